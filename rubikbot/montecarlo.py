"""Monte-Carlo execution of one plan: many seeded trials on a backend, in this process, over local
processes, or on a dask cluster (`rubikbot.cluster`).

Trial i runs with the seed `trial_seeds(seed, trials)[i]` (numpy `SeedSequence(seed).spawn`), whatever
process runs it, so `workers=K` or `cluster=...` gives exactly the reports of `workers=1`.

The executors (`open_executor`: `InlineExecutor`, `ProcessExecutor`, `rubikbot.cluster.DaskExecutor`)
run batches of work and yield their results as they finish; `rubikbot study` uses them too. A worker
keeps its open backends and parsed plans between batches (per thread: `backend_for`, `cached_plan`).

With `TrialSpec.inspect` set (the pybullet backend given a CUBE), the robot does not know the cube:
each trial resets the backend with the true cube, reads it with the backend's `inspect()` (a camera
tour whose time is costed as the `inspection` kind of the report), plans from the facelets it read
with the named planner, and executes that plan. A facelet the camera cannot read, or a read cube the
planner cannot plan, is a `TrialError` (a ValueError naming it), not a guess.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Sequence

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


class _WorkerCache(threading.local):
    """What one worker thread keeps between batches: open backends and parsed plans. Per thread (a
    dask worker may run several tasks at once; a backend runs one trial at a time); the robot models
    and solver tables behind them are loaded once per process (`load_model`, `solver.tables`)."""

    def __init__(self) -> None:
        from collections import OrderedDict

        self.backends: dict[Any, Any] = {}
        self.plans: OrderedDict[Any, Any] = OrderedDict()


PLANS_KEPT = 256
"""Plans a worker thread keeps (the most recently used): a study of thousands of cubes plans each
once per cell and moves on."""
READ_CUBE_SOLVE_S = 120.0
"""Solver timeout for a cube read by inspection: a slow cube on a busy machine is not a failed trial."""


_WORKER = _WorkerCache()


def backend_for(backend: str, robot: str | None, options: Mapping[str, Any], record: str | None = None,
                table: str = "rules"):
    """The open backend of this thread for (backend, robot profile, options, transition table),
    opened on first use."""
    key = (backend, robot, tuple(sorted(options.items())), record, table)
    entry = _WORKER.backends.get(key)
    if entry is None:
        from rubikbot import backends
        from rubikbot.motion.model import load_model

        model = load_model(robot, table=table)
        opts = dict(options)
        if record:
            opts["record"] = record
        entry = backends.get(backend)(model, **opts)
        entry.open()
        _WORKER.backends[key] = entry
    return entry


def cached_plan(key: Any, make: Callable[[], Any]) -> Any:
    """The plan cached under `key` in this thread, made by `make()` the first time."""
    plans = _WORKER.plans
    plan = plans.get(key)
    if plan is None:
        plan = plans[key] = make()
        while len(plans) > PLANS_KEPT:
            plans.popitem(last=False)
    else:
        plans.move_to_end(key)
    return plan


def _backend_for(spec: TrialSpec):
    return backend_for(spec.backend, spec.robot, spec.options, spec.record, spec.table)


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

    def make():
        from rubikbot.solver import IMPROVE_NODES, NoSolutionError, solve

        read = Cube.from_facelets(facelets)
        try:
            # improved for a count of search nodes, not seconds of wall clock: the same turns
            # whichever worker plans it and however loaded the machine (docs/pybullet.md)
            turns = solve(read, max_length=20, timeout=READ_CUBE_SOLVE_S, improve_nodes=IMPROVE_NODES).moves
            plan = planners.get(planner_name)(backend.model, read, turns, pretouch=pretouch)
        except (ValueError, AssertionError, NoSolutionError) as exc:  # no plan, or the planner's own check failed
            raise TrialError(f"trial {index}: planner {planner_name} on the inspected cube: {exc}") from None
        if spec.table == "validated":  # the arms execute the table's own joint trajectories
            from rubikbot.kinematics.table import attach_trajectories

            return attach_trajectories(plan, backend.model.table)
        return plan

    plan = cached_plan(("plan-of", planner_name, pretouch, spec.robot, spec.table, facelets), make)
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
    plan = cached_plan(("plan", spec.plan_key or id(spec.plan)), lambda: Plan.from_dict(dict(spec.plan)))
    out = []
    for i, s in items:
        _record_into(spec, backend, i)
        out.append((i, backend.run(plan, cube, seed=s).to_dict()))
    return out


def close_all() -> None:
    """Close this thread's backends and forget its plans."""
    for backend in _WORKER.backends.values():
        backend.close()
    _WORKER.backends.clear()
    _WORKER.plans.clear()


def batch_size(items: int, workers: int) -> int:
    """Trials per task: about eight tasks per worker (so that a slow or lost worker is caught up
    by the others), at most 50 (so that progress moves and an interrupt loses little)."""
    return max(1, min(50, items // (workers * 8) or 1))


def run_trials(spec: TrialSpec, trials: int, seed: int, workers: int = 1,
               advance: Callable[[int], Any] | None = None, cluster: str | None = None) -> list[Any]:
    """Reports of `trials` executions, in trial order. `advance(n)` is called as trials finish.

    `workers` processes on this machine, or with `cluster` the dask scheduler at that address
    ("local": a local cluster of `workers` processes, default one per CPU; see `rubikbot.cluster`).
    """
    import functools

    from rubikbot.backends.base import Report

    seeds = trial_seeds(seed, trials)
    items = list(enumerate(seeds))
    step = advance or (lambda n: None)
    results: dict[int, dict[str, Any]] = {}
    preload = functools.partial(load_tables, [spec.robot], solver=bool(spec.inspect))
    with open_executor(workers if trials > 1 else 1, cluster, preload) as executor:
        size = 1 if executor.workers <= 1 else batch_size(trials, executor.workers)
        chunks = [items[k:k + size] for k in range(0, len(items), size)]
        for done in executor.imap_unordered(functools.partial(run_chunk, spec), chunks):
            for i, rep in done:
                results[i] = rep  # keyed by trial: a batch run twice (a lost worker) counts once
            step(len(done))
    return [Report.from_dict(results[i]) for i in range(trials)]


class Executor:
    """Runs `fn(item)` for many items, in this process, in local processes or on a dask cluster,
    and yields the results as they finish. Use as a context manager: leaving the block (normally,
    on an error, on Ctrl-C or SIGTERM) stops every worker it started."""

    workers: int = 1
    """How many items run at once."""

    def imap_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers (idempotent)."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """Everything in this process and thread (`--workers 1`)."""

    def imap_unordered(self, fn, items):
        for item in items:
            yield fn(item)

    def close(self) -> None:
        close_all()


class ProcessExecutor(Executor):
    """A pool of spawned processes on this machine (`--workers K`). Workers ignore Ctrl-C (the
    parent stops them) and die with the parent."""

    def __init__(self, workers: int, preload: Callable[[], Any] | None = None) -> None:
        import multiprocessing

        self.workers = workers
        with _sigint_ignored():  # inherited by the spawned interpreters: a Ctrl-C while they import
            # (before `_worker_init` runs) must not print a KeyboardInterrupt traceback from each
            self._pool = multiprocessing.get_context("spawn").Pool(processes=workers, initializer=_worker_init,
                                                                   initargs=(preload,))

    def imap_unordered(self, fn, items):
        yield from self._pool.imap_unordered(fn, items)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


@contextmanager
def open_executor(workers: int = 1, cluster: str | None = None,
                  preload: Callable[[], Any] | None = None) -> Iterator[Executor]:
    """The executor for `--workers` / `--cluster` (a local cluster of `workers` processes, one per
    CPU when `workers` is 1). `preload()` runs once in each worker process before its first task
    (loading tables). SIGTERM stops the work as Ctrl-C does (see `terminate_as_exit`)."""
    with terminate_as_exit():
        if cluster is not None:
            from rubikbot.cluster import DaskExecutor

            executor: Executor = DaskExecutor(cluster, workers=None if workers <= 1 else workers,
                                              preload=preload)
        elif workers > 1:
            executor = ProcessExecutor(workers, preload)
        else:
            executor = InlineExecutor()
        with executor:
            yield executor


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored in this process while the block starts child processes (main thread only)."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Terminated(SystemExit):
    """SIGTERM arrived: the work stops as on Ctrl-C, workers are stopped, exit code 143."""


@contextmanager
def terminate_as_exit() -> Iterator[None]:
    """While the block runs, SIGTERM raises `Terminated` in the main thread, so that the blocks
    around it close their workers (without it the parent dies at once, and each worker prints a
    BrokenPipeError traceback and leaves semaphores behind)."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise Terminated(128 + signal.SIGTERM)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _worker_init(preload: Callable[[], Any] | None = None) -> None:
    """Worker processes leave Ctrl-C to the parent, which stops them (a worker would otherwise report
    the KeyboardInterrupt as its chunk's result and go on with the next chunk), and on Linux they
    get SIGTERM when the parent dies, however it dies."""
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: workers end on a broken pipe
            pass
    if preload is not None:
        preload()


def load_tables(robots: Sequence[str | None], solver: bool = False) -> None:
    """Load the transition tables of these robot profiles (and the solver's tables) into this
    process: a worker's preload, so that no task pays for them."""
    from rubikbot.motion.model import load_model

    for robot in robots:
        load_model(robot).table
    if solver:
        from rubikbot.solver import tables

        tables.load()
