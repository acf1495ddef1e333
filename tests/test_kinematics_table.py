"""The validated PR2 table shipped in the package: an independent replay of its trajectories in
pybullet, IK round trips of the kept poses, trajectories attached to a plan, the validation report,
and a validation from scratch of one heading (so that it runs in about a minute) agreeing with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from validated_checks import configurations_agree_with_a_fresh_validation, replay_transitions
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


def test_every_kept_trajectory_replays_within_limits_and_collision_free(pr2_table):
    """A random sample of 520 arm-move transitions, each replayed at 10 points per segment in a fresh
    pybullet world (tests/validated_checks.py): joint limits, velocity limits x the speed scale, no
    collision."""
    replayed, kinds = replay_transitions(pr2_table, 520, seed=11)
    assert replayed == 520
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
    assert configurations_agree_with_a_fresh_validation(pr2_table, heading=3) >= 20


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


def test_a_table_validated_anew_gets_caches_of_its_own():
    """The derived caches (macro classes, inspection tours) are keyed by the table's `version`, which
    follows its contents: a table validated again under the same key with other results (a changed
    validator) must not load classes built from the shipped one (it did: every sequential-optimal
    plan then failed its replay)."""
    from rubikbot import cache
    from rubikbot.kinematics.table import ValidatedTable, shipped_path

    profile = load_profile(None)
    arrays = dict(cache.read_file(shipped_path(profile)))
    same = ValidatedTable(profile, dict(arrays))
    assert ValidatedTable(profile, arrays).version == same.version
    edited = np.array(arrays["duration"])
    edited[0] += 0.1
    arrays["duration"] = edited
    assert ValidatedTable(profile, arrays).version != same.version
