"""Checks of a validated table for the kinematics tests: an independent replay of its trajectories
(the robot's URDFs loaded afresh with pybullet's own self-collision, not the validator's proxy
bodies, one `performCollisionDetection` per point), and a validation from scratch of one heading
that must keep the same joint configurations. Work for a robot of one URDF (the PR2) and for one
URDF body per arm (the Panda pair)."""

from __future__ import annotations

import numpy as np


class Replay:
    """The robot in a fresh DIRECT client. Link pairs the SRDF disables, and pairs touching at home,
    are not collisions; closed pads may touch the cube. Links are (body, link index) pairs."""

    def __init__(self, profile) -> None:
        import xml.etree.ElementTree as ET

        from rubikbot.kinematics.robot import pybullet_module, quiet_native_output

        pb = self.pb = pybullet_module()
        kin = self.kin = profile.kinematics
        flags = pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        with quiet_native_output():
            self.c = c = pb.connect(pb.DIRECT)

            def load(urdf, base) -> int:
                return pb.loadURDF(str(urdf), base.position, base.quaternion, useFixedBase=True, flags=flags,
                                   physicsClientId=c)

            main = load(kin.urdf, kin.base) if kin.urdf is not None else None
            self.arm_body = {a.name: (load(a.urdf, a.base or kin.base) if a.urdf is not None else main)
                             for a in kin.arms}
        self.bodies = sorted({b for b in [main, *self.arm_body.values()] if b is not None})
        self.link_name: dict[tuple[int, int], str] = {}
        joints: dict[int, dict[str, int]] = {}
        for body in self.bodies:
            joints[body] = {}
            self.link_name[(body, -1)] = pb.getBodyInfo(body, physicsClientId=c)[0].decode()
            for j in range(pb.getNumJoints(body, physicsClientId=c)):
                info = pb.getJointInfo(body, j, physicsClientId=c)
                joints[body][info[1].decode()] = j
                self.link_name[(body, j)] = info[12].decode()
        for name, value in kin.fixed_joints.items():
            for body in self.bodies:
                if name in joints[body]:
                    pb.resetJointState(body, joints[body][name], value, physicsClientId=c)
        self.arm_joints = {a.name: [joints[self.arm_body[a.name]][j] for j in a.joints] for a in kin.arms}
        self.grip_joints = {a.name: [joints[self.arm_body[a.name]][j] for j in a.gripper.joints] for a in kin.arms}
        link_of = {(body, name): link for (body, link), name in self.link_name.items()}
        self.contact = {a.name: {(self.arm_body[a.name], link_of[(self.arm_body[a.name], n)]) for n in a.contact_links}
                        for a in kin.arms}
        half = kin.cube_edge_m / 2
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=c)
        self.cube = pb.createMultiBody(0, shape, basePosition=kin.cube.position, physicsClientId=c)
        self.disabled: set[frozenset] = set()
        if kin.srdf is not None and main is not None:
            for d in ET.parse(kin.srdf).getroot().iter("disable_collisions"):
                a, b = (main, d.get("link1")), (main, d.get("link2"))
                if a in link_of and b in link_of:
                    self.disabled.add(frozenset(((main, link_of[a]), (main, link_of[b]))))
        for a in kin.arms:
            self.set(a.name, a.home, a.gripper.open)
        self.disabled |= {frozenset(pair) for pair in self._robot_pairs()}

    def set(self, arm: str, q, grip: float) -> None:
        body = self.arm_body[arm]
        for j, v in zip(self.arm_joints[arm], q):
            self.pb.resetJointState(body, j, float(v), physicsClientId=self.c)
        for j in self.grip_joints[arm]:
            self.pb.resetJointState(body, j, grip, physicsClientId=self.c)

    def set_cube(self, quaternion) -> None:
        self.pb.resetBasePositionAndOrientation(self.cube, self.kin.cube.position, quaternion, physicsClientId=self.c)

    def _contacts(self):
        self.pb.performCollisionDetection(physicsClientId=self.c)
        return [p for p in self.pb.getContactPoints(physicsClientId=self.c) if p[8] < 0]

    def _robot_pairs(self):
        return [((p[1], p[3]), (p[2], p[4])) for p in self._contacts() if p[1] in self.bodies and p[2] in self.bodies]

    def collisions(self, closed_arms=()) -> list:
        """Penetrations now: (link, link or "cube", depth), without the allowed pairs."""
        out = []
        pads = set().union(*(self.contact[a] for a in closed_arms)) if closed_arms else set()
        for p in self._contacts():
            a, b = (p[1], p[3]), (p[2], p[4])
            if p[1] in self.bodies and p[2] in self.bodies:
                if frozenset((a, b)) not in self.disabled:
                    out.append((self.link_name[a], self.link_name[b], p[8]))
            elif self.cube in (p[1], p[2]):
                link = a if p[1] != self.cube else b
                if link not in pads:
                    out.append((self.link_name[link], "cube", p[8]))
        return out


def arm_poses(table, state):
    """Each arm's configuration, whether its gripper is closed, and its status in a table state."""
    _, left, right = table.split(state)
    out = {}
    for arm, status in zip(("left", "right"), (left, right)):
        q = table.configuration(arm, status)
        closed = status != 0 and (status - 1) % 3 == 2
        out[arm] = (q, closed, status)
    return out


def replay_transitions(table, count: int, seed: int) -> tuple[int, set[str]]:
    """Replay `count` random arm-move transitions of `table` (every one if fewer) at 10 points per
    segment: joint limits, velocity limits x the speed scale, no collision with the body, the other
    arm where it stands, or the cube (asserts). Returns how many were replayed and their kinds."""
    from rubikbot.kinematics.poses import quaternion_of, rotation_about
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.motion.grasps import GRASPS
    from rubikbot.motion.plan import KINDS

    profile = table.profile
    kin = profile.kinematics
    replay = Replay(profile)
    handles = {a.name: a for a in load_robot(kin).arms}
    rng = np.random.default_rng(seed)
    moves = [e for e, code in enumerate(table.trajectory_code) if code >= 0]
    sources = np.searchsorted(np.asarray(table.offsets), np.arange(table.n_edges), side="right") - 1
    picked = rng.choice(len(moves), size=min(count, len(moves)), replace=False)
    kinds = set()
    for i in picked:
        e = moves[i]
        state = int(sources[e])        # orientation 0: trajectories do not depend on it
        kind, arm_index, *_ = table.edge(e)
        arm = ("left", "right")[arm_index]
        other = ("left", "right")[1 - arm_index]
        traj = table.trajectory(e)
        handle = handles[arm]
        oq, oclosed, _ = arm_poses(table, state)[other]
        replay.set(other, oq, kin.arm(other).gripper.closed if oclosed else kin.arm(other).gripper.open)
        closed = KINDS[kind] in ("turn", "reorient")
        grip = kin.arm(arm).gripper.closed if closed else kin.arm(arm).gripper.open
        pos = np.array(traj.positions)
        times = np.array(traj.times)
        lower, upper = np.array(handle.lower), np.array(handle.upper)
        assert (pos >= lower - 1e-6).all() and (pos <= upper + 1e-6).all(), (KINDS[kind], e)
        vel = np.abs(np.diff(pos, axis=0)) / np.diff(times)[:, None]
        limit = np.array(handle.velocity) * kin.speed_scale
        assert (vel <= limit * (1 + 1e-6)).all(), (KINDS[kind], e, vel.max(axis=0), limit)
        closed_arms = ([arm] if closed else []) + ([other] if oclosed else [])
        for a, b in zip(pos, pos[1:]):
            for f in np.linspace(0, 1, 10, endpoint=False):
                q = a + (b - a) * f
                replay.set(arm, q, grip)
                if KINDS[kind] == "reorient":     # the cube turns with the holder
                    g = GRASPS[table.edge(e)[4]]
                    replay.set_cube(quaternion_of(rotation_about(g.h, q[-1] - pos[0][-1])))
                hits = replay.collisions(closed_arms)
                assert not hits, (KINDS[kind], table.describe(state), hits)
        replay.set_cube((0, 0, 0, 1))
        kinds.add(KINDS[kind])
    return len(picked), kinds


SAME_SOLUTION_RAD = 0.01
"""Two joint configurations closer than this in every joint are the same IK solution."""


def configurations_agree_with_a_fresh_validation(table, heading: int) -> int:
    """Validate `table`'s profile now on the grasps of one heading only; assert that the two know the
    same configurations and keep the same IK solution for each (the table is what this code
    computes). The IK stops once the pose error is a tenth of its tolerances, so the last digits
    depend on the numpy build, and a 7-joint arm may drift along its redundancy: with numpy 2.4.6,
    up to 2.2e-5 rad (PR2) and 8.9e-4 rad (Panda) from the shipped tables. SAME_SOLUTION_RAD (0.57°)
    allows that and not much more. Returns how many were compared."""
    import pytest

    from rubikbot.kinematics.table import ValidatedTable
    from rubikbot.kinematics.validate import run_validation
    from rubikbot.motion.grasps import GRASPS

    small = ValidatedTable(table.profile, run_validation(table.profile, workers=1, headings=(heading,)).arrays)
    compared = 0
    for arm in ("left", "right"):
        for g in GRASPS:
            if g.heading != heading:
                continue
            for mode in (1, 2):
                mine, stored = small.configuration(arm, 3 * g.index + mode), table.configuration(arm, 3 * g.index + mode)
                assert (mine is None) == (stored is None), (arm, g.id, mode)
                if mine is not None:
                    assert mine == pytest.approx(stored, abs=SAME_SOLUTION_RAD), (arm, g.id, mode)
                    compared += 1
    return compared
