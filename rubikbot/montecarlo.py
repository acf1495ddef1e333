"""Monte-Carlo execution of one plan: many seeded trials on a backend, optionally over processes.

Trial i runs with the seed `trial_seeds(seed, trials)[i]` (numpy `SeedSequence(seed).spawn`), whatever
process runs it, so `workers=K` gives exactly the reports of `workers=1`.

With `TrialSpec.inspect` set (the pybullet backend given a CUBE), the robot does not know the cube:
each trial resets the backend with the true cube, reads it with the backend's `inspect()` (a camera
tour whose time is costed as the `inspection` kind of the report), plans from the facelets it read
with the named planner, and executes that plan. A facelet the camera cannot read, or a read cube the
planner cannot plan, is a `TrialError` (a ValueError naming it), not a guess.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np


@dataclass(frozen=True)
class TrialSpec:
    """Everything a worker process needs to run trials (plain values, picklable)."""

    backend: str
    plan: Mapping[str, Any]
    """The plan document (`Plan.to_dict()`)."""
    facelets: str
    """The cube the robot starts from."""
    robot: str | None = None
    """Profile file (None: the default PR2)."""
    options: Mapping[str, Any] = field(default_factory=dict)
    """Backend options (e.g. errors=True)."""
    plan_key: str = ""
    """A digest of the plan document, so worker processes parse each plan once."""
    inspect: Mapping[str, Any] | None = None
    """When set, {"planner": name, "pretouch": bool}: inspect the cube first and plan from what was
    read (`plan` is then unused)."""
    record: str | None = None
    """A directory for recorded frames (a backend `record=` option); trial i records into
    DIR/trial_iiii when there is more than one trial."""
    trials: int = 1
    table: str = "rules"
    """The transition table the plans are made on (`rules` or `validated`): the backend's model uses
    the same one (the pybullet backend plans its inspection tour and, with `inspect`, the trial's plan
    on it)."""

    @classmethod
    def make(cls, backend: str, plan: Any, facelets: str, robot: str | None = None,
             options: Mapping[str, Any] | None = None, *, inspect: Mapping[str, Any] | None = None,
             record: str | None = None, trials: int = 1, table: str = "rules") -> "TrialSpec":
        import hashlib
        import json

        if plan is None:
            doc: dict[str, Any] = {}
        else:
            doc = plan.to_dict() if hasattr(plan, "to_dict") else dict(plan)
        key = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
        return cls(backend, doc, facelets, robot, dict(options or {}), key,
                   dict(inspect) if inspect else None, record, trials, table)


class TrialError(ValueError):
    """A trial cannot go on for a reason that is not a robot failure (an unreadable facelet, a read
    cube the planner cannot plan). Plain message, so it crosses process boundaries."""


def trial_seeds(seed: int, trials: int) -> list[int]:
    """Independent 64-bit seeds for trials 0..trials-1, derived from (seed, trial index)."""
    children = np.random.SeedSequence(seed).spawn(trials)
    return [int(c.generate_state(1, np.uint64)[0]) for c in children]


def random_turns(n: int, seed: int) -> tuple[str, ...]:
    """N random face turns (faces and amounts uniform, never the same face twice in a row)."""
    from rubikbot.cube import FACES

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x52554249]))  # own stream, not trials'
    out: list[str] = []
    prev = ""
    for _ in range(n):
        face = prev
        while face == prev:
            face = FACES[int(rng.integers(6))]
        out.append(face + ("", "2", "'")[int(rng.integers(3))])
        prev = face
    return tuple(out)


_CACHE: dict[Any, Any] = {}


def _backend_for(spec: TrialSpec):
    """One open backend and the plan per process and spec (workers run many chunks)."""
    key = (spec.backend, spec.robot, tuple(sorted(spec.options.items())), spec.record, spec.table)
    entry = _CACHE.get(key)
    if entry is None:
        from rubikbot import backends
        from rubikbot.motion.model import load_model

        model = load_model(spec.robot, table=spec.table)
        options = dict(spec.options)
        if spec.record:
            options["record"] = spec.record
        backend = backends.get(spec.backend)(model, **options)
        backend.open()
        entry = _CACHE[key] = backend
    return entry


def _record_into(spec: TrialSpec, backend: Any, index: int) -> None:
    if spec.record and spec.trials > 1:
        from pathlib import Path

        backend.record_dir = Path(spec.record) / f"trial_{index:04d}"


def _inspect_and_run(spec: TrialSpec, backend: Any, cube: Any, index: int, seed: int) -> dict[str, Any]:
    """Reset with the true cube, read it with the camera, plan from the reading, execute the plan."""
    import dataclasses
    from types import MappingProxyType

    from rubikbot.backends.base import Report
    from rubikbot.cube import Cube, InvalidCubeError
    from rubikbot.motion import planners

    planner_name = spec.inspect["planner"]
    pretouch = bool(spec.inspect.get("pretouch", True))
    backend.reset(cube, seed=seed)
    try:
        facelets, actions, seconds = backend.inspect()
    except InvalidCubeError as exc:  # UnreadableFaceletError names the facelet(s)
        raise TrialError(f"trial {index}: the camera inspection: {exc}") from None
    except RuntimeError as exc:  # a motion of the tour failed physically: a failed trial
        cause = backend.failures[-1] if getattr(backend, "failures", None) else str(exc)
        done = getattr(backend, "inspection_progress", {})
        extras = dict(backend.report_extras())
        extras.update({"failed_in": "inspection", "inspection_error": str(exc), "simulated_time_s": None,
                       "inspection_time_s": round(done.get("seconds", 0.0), 3)})
        return Report(backend=backend.name, planner=planner_name, robot=backend.model.profile.name,
                      success=False, failure_cause=cause, failure_step=None, turns_planned=0,
                      turns_completed=0, total_time_s=round(done.get("seconds", 0.0), 6),
                      time_by_kind=MappingProxyType({"inspection": round(done.get("seconds", 0.0), 6)}),
                      motions=0, primitive_moves=0, sensing_time_s=0.0, steps_executed=0, solved=None,
                      extras=MappingProxyType(extras)).to_dict()
    pkey = ("plan-of", planner_name, pretouch, spec.robot, spec.table, facelets)
    plan = _CACHE.get(pkey)
    if plan is None:
        try:
            plan = planners.get(planner_name)(backend.model, Cube.from_facelets(facelets), None,
                                              pretouch=pretouch)
        except (ValueError, AssertionError) as exc:  # no plan, or the planner's own check failed
            raise TrialError(f"trial {index}: planner {planner_name} on the inspected cube: {exc}") from None
        if spec.table == "validated":  # the arms execute the table's own joint trajectories
            from rubikbot.kinematics.table import attach_trajectories

            plan = attach_trajectories(plan, backend.model.table)
        _CACHE[pkey] = plan
    report = backend.run(plan, cube, seed=seed)
    sensing = sum(a.duration_s for a in actions if a.kind == "pretouch")
    by_kind = {"inspection": round(seconds, 6), **report.time_by_kind}
    extras = dict(report.extras)
    extras.update({"estimated_time_s": plan.summary.estimated_time_s,
                   "plan": {"turns": len(plan.turns), "moves": " ".join(str(t) for t in plan.turns),
                            "motions": plan.summary.motions,
                            "primitive_moves": plan.summary.primitive_moves,
                            "estimated_time_s": plan.summary.estimated_time_s}})
    report = dataclasses.replace(report, total_time_s=round(report.total_time_s + seconds, 6),
                                 time_by_kind=MappingProxyType(by_kind),
                                 sensing_time_s=round(report.sensing_time_s + sensing, 6),
                                 extras=MappingProxyType(extras))
    return report.to_dict()


def run_chunk(spec: TrialSpec, items: Sequence[tuple[int, int]]) -> list[tuple[int, dict[str, Any]]]:
    """Run trials [(index, seed), ...]; returns [(index, report dict), ...]."""
    from rubikbot.cube import Cube
    from rubikbot.motion.plan import Plan

    backend = _backend_for(spec)
    cube = Cube.from_facelets(spec.facelets)
    if spec.inspect:
        out = []
        for i, s in items:
            _record_into(spec, backend, i)
            out.append((i, _inspect_and_run(spec, backend, cube, i, s)))
        return out
    key = ("plan", spec.plan_key or id(spec.plan))
    plan = _CACHE.get(key)
    if plan is None:
        plan = _CACHE[key] = Plan.from_dict(dict(spec.plan))
    out = []
    for i, s in items:
        _record_into(spec, backend, i)
        out.append((i, backend.run(plan, cube, seed=s).to_dict()))
    return out


def close_all() -> None:
    for key, value in _CACHE.items():
        if key[0] not in ("plan", "plan-of"):
            value.close()
    _CACHE.clear()


def run_trials(spec: TrialSpec, trials: int, seed: int, workers: int = 1,
               advance: Callable[[int], Any] | None = None) -> list[Any]:
    """Reports of `trials` executions, in trial order. `advance(n)` is called as trials finish."""
    from rubikbot.backends.base import Report

    seeds = trial_seeds(seed, trials)
    items = list(enumerate(seeds))
    step = advance or (lambda n: None)
    results: dict[int, dict[str, Any]] = {}
    if workers <= 1 or trials <= 1:
        try:
            for item in items:
                for i, rep in run_chunk(spec, [item]):
                    results[i] = rep
                step(1)
        finally:
            close_all()
    else:
        import functools
        import multiprocessing

        size = max(1, min(50, trials // (workers * 8) or 1))
        chunks = [items[k:k + size] for k in range(0, len(items), size)]
        ctx = multiprocessing.get_context("spawn")
        # leaving the block terminates the pool: on Ctrl-C, or a trial that raised, every worker
        # stops now instead of running the rest
        with ctx.Pool(processes=min(workers, len(chunks)), initializer=_ignore_interrupts) as pool:
            for done in pool.imap_unordered(functools.partial(run_chunk, spec), chunks):
                for i, rep in done:
                    results[i] = rep
                step(len(done))
    return [Report.from_dict(results[i]) for i in range(trials)]


def _ignore_interrupts() -> None:
    """Worker processes leave Ctrl-C to the parent, which stops them (a worker would otherwise report
    the KeyboardInterrupt as its chunk's result and go on with the next chunk)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
