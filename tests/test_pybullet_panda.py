"""The pybullet backend with the Panda pair (rubikbot/motion/profiles/panda.yaml): two arms with URDFs
of their own, merged into one simulated body, carry the grippers along the validated table's joint
trajectories. A short plan reaches every contact pose the plan's joints give within 5 mm, the held
cube survives the other arm's turn, no jaw touches the table the arms stand on, and `simulate
--backend pybullet --robot panda.yaml` runs (it used to be refused)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import Cube, format_moves, invert_moves
from rubikbot.motion.profile import PROFILES_DIR

PANDA = PROFILES_DIR / "panda.yaml"


@pytest.fixture(scope="module")
def panda():
    from rubikbot.motion.model import load_model

    return load_model(PANDA, table="validated")


def _planned_grip_position(arm, trajectory) -> np.ndarray:
    """Where the plan's joints put the gripper at the end of `trajectory`."""
    order = [trajectory.joints.index(j) for j in arm.desc.joints]
    return arm.grip_pose_at(np.asarray(trajectory.positions[-1])[order])[0]


@pytest.fixture(scope="module")
def turn_run(panda):
    """Two face turns planned on the validated table and executed by the Panda arms (errors off),
    watched: at each close, the gripper against the contact pose of the plan's approach; every 24
    physics steps, the jaws' contacts with the table and the lowest point of the jaws."""
    from rubikbot import backends
    from rubikbot.backends.pybullet.backend import TABLE_DROP
    from rubikbot.kinematics.table import attach_trajectories
    from rubikbot.motion.planners import get

    turns = "R U"
    cube = Cube.from_scramble(format_moves(invert_moves(turns)))
    plan = attach_trajectories(get("fsm")(panda, cube=cube, turns=turns, pretouch=True), panda.table)
    watched, contact_gaps, table_contacts, lowest = [], [], [], [np.inf]
    with backends.get("pybullet")(panda, errors=False) as b:
        b.reset(cube, seed=0)
        p = b.world.p

        def watch():
            if b.world.steps % 24:
                return
            for hand in b.arms.values():
                body = hand.gripper.body
                table_contacts.extend(p.getContactPoints(bodyA=body, bodyB=b.world.table))
                lowest[0] = min([lowest[0], *(p.getAABB(body, k)[0][2] for k in range(-1, p.getNumJoints(body)))])

        b.world.before_step.append(watch)
        approaches = {}
        for action in plan.actions:
            if action.kind == "approach":
                approaches[action.gripper] = action.trajectory
            if action.kind == "close":
                hand = b.arms[action.gripper]
                planned = _planned_grip_position(hand.mount.arm, approaches[action.gripper])
                contact_gaps.append(float(np.linalg.norm(hand.gripper.pose()[0] - planned)))
            before = b.cube.core_pose()[0]
            result = b.execute(action)
            holder = next((h for h in b.arms.values() if h is not b.arms[action.gripper] and h.closed), None)
            holding = holder is not None and holder.gripper.holding
            watched.append((action, result, before, b.cube.core_pose()[0], holding))
        extras = dict(b.report_extras())
        final = b.final_facelets()
        table_top = b.robot_desc.table.top_z
        catch_table_top = b.workspace[2] - TABLE_DROP
    return plan, watched, extras, final, contact_gaps, table_contacts, lowest[0], table_top, catch_table_top


def test_panda_arms_reach_each_contact_pose_within_5_mm_of_the_plan(turn_run):
    plan, watched, extras, final, gaps, *_ = turn_run
    assert all(r.ok for _a, r, *_ in watched), [(str(a), r.cause) for a, r, *_ in watched if not r.ok]
    assert final == Cube.solved().facelets
    assert extras["robot_model"] == "panda-pair"
    assert len(gaps) == sum(a.kind == "close" for a in plan.actions) >= 2
    assert max(gaps) < 5e-3, gaps
    assert extras["contact_error_mm"]["max"] < 5.0
    tracking = extras["arm_tracking_error_mm"]
    assert 0.0 <= tracking["mean"] <= tracking["max"]


def test_panda_held_cube_survives_the_other_arms_turn(turn_run):
    _plan, watched, extras, *_ = turn_run
    turns = [w for w in watched if w[0].kind == "turn"]
    assert len(turns) == 2
    for _action, result, before, after, holding in turns:
        assert result.ok and holding
        assert np.linalg.norm(after - before) < 0.002
    assert extras["holding_compliance_mm"]["give"]["max"] < 2.0


def test_panda_jaws_never_touch_the_table_the_arms_stand_on(turn_run):
    """The table is where the profile stands the arms (their bases' height), below everything the
    motion planner checked; a catch table 0.25 m under the cube stood in the way of the left arm's
    transits (its jaw hit it, joint 6 was shoved 0.7-1.2 rad off its command and the cube dropped)."""
    *_, table_contacts, lowest, table_top, catch_table_top = turn_run
    assert table_top == 0.0
    assert not table_contacts
    assert table_top < lowest < catch_table_top  # this plan takes a jaw below where that table stood


def test_simulate_runs_the_panda_in_pybullet():
    """`simulate --backend pybullet` with the Panda profile executes on its arms (no refusal)."""
    r = CliRunner().invoke(main, ["simulate", "--protocol", "1-2", "--backend", "pybullet", "--robot", str(PANDA),
                                  "--seed", "3", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["robot_model"] == "panda-pair" and doc["successes"] == 1, doc.get("failure_causes")
    assert set(doc["arm_tracking_error_mm"]) == {"max", "mean"}


def test_the_scene_camera_frames_both_panda_arms_and_the_cube(panda):
    """`--record` and `--video` show the robot: the cube, both arms' bases and the space their arms
    reach above them project inside the scene camera's picture (the PR2 scene's placement showed
    only part of the left arm)."""
    pytest.importorskip("pybullet")
    from rubikbot.backends.pybullet.backend import view_of_table
    from rubikbot.backends.pybullet.robot import robot_description

    desc = robot_description(panda.profile)
    eye, target = view_of_table(desc.table, 52)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    half_v = np.tan(np.radians(52) / 2)
    half_h = half_v * 4 / 3
    kin = panda.profile.kinematics
    bases = [np.array((arm.base or kin.base).position, dtype=float) for arm in kin.arms]
    points = [np.array(desc.cube_position)] + bases + [b + [0.0, 0.0, 0.6] for b in bases]
    assert len(bases) == 2
    for point in points:
        v = point - eye
        depth = v @ forward
        assert depth > 0
        assert abs(v @ right) / depth < half_h and abs(v @ up) / depth < half_v, point
