"""The validated PR2 table shipped in the package: an independent replay of its trajectories in
pybullet, IK round trips of the kept poses, trajectories attached to a plan, the validation report,
and a validation from scratch of one heading (so that it runs in about a minute) agreeing with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rubikbot.motion.plan import ARM_TRAJECTORY_KINDS, Plan
from rubikbot.motion.profile import load_profile


@pytest.fixture(scope="module")
def pr2_table(tmp_path_factory, monkeypatch_module):
    """The shipped table, read from the package (an empty cache folder: not a cached copy)."""
    from rubikbot.kinematics.table import load_cached, shipped_path

    monkeypatch_module.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    profile = load_profile()
    assert shipped_path(profile).exists(), (
        "the shipped validated PR2 table is missing or stale for this validator and profile: "
        "rebuild it with `python benchmarks/kinematics_validation.py --cold --ship`")
    table = load_cached(profile)
    assert table is not None
    return table


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


class Replay:
    """An independent check of trajectories: the URDF loaded afresh with pybullet's own self-collision
    (not the validator's proxies), one `performCollisionDetection` per point; pairs the SRDF
    disables, and pairs touching at home, are not collisions; closed pads may touch the cube."""

    def __init__(self, profile) -> None:
        import xml.etree.ElementTree as ET

        from rubikbot.kinematics.robot import _pybullet, quiet_native_output

        pb = self.pb = _pybullet()
        kin = self.kin = profile.kinematics
        with quiet_native_output():
            self.c = c = pb.connect(pb.DIRECT)
            self.body = pb.loadURDF(str(kin.urdf), kin.base.position, kin.base.quaternion, useFixedBase=True,
                                    flags=pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                                    physicsClientId=c)
        joints = {pb.getJointInfo(self.body, j, physicsClientId=c)[1].decode(): j
                  for j in range(pb.getNumJoints(self.body, physicsClientId=c))}
        self.link_name = {j: pb.getJointInfo(self.body, j, physicsClientId=c)[12].decode()
                          for j in range(pb.getNumJoints(self.body, physicsClientId=c))}
        self.link_name[-1] = pb.getBodyInfo(self.body, physicsClientId=c)[0].decode()
        self.link_of = {v: k for k, v in self.link_name.items()}
        for name, value in kin.fixed_joints.items():
            pb.resetJointState(self.body, joints[name], value, physicsClientId=c)
        self.arm_joints = {a.name: [joints[j] for j in a.joints] for a in kin.arms}
        self.grip_joints = {a.name: [joints[j] for j in a.gripper.joints] for a in kin.arms}
        self.contact = {a.name: {self.link_of[l] for l in a.contact_links} for a in kin.arms}
        half = kin.cube_edge_m / 2
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=c)
        self.cube = pb.createMultiBody(0, shape, basePosition=kin.cube.position, physicsClientId=c)
        self.disabled = set()
        if kin.srdf is not None:
            for d in ET.parse(kin.srdf).getroot().iter("disable_collisions"):
                if d.get("link1") in self.link_of and d.get("link2") in self.link_of:
                    self.disabled.add(frozenset((self.link_of[d.get("link1")], self.link_of[d.get("link2")])))
        for a in kin.arms:
            self.set(a.name, a.home, a.gripper.open)
        self.disabled |= {frozenset((p[3], p[4])) for p in self._contacts() if p[2] == self.body}

    def set(self, arm: str, q, grip: float) -> None:
        for j, v in zip(self.arm_joints[arm], q):
            self.pb.resetJointState(self.body, j, float(v), physicsClientId=self.c)
        for j in self.grip_joints[arm]:
            self.pb.resetJointState(self.body, j, grip, physicsClientId=self.c)

    def _contacts(self):
        self.pb.performCollisionDetection(physicsClientId=self.c)
        return [p for p in self.pb.getContactPoints(physicsClientId=self.c) if p[8] < 0]

    def collisions(self, closed_arms=()) -> list:
        out = []
        pads = set().union(*(self.contact[a] for a in closed_arms)) if closed_arms else set()
        for p in self._contacts():
            if p[1] == p[2] == self.body:
                if frozenset((p[3], p[4])) not in self.disabled:
                    out.append((self.link_name[p[3]], self.link_name[p[4]], p[8]))
            elif self.cube in (p[1], p[2]):
                link = p[3] if p[1] == self.body else p[4]
                if link not in pads:
                    out.append((self.link_name[link], "cube", p[8]))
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
    """A random sample of 520 arm-move transitions, each replayed at 10 points per segment in a fresh
    pybullet world: joint limits, velocity limits x the speed scale, no collision."""
    from rubikbot.motion.plan import KINDS

    table = pr2_table
    profile = table.profile
    kin = profile.kinematics
    replay = Replay(profile)
    from rubikbot.kinematics.robot import load_robot

    handles = {a.name: a for a in load_robot(kin).arms}
    rng = np.random.default_rng(11)
    moves = [e for e, code in enumerate(table.trajectory_code) if code >= 0]
    sources = np.searchsorted(np.asarray(table.offsets), np.arange(table.n_edges), side="right") - 1
    picked = rng.choice(len(moves), size=min(520, len(moves)), replace=False)
    assert len(picked) >= 500
    checked = 0
    kinds = set()
    for i in picked:
        e = moves[i]
        state = int(sources[e])        # orientation 0: trajectories do not depend on it
        kind, arm_index, *_ = table.edge(e)
        arm = ("left", "right")[arm_index]
        other = ("left", "right")[1 - arm_index]
        traj = table.trajectory(e)
        handle = handles[arm]
        oq, oclosed, _ = _poses(table, state)[other]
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
                    from rubikbot.kinematics.poses import quaternion_of, rotation_about
                    from rubikbot.motion.grasps import GRASPS

                    g = GRASPS[table.edge(e)[4]]
                    replay.pb.resetBasePositionAndOrientation(
                        replay.cube, kin.cube.position, quaternion_of(rotation_about(g.h, q[-1] - pos[0][-1])),
                        physicsClientId=replay.c)
                hits = replay.collisions(closed_arms)
                assert not hits, (KINDS[kind], table.describe(state), hits)
        replay.pb.resetBasePositionAndOrientation(replay.cube, kin.cube.position, (0, 0, 0, 1),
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
    """A walk of 60 random transitions from the start (no face turns), made into a plan: every arm action gets its trajectory, each starting where that arm's previous one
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
    plan = attach_trajectories(Plan("fsm", "pr2", (), tuple(actions)), table)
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


def test_one_heading_validated_from_scratch_agrees_with_the_shipped_table(pr2_table):
    """The validator run now on the grasps of one heading (-y, the start grasp's) keeps, of every
    configuration both tables know, the same joint configuration as the shipped table: the shipped
    file is what this code computes."""
    from rubikbot.kinematics.table import ValidatedTable
    from rubikbot.kinematics.validate import run_validation
    from rubikbot.motion.grasps import GRASPS

    profile = load_profile()
    small = ValidatedTable(profile, run_validation(profile, workers=1, headings=(3,)).arrays)
    compared = 0
    for arm in ("left", "right"):
        for g in GRASPS:
            if g.heading != 3:
                continue
            for mode in (1, 2):
                mine, shipped = small.configuration(arm, 3 * g.index + mode), pr2_table.configuration(arm, 3 * g.index + mode)
                assert (mine is None) == (shipped is None), (arm, g.id, mode)
                if mine is not None:
                    assert mine == pytest.approx(shipped, abs=1e-9), (arm, g.id, mode)
                    compared += 1
    assert compared >= 20


def test_a_continuous_wrist_winds_beyond_its_sampling_bounds(pr2_table):
    """The PR2's wrist roll is continuous: the home -/+ 2 pi the table stores only bound the planner's
    sampling, so an arm move shifted by the roll that several turns wound up (2 pi and more) is kept,
    not refused — the other joints are still checked (a sequential-optimal plan of 'R U F2 D' L B' on
    the full table winds the right wrist by 2 pi before its last turn)."""
    from rubikbot.motion.profile import ARMS

    table = pr2_table
    e = next(e for e in range(table.n_edges) if table.trajectory_code[e] >= 0)
    base = table.trajectory(e)
    arm = ARMS.index(base.arm)
    assert table.continuous_roll[arm]
    upper = table.joint_limits[arm, 1, len(base.joints) - 1]
    wound = table.trajectory(e, roll_offset=upper + 2 * math.pi)
    assert np.array(wound.positions)[:, -1] == pytest.approx(np.array(base.positions)[:, -1] + upper + 2 * math.pi)
    assert np.array(wound.positions)[:, :-1] == pytest.approx(np.array(base.positions)[:, :-1])
