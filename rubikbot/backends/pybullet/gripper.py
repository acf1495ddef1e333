"""A parallel-jaw gripper (our URDF in rubikbot/backends/assets/) driven by a constraint.

The palm is a dynamic body held by a fixed constraint to the world whose target pose is changed every
physics step (`drive_to`); the two fingers are prismatic joints under position control with a force
limit. A closed gripper holds what its pads touch through grasp constraints created from the contacts
(`grip`), and lets go by removing them (`release`).
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from rubikbot.backends.pybullet import geometry as g
from rubikbot.backends.pybullet.cube import GROUP_CUBE, GROUP_WORLD

ASSETS = Path(__file__).resolve().parent.parent / "assets"
URDF = ASSETS / "parallel_gripper.urdf"


def gripper_urdf(pad_m: float, pad_thickness_m: float = 0.003) -> Path:
    """The gripper URDF with its pads resized to `pad_m` (a square pad), written to a temporary file."""
    tree = ET.parse(URDF)
    for link in tree.getroot().iter("link"):
        for tag in ("visual", "collision"):
            for el in link.iter(tag):
                if el.get("name") != "pad":
                    continue
                box = el.find("geometry/box")
                box.set("size", f"{pad_m:.6f} {pad_thickness_m:.6f} {pad_m:.6f}")
    out = Path(tempfile.mkdtemp(prefix="rubikbot-gripper-")) / "parallel_gripper.urdf"
    tree.write(out)
    return out


class Gripper:
    def __init__(self, world, name: str, urdf: Path, position, rotation, drive_force: float = 400.0,
                 jaw_force: float = 30.0) -> None:
        self.world = world
        self.p = p = world.p
        self.name = name
        self.body = p.loadURDF(str(urdf), list(position), g.quat_from_matrix(rotation),
                               flags=p.URDF_USE_INERTIA_FROM_FILE)
        self.jaws = []
        self.pads = []
        for j in range(p.getNumJoints(self.body)):
            info = p.getJointInfo(self.body, j)
            if info[1].decode().startswith("jaw_"):
                self.jaws.append(j)
                self.pads.append(j)  # each finger link carries its pad (link index == joint index)
        for link in range(-1, p.getNumJoints(self.body)):
            p.setCollisionFilterGroupMask(self.body, link, GROUP_WORLD, GROUP_WORLD | GROUP_CUBE)
            p.changeDynamics(self.body, link, lateralFriction=1.5, linearDamping=0.0, angularDamping=0.0)
        self.drive_force = drive_force
        self.jaw_force = jaw_force
        self.drive = p.createConstraint(self.body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                        list(position), childFrameOrientation=g.quat_from_matrix(rotation))
        p.changeConstraint(self.drive, maxForce=drive_force)
        self.target = (np.asarray(position, float), np.asarray(rotation, float))
        self.grips: list[int] = []
        self.gripped: list[int] = []
        self.jaw_target = 0.05
        self.mounted: tuple[int, int] | None = None

    def mount(self, body: int, link: int, offset=(0.0, 0.0, 0.0), axes=None, force: float = 5000.0) -> None:
        """Fix the gripper rigidly to a robot link, its frame at `offset` in the link frame with the
        link-frame axes `axes` (columns h, p, t), instead of driving it through the world; the arm
        then carries it."""
        p = self.p
        p.removeConstraint(self.drive)
        rot = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
        # constraint frames are given relative to the link's centre of mass frame
        info = p.getDynamicsInfo(body, link)
        inv_pos, inv_orn = p.invertTransform(info[3], info[4])
        frame_pos, frame_orn = p.multiplyTransforms(inv_pos, inv_orn, list(map(float, offset)),
                                                    g.quat_from_matrix(rot))
        ls = p.getLinkState(body, link, computeForwardKinematics=1)
        pos, orn = p.multiplyTransforms(ls[4], ls[5], list(map(float, offset)), g.quat_from_matrix(rot))
        p.resetBasePositionAndOrientation(self.body, pos, orn)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        self.drive = p.createConstraint(body, link, self.body, -1, p.JOINT_FIXED, [0, 0, 0], frame_pos,
                                        [0, 0, 0], parentFrameOrientation=frame_orn)
        p.changeConstraint(self.drive, maxForce=force)
        self.mounted = (body, link)

    def masses(self) -> list[tuple[int, float]]:
        """(link, mass) of the gripper's base (-1) and fingers."""
        return [(link, self.p.getDynamicsInfo(self.body, link)[0])
                for link in range(-1, self.p.getNumJoints(self.body))]

    # -- pose ----------------------------------------------------------------------------------------

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, q = self.p.getBasePositionAndOrientation(self.body)
        return np.array(pos), g.matrix_from_quat(q)

    def drive_to(self, position, rotation, force: float | None = None) -> None:
        self.target = (np.asarray(position, float), np.asarray(rotation, float))
        self.p.changeConstraint(self.drive, jointChildPivot=list(map(float, position)),
                                jointChildFrameOrientation=g.quat_from_matrix(rotation),
                                maxForce=self.drive_force if force is None else force)

    def teleport(self, position, rotation) -> None:
        """Kinematic move (transit): put the gripper at a pose at once (and its drive target)."""
        self.p.resetBasePositionAndOrientation(self.body, list(map(float, position)),
                                               g.quat_from_matrix(rotation))
        self.p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        self.drive_to(position, rotation)

    # -- jaws ----------------------------------------------------------------------------------------

    def jaw_positions(self) -> list[float]:
        return [self.p.getJointState(self.body, j)[0] for j in self.jaws]

    def set_jaws(self, opening: float, force: float | None = None) -> None:
        """Command each pad's inner face to `opening` metres from the centre line."""
        self.jaw_target = opening
        for j in self.jaws:
            self.p.setJointMotorControl2(self.body, j, self.p.POSITION_CONTROL, targetPosition=opening,
                                         force=self.jaw_force if force is None else force, maxVelocity=0.08)

    def reset_jaws(self, opening: float) -> None:
        for j in self.jaws:
            self.p.resetJointState(self.body, j, opening)
        self.set_jaws(opening)

    # -- contacts and grips -------------------------------------------------------------------------

    def pad_contacts(self, bodies) -> list[list[tuple[int, float, np.ndarray]]]:
        """Per pad: (body, normal force, contact point on the pad) for every contact with `bodies`."""
        out = []
        wanted = set(bodies)
        for link in self.pads:
            found = []
            for c in self.p.getContactPoints(bodyA=self.body, linkIndexA=link):
                if c[2] in wanted:
                    found.append((c[2], float(c[9]), np.array(c[5])))
            out.append(found)
        return out

    def grip(self, bodies, force: float) -> None:
        """Hold each body (fixed constraint palm -> body at the current relative pose)."""
        p = self.p
        bp, bq = p.getBasePositionAndOrientation(self.body)
        ip, iq = p.invertTransform(bp, bq)
        for b in bodies:
            cp, cq = p.getBasePositionAndOrientation(b)
            rp, rq = p.multiplyTransforms(ip, iq, cp, cq)
            cid = p.createConstraint(self.body, -1, b, -1, p.JOINT_FIXED, [0, 0, 0], rp, [0, 0, 0],
                                     parentFrameOrientation=rq, childFrameOrientation=[0, 0, 0, 1])
            p.changeConstraint(cid, maxForce=force)
            self.grips.append(cid)
            self.gripped.append(b)

    def release(self) -> None:
        for cid in self.grips:
            self.p.removeConstraint(cid)
        self.grips = []
        self.gripped = []

    @property
    def holding(self) -> bool:
        return bool(self.grips)
