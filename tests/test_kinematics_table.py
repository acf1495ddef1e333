"""A validated PR2 table (grasps of three headings, so that it builds in a few minutes; not cached):
an independent replay of trajectories in pybullet, IK round trips of the kept poses, trajectories
attached to a plan, and the validation report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rubikbot.motion.plan import ARM_TRAJECTORY_KINDS, Plan
from rubikbot.motion.profile import load_profile


HEADINGS = (2, 3, 4)   # +y, -y, +z: both arms' side grasps and the grasps from above


@pytest.fixture(scope="module")
def pr2_table():
    import os

    from rubikbot.kinematics.table import ValidatedTable
    from rubikbot.kinematics.validate import run_validation

    profile = load_profile()
    run = run_validation(profile, workers=os.cpu_count() or 1, headings=HEADINGS)
    return ValidatedTable(profile, run.arrays)


class Replay:
    """An independent check of trajectories: the real robot bodies (not the validator's proxies),
    pybullet's closest points between them, ten points per trajectory segment."""

    def __init__(self, profile) -> None:
        from rubikbot.kinematics.robot import _pybullet, load_robot

        self.pb = _pybullet()
        self.robot = load_robot(profile.kinematics)
        self.kin = profile.kinematics
        self.c = self.robot.client
        self.pairs = self._pairs(profile)

    def _pairs(self, profile):
        """Link pairs to test: each arm's links against the other arm's links, the cube and the body
        links neither arm moves, except the SRDF's disabled pairs and pairs touching at home."""
        import xml.etree.ElementTree as ET

        pb, c = self.pb, self.c
        disabled = set()
        if self.kin.srdf is not None:
            for d in ET.parse(self.kin.srdf).getroot().iter("disable_collisions"):
                disabled.add(frozenset((d.get("link1"), d.get("link2"))))

        def name(body, link):
            return pb.getJointInfo(body, link, physicsClientId=c)[12].decode() if link >= 0 else \
                pb.getBodyInfo(body, physicsClientId=c)[0].decode()

        arm_links = {(a.body, l) for a in self.robot.arms for l in a.links}
        static = [(b, l) for b in self.robot.bodies for l in range(-1, pb.getNumJoints(b, physicsClientId=c))
                  if (b, l) not in arm_links and pb.getCollisionShapeData(b, l, physicsClientId=c)]
        pairs = []
        left, right = self.robot.arms
        for arm, other in ((left, right), (right, left)):
            mine = [(arm.body, l) for l in arm.links if pb.getCollisionShapeData(arm.body, l, physicsClientId=c)]
            targets = static + ([(other.body, l) for l in other.links] if arm is left else [])
            for i, a in enumerate(mine):
                for b in targets + mine[i + 1:]:
                    if frozenset((name(*a), name(*b))) not in disabled:
                        pairs.append((arm.name, a, b))
        # pairs already touching at home are structural (overlapping meshes of neighbouring parts)
        for arm in self.robot.arms:
            self.set(arm, arm.home, arm.gripper_open)
        return [p for p in pairs if not self._touch(p[1], p[2], 0.0)]

    def set(self, arm, q, grip):
        from rubikbot.kinematics.robot import set_configuration, set_gripper

        set_configuration(self.pb, arm, q, self.c)
        set_gripper(self.pb, arm, grip, self.c)

    def _touch(self, a, b, margin):
        return bool(self.pb.getClosestPoints(a[0], b[0], margin, a[1], b[1], physicsClientId=self.c))

    def collisions(self, touching=()) -> list:
        """Pairs in collision; `touching`: (body, link) allowed to touch the cube (closed pads)."""
        out = []
        for arm, a, b in self.pairs:
            if self._touch(a, b, 0.0):
                out.append((a, b))
        for arm in self.robot.arms:
            for link in arm.links:
                if (arm.body, link) in touching:
                    continue
                if self.pb.getClosestPoints(arm.body, self.robot.cube, 0.0, link, -1, physicsClientId=self.c):
                    out.append(((arm.body, link), "cube"))
        return out


def _poses(table, state):
    """Each arm's configuration and jaw opening in a table state (gripper statuses)."""
    _, left, right = table.split(state)
    out = {}
    for arm, status in zip(("left", "right"), (left, right)):
        q = table.configuration(arm, status)
        closed = status != 0 and (status - 1) % 3 == 2
        out[arm] = (q, closed, status)
    return out


def test_every_kept_trajectory_replays_within_limits_and_collision_free(pr2_table):
    """A random sample of 600 arm-move transitions, each replayed at 10 points per segment in a fresh
    pybullet world: joint limits, velocity limits x the speed scale, no collision."""
    from rubikbot.motion.plan import KINDS

    table = pr2_table
    profile = table.profile
    replay = Replay(profile)
    rng = np.random.default_rng(11)
    moves = [e for e, code in enumerate(table.trajectory_code) if code >= 0]
    sources = np.searchsorted(np.asarray(table.offsets), np.arange(table.n_edges), side="right") - 1
    picked = rng.choice(len(moves), size=min(600, len(moves)), replace=False)
    assert len(picked) >= 500
    checked = 0
    kinds = set()
    for i in picked:
        e = moves[i]
        config = int(sources[e])
        state = config  # orientation 0: trajectories do not depend on it
        kind, arm_index, *_ = table.edge(e)
        arm_name = ("left", "right")[arm_index]
        traj = table.trajectory(e)
        handle = replay.robot.arm(arm_name)
        other = replay.robot.arms[1 - arm_index]
        poses = _poses(table, state)
        oq, oclosed, _ = poses[other.name]
        replay.set(other, oq, other.gripper_closed if oclosed else other.gripper_open)
        closed = KINDS[kind] in ("turn", "reorient")
        grip = handle.gripper_closed if closed else handle.gripper_open
        pos = np.array(traj.positions)
        times = np.array(traj.times)
        lower, upper = np.array(handle.lower), np.array(handle.upper)
        assert (pos >= lower - 1e-6).all() and (pos <= upper + 1e-6).all(), (KINDS[kind], e)
        vel = np.abs(np.diff(pos, axis=0)) / np.diff(times)[:, None]
        limit = np.array(handle.velocity) * profile.kinematics.speed_scale
        assert (vel <= limit * (1 + 1e-6)).all(), (KINDS[kind], e, vel.max(axis=0), limit)
        touching = {(handle.body, l) for l in handle.contact_links} if closed else set()
        if oclosed:
            touching |= {(other.body, l) for l in other.contact_links}
        for a, b in zip(pos, pos[1:]):
            for f in np.linspace(0, 1, 10):
                q = a + (b - a) * f
                replay.set(handle, q, grip)
                if KINDS[kind] == "reorient":     # the cube turns with the holder
                    from rubikbot.kinematics.poses import quaternion_of, rotation_about
                    from rubikbot.motion.grasps import GRASPS

                    g = GRASPS[table.edge(e)[4]]
                    angle = q[-1] - pos[0][-1]
                    replay.pb.resetBasePositionAndOrientation(replay.robot.cube, profile.kinematics.cube.position,
                                                              quaternion_of(rotation_about(g.h, angle)),
                                                              physicsClientId=replay.c)
                hits = replay.collisions(touching)
                assert not hits, (KINDS[kind], table.describe(state), hits)
        replay.pb.resetBasePositionAndOrientation(replay.robot.cube, profile.kinematics.cube.position, (0, 0, 0, 1),
                                                  physicsClientId=replay.c)
        checked += 1
        kinds.add(KINDS[kind])
    assert checked >= 500
    assert {"transit", "reposition", "approach", "retreat"} <= kinds


def test_ik_round_trip_of_every_kept_pose(pr2_table):
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.motion.grasps import GRASPS

    table = pr2_table
    kin = table.profile.kinematics
    robot = load_robot(kin)
    worst_mm = worst_deg = 0.0
    for arm in ("left", "right"):
        ik = ArmIK(robot, arm)
        for g in GRASPS:
            for mode, along in ((1, -kin.pregrasp_m), (2, 0.0)):
                q = table.configuration(arm, 3 * g.index + mode)
                if q is None:
                    continue
                errs = [ik.error(q, tool_pose(kin, kin.arm(arm), g, along=along, flip=f)) for f in (False, True)]
                err = min(errs, key=lambda e: e.position_m + e.angle_rad)
                worst_mm = max(worst_mm, err.position_m * 1000)
                worst_deg = max(worst_deg, math.degrees(err.angle_rad))
    assert worst_mm <= 1.0 and worst_deg <= 0.5, (worst_mm, worst_deg)


def test_validation_report(pr2_table):
    report = pr2_table.report
    assert report["kept"]["edges"] == pr2_table.n_edges > 1000
    by = report["by_kind"]
    assert by["transit"]["kept"] > 0 and by["approach"]["kept"] > 0 and by["reposition"]["kept"] > 0
    assert sum(by[k]["collision"] for k in by) > 0           # the real arms do collide somewhere
    for e, code in enumerate(pr2_table.trajectory_code[:5000]):
        if code >= 0:   # every arm move has a trajectory lasting its duration
            assert pr2_table.trajectory(e).times[-1] == pytest.approx(pr2_table.edge(e)[3])


def test_a_plan_on_the_validated_table_carries_chained_trajectories(pr2_table, tmp_path):
    """A walk of 60 random transitions from the start (no face turns in this partial table), made
    into a plan: every arm action gets its trajectory, each starting where that arm's previous one
    ended; the document round-trips with them and the cube pose."""
    from rubikbot.kinematics.table import attach_trajectories
    from rubikbot.motion.compiler import K_PRETOUCH, K_TURN

    table = pr2_table
    rng = np.random.default_rng(2)
    state = table.start_state
    actions = []
    for _ in range(60):
        options = [e for e in table.successors(state) if e.kind not in (K_TURN, K_PRETOUCH)]
        edge = options[int(rng.integers(len(options)))]
        actions.append(table.action(state, edge.edge))
        state = edge.target
    plan = attach_trajectories(Plan("walk", "pr2", (), tuple(actions)), table)
    assert plan.cube_pose.position == pytest.approx(table.profile.kinematics.cube.position)
    ends = {}
    moved = 0
    for a in plan.actions:
        if a.kind in ARM_TRAJECTORY_KINDS:
            moved += 1
            assert a.trajectory is not None and a.trajectory.arm == a.gripper
            assert a.trajectory.times[-1] == pytest.approx(a.duration_s)
            if a.gripper in ends:
                assert a.trajectory.positions[0] == pytest.approx(ends[a.gripper], abs=1e-6)
            ends[a.gripper] = a.trajectory.positions[-1]
        else:
            assert a.trajectory is None
    assert moved > 20
    for name in ("p.json", "p.yaml"):
        plan.save(tmp_path / name)
        assert Plan.load(tmp_path / name) == plan
