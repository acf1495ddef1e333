"""The second kinematic profile: two Franka Panda arms (rubikbot/motion/profiles/panda.yaml). Its
validated table ships in the package and leaves no face unturnable; every planner plans a 20-move
solve on it that passes the validator, and the plan's trajectories replay, arm by arm with the other
arm where the plan has it, within the joint and velocity limits and free of collisions."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import Cube
from rubikbot.motion.plan import ARM_TRAJECTORY_KINDS, Plan
from rubikbot.motion.profile import PROFILES_DIR, load_profile
from validated_checks import Replay, arm_poses, configurations_agree_with_a_fresh_validation, replay_transitions

PANDA = PROFILES_DIR / "panda.yaml"
SCRAMBLE = "R U2 F' L D2 B R' U F2 L' D B2 U' R2 F D' L2 B' U R'"
SOLVE = " ".join(reversed([m[0] if m.endswith("'") else (m if m.endswith("2") else m + "'")
                           for m in SCRAMBLE.split()]))


@pytest.fixture(scope="module")
def panda_table():
    """The shipped table, read from the package file itself (not a cached copy)."""
    from rubikbot import cache
    from rubikbot.kinematics.table import ValidatedTable, shipped_path

    profile = load_profile(PANDA)
    path = shipped_path(profile)
    assert path.exists(), ("the shipped validated Panda table is missing or stale for this validator and profile: "
                           "rebuild it with `python benchmarks/kinematics_validation.py --robot "
                           "rubikbot/motion/profiles/panda.yaml --cold --ship`")
    return ValidatedTable(profile, cache.read_file(path))


def test_the_solve_is_twenty_face_turns():
    assert len(SOLVE.split()) == 20 and Cube.from_scramble(SCRAMBLE).apply(SOLVE.split()).is_solved()


def test_the_shipped_panda_table_turns_every_face(panda_table):
    from rubikbot.kinematics.validate import unturnable_faces

    assert unturnable_faces(panda_table) == ""
    by = panda_table.report["by_kind"]
    assert by["turn"]["kept"] > 0 and by["transit"]["kept"] > 0 and by["approach"]["kept"] > 0
    assert panda_table.report["robot"] == "panda-pair"


def replay_plan(plan: Plan, table) -> int:
    """Replay every trajectory of `plan` at 10 points per segment in a fresh pybullet world, the other
    arm where the plan left it and each gripper open or closed as the plan has it: joint limits,
    velocity limits x the speed scale, no collision; each trajectory starts where that arm stands.
    Returns how many trajectories were replayed."""
    from rubikbot.kinematics.poses import quaternion_of, rotation_about
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.motion.grasps import Grasp

    kin = table.profile.kinematics
    replay = Replay(table.profile)
    handles = {a.name: a for a in load_robot(kin).arms}
    now = {arm: (np.array(q), closed) for arm, (q, closed, _) in arm_poses(table, table.start_state).items()}
    replayed = 0
    for action in plan.actions:
        arm = action.gripper
        if action.kind in ("open", "close"):
            now[arm] = (now[arm][0], action.kind == "close")
            continue
        if action.kind not in ARM_TRAJECTORY_KINDS:
            continue
        traj = action.trajectory
        assert traj is not None and traj.arm == arm and traj.times[-1] == pytest.approx(action.duration_s)
        pos, times = np.array(traj.positions), np.array(traj.times)
        assert np.abs(pos[0] - now[arm][0]).max() < 1e-6, (action, "starts away from where the arm is")
        handle = handles[arm]
        assert (pos >= np.array(handle.lower) - 1e-6).all() and (pos <= np.array(handle.upper) + 1e-6).all()
        vel = np.abs(np.diff(pos, axis=0)) / np.diff(times)[:, None]
        assert (vel <= np.array(handle.velocity) * kin.speed_scale * (1 + 1e-6)).all(), action
        other = "right" if arm == "left" else "left"
        replay.set(other, now[other][0], kin.arm(other).gripper.closed if now[other][1] else kin.arm(other).gripper.open)
        grip = kin.arm(arm).gripper.closed if now[arm][1] else kin.arm(arm).gripper.open
        closed_arms = [a for a in ("left", "right") if now[a][1]]
        for a, b in zip(pos, pos[1:]):
            for f in np.linspace(0, 1, 10, endpoint=False):
                q = a + (b - a) * f
                replay.set(arm, q, grip)
                if action.kind == "reorient":      # the cube turns with the holder
                    replay.set_cube(quaternion_of(rotation_about(Grasp.parse(action.grasp).h, q[-1] - pos[0][-1])))
                hits = replay.collisions(closed_arms)
                assert not hits, (action, hits)
        replay.set_cube((0, 0, 0, 1))
        now[arm] = (pos[-1], now[arm][1])
        replayed += 1
    return replayed


@pytest.mark.parametrize("planner", ["fsm", "sequential-optimal", "joint"])
def test_the_panda_plans_and_validates_a_20_move_solve(panda_table, planner, tmp_path):
    """`rubikbot plan` on the Panda profile (its default table: the validated one) with each planner;
    the plan passes the validator on the validated table, solves the cube, and its trajectories
    replay collision-free."""
    from rubikbot.kinematics.table import cube_pose
    from rubikbot.motion.model import RobotModel
    from rubikbot.motion.validate import validate

    out = tmp_path / "plan.json"
    choice = ["--joint", "--time-budget", "1"] if planner == "joint" else ["--planner", planner]
    result = CliRunner().invoke(main, ["plan", SCRAMBLE, "--robot", str(PANDA), "--turns", SOLVE, *choice,
                                       "--json", "-o", str(out)])
    assert result.exit_code == 0, result.output
    plan = Plan.load(out)
    doc = json.loads(result.stdout)
    doc.pop("planner_stats", None)          # the joint planner's search report: not part of the plan file
    assert plan.to_dict() == doc
    assert plan.robot == "panda-pair" and plan.planner == planner
    # the joint planner searches the solutions with the motions and may find a shorter one to run
    assert len(plan.turns) == 20 if planner != "joint" else len(plan.turns) <= 20
    assert plan.cube_pose == cube_pose(panda_table.profile)
    validate(plan, RobotModel.with_table(panda_table.profile, "validated", panda_table), Cube.from_scramble(SCRAMBLE))
    moves = sum(a.kind in ARM_TRAJECTORY_KINDS for a in plan.actions)
    assert replay_plan(plan, panda_table) == moves >= 40


def test_the_panda_plans_with_the_solver(solver_tables):
    result = CliRunner().invoke(main, ["plan", SCRAMBLE, "--robot", str(PANDA), "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert Cube.from_scramble(SCRAMBLE).apply(doc["turns"]).is_solved() and len(doc["turns"]) <= 20
    assert doc["robot"] == "panda-pair" and "cube_pose" in doc


def test_the_panda_simulates_on_the_dry_run():
    result = CliRunner().invoke(main, ["simulate", "R U F' L2", "--robot", str(PANDA), "--trials", "20", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["trials"] == 20


def test_random_kept_panda_transitions_replay_within_limits_and_collision_free(panda_table):
    replayed, kinds = replay_transitions(panda_table, 200, seed=5)
    assert replayed == 200 and {"transit", "approach", "retreat", "turn"} <= kinds


def test_one_heading_validated_from_scratch_agrees_with_the_shipped_panda_table(panda_table):
    """The shipped file is what this code computes: the left arm's grasps pointing -y (the start
    grasp's heading), validated now, keep the same joint configurations."""
    assert configurations_agree_with_a_fresh_validation(panda_table, heading=3) >= 20
