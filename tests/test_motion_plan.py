"""Plan/Action values and documents, motion counting, Report values, registries."""

from __future__ import annotations

import pytest

from rubikbot import backends
from rubikbot.backends.base import Report
from rubikbot.motion import planners
from rubikbot.motion.plan import Action, Plan, PlanFormatError, count_motions


def _turn(gripper, grasp, face, angle):
    return Action(gripper, "turn", grasp, face, angle, 2.0)


TURN_R = [Action("right", "transit", "+y/r0/d1/C", duration_s=2.0),
          Action("right", "pretouch", "+y/r0/d1/C", duration_s=1.5),
          Action("right", "approach", "+y/r0/d1/C", duration_s=1.0),
          Action("right", "close", "+y/r0/d1/C", duration_s=1.0),
          _turn("right", "+y/r0/d1/C", "R", 90),
          Action("right", "open", "+y/r1/d1/C", duration_s=1.0),
          Action("right", "retreat", "+y/r1/d1/C", duration_s=1.0),
          Action("right", "transit", None, duration_s=2.0)]
HANDOFF = [Action("right", "transit", "+y/r1/d2/C", duration_s=2.0),
           Action("right", "approach", "+y/r1/d2/C", duration_s=1.0),
           Action("right", "close", "+y/r1/d2/C", duration_s=1.0),
           Action("left", "open", "-y/r0/d2/C", duration_s=1.0),
           Action("left", "retreat", "-y/r0/d2/C", duration_s=1.0),
           Action("left", "transit", None, duration_s=2.0)]


def test_action_validation():
    with pytest.raises(PlanFormatError):
        Action("middle", "turn")
    with pytest.raises(PlanFormatError):
        Action("left", "spin")
    with pytest.raises(PlanFormatError):
        Action("left", "turn", "+y/r0/d1/C", "Q", 90)
    with pytest.raises(PlanFormatError):
        Action("left", "turn", "+y/r0/d1/C", "R", 45)
    with pytest.raises(PlanFormatError):
        Action("left", "close", "+y/r0/d7/C")
    with pytest.raises(PlanFormatError):
        Action("left", "close", duration_s=-1)
    assert str(_turn("right", "+y/r0/d1/C", "R", -90).move) == "R'"
    assert str(_turn("right", "+y/r0/d1/C", "R", -180).move) == "R2"


def test_motion_counting():
    assert count_motions(TURN_R) == 1
    assert count_motions(HANDOFF) == 1
    assert count_motions(HANDOFF + TURN_R) == 2
    assert count_motions(TURN_R + HANDOFF + TURN_R) == 3
    # a regrasp: helper closes, holder re-closes elsewhere, helper leaves -> one motion
    regrasp = HANDOFF[:4] + [Action("left", "retreat", "-y/r0/d2/C", duration_s=1.0),
                             Action("left", "reposition", "-y/r0/d2/LC", duration_s=1.0),
                             Action("left", "approach", "-y/r0/d2/LC", duration_s=1.0),
                             Action("left", "close", "-y/r0/d2/LC", duration_s=1.0),
                             Action("right", "open", "+y/r1/d2/C", duration_s=1.0)]
    assert count_motions(regrasp) == 1


def test_plan_summary_and_round_trip(tmp_path):
    plan = Plan("fsm", "pr2", ("R",), tuple(TURN_R), scramble="R'", facelets=None)
    s = plan.summary
    assert (s.turns, s.motions, s.primitive_moves) == (1, 1, 7)
    assert s.estimated_time_s == pytest.approx(11.5)
    assert s.by_kind["transit"] == 4.0 and s.sensing_time_s == 1.5
    doc = plan.to_dict()
    assert set(doc) == {"planner", "robot", "scramble", "facelets", "turns", "actions", "summary"}
    assert set(doc["actions"][0]) >= {"gripper", "kind", "grasp", "face", "angle", "duration_s"}
    assert set(doc["summary"]) == {"turns", "motions", "primitive_moves", "estimated_time_s", "by_kind"}
    assert Plan.from_json(plan.to_json()) == plan
    for name in ("p.json", "p.yaml"):
        path = plan.save(tmp_path / name)
        assert Plan.load(path) == plan


def test_plan_documents_are_checked(tmp_path):
    with pytest.raises(PlanFormatError, match="turn actions perform R"):
        Plan("fsm", "pr2", ("U",), tuple(TURN_R))
    doc = Plan("fsm", "pr2", ("R",), tuple(TURN_R)).to_dict()
    doc["summary"]["motions"] = 9
    with pytest.raises(PlanFormatError, match="summary motions"):
        Plan.from_dict(doc)
    doc = Plan("fsm", "pr2", ("R",), tuple(TURN_R)).to_dict()
    doc["actions"][3]["kind"] = "grab"
    with pytest.raises(PlanFormatError, match="action 3"):
        Plan.from_dict(doc)
    bad = tmp_path / "bad.json"
    bad.write_text("{nope")
    with pytest.raises(PlanFormatError, match="bad.json: not valid JSON"):
        Plan.load(bad)
    with pytest.raises(PlanFormatError, match="has no 'actions'"):
        Plan.from_dict({"planner": "x", "robot": "y", "turns": []})


def test_report_round_trip():
    r = Report(backend="dryrun", planner="fsm", robot="pr2", success=False, failure_cause="dropped cube",
               failure_step=7, turns_planned=20, turns_completed=3, total_time_s=50.0,
               time_by_kind={"turn": 6.0}, motions=5, primitive_moves=40, sensing_time_s=3.0,
               steps_executed=8, solved=None)
    assert Report.from_dict(r.to_dict()) == r
    with pytest.raises(Exception):
        r.success = True  # type: ignore[misc]


def test_registries_fail_loudly():
    with pytest.raises(ValueError, match="unknown backend 'nope'"):
        backends.get("nope")
    with pytest.raises(ValueError, match="unknown planner 'nope'"):
        planners.get("nope")
    assert "dryrun" in backends.names() and "fsm" in planners.names()


@pytest.mark.parametrize("name", ["p.json", "p.yaml"])
def test_save_is_atomic(tmp_path, monkeypatch, name):
    """A failure while saving (disk full, Ctrl-C) leaves the previous file whole and no temporary."""
    import os

    plan = Plan("fsm", "pr2", ("R",), tuple(TURN_R), scramble="R'")
    path = tmp_path / name
    path.write_text("previous plan")

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError):
        plan.save(path)
    assert path.read_text() == "previous plan"
    assert [p.name for p in tmp_path.iterdir()] == [name]
    monkeypatch.undo()
    plan.save(path)
    assert Plan.load(path) == plan and [p.name for p in tmp_path.iterdir()] == [name]
