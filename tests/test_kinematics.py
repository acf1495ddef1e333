"""The kinematic model without a full validation: profile section, loader, grasp poses, IK, collision
checks, planning and time parameterisation, the trajectory value, bad input of the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from rubikbot.cli import main
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.plan import Action, CubePose, Plan, PlanFormatError, Trajectory
from rubikbot.motion.profile import DEFAULT_PROFILE, PROFILES_DIR, ProfileError, load_profile

PR2_TEXT = DEFAULT_PROFILE.read_text()
PANDA = PROFILES_DIR / "panda.yaml"


@pytest.fixture(scope="module")
def pr2():
    from rubikbot.kinematics.robot import load_robot

    profile = load_profile()
    return profile, load_robot(profile.kinematics)


# -- the profile section and the loader ----------------------------------------------------------------

def test_pr2_profile_has_a_shipped_robot_model():
    kin = load_profile().kinematics
    assert kin.urdf.is_file() and kin.urdf.name == "pr2.urdf"
    meshes = list((kin.urdf.parent.parent / "meshes").rglob("*.stl"))
    assert len(meshes) == 26
    assert (kin.urdf.parent.parent / "LICENSE").is_file() and (kin.urdf.parent.parent / "PROVENANCE.md").is_file()
    assert 0 < kin.speed_scale <= 1
    assert [len(a.joints) for a in kin.arms] == [7, 7]


def test_loader_opens_the_pr2_in_direct_mode(pr2):
    profile, robot = pr2
    import pybullet as pb

    assert pb.getConnectionInfo(robot.client)["connectionMethod"] == pb.DIRECT
    for arm in robot.arms:
        assert len(arm.joints) == 7 and arm.tool_link >= 0 and arm.tool_link in arm.links
        assert arm.continuous[-1]                      # the PR2's wrist roll is continuous
        assert all(v > 0 for v in arm.velocity)


@pytest.mark.parametrize("old, new, message", [
    ("  speed_scale: 0.", "  speed_scale: 1.", "kinematics.speed_scale: expected a positive number at most 1.0"),
    ("  speed_scale: 0.", "  speed_scale: .nan #", "kinematics.speed_scale: expected a positive finite number"),
    ("  acceleration_rad_s2: 2.0", "  acceleration_rad_s2: .inf", "kinematics.acceleration_rad_s2: expected"),
    ("    edge_m: 0.057", "    edge_m: 5", "kinematics.cube.edge_m: expected a cube edge between"),
    ("    position: [0.42, 0.0, 0.75]", "    position: [0.42, 0.0]", "kinematics.cube.position: expected a list of 3"),
    ("  urdf: \"rubikbot:robots/pr2/urdf/pr2.urdf\"", "  urdf: nowhere.urdf",
     "kinematics.urdf: expected an existing URDF file"),
    ("      tool_axes: {approach: \"+x\", pinch: \"+y\"}\n      tool_offset_m: [0.003, 0.0, 0.0]   # pads end 9.5 mm beyond (docs/kinematics.md)\n      home: [1.2",
     "      tool_axes: {approach: \"+x\", pinch: \"-x\"}\n      tool_offset_m: [0.003, 0.0, 0.0]   # pads end 9.5 mm beyond (docs/kinematics.md)\n      home: [1.2",
     "kinematics.arms.left.tool_axes: expected approach and pinch axes that are perpendicular"),
    ("      home: [1.2, 0.0, 0.0, -1.6, 0.0, -0.5, 0.0]", "      home: [1.2, 0.0]",
     "kinematics.arms.left.home: expected a list of 7"),
    ("  pregrasp_m: 0.05", "  pregrasp_m: 0.05\n  spead_scale: 1", "kinematics.spead_scale: unknown key"),
])
def test_bad_kinematics_section_is_one_line(tmp_path, old, new, message):
    assert old in PR2_TEXT, old
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace(old, new, 1))
    with pytest.raises(ProfileError) as err:
        load_profile(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def _write(tmp_path, old, new):
    assert old in PR2_TEXT, old
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, message", [
    ("tool_link: l_gripper_tool_frame", "tool_link: l_gripper_tool", "tool link 'l_gripper_tool' is not in the URDF"),
    ("[l_shoulder_pan_joint,", "[l_shoulder_pan,", "joint 'l_shoulder_pan' is not in the URDF"),
    ("      home: [1.2, 0.0, 0.0, -1.6, 0.0, -0.5, 0.0]", "      home: [1.2, 3.0, 0.0, -1.6, 0.0, -0.5, 0.0]",
     "home position 3 of joint 'l_shoulder_lift_joint' is outside its limits"),
    ("      home: [1.2, 0.0, 0.0, -1.6, 0.0, -0.5, 0.0]", "      home: [0.0, 1.39, 0.0, 0.0, 0.0, 0.0, 0.0]",
     "kinematics.arms.left.home: the home configuration collides with"),
    ("    position: [0.42, 0.0, 0.75]", "    position: [2.5, 0.0, 0.75]", "no arm reaches the cube at (2.5, 0, 0.75)"),
    ("    torso_lift_joint: 0.20", "    torso_lift_joint: 0.9", "fixed joint 'torso_lift_joint' at 0.9 is outside"),
])
def test_bad_robot_model_is_exit_2_before_long_work(tmp_path, old, new, message):
    path = _write(tmp_path, old, new)
    for command in (["tables", "validate"], ["robot"], ["plan", "R", "--table", "validated"]):
        if command == ["robot"] and "collides" in message or command == ["robot"] and "reaches" in message:
            continue  # `robot` only loads the model; collisions and reach are the validation's checks
        result = CliRunner().invoke(main, [*command, "--robot", str(path)])
        assert result.exit_code == 2, (command, result.output)
        assert message in result.output, (command, result.output)
        assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_a_urdf_that_does_not_load_is_exit_2(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    path = _write(tmp_path, "  urdf: \"rubikbot:robots/pr2/urdf/pr2.urdf\"", f"  urdf: {bad}")
    result = CliRunner().invoke(main, ["robot", "--robot", str(path)])
    assert result.exit_code == 2, result.output
    assert "pybullet cannot load this URDF" in result.output and "Traceback" not in result.output


def test_validated_table_needs_a_kinematics_section(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT[:PR2_TEXT.index("# The PR2's kinematic model")])
    for command in (["tables", "validate"], ["robot"], ["plan", "R", "--table", "validated"]):
        result = CliRunner().invoke(main, [*command, "--robot", str(path)])
        assert result.exit_code == 2 and "kinematics section" in result.output, (command, result.output)


def test_robot_command_prints_the_model():
    result = CliRunner().invoke(main, ["robot", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["name"] == "pr2" and doc["urdf"][0].endswith("pr2.urdf")
    assert [a["name"] for a in doc["arms"]] == ["left", "right"]
    left = doc["arms"][0]
    assert left["tool_link"] == "l_gripper_tool_frame" and len(left["joints"]) == 7
    assert left["joints"][0]["name"] == "l_shoulder_pan_joint" and left["joints"][0]["lower"] < 0 < left["joints"][0]["upper"]
    assert left["joints"][6]["continuous"] and left["joints"][6]["lower"] is None
    assert doc["cube_pose"]["position"] == pytest.approx([0.42, 0.0, 0.75])
    assert doc["cube_pose"]["quaternion"] == pytest.approx([0, 0, 0, 1])
    text = CliRunner().invoke(main, ["robot"])
    assert text.exit_code == 0 and "l_shoulder_pan_joint" in text.output and "continuous" in text.output


# -- grasp poses and IK ----------------------------------------------------------------------------------

def test_grasp_poses_put_the_pads_on_the_grasp_point():
    from rubikbot.kinematics.poses import approach_offsets, pad_centre, tool_pose

    profile = load_profile()
    kin = profile.kinematics
    s = kin.cube_edge_m / 3
    g = Grasp.parse("-y/r0/d1/C")                      # pointing -y: it comes from +y, one layer deep
    assert pad_centre(kin, g) == pytest.approx(np.array(kin.cube.position) + [0, s, 0])
    g2 = Grasp.parse("+x/r0/d2/LC")
    assert pad_centre(kin, g2) == pytest.approx(np.array(kin.cube.position) + s * (-0.5 * np.array(g2.h)
                                                                                  - 0.5 * np.array(g2.t)))
    offsets = approach_offsets(kin, profile.pretouch)
    assert offsets[0] == -kin.pregrasp_m and offsets[-1] == 0.0 and len(offsets) == 10
    pre = tool_pose(kin, kin.arm("left"), g, along=-kin.pregrasp_m)
    at = tool_pose(kin, kin.arm("left"), g)
    assert np.subtract(at.position, pre.position) == pytest.approx(np.array(g.h) * kin.pregrasp_m)
    rolled = tool_pose(kin, kin.arm("left"), g, roll=math.pi / 2)
    assert rolled.position == pytest.approx(at.position)   # span C: the roll axis goes through the pads


def test_ik_round_trip_within_1mm_and_half_a_degree(pr2):
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose

    profile, robot = pr2
    kin = profile.kinematics
    rng = np.random.default_rng(3)
    solved = 0
    for arm in ("left", "right"):
        ik = ArmIK(robot, arm)
        handle = robot.arm(arm)
        seeds = [np.array(handle.home)] + [rng.uniform(handle.lower, handle.upper) for _ in range(6)]
        for gid in ("-y/r0/d2/C", "+y/r1/d2/LC", "-z/r0/d1/C", "+z/r1/d2/CR", "+x/r0/d1/C"):
            target = tool_pose(kin, kin.arm(arm), Grasp.parse(gid))
            q = ik.solve(target, seeds)
            if q is None:
                continue
            solved += 1
            err = ik.error(q, target)
            assert err.position_m <= 1e-3 and math.degrees(err.angle_rad) <= 0.5
            assert ik.within_limits(q)
    assert solved >= 6


def test_left_arm_reaching_across_to_point_plus_y_collides_with_the_right_arm_holding_there(pr2):
    """The reach list says the left arm never points +y. IK finds such poses (the arm reaches across
    the chest: the validation names them as IK-only grasps), but with the right arm holding the cube
    from that side, as the right arm does for the left's turns, they collide with it."""
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.kinematics.scene import CollisionScene

    profile, robot = pr2
    kin = profile.kinematics
    handle, right = robot.arm("left"), robot.arm("right")
    rng = np.random.default_rng(5)
    holder = ArmIK(robot, "right").solve(tool_pose(kin, kin.arm("right"), Grasp.parse("+y/r1/d2/C")), [right.home])
    assert holder is not None
    scene = CollisionScene(load_robot(kin), "left", [(right.home, right.gripper_open), (holder, right.gripper_closed)])
    ik = ArmIK(robot, "left")
    seeds = [np.array(handle.home)] + [rng.uniform(handle.lower, handle.upper) for _ in range(8)]
    found = 0
    for g in GRASPS:
        if g.heading != 2 or g.depth != 1:
            continue
        q = ik.solve(tool_pose(kin, kin.arm("left"), g), seeds)
        if q is not None:
            found += 1
            hit = scene.check(q, handle.gripper_closed, contact=True, copies=None)
            assert hit.static or 1 in hit.copies, g.id
    assert found > 0


def test_two_arms_whose_links_intersect_are_a_collision(pr2):
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.kinematics.scene import CollisionScene

    profile, robot = pr2
    kin = profile.kinematics
    g = Grasp.parse("+z/r0/d2/C")                      # both grippers pointing down into U, same place
    qs = {}
    for arm in ("left", "right"):
        handle = robot.arm(arm)
        qs[arm] = ArmIK(robot, arm).solve(tool_pose(kin, kin.arm(arm), g), [handle.home])
        assert qs[arm] is not None
    right = robot.arm("right")
    scene = CollisionScene(load_robot(kin), "left", [(right.home, right.gripper_open), (qs["right"], right.gripper_closed)])
    hit = scene.check(qs["left"], robot.arm("left").gripper_closed, contact=True, copies=None)
    assert hit.copies == {1}                            # the right arm at the same grasp, not at home


# -- planning and timing -----------------------------------------------------------------------------

def test_rrt_connect_goes_around_an_obstacle():
    from rubikbot.kinematics.planning import densify, rrt_connect

    def free(q):
        return not (abs(q[0]) < 0.3 and q[1] < 0.8)     # a wall between start and goal, open at the top

    path = rrt_connect([-1, 0], [1, 0], [-2, -2], [2, 2], free, seed=1)
    assert path is not None and len(path) >= 3
    assert all(free(q) for q in densify(path, 0.01))
    assert np.allclose(path[0], [-1, 0]) and np.allclose(path[-1], [1, 0])


def test_rrt_connect_depends_on_its_inputs_not_on_the_clock():
    """The search's budget counts collision checks: a slower checker (a loaded machine) gives the
    same path, and a budget too small to get round the wall gives none."""
    import time

    from rubikbot.kinematics.planning import rrt_connect

    def free(q):
        return not (abs(q[0]) < 0.3 and q[1] < 0.8)

    def slow(q):
        time.sleep(2e-5)
        return free(q)

    fast_path = rrt_connect([-1, 0], [1, 0], [-2, -2], [2, 2], free, seed=7)
    slow_path = rrt_connect([-1, 0], [1, 0], [-2, -2], [2, 2], slow, seed=7)
    assert fast_path is not None and np.array_equal(np.array(fast_path), np.array(slow_path))
    assert rrt_connect([-1, 0], [1, 0], [-2, -2], [2, 2], free, seed=7, max_checks=3) is None


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.floats(-3, 3), min_size=3, max_size=3), min_size=2, max_size=6),
       st.floats(0.1, 1.0), st.floats(0.5, 5.0))
def test_time_parameterisation_respects_velocity_limits(points, scale, accel):
    from rubikbot.kinematics.planning import time_parameterise

    velocity = [1.0, 2.0, 3.0]
    t = time_parameterise(points, velocity, scale, accel)
    assert t.times[0] == 0 and (np.diff(t.times) > 0).all()
    assert np.allclose(t.positions[0], points[0]) and np.allclose(t.positions[-1], points[-1])
    v = np.abs(np.diff(t.positions, axis=0)) / np.diff(t.times)[:, None]
    assert (v <= np.array(velocity) * scale * (1 + 1e-6) + 1e-9).all()


# -- the plan document ---------------------------------------------------------------------------------

def test_trajectory_and_cube_pose_round_trip(tmp_path):
    traj = Trajectory("left", ("a", "b"), (0.0, 0.5, 1.2), ((0, 0), (0.1, 0.2), (0.3, 0.4)))
    action = Action("left", "transit", "-y/r0/d2/C", duration_s=1.2, trajectory=traj)
    plan = Plan("fsm", "pr2", (), (action, Action("left", "transit", None, duration_s=1.0)),
                cube_pose=CubePose((0.4, 0.0, 0.75), (0, 0, 0, 1)))
    doc = plan.to_dict()
    assert doc["actions"][0]["trajectory"] == {"arm": "left", "joints": ["a", "b"], "times": [0.0, 0.5, 1.2],
                                               "positions": [[0.0, 0.0], [0.1, 0.2], [0.3, 0.4]]}
    assert "trajectory" not in doc["actions"][1]
    assert doc["cube_pose"] == {"position": [0.4, 0.0, 0.75], "quaternion": [0.0, 0.0, 0.0, 1.0]}
    for name in ("p.json", "p.yaml"):
        plan.save(tmp_path / name)
        assert Plan.load(tmp_path / name) == plan


@pytest.mark.parametrize("change, message", [
    (lambda t: {**t, "times": [0.0, 0.5, 0.5]}, "increase strictly"),
    (lambda t: {**t, "times": [0.1, 0.5, 1.2]}, "start at 0"),
    (lambda t: {**t, "positions": [[0, 0], [0, 0]]}, "one row per time"),
    (lambda t: {**t, "positions": [[0, 0], [0, "x"], [0, 0]]}, "finite numbers"),
    (lambda t: {**t, "arm": "middle"}, "left or right"),
    (lambda t: {**t, "speed": 1}, "unknown trajectory field"),
    (lambda t: {**t, "times": [0.0, 0.5, 2.0]}, "the trajectory lasts 2.000000 s but the action"),
])
def test_bad_trajectory_in_a_plan_file(change, message):
    t = {"arm": "left", "joints": ["a", "b"], "times": [0.0, 0.5, 1.2], "positions": [[0, 0], [0, 0], [0, 0]]}
    doc = {"planner": "fsm", "robot": "pr2", "turns": [],
           "actions": [{"gripper": "left", "kind": "transit", "grasp": "-y/r0/d2/C", "duration_s": 1.2,
                        "trajectory": change(t)}]}
    with pytest.raises(PlanFormatError) as err:
        Plan.from_dict(doc)
    assert message in str(err.value)


def test_a_close_carries_no_trajectory():
    traj = Trajectory("left", ("a",), (0.0, 1.1), ((0,), (0,)))
    with pytest.raises(PlanFormatError, match="does not move the arm"):
        Action("left", "close", "-y/r0/d2/C", duration_s=1.1, trajectory=traj)


def test_panda_profile_loads_two_bodies():
    from rubikbot.kinematics.robot import load_robot

    profile = load_profile(PANDA)
    robot = load_robot(profile.kinematics)
    assert len(robot.bodies) == 2 and robot.arms[0].body != robot.arms[1].body
    assert not robot.arms[0].continuous[-1]             # the Panda's last joint is limited
    assert Path(profile.kinematics.arms[0].urdf).name == "panda.urdf"
