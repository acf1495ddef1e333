"""The pybullet backend: physical turns agree with the cube model, jams, ray pre-touch, inspection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rubikbot.cube import Cube, format_moves, invert_moves


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """The PR2 profile without its kinematics section: the floating-gripper scene."""
    import yaml

    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import DEFAULT_PROFILE

    data = yaml.safe_load(DEFAULT_PROFILE.read_text())
    data.pop("kinematics", None)
    path = tmp_path_factory.mktemp("floating") / "pr2-floating.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_model(path)


@pytest.fixture()
def backend(model):
    from rubikbot import backends

    b = backends.get("pybullet")(model, errors=False)
    b.open()
    yield b
    b.close()


def _plan(model, turns, pretouch=True):
    from rubikbot.motion.planners import get

    cube = Cube.from_scramble(format_moves(invert_moves(turns)))
    return cube, get("fsm")(model, cube=cube, turns=turns, pretouch=pretouch)


def test_one_turn(model, backend):
    cube, plan = _plan(model, "R")
    report = backend.run(plan, cube, seed=0)
    assert report.success, report.failure_cause
    assert report.extras["final_facelets"] == Cube.solved().facelets
    # simulated time agrees with the plan's estimate (the dry run's figure) within 10 %
    assert abs(report.extras["simulated_time_s"] - plan.summary.estimated_time_s) \
        <= 0.1 * plan.summary.estimated_time_s


def test_a_turn_that_leaves_the_cube_in_another_state_fails_at_that_turn(model, backend, monkeypatch):
    """A layer dragged along by a turn (here: the first turn also turns U, as a pad on the
    neighbouring layer would) fails that turn, not a cube found unsolved at the end."""
    from rubikbot.backends.pybullet.cube import PhysicalCube
    from rubikbot.cube import Move
    from rubikbot.sensing.errors import MISSED_LAYER

    end_turn = PhysicalCube.end_turn
    calls = []

    def dragging(self):
        out = end_turn(self)
        if not calls:
            self.scramble([Move.parse("U")])
        calls.append(1)
        return out

    monkeypatch.setattr(PhysicalCube, "end_turn", dragging)
    cube, plan = _plan(model, "R F")
    report = backend.run(plan, cube, seed=0)
    assert not report.success and report.failure_cause == MISSED_LAYER
    assert report.turns_completed == 0
    assert "another state than the plan's" in report.extras["failure_detail"]


def test_each_turn_matches_the_cube_model(model, backend):
    from rubikbot.backends.base import cube_of_plan

    turns = "U' F2 L D B'"
    cube, plan = _plan(model, turns)
    backend.reset(cube, seed=0)
    state = cube
    for action in plan.actions:
        assert backend.execute(action).ok
        if action.kind == "turn":
            state = state.apply(str(action.move))
            assert backend.final_facelets() == state.facelets, action
    assert state.is_solved() and cube_of_plan(plan) == cube


def test_few_turns_with_errors_and_pretouch(model):
    from rubikbot import backends

    cube, plan = _plan(model, "R U F'")
    with backends.get("pybullet")(model, errors=True, pretouch=True) as b:
        report = b.run(plan, cube, seed=3)
    assert report.success, report.failure_cause
    assert report.extras["pretouch_scans"] == sum(a.kind == "pretouch" for a in plan.actions)


def test_misaligned_layer_jams_a_crossing_turn(model, backend):
    from rubikbot.backends.pybullet import geometry as g

    cube, plan = _plan(model, "U")
    backend.reset(cube, seed=0)
    pc = backend.cube
    p = backend.world.p
    # leave the R layer 20 degrees off the lattice (more than the 8 degree corner-cutting tolerance)
    pc.begin_turn("R")
    centre = pc.centre_body("R")
    pos, q = p.getBasePositionAndOrientation(centre)
    rot = g.axis_angle(g.NORMALS["R"], math.radians(20.0)) @ g.matrix_from_quat(q)
    drive = p.createConstraint(centre, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                               childFrameOrientation=g.quat_from_matrix(rot))
    backend.world.step(120)
    p.removeConstraint(drive)
    pc.end_turn()
    assert pc.misaligned and abs(pc.misaligned[1]) > 15
    causes = []
    for action in plan.actions:
        r = backend.execute(action)
        if not r.ok:
            causes.append((action.kind, r.cause))
            break
    assert causes == [("turn", "jammed turn")]
    # the jammed layer did not turn: the U face still shows its colour in the model's unturned state
    assert pc.facelets()[:9] == cube.facelets[:9]


def test_ray_pretouch_recovers_an_injected_offset(model, backend):
    from rubikbot.motion.plan import Action

    cube, plan = _plan(model, "R")
    backend.reset(cube, seed=0)
    transit = next(a for a in plan.actions if a.kind == "transit")
    backend.execute(transit)
    arm = backend.arms[transit.gripper]
    pos, rot = arm.gripper.pose()
    offset_g = np.array([2.0, 1.5, 0.0])  # mm along (h, p): the gripper is off, so the cube seems off
    arm.gripper.teleport(pos - rot @ offset_g / 1000.0, rot)
    backend.execute(Action(transit.gripper, "pretouch", transit.grasp, duration_s=1.5))
    est = backend.sensing_log[-1]
    assert est.seen
    assert np.allclose(est.translation_mm[:2], offset_g[:2], atol=0.6), est.translation_mm


def test_inspection_reads_the_scrambled_cube(model, backend):
    cube = Cube.random(11)
    backend.reset(cube, seed=1)
    facelets, actions, seconds = backend.inspect()
    assert facelets == cube.facelets
    assert seconds == pytest.approx(sum(a.duration_s for a in actions), rel=0.1)
    assert {a.kind for a in actions} >= {"reorient", "close", "open"}


def test_gui_without_display_is_a_clear_error(model, monkeypatch):
    from rubikbot import backends
    from rubikbot.backends.pybullet.world import BackendUnavailable

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    b = backends.get("pybullet")(model, gui=True)
    with pytest.raises(BackendUnavailable, match="display"):
        b.open()


def test_record_writes_frames_and_a_contact_sheet(model, tmp_path):
    from rubikbot import backends

    cube, plan = _plan(model, "F")
    with backends.get("pybullet")(model, errors=False, record=tmp_path) as b:
        report = b.run(plan, cube, seed=0)
    assert report.success
    frames = sorted(tmp_path.glob("frame_*.png"))
    assert len(frames) == len(plan.actions) + 1  # the start and one per action
    assert (tmp_path / "contact_sheet.png").exists()


def test_reset_after_inspection_with_another_cube_rebuilds(model, backend):
    backend.reset(Cube.random(3), seed=0)
    backend.inspect()
    other = Cube.random(4)
    backend.reset(other, seed=0)
    assert backend.final_facelets() == other.facelets


def test_inspection_tour_is_searched_once_per_model(model, tmp_path, monkeypatch):
    from rubikbot.backends.pybullet import inspection as ins
    from rubikbot.motion.plan import Action

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    ins.forget_tours()
    calls = []
    table = model.table
    # a real (short) tour: the first grasp-changing edge out of the start state and back
    from rubikbot.motion.compiler import K_PRETOUCH, K_TURN
    from rubikbot.motion.reach import cheapest_way

    edge = next(e for e in table.successors(table.start_state) if e.kind not in (K_TURN, K_PRETOUCH))
    there = table.action(table.start_state, edge.edge)
    back = cheapest_way(table, edge.target, lambda s: s == table.start_state, max_states=10_000)
    tour = ["show F", there] + [table.action(s, e.edge) for s, e in back.path]

    def search(t, pretouch=True, max_nodes=0):
        calls.append(pretouch)
        return list(tour)

    monkeypatch.setattr(ins, "plan_inspection", search)
    first = ins.cached_inspection(table, pretouch=True)
    assert first == tour and calls == [True]
    assert ins.cached_inspection(table, pretouch=True) == tour and calls == [True]   # memory
    ins.forget_tours()
    assert ins.cached_inspection(table, pretouch=True) == tour and calls == [True]   # disk
    assert all(isinstance(a, (str, Action)) for a in first)
    ins.cached_inspection(table, pretouch=False)  # its own entry, not a stale version of the other
    assert calls == [True, False]
    ins.forget_tours()
    ins.cached_inspection(table, pretouch=True)
    assert calls == [True, False]
    # a cached tour that does not replay on the table is searched again
    ins.forget_tours()
    tour[1] = Action(gripper=there.gripper, kind="turn", face="U", angle=90, duration_s=1.0)
    monkeypatch.setattr(ins, "replays", lambda t, steps: steps == tour)
    ins.cached_inspection(table, pretouch=True)
    assert calls == [True, False, True]
