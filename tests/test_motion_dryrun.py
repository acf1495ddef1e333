"""The dry-run backend through the Backend lifecycle."""

from __future__ import annotations

import dataclasses
import random

import pytest

from rubikbot import backends
from rubikbot.backends.base import Backend, Report
from rubikbot.cube import ALL_MOVES, Cube, invert_moves
from rubikbot.motion import planners
from rubikbot.motion.model import load_model
from rubikbot.motion.plan import Action

MODEL = load_model()
DryRun = backends.get("dryrun")


def fsm_plan(seed: int, n: int = 12):
    rng = random.Random(seed)
    scramble = [str(rng.choice(ALL_MOVES)) for _ in range(n)]
    cube = Cube.from_scramble(scramble)
    return planners.get("fsm")(MODEL, cube, invert_moves(scramble)), cube


def test_is_a_backend():
    assert issubclass(DryRun, Backend) and DryRun.name == "dryrun"
    with pytest.raises(TypeError, match="unknown dryrun option"):
        DryRun(MODEL, gui=True)


def test_executes_a_valid_plan():
    plan, cube = fsm_plan(1)
    with DryRun(MODEL) as backend:
        report = backend.run(plan)
    assert isinstance(report, Report)
    assert report.success and report.solved and report.failure_cause is None
    assert report.turns_completed == report.turns_planned == len(plan.turns)
    assert report.total_time_s == pytest.approx(plan.summary.estimated_time_s)
    assert report.motions == plan.summary.motions
    assert report.primitive_moves == plan.summary.primitive_moves
    assert report.sensing_time_s == pytest.approx(plan.summary.sensing_time_s)
    assert dict(report.time_by_kind) == pytest.approx(dict(plan.summary.by_kind))
    assert Report.from_dict(report.to_dict()) == report


def test_stops_at_an_invalid_step():
    plan, cube = fsm_plan(2)
    acts = list(plan.actions)
    k = next(i for i, a in enumerate(acts) if a.kind == "turn")
    # swap the turn with the close before it: turning an open gripper is not a transition
    acts[k - 1], acts[k] = acts[k], acts[k - 1]
    broken = dataclasses.replace(plan, actions=tuple(acts))
    with DryRun(MODEL) as backend:
        report = backend.run(broken, cube)
    assert not report.success
    assert report.failure_step == k - 1 and "not in the transition table" in report.failure_cause
    assert report.turns_completed == 0 and report.steps_executed == k


def test_unsolved_end_is_a_failure():
    plan, cube = fsm_plan(3)
    with DryRun(MODEL) as backend:
        report = backend.run(plan, Cube.from_scramble("R"))
    assert not report.success and report.solved is False and report.turns_completed == len(plan.turns)


def test_lifecycle_is_enforced():
    backend = DryRun(MODEL)
    with pytest.raises(RuntimeError):
        backend.reset(Cube.solved())
    backend.open()
    with pytest.raises(RuntimeError):
        backend.execute(Action("left", "open", "-y/r0/d2/C", duration_s=0.9))
    backend.close()
    backend.close()


def test_error_model_runs_are_reproducible_and_sensing_helps():
    if not MODEL.profile.error_model:
        pytest.skip("the profile has no error model")
    plan, cube = fsm_plan(4, 20)
    with DryRun(MODEL, errors=True) as backend:
        a = [backend.run(plan, cube, seed=s) for s in range(8)]
        b = [backend.run(plan, cube, seed=s) for s in range(8)]
    assert a == b
    with DryRun(MODEL, errors=True, sensing=False) as blind:
        c = [blind.run(plan, cube, seed=s) for s in range(8)]
    assert sum(r.turns_completed for r in a) > sum(r.turns_completed for r in c)
    for r in c:
        if not r.success:
            assert r.failure_cause and r.failure_step is not None
