"""The pybullet backend with the whole robot: the arms carry the grippers, the fingers are geared,
the video option, and the CLI checks of --video / --record / --gui before any work starts."""

from __future__ import annotations

import time

import numpy as np
import pytest
from click.testing import CliRunner

from rubikbot.backends.pybullet.robot import robot_description
from rubikbot.cli import main
from rubikbot.cube import Cube, format_moves, invert_moves


@pytest.fixture(scope="module")
def model():
    from rubikbot.motion.model import load_model

    m = load_model()
    assert m.profile.kinematics is not None  # the PR2 profile carries its robot
    return m


def _plan(model, turns, pretouch=True):
    from rubikbot.motion.planners import get

    cube = Cube.from_scramble(format_moves(invert_moves(turns)))
    return cube, get("fsm")(model, cube=cube, turns=turns, pretouch=pretouch)


@pytest.fixture(scope="module")
def turn_run(model):
    """One face turn executed by the arms (errors off), watched step by step."""
    from rubikbot import backends

    cube, plan = _plan(model, "R")
    watched = []
    with backends.get("pybullet")(model, errors=False, robot=robot_description(model.profile)) as b:
        b.reset(cube, seed=0)
        holder = next(h for h in b.arms.values() if h.closed)
        for action in plan.actions:
            before = b.cube.core_pose()[0]
            result = b.execute(action)
            watched.append((action, result, before, b.cube.core_pose()[0], holder.gripper.holding))
        report_extras = dict(b.report_extras())
        final = b.final_facelets()
    return plan, watched, report_extras, final


def test_arms_reach_each_contact_pose_within_5_mm(turn_run):
    plan, watched, extras, final = turn_run
    assert all(r.ok for _a, r, *_ in watched), [(str(a), r.cause) for a, r, *_ in watched if not r.ok]
    assert final == Cube.solved().facelets
    assert extras["robot_model"] == "pr2"
    closes = sum(a.kind == "close" for a in plan.actions)
    assert closes >= 1 and extras["contact_error_mm"]["max"] < 5.0
    tracking = extras["arm_tracking_error_mm"]
    assert 0.0 <= tracking["mean"] <= tracking["max"] < 5.0


def test_held_cube_survives_the_other_arms_turn(turn_run):
    _plan_, watched, extras, _final = turn_run
    turn = next(w for w in watched if w[0].kind == "turn")
    _action, result, before, after, holding = turn
    assert result.ok and holding
    assert np.linalg.norm(after - before) < 0.002  # the holder's arm gives less than 2 mm
    give = extras["holding_compliance_mm"]["give"]
    assert give is not None and give["max"] < 2.0


def test_arms_stay_on_the_joint_paths_the_motion_planner_checked():
    """On the validated table, with the error model on: every free-space move ends on the IK solution
    nearest the plan's own end configuration (the jaws half turned where the plan keeps a turn's
    roll) and every contact move starts from the plan's configurations, so the arm never swings to
    another branch of its IK on the way (it used to, with tracking errors of 50-150 mm)."""
    from rubikbot import backends
    from rubikbot.kinematics.table import attach_trajectories
    from rubikbot.motion.model import load_model

    validated = load_model(None, table="validated")
    cube, plan = _plan(validated, "R U F'")
    plan = attach_trajectories(plan, validated.table)
    with backends.get("pybullet")(validated, errors=True) as b:
        report = b.run(plan, cube, seed=5)
    assert report.success, (report.failure_cause, report.extras.get("failure_detail"))
    tracking = report.extras["arm_tracking_error_mm"]
    assert tracking["max"] < 5.0, tracking
    assert abs(report.extras["simulated_time_s"] - plan.summary.estimated_time_s) < 0.05 * plan.summary.estimated_time_s


def test_mimic_fingers_open_and_close_symmetrically(model):
    from rubikbot.backends.pybullet.robot import ArmRobot, robot_description
    from rubikbot.backends.pybullet.world import World

    with World() as w:
        robot = ArmRobot(w, robot_description(model.profile))
        arm = robot.arms["left"]
        p = w.p
        assert len(arm.fingers) == 4
        spans = []
        for opening in (0.040, 0.0285, 0.010):
            arm.set_fingers(robot.finger_angle(opening))
            w.step(360)
            q = [p.getJointState(robot.body, j)[0] for j in arm.fingers]
            ratios = [robot.mimic_ratio(j) for j in arm.fingers[1:]]
            assert all(abs(qj - r * q[0]) < 0.01 for qj, r in zip(q[1:], ratios)), q
            # the two fingertips stand mirror-symmetric about the gripper's centre plane
            pos, rot = arm.tool_pose()
            tips = [rot.T @ (np.array(p.getLinkState(robot.body, j)[4]) - pos) for j in arm.fingers[2:]]
            assert abs(tips[0][1] + tips[1][1]) < 1e-3 and abs(tips[0][0] - tips[1][0]) < 1e-3
            spans.append(abs(tips[0][1] - tips[1][1]))
        assert spans[0] > spans[1] > spans[2]  # they open and close with the command
        robot.close()


def test_ik_near_a_joint_limit_uses_the_rest_of_the_arm(model):
    """A pose the unconstrained solution from the current configuration reaches only with the wrist
    flex 3 mrad past its limit (a reorientation of the inspection tour with the cube 1 mm off): the
    solver holds the wrist at the limit and the other joints make up for it."""
    from rubikbot.backends.pybullet.robot import ArmRobot, robot_description
    from rubikbot.backends.pybullet.world import World

    with World() as w:
        robot = ArmRobot(w, robot_description(model.profile))
        arm = robot.arms["right"]
        kin = robot.kin
        near = np.array([-0.197, 0.562, -1.154, -1.89, -2.085, -2.09, 5.505])
        flex = arm.desc.joints.index("r_wrist_flex_joint")
        past = near.copy()
        past[flex] = arm.limits.lower[flex] - 0.003
        target = kin.fk(arm.kin_joints, past, arm.kin_tool)
        sol = kin.ik(arm.kin_joints, arm.kin_tool, *target, [near, arm.home], arm.limits, random_seeds=0)
        assert sol.ok and arm.limits.within(sol.q), sol
        assert sol.position_error_m < 1e-4 and sol.rotation_error_rad < 1e-3
        assert np.abs(sol.q - near).max() < 0.2     # a nearby configuration, not another branch
        robot.close()


def test_video_round_trip(tmp_path):
    from rubikbot.backends.pybullet.video import VideoWriter, read_frames

    rng = np.random.default_rng(0)
    for name in ("run.mp4", "run.gif"):
        writer = VideoWriter(tmp_path / name, size=(64, 48))
        for k in range(7):
            frame = np.zeros((48, 64, 3), np.uint8)
            frame[:, : 8 * (k + 1)] = 200
            frame[::7] = rng.integers(0, 255, (1, 64, 3))
            writer.add(frame)
        writer.close()
        frames = read_frames(tmp_path / name)
        assert len(frames) == writer.frames == 7
        assert frames[0].shape == (48, 64, 3)
        # the bright band grows frame by frame
        widths = [int((f[20, :, 0] > 100).sum()) for f in frames]
        assert widths == sorted(widths) and widths[-1] > widths[0]


def _cli(*args, env=None):
    return CliRunner().invoke(main, ["simulate", *args], env=env)


@pytest.mark.parametrize("target, message", [("run.avi", "the video format is given by the suffix"),
                                             ("missing/run.mp4", "no directory"),
                                             ("readonly/run.mp4", "not writable")])
def test_bad_video_path_is_a_one_line_error_before_the_run(tmp_path, target, message, monkeypatch):
    import os

    (tmp_path / "readonly").mkdir()
    os.chmod(tmp_path / "readonly", 0o500)
    if os.access(tmp_path / "readonly", os.W_OK):  # root writes anywhere: emulate the refusal
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, m: False if "readonly" in str(p) else real(p, m))
    t0 = time.perf_counter()
    r = _cli("R U", "--backend", "pybullet", "--video", str(tmp_path / target))
    assert r.exit_code == 2, r.output
    assert message in r.output and len(r.output.strip().splitlines()) == 1
    assert time.perf_counter() - t0 < 20  # refused before the trials, not after


def test_video_needs_a_simulator(tmp_path):
    r = _cli("R U", "--video", str(tmp_path / "run.mp4"))
    assert r.exit_code == 2 and "--video needs a simulator backend" in r.output


def test_record_refuses_a_directory_with_frames_of_an_earlier_run(tmp_path):
    (tmp_path / "frame_0000.png").write_bytes(b"\x89PNG old")
    r = _cli("R U", "--backend", "pybullet", "--record", str(tmp_path))
    assert r.exit_code == 2, r.output
    assert "already holds frames of an earlier run (frame_0000.png)" in r.output
    assert (tmp_path / "frame_0000.png").read_bytes() == b"\x89PNG old"  # nothing was removed


def test_gui_with_a_display_nobody_answers_is_a_one_line_error(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":93")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    r = _cli("R U", "--backend", "pybullet", "--gui")
    assert r.exit_code == 2, r.output
    assert "no X server answers on DISPLAY=:93" in r.output and len(r.output.strip().splitlines()) == 1


def test_a_transit_follows_the_plans_joint_trajectory(model):
    """The arm follows the action's trajectory (here one bending the shoulder 0.3 rad off the straight
    joint line half way) and ends on the IK solution of its actual target."""
    import dataclasses

    from rubikbot import backends
    from rubikbot.motion.plan import Trajectory

    cube, plan = _plan(model, "R")
    transit = next(a for a in plan.actions if a.kind == "transit" and a.grasp)
    with backends.get("pybullet")(model, errors=False, robot=robot_description(model.profile)) as b:
        b.reset(cube, seed=0)
        hand = b.arms[transit.gripper]
        arm = hand.mount.arm
        start = arm.command.copy()
        # where the transit will go: the pre-grasp of its grasp, solved by IK
        from rubikbot.motion.grasps import Grasp

        hand.grasp = Grasp.parse(transit.grasp)
        pos, frame = b.target_pose(hand)
        goal = arm.ik(pos - frame[:, 0] * 0.05, frame).q
        mid = (start + goal) / 2
        mid[0] += 0.3
        times = (0.0, transit.duration_s / 2, transit.duration_s)
        traj = Trajectory(transit.gripper, tuple(arm.desc.joints), times,
                          (tuple(start), tuple(mid), tuple(goal)))
        seen = []
        steps = [0]
        half = int(round(transit.duration_s / 2 / b.settings.time_step))

        def watch():
            steps[0] += 1
            if steps[0] == half:
                seen.append(arm.q())

        b.world.before_step.append(watch)
        result = b.execute(dataclasses.replace(transit, trajectory=traj))
        b.world.before_step.remove(watch)
        assert result.ok, result.cause
        assert abs(seen[0][0] - mid[0]) < 0.05          # it bent with the trajectory
        # and arrived where the target is (the 7-joint arm may sit elsewhere in its null space)
        # within 3 mm at the last step (the arm is still settling: the pre-touch pause follows)
        assert np.linalg.norm(arm.tool_pose()[0] - (pos - frame[:, 0] * 0.05)) < 3e-3


def _cell_medians(view) -> np.ndarray:
    """9×3 median RGB of the middle half of each cell of a rectified face view, in reading order."""
    a = np.asarray(view, dtype=float)[..., :3]
    h, w = a.shape[:2]
    cells = []
    for r in range(3):
        for c in range(3):
            y0, y1 = int((r + 0.25) * h / 3), int((r + 0.75) * h / 3)
            x0, x1 = int((c + 0.25) * w / 3), int((c + 0.75) * w / 3)
            cells.append(np.median(a[y0:y1, x0:x1].reshape(-1, 3), axis=0))
    return np.array(cells)


def test_the_head_camera_sees_the_face_shown_to_it(model):
    """The PR2's head camera (pointed by its pan and tilt joints) looks down on the held cube; the
    face turned to it, rectified, shows the stickers the cube state says, cell by cell."""
    from rubikbot import backends
    from rubikbot.backends.pybullet.cube import STICKER_RGBA

    cube = Cube.random(5)
    with backends.get("pybullet")(model, errors=False, robot=robot_description(model.profile)) as b:
        b.reset(cube, seed=0)
        camera = b.head_camera()
        eye = camera.eye
        assert eye[2] > b.workspace[2] + 0.3  # from the head, above the cube
        view = camera.face_view(camera.render(), b.cube, "F")
    samples = _cell_medians(view)
    names = list(STICKER_RGBA)
    refs = np.array([np.array(STICKER_RGBA[f][:3]) / sum(STICKER_RGBA[f][:3]) for f in names])
    chroma = samples / samples.sum(axis=1, keepdims=True)
    seen = "".join(names[int(np.argmin(np.linalg.norm(refs - c, axis=1)))] for c in chroma)
    assert seen == cube.facelets[18:27]


def test_the_arms_show_every_face_to_the_head_camera_and_it_reads_the_cube():
    """On the validated PR2 table (the default for the PR2), the arms' inspection tour shows all six
    faces to the head camera, and the stickers read are the scrambled cube's."""
    from rubikbot import backends
    from rubikbot.kinematics.table import load_cached
    from rubikbot.motion.model import RobotModel
    from rubikbot.motion.profile import load_profile

    profile = load_profile()
    validated = RobotModel.with_table(profile, "validated", load_cached(profile))
    cube = Cube.random(3)
    with backends.get("pybullet")(validated, errors=False, robot=robot_description(profile)) as b:
        b.reset(cube, seed=0)
        facelets, actions, seconds = b.inspect()
    assert facelets == cube.facelets
    assert actions and seconds > 0
