"""The robot in the simulation: a URDF with two arms driven by joint position/velocity control.

The robot is data (the profile's `kinematics` section: URDF, base pose, torso height, per arm its
joint names, tool link and home configuration); nothing here names a PR2 joint. `ArmRobot` loads the
URDF as a fixed-base multibody into the physics `World`, holds the torso, and drives each arm's joints
with `POSITION_CONTROL` (target positions and velocities, forces capped at the URDF's effort limits).

Inverse and forward kinematics run on a second, kinematic-only pybullet client with the same URDF
(`KinematicModel`), so solving IK never disturbs the physics state.

The arms are spring-counterbalanced on the real robot; here the counterbalance is modelled by
compensating gravity on the robot's links exactly (the world then applies gravity only to the free
bodies; see `World.gravity_bodies`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, NamedTuple, Sequence

import numpy as np

from rubikbot.backends.pybullet import geometry as g
from rubikbot.kinematics.ik import refine_within_limits, relative_quaternion


@dataclass(frozen=True)
class ArmDescription:
    """One arm of the robot: its joints (shoulder to wrist), the link whose frame is the tool frame
    (x = approach direction h, y = pinch axis p, z = h x p, origin between the fingertips) and its
    home configuration (radians, in joint order)."""

    joints: tuple[str, ...]
    tool_link: str
    home: tuple[float, ...]
    finger_joints: tuple[str, ...] = ()
    """The robot's own finger joints: the first drives, the others follow it through gear constraints
    with the ratios of the URDF's <mimic> tags (pybullet does not honour <mimic>)."""
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """From the tool link's origin to the gripper frame's origin (midway between the pads), tool frame."""
    tool_axes: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    """The gripper frame's axes h (approach), p (pinch), t = h x p in tool-link coordinates."""
    prefix: str = ""
    """What the simulated body's URDF puts before this arm's joint and link names: arms with URDFs of
    their own are merged into one body, each arm's names under `<arm>/` (`merged_urdf`)."""

    def body_name(self, name: str) -> str:
        """A joint or link of this arm as the simulated body names it."""
        return self.prefix + name

    def grip_in_tool(self) -> tuple[np.ndarray, np.ndarray]:
        """The gripper frame in the tool link's frame: (origin, rotation whose columns are h, p, t)."""
        return np.array(self.tool_offset, dtype=float), np.array(self.tool_axes, dtype=float).T


class TableTop(NamedTuple):
    """A static table: the height of its top and its rectangle in the world's xy plane (m)."""

    top_z: float
    centre: tuple[float, float]
    half_size: tuple[float, float]


@dataclass(frozen=True)
class RobotDescription:
    """What the simulator needs of a robot: where its URDF is and how it stands."""

    name: str
    urdf: Path
    base_position: tuple[float, float, float]
    base_quaternion: tuple[float, float, float, float]
    arms: Mapping[str, ArmDescription]
    fixed_joints: Mapping[str, float]
    """Joints held at a value during the whole run (the torso lift, the head), by name."""
    cube_position: tuple[float, float, float]
    """The cube's working position (its centre) in the world frame."""
    camera_link: str | None = None
    """The link of the head camera (its optical frame: z forward, x right, y down)."""
    head_joints: tuple[str, str] | None = None
    """Pan and tilt joints that point the head camera at the cube."""
    table: TableTop | None = None
    """The table the arms stand on, when the scene must have it where the robot stands (arms with URDFs
    of their own, on one table at their bases' height); None: a table under the cube that catches it."""


@dataclass(frozen=True)
class JointLimits:
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray

    @property
    def bounded(self) -> np.ndarray:
        """Which joints have position limits (continuous joints have lower > upper in pybullet)."""
        return self.lower <= self.upper

    def within(self, q: np.ndarray, slack: float = 1e-6) -> bool:
        b = self.bounded
        return bool(np.all(~b | ((q >= self.lower - slack) & (q <= self.upper + slack))))

    def wrap_near(self, q: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Continuous joints moved by whole turns to lie within half a turn of `reference`."""
        turns = np.round((q - reference) / (2 * math.pi))
        return np.where(self.bounded, q, q - 2 * math.pi * turns)


@dataclass(frozen=True)
class IkSolution:
    q: np.ndarray
    position_error_m: float
    rotation_error_rad: float
    ok: bool
    """Within tolerance and within the joint limits."""


class KinematicModel:
    """The robot's URDF in its own kinematic-only DIRECT client: IK and FK without touching physics."""

    def __init__(self, robot: RobotDescription) -> None:
        import pybullet
        from pybullet_utils import bullet_client

        from rubikbot.backends.pybullet.world import quiet_stdout

        with quiet_stdout((1, 2)):
            self.p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
            self.body = _load(self.p, robot)
        self.index = _joint_index(self.p, self.body)
        self.links = _link_index(self.p, self.body)
        self.movable = [j for j in range(self.p.getNumJoints(self.body))
                        if self.p.getJointInfo(self.body, j)[2] != self.p.JOINT_FIXED]
        for name, value in robot.fixed_joints.items():
            self.p.resetJointState(self.body, self.index[name], value)
        self.position = {j: k for k, j in enumerate(self.movable)}

    def set(self, joints: Sequence[int], q: Sequence[float]) -> None:
        for j, v in zip(joints, q):
            self.p.resetJointState(self.body, j, float(v))

    def link_pose(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """A link's world frame (-1: the base) in the twin's current configuration."""
        if link < 0:
            bp, bq = self.p.getBasePositionAndOrientation(self.body)
            return np.array(bp), g.matrix_from_quat(bq)
        ls = self.p.getLinkState(self.body, link, computeForwardKinematics=1)
        return np.array(ls[4]), g.matrix_from_quat(ls[5])

    def fk(self, joints: Sequence[int], q: Sequence[float], link: int) -> tuple[np.ndarray, np.ndarray]:
        self.set(joints, q)
        ls = self.p.getLinkState(self.body, link, computeForwardKinematics=1)
        return np.array(ls[4]), g.matrix_from_quat(ls[5])

    def ik(self, joints: Sequence[int], link: int, position, rotation, seeds: Sequence[Sequence[float]],
           limits: "JointLimits", tolerance_m: float = 1e-4, tolerance_rad: float = 1e-3,
           random_seeds: int = 12, rng: np.random.Generator | None = None) -> "IkSolution":
        """Joint values of `joints` putting `link` at the pose, within `limits`.

        From each seed in turn: first damped least squares on the arm's Jacobian clamped to the
        limits, straight from the seed (the nearest solution: the arm stays on its branch), then
        pybullet's IK with every other joint damped so that only the arm moves, refined the same way;
        then the same from random configurations inside the limits. The first solution within tolerance and
        limits wins. Continuous joints are wrapped to the turn nearest the first seed."""
        p = self.p
        # calculateInverseKinematics takes its target in the base's frame (as in rubikbot.kinematics.ik)
        base_position, base_quaternion = p.getBasePositionAndOrientation(self.body)
        base_rotation = g.matrix_from_quat(base_quaternion)
        ik_position = (base_rotation.T @ (np.asarray(position, float) - np.array(base_position))).tolist()
        ik_quaternion = relative_quaternion(base_quaternion, g.quat_from_matrix(rotation))
        cols = [self.position[j] for j in joints]
        damping = [0.01 if j in set(joints) else 1000.0 for j in self.movable]
        rng = rng or np.random.default_rng(0)
        reference = np.asarray(seeds[0], float)
        candidates = [np.asarray(s, float) for s in seeds]
        lo = np.where(limits.bounded, limits.lower, -math.pi)
        hi = np.where(limits.bounded, limits.upper, math.pi)
        lo_clamp = np.where(limits.bounded, limits.lower, -np.inf)
        hi_clamp = np.where(limits.bounded, limits.upper, np.inf)
        goal_position, goal_rotation = np.asarray(position, float), np.asarray(rotation, float)

        def refined(q: np.ndarray) -> tuple[np.ndarray, float, float]:
            q = refine_within_limits(lambda q: self.fk(joints, q, link), lambda q: self._jacobian(joints, link),
                                     np.clip(q, lo_clamp, hi_clamp), goal_position, goal_rotation,
                                     lo_clamp, hi_clamp, free_blocked=True)
            pos, rot = self.fk(joints, q, link)
            return q, float(np.linalg.norm(pos - goal_position)), g.rotation_angle(rot @ goal_rotation.T)

        best = IkSolution(reference, math.inf, math.inf, False)
        k = 0
        while k < len(candidates) + random_seeds:
            q = candidates[k] if k < len(candidates) else rng.uniform(lo, hi)
            k += 1
            if k <= len(candidates):  # the solution nearest a given seed first
                near, e_pos, e_rot = refined(q)
                if e_pos < tolerance_m and e_rot < tolerance_rad and limits.within(near):
                    return IkSolution(limits.wrap_near(near, reference), e_pos, e_rot, True)
            for _ in range(12):
                self.set(joints, q)
                sol = p.calculateInverseKinematics(self.body, link, ik_position, ik_quaternion,
                                                   jointDamping=damping, maxNumIterations=100,
                                                   residualThreshold=1e-7)
                q = limits.wrap_near(np.array([sol[c] for c in cols]), reference)
                pos, rot = self.fk(joints, q, link)
                e_pos = float(np.linalg.norm(pos - np.asarray(position)))
                e_rot = g.rotation_angle(rot @ np.asarray(rotation).T)
                if e_pos < tolerance_m and e_rot < tolerance_rad:
                    break
            ok = e_pos < tolerance_m and e_rot < tolerance_rad and limits.within(q)
            if not ok:  # a joint past its limit (or no convergence): the rest of the arm makes up for it
                q, e_pos, e_rot = refined(q)
                ok = e_pos < tolerance_m and e_rot < tolerance_rad and limits.within(q)
            if ok:
                return IkSolution(q, e_pos, e_rot, True)
            if limits.within(q) and e_pos + 0.05 * e_rot < best.position_error_m + 0.05 * best.rotation_error_rad:
                best = IkSolution(q, e_pos, e_rot, False)
        return best

    def _jacobian(self, joints: Sequence[int], link: int) -> np.ndarray:
        """The world-frame 6 x len(joints) Jacobian of `link`'s frame origin in the current configuration."""
        p = self.p
        state = p.getLinkState(self.body, link, computeForwardKinematics=1)
        inverse = p.invertTransform(state[0], state[1])   # calculateJacobian wants the point in the COM frame
        local = p.multiplyTransforms(inverse[0], inverse[1], state[4], state[5])[0]
        q_all = [p.getJointState(self.body, j)[0] for j in self.movable]
        zeros = [0.0] * len(self.movable)
        jt, jr = p.calculateJacobian(self.body, link, local, q_all, zeros, zeros)
        base = g.matrix_from_quat(p.getBasePositionAndOrientation(self.body)[1])
        cols = [self.position[j] for j in joints]
        return np.vstack([base @ np.array(jt)[:, cols], base @ np.array(jr)[:, cols]])

    def close(self) -> None:
        try:
            self.p.disconnect()
        except Exception:  # pragma: no cover - already gone
            pass


@dataclass
class Tracking:
    """Arm tracking: distance between where the controller is told to put the tool and where it is."""

    samples: int = 0
    total_m: float = 0.0
    max_m: float = 0.0

    def add(self, error_m: float) -> None:
        self.samples += 1
        self.total_m += error_m
        self.max_m = max(self.max_m, error_m)


class Arm:
    """One arm of the simulated robot: joints, limits, its tool link, and the commanded trajectory."""

    def __init__(self, robot: "ArmRobot", name: str, desc: ArmDescription) -> None:
        p = robot.p
        self.robot = robot
        self.name = name
        self.desc = desc
        missing = [j for j in desc.joints if desc.body_name(j) not in robot.index]
        if missing:
            raise ValueError(f"{robot.desc.urdf.name}: arm {name}: no joint {missing[0]!r} in the URDF")
        tool = desc.body_name(desc.tool_link)
        if tool not in robot.kin.links:
            raise ValueError(f"{robot.desc.urdf.name}: arm {name}: no link {desc.tool_link!r} in the URDF")
        self.joints = [robot.index[desc.body_name(j)] for j in desc.joints]
        kin = robot.kin
        self.kin_joints = [kin.index[desc.body_name(j)] for j in desc.joints]
        self.kin_tool = kin.links[tool]
        info = [p.getJointInfo(robot.body, j) for j in self.joints]
        self.limits = JointLimits(np.array([i[8] for i in info]), np.array([i[9] for i in info]),
                                  np.array([i[10] for i in info]), np.array([i[11] for i in info]))
        self.home = np.array(desc.home, dtype=float)
        self.command = self.home.copy()
        self.command_velocity = np.zeros(len(self.joints))
        self.tracking = Tracking()
        fingers = [desc.body_name(j) for j in desc.finger_joints]
        missing = [j for j in fingers if j not in robot.index or j not in robot.kin.index]
        if missing:
            raise ValueError(f"{robot.desc.urdf.name}: arm {name}: no joint {missing[0]!r} in the URDF")
        self.fingers = [robot.index[j] for j in fingers]
        self.grip_offset, self.grip_axes = desc.grip_in_tool()
        # the tool link is merged into a moving link of the physics body: the gripper frame in it
        self.anchor, anchor_pos, anchor_rot = robot.frame(tool)
        self.anchor_grip = (anchor_pos + anchor_rot @ self.grip_offset, anchor_rot @ self.grip_axes)

    # -- state ---------------------------------------------------------------------------------------

    def q(self) -> np.ndarray:
        return np.array([s[0] for s in self.robot.p.getJointStates(self.robot.body, self.joints)])

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The gripper frame (pad midpoint; axes h, p, t) where the arm's joints put it now."""
        return self.robot.pose_in(self.anchor, *self.anchor_grip)

    def commanded_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The gripper frame where the commanded joints would put it."""
        return self.grip_pose_at(self.command)

    def grip_pose_at(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The gripper frame where the joints at `q` would put it."""
        return self._grip_of_tool(*self.robot.kin.fk(self.kin_joints, q, self.kin_tool))

    def _grip_of_tool(self, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pos + rot @ self.grip_offset, rot @ self.grip_axes

    def _tool_of_grip(self, pos, rot) -> tuple[np.ndarray, np.ndarray]:
        tool_rot = np.asarray(rot, float) @ self.grip_axes.T
        return np.asarray(pos, float) - tool_rot @ self.grip_offset, tool_rot

    def tracking_error(self) -> float:
        """How far (m) the tool is from where the commanded joints would put it."""
        return float(np.linalg.norm(self.tool_pose()[0] - self.commanded_pose()[0]))

    # -- control -------------------------------------------------------------------------------------

    def reset(self, q: Sequence[float]) -> None:
        """Put the arm at q at once (scene set-up only) and hold it there."""
        q = np.asarray(q, dtype=float)
        for j, v in zip(self.joints, q):
            self.robot.p.resetJointState(self.robot.body, j, float(v), 0.0)
        self.drive(q, np.zeros(len(q)))

    def drive(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Position/velocity control toward (q, qd), each joint's force capped at its effort limit."""
        self.command = np.asarray(q, dtype=float)
        self.command_velocity = np.clip(qd, -self.limits.velocity, self.limits.velocity)
        self.robot.p.setJointMotorControlArray(
            self.robot.body, self.joints, self.robot.p.POSITION_CONTROL,
            targetPositions=self.command.tolist(), targetVelocities=self.command_velocity.tolist(),
            forces=self.limits.effort.tolist(),
            positionGains=[self.robot.position_gain] * len(self.joints),
            velocityGains=[self.robot.velocity_gain] * len(self.joints))

    def ik(self, position, rotation, near: Sequence[float] | None = None, random_seeds: int = 12) -> IkSolution:
        """Joints putting the gripper frame at the pose, from `near` (default: the current command) first, so that
        the solution is the nearby one and wrist rolls stay continuous, then the home configuration,
        then random configurations."""
        first = self.command if near is None else np.asarray(near, float)
        tool_pos, tool_rot = self._tool_of_grip(position, rotation)
        return self.robot.kin.ik(self.kin_joints, self.kin_tool, tool_pos, tool_rot, [first, self.home],
                                 self.limits, random_seeds=random_seeds)

    def set_fingers(self, angle: float) -> None:
        """Drive the finger joint to `angle`; its mimics follow through the gear constraints."""
        if not self.fingers:
            return
        p = self.robot.p
        p.setJointMotorControl2(self.robot.body, self.fingers[0], p.POSITION_CONTROL, targetPosition=angle,
                                force=self.robot.finger_force)


class ArmRobot:
    """The robot body in the physics world, its arms, and its kinematic twin."""

    position_gain = 0.3
    velocity_gain = 1.0
    finger_force = 20.0

    def __init__(self, world, desc: RobotDescription) -> None:
        from rubikbot.backends.pybullet.world import quiet_stdout

        self.world = world
        self.p = p = world.p
        self.desc = desc
        self.kin = KinematicModel(desc)
        for name in list(desc.fixed_joints) + list(desc.head_joints or ()):
            if name not in self.kin.index:
                raise ValueError(f"{desc.urdf.name}: no joint {name!r} in the URDF")
        with quiet_stdout((1, 2)):  # the URDF importer warns about frame links without inertia
            self.body = _load(p, desc, simplified=True)
        self.index = _joint_index(p, self.body)
        self.links = _link_index(p, self.body)
        self.mimics = _mimic_multipliers(desc.urdf)
        n = p.getNumJoints(self.body)
        movable = [j for j in range(n) if p.getJointInfo(self.body, j)[2] != p.JOINT_FIXED]
        # no joint friction motors: only the controllers below act
        p.setJointMotorControlArray(self.body, movable, p.VELOCITY_CONTROL, forces=[0.0] * len(movable))
        for name, value in desc.fixed_joints.items():
            self.hold(name, value)
        self.arms = {name: Arm(self, name, a) for name, a in desc.arms.items()}
        for arm in self.arms.values():
            arm.reset(arm.home)
            self._gear_fingers(arm)
        self._filter_collisions()
        self.counterbalanced = [(self.body, self._links_of_arms())]
        self._finger_table = self._finger_openings()
        self.head = self._point_head(np.asarray(desc.cube_position, float)) if desc.head_joints else None

    def frame(self, link: str) -> tuple[int, np.ndarray, np.ndarray]:
        """Where a URDF link sits in the physics body, whose fixed links are merged: (the moving link
        it was merged into, -1 for the base; its pose in that link's frame)."""
        kin = self.kin
        k = kin.links.get(link)
        if k is None:
            raise ValueError(f"{self.desc.urdf.name}: no link {link!r} in the URDF")
        anchor = k
        while anchor >= 0 and kin.p.getJointInfo(kin.body, anchor)[12].decode() not in self.links:
            anchor = kin.p.getJointInfo(kin.body, anchor)[16]
        pos, rot = kin.link_pose(k)
        if anchor < 0:
            apos, arot = kin.link_pose(-1)
            index = -1
        else:
            apos, arot = kin.link_pose(anchor)
            index = self.links[kin.p.getJointInfo(kin.body, anchor)[12].decode()]
        return index, arot.T @ (pos - apos), arot.T @ rot

    def pose_in(self, link: int, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The world pose of a frame given in a physics link's frame."""
        if link < 0:
            bp, bq = self.p.getBasePositionAndOrientation(self.body)
            lpos, lrot = np.array(bp), g.matrix_from_quat(bq)
        else:
            ls = self.p.getLinkState(self.body, link, computeForwardKinematics=1)
            lpos, lrot = np.array(ls[4]), g.matrix_from_quat(ls[5])
        return lpos + lrot @ pos, lrot @ rot

    def _filter_collisions(self) -> None:
        """The arms' links collide with the cube only (never with the table, the mounted jaw model or
        each other); the robot's own fingers, replaced by the jaw model, and the rest of the body
        collide with nothing."""
        from rubikbot.backends.pybullet.cube import GROUP_CUBE, GROUP_ROBOT

        p = self.p
        fingers = {j for arm in self.arms.values() for j in arm.fingers}
        arm_links = {link for link, _m in self._links_of_arms()}
        for link in range(-1, p.getNumJoints(self.body)):
            if link in arm_links and link not in fingers:
                p.setCollisionFilterGroupMask(self.body, link, GROUP_ROBOT, GROUP_CUBE)
            else:
                p.setCollisionFilterGroupMask(self.body, link, 0, 0)

    def hold(self, joint: str, value: float) -> None:
        j = self.index[joint]
        self.p.resetJointState(self.body, j, value, 0.0)
        self.p.setJointMotorControl2(self.body, j, self.p.POSITION_CONTROL, targetPosition=value,
                                     force=self.p.getJointInfo(self.body, j)[10] or 100.0)

    def _gear_fingers(self, arm: Arm) -> None:
        """Tie each mimic finger joint to the driving one with a gear constraint (ratio from the URDF's
        mimic multiplier: pybullet does not honour <mimic>)."""
        p = self.p
        if not arm.fingers:
            return
        lead = arm.fingers[0]
        for j in arm.fingers[1:]:
            ratio = self.mimic_ratio(j)
            c = p.createConstraint(self.body, lead, self.body, j, p.JOINT_GEAR, [0, 0, 1], [0, 0, 0], [0, 0, 0])
            # gear constraint: q_lead * gearRatio + q_child = 0 in pybullet's sign convention
            p.changeConstraint(c, gearRatio=-ratio, maxForce=1000.0, erp=0.8)
            p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, force=0.0)

    def mimic_ratio(self, joint: int) -> float:
        """The URDF's mimic multiplier of a finger joint (1 when it names none)."""
        return self.mimics.get(self.p.getJointInfo(self.body, joint)[1].decode(), ("", 1.0))[1]

    def _links_of_arms(self) -> list[tuple[int, float]]:
        """(link, mass) of every link the arms carry (from their first joint outward)."""
        p = self.p
        parents = {j: p.getJointInfo(self.body, j)[16] for j in range(p.getNumJoints(self.body))}
        roots = {arm.joints[0] for arm in self.arms.values()}
        out = []
        for link in range(p.getNumJoints(self.body)):
            k = link
            while k >= 0 and k not in roots:
                k = parents[k]
            if k in roots:
                out.append((link, p.getDynamicsInfo(self.body, link)[0]))
        return out

    def counterbalance_bodies(self, bodies: Sequence[tuple[int, Sequence[tuple[int, float]]]]) -> None:
        """Also carry the weight of these bodies' links (a gripper mounted on an arm)."""
        self.counterbalanced.extend((b, list(links)) for b, links in bodies)

    def counterbalance(self, g_z: float) -> None:
        """Cancel gravity on the arms and what they carry (the robot's spring counterbalance): call
        before each physics step. (pybullet's module functions are called directly: the bullet
        client's per-call wrapper costs more than the call at this rate.)"""
        import pybullet

        cid = self.p._client
        apply = pybullet.applyExternalForce
        for body, links in self.counterbalanced:
            arm_links = [link for link, _m in links if link >= 0]
            coms = {link: st[0] for link, st in zip(arm_links, pybullet.getLinkStates(
                body, arm_links, physicsClientId=cid))} if arm_links else {}
            for link, mass in links:
                com = coms[link] if link >= 0 else pybullet.getBasePositionAndOrientation(
                    body, physicsClientId=cid)[0]
                apply(body, link, (0.0, 0.0, -mass * g_z), com, pybullet.WORLD_FRAME, physicsClientId=cid)

    # -- fingers -------------------------------------------------------------------------------------

    def _finger_openings(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(finger angles, openings): how far each fingertip stands from the centre line (m) at each
        angle of the driving finger joint, measured on the kinematic twin (0 when closed)."""
        arm = next((a for a in self.arms.values() if a.fingers), None)
        if arm is None:
            return None
        kin = self.kin
        names = [arm.desc.body_name(n) for n in arm.desc.finger_joints]
        fingers = [kin.index[n] for n in names]
        lead = fingers[0]
        info = kin.p.getJointInfo(kin.body, lead)
        tips = [j for j in fingers if not any(kin.p.getJointInfo(kin.body, k)[16] == j for k in fingers)]
        angles = np.linspace(max(0.0, info[8]), info[9], 40)
        ratios = [1.0] + [self.mimics.get(n, ("", 1.0))[1] for n in names[1:]]
        spans = []
        for a in angles:
            kin.set(fingers, [a * r for r in ratios])
            pts = [np.array(kin.p.getLinkState(kin.body, j, computeForwardKinematics=1)[4]) for j in tips]
            spans.append(float(np.linalg.norm(pts[0] - pts[-1])) if len(pts) > 1 else 0.0)
        spans = np.array(spans)
        return angles, (spans - spans[0]) / 2.0

    def finger_angle(self, opening: float) -> float:
        """The driving finger joint's angle that opens the robot's fingertips to `opening` (m from the
        centre line), so the robot's own fingers show what the jaw model does."""
        if self._finger_table is None:
            return 0.0
        angles, openings = self._finger_table
        return float(np.interp(opening, openings, angles))

    # -- head ----------------------------------------------------------------------------------------

    def _point_head(self, target: np.ndarray) -> tuple[float, float]:
        """Pan and tilt that point the camera's optical axis at `target` (Newton steps on the
        kinematic twin), held in the physics."""
        pan, tilt = self.desc.head_joints
        joints = [self.kin.index[pan], self.kin.index[tilt]]
        q = np.zeros(2)

        def angles(q):
            eye, forward, _up = self._camera_frame(joints, q)
            d = target - eye
            want = np.array([math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1]))])
            have = np.array([math.atan2(forward[1], forward[0]),
                             math.atan2(forward[2], math.hypot(forward[0], forward[1]))])
            return (want - have + math.pi) % (2 * math.pi) - math.pi

        for _ in range(8):
            e = angles(q)
            if np.max(np.abs(e)) < 1e-5:
                break
            jac = np.zeros((2, 2))
            for k in range(2):
                dq = np.zeros(2)
                dq[k] = 1e-4
                jac[:, k] = (e - angles(q + dq)) / 1e-4
            q = q + np.linalg.lstsq(jac, e, rcond=None)[0]
        self.hold(pan, float(q[0]))
        self.hold(tilt, float(q[1]))
        return float(q[0]), float(q[1])

    def _camera_frame(self, joints, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        link = self.kin.links[self.desc.camera_link]
        pos, rot = self.kin.fk(joints, q, link)
        return pos, rot[:, 2], -rot[:, 1]  # optical frame: z forward, y down

    def look_at(self, target) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The head camera's (eye, forward, up) in the world, the head pointed at `target`."""
        if self.desc.camera_link is None:
            raise ValueError(f"{self.desc.name}: the robot description names no camera link")
        if self.desc.head_joints:
            self.head = self._point_head(np.asarray(target, dtype=float))
        link, pos, rot = self.frame(self.desc.camera_link)
        eye, rot = self.pose_in(link, pos, rot)
        return eye, rot[:, 2], -rot[:, 1]

    def close(self) -> None:
        self.kin.close()


def _load(p, desc: RobotDescription, simplified: bool = False) -> int:
    """The robot's body: the URDF as it is (the kinematic twin), or `simplified` for the physics: every
    joint the simulation does not move made fixed and merged into its parent link (the PR2's casters,
    wheels, laser and frame links: 81 links become 25, and a physics step costs 2.5 times less)."""
    flags = p.URDF_USE_INERTIA_FROM_FILE
    path = desc.urdf
    if simplified:
        path = _simplified_urdf(desc)
        flags |= p.URDF_MERGE_FIXED_LINKS
    return p.loadURDF(str(path), list(desc.base_position), list(desc.base_quaternion),
                      useFixedBase=True, flags=flags)


_SIMPLIFIED: dict[tuple, Path] = {}


def _simplified_urdf(desc: RobotDescription) -> Path:
    """A copy of the URDF (written once per process) in which only the arms', fingers', head and
    held joints move; mesh paths made absolute; frame links without <inertial> given a negligible
    one (pybullet's default, 1 kg and 1 kg m^2, would make the PR2's wrist a flywheel)."""
    import tempfile
    import xml.etree.ElementTree as ET

    keep = {a.body_name(j) for a in desc.arms.values() for j in (*a.joints, *a.finger_joints)}
    keep |= set(desc.fixed_joints) | set(desc.head_joints or ())
    key = (str(desc.urdf), desc.urdf.stat().st_mtime_ns, tuple(sorted(keep)))
    if key in _SIMPLIFIED and _SIMPLIFIED[key].is_file():
        return _SIMPLIFIED[key]
    tree = ET.parse(desc.urdf)
    root = tree.getroot()
    for joint in root.iter("joint"):
        if joint.get("name") not in keep:
            joint.set("type", "fixed")
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((desc.urdf.parent / name).resolve()))
    for link in root.iter("link"):
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value="0.0001")
            ET.SubElement(inertial, "inertia", ixx="1e-8", iyy="1e-8", izz="1e-8", ixy="0", ixz="0", iyz="0")
    out = Path(tempfile.mkdtemp(prefix="rubikbot-robot-")) / desc.urdf.name
    tree.write(out)
    _SIMPLIFIED[key] = out
    return out


def _joint_index(p, body: int) -> dict[str, int]:
    return {p.getJointInfo(body, j)[1].decode(): j for j in range(p.getNumJoints(body))}


def _link_index(p, body: int) -> dict[str, int]:
    return {p.getJointInfo(body, j)[12].decode(): j for j in range(p.getNumJoints(body))}


def _mimic_multipliers(urdf: Path) -> dict[str, tuple[str, float]]:
    """joint name -> (the joint it mimics, multiplier), from the URDF's <mimic> tags."""
    import xml.etree.ElementTree as ET

    out = {}
    for joint in ET.parse(urdf).getroot().iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            out[joint.get("name")] = (mimic.get("joint"), float(mimic.get("multiplier", "1")))
    return out


def smooth(a: float) -> tuple[float, float]:
    """A minimum-jerk time scaling s(a) on [0, 1] and its derivative ds/da (zero speed at both ends)."""
    a = min(1.0, max(0.0, a))
    return 10 * a ** 3 - 15 * a ** 4 + 6 * a ** 5, 30 * a ** 2 - 60 * a ** 3 + 30 * a ** 4


def joint_path(start: np.ndarray, end: np.ndarray) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
    """q(a), dq/da of a straight joint-space move with minimum-jerk timing (a in [0, 1])."""
    delta = end - start

    def at(a: float):
        s, ds = smooth(a)
        return start + delta * s, delta * ds

    return at


class ArmBody(NamedTuple):
    """An arm that brings its own URDF: its name in the profile, the URDF, and where its base stands."""

    name: str
    urdf: Path
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]


def merged_urdf(arms: Sequence[ArmBody]) -> Path:
    """One URDF carrying arms that have URDFs of their own: a `world` root link, and each arm's links
    and joints renamed `<arm>/<name>` under a fixed joint at the arm's base pose. Mesh paths are made
    absolute. Written once into the temporary folder, under a name given by its content."""
    import hashlib
    import tempfile
    import xml.etree.ElementTree as ET

    from rubikbot.files import mesh_path, write_atomic
    from rubikbot.kinematics.robot import pybullet_module

    root = ET.Element("robot", name="+".join(arm.name for arm in arms))
    ET.SubElement(root, "link", name="world")
    for arm in arms:
        prefix = f"{arm.name}/"
        part = ET.parse(arm.urdf).getroot()
        for mesh in part.iter("mesh"):
            mesh.set("filename", str(mesh_path(arm.urdf.parent, mesh.get("filename", ""))))
        children = {j.find("child").get("link") for j in part.iter("joint")}
        first = next(link.get("name") for link in part.findall("link") if link.get("name") not in children)
        for link in part.findall("link"):
            link.set("name", prefix + link.get("name"))
            root.append(link)
        for joint in part.findall("joint"):
            joint.set("name", prefix + joint.get("name"))
            for tag in ("parent", "child"):
                joint.find(tag).set("link", prefix + joint.find(tag).get("link"))
            mimic = joint.find("mimic")
            if mimic is not None:
                mimic.set("joint", prefix + mimic.get("joint"))
            root.append(joint)
        for material in part.findall("material"):
            root.append(material)
        mount = ET.SubElement(root, "joint", name=f"{prefix}mount", type="fixed")
        ET.SubElement(mount, "parent", link="world")
        ET.SubElement(mount, "child", link=prefix + first)
        rpy = pybullet_module().getEulerFromQuaternion(list(arm.quaternion))   # URDF order: roll, pitch, yaw
        ET.SubElement(mount, "origin", xyz=" ".join(map(repr, map(float, arm.position))),
                      rpy=" ".join(map(repr, rpy)))
    text = ET.tostring(root, encoding="unicode")
    folder = Path(tempfile.gettempdir()) / f"rubikbot-robot-{hashlib.sha256(text.encode()).hexdigest()[:16]}"
    out = folder / "merged.urdf"
    if not out.is_file():
        folder.mkdir(exist_ok=True)
        write_atomic(out, text)   # a process reading it never sees half a file
    return out


def robot_description(profile) -> RobotDescription | None:
    """The robot of a profile's `kinematics` section, or None (the floating-gripper scene). Arms with
    URDFs of their own (the Panda pair) become one body (`merged_urdf`)."""
    from rubikbot.motion.orientation import DIRECTIONS

    kin = profile.kinematics
    if kin is None:
        return None
    own = [a for a in kin.arms if a.urdf is not None]
    if own and len(own) != len(kin.arms):
        raise ValueError(f"{profile.source}: kinematics: the pybullet backend simulates either one robot "
                         "body carrying both arms (kinematics.urdf) or arms that each have their own URDF")
    arms = {}
    for a in kin.arms:
        h = np.array(DIRECTIONS[a.approach_axis], dtype=float)
        p = np.array(DIRECTIONS[a.pinch_axis], dtype=float)
        axes = (tuple(h), tuple(p), tuple(np.cross(h, p)))
        arms[a.name] = ArmDescription(joints=a.joints, tool_link=a.tool_link, home=a.home,
                                      finger_joints=a.gripper.joints, tool_offset=a.tool_offset,
                                      tool_axes=axes, prefix=f"{a.name}/" if own else "")
    camera = kin.camera
    table = None
    if own:
        bases = [a.base or kin.base for a in kin.arms]
        bodies = [ArmBody(a.name, a.urdf, tuple(b.position), tuple(b.quaternion)) for a, b in zip(kin.arms, bases)]
        urdf = merged_urdf(bodies)
        position, quaternion = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
        table = _table_under(bodies, kin.cube.position)
    else:
        urdf, position, quaternion = kin.urdf, kin.base.position, kin.base.quaternion
    return RobotDescription(
        name=profile.name, urdf=urdf, base_position=tuple(position), base_quaternion=tuple(quaternion),
        arms=arms, fixed_joints=dict(kin.fixed_joints), cube_position=kin.cube.position,
        camera_link=camera.link if camera else None,
        head_joints=(camera.pan_joint, camera.tilt_joint) if camera else None, table=table)


def _table_under(bodies: Sequence[ArmBody], cube_position: Sequence[float], margin: float = 0.25) -> TableTop:
    """The table the arms' bases stand on: its top at their height, reaching `margin` (m) beyond the
    bases and the cube. (The motion planner's world has nothing between the table and the cube: a
    table any higher is an obstacle no transit was checked against.)"""
    corners = np.array([b.position[:2] for b in bodies] + [tuple(cube_position[:2])], dtype=float)
    low, high = corners.min(axis=0) - margin, corners.max(axis=0) + margin
    centre, half = (low + high) / 2, (high - low) / 2
    return TableTop(float(min(b.position[2] for b in bodies)), (float(centre[0]), float(centre[1])),
                    (float(half[0]), float(half[1])))
