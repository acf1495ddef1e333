"""Running a study: its trials in batches over an executor, rows appended as batches finish.

Trial t on cube c of a cube set runs with the seed `derived_seed(study seed, set, c, t)`, the same in
every cell (common random numbers: cells differ by their parameters, not their luck), whichever
worker runs it. A worker plans each cube once per cell (and keeps the plan for that cell's other
trials on it), executes the trials, and returns finished rows; the client writes them. Rows are keyed
by (cell, cube, trial): a batch that ran twice (a lost worker) is written once, and a rerun skips
what the file already holds.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any, Callable

from rubikbot.motion.plan import KINDS
from rubikbot.study.results import KEY, ResultsError, ResultsFile, row_key
from rubikbot.study.spec import Cell, StartCube, Study, backend_options, derived_seed

MAX_BATCH = 50


@dataclass(frozen=True)
class CellRun:
    """What a worker needs of a cell (plain, picklable values)."""

    key: str
    planner: str
    robot: str | None
    pretouch: bool
    planner_options: tuple[tuple[str, Any], ...]
    backend: str
    options: tuple[tuple[str, Any], ...]
    row: tuple[tuple[str, Any], ...]
    """The cell's columns of every row."""


@dataclass(frozen=True)
class Trial:
    cube: int
    trial: int
    seed: int
    start: StartCube


@dataclass(frozen=True)
class Batch:
    cell: CellRun
    trials: tuple[Trial, ...]


def cell_run(cell: Cell) -> CellRun:
    row = (("cell", cell.key), ("planner", cell.planner), ("robot", cell.robot.label),
           ("error_scale", cell.error_scale), ("pretouch", cell.pretouch), ("cubes", cell.cubes.label),
           ("backend", cell.backend))
    return CellRun(cell.key, cell.planner, cell.robot.path, cell.pretouch, cell.planner_options, cell.backend,
                   tuple(sorted(backend_options(cell).items())), row)


def trial_keys(study: Study) -> list[tuple[str, int, int]]:
    """Every (cell, cube, trial) of the study, in the study's order (the order of the final file)."""
    return [(cell.key, c, t) for cell in study.cells for c in range(len(cell.cubes.cubes))
            for t in range(cell.trials)]


def trial_seed(study: Study, cell: Cell, cube: int, trial: int) -> int:
    return derived_seed(study.seed, int(cell.cubes.digest, 16) & 0xFFFFFFFF, cube, trial)


def batches(study: Study, done: set[tuple[str, int, int]], workers: int) -> list[Batch]:
    """The trials not yet in `done`, in batches of one cell each (cube by cube, so a worker plans a
    cube once for all its trials), sized for about eight batches per worker."""
    todo = sum(1 for k in trial_keys(study) if k not in done)
    size = max(1, min(MAX_BATCH, todo // (max(1, workers) * 8) or 1))
    out: list[Batch] = []
    for cell in study.cells:
        run = cell_run(cell)
        pending: list[Trial] = []
        for c, start in enumerate(cell.cubes.cubes):
            for t in range(cell.trials):
                if (cell.key, c, t) in done:
                    continue
                pending.append(Trial(c, t, trial_seed(study, cell, c, t), start))
                if len(pending) == size:
                    out.append(Batch(run, tuple(pending)))
                    pending = []
        if pending:
            out.append(Batch(run, tuple(pending)))
    return out


class _Planned:
    """A plan (or why there is none) and the wall time the planner took."""

    def __init__(self, plan: Any, error: str | None, seconds: float) -> None:
        self.plan, self.error, self.seconds = plan, error, seconds


def _plan(cell: CellRun, start: StartCube) -> _Planned:
    """Plan one cube. A cube to solve is solved first with the two-phase search's first solution
    (deterministic, unlike a search that keeps improving for a while: the rows must not depend on
    the machine's load), and the planner gets those turns with the cube."""
    from rubikbot.cube import Cube
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.solver import NoSolutionError, solve

    model = load_model(cell.robot)
    options = dict(cell.planner_options)
    began = time.perf_counter()
    try:
        if start.turns:
            cube, turns = None, start.turns
        else:
            cube = Cube.from_facelets(start.facelets)
            timeout = float(options.get("timeout", 120.0))
            turns = tuple(str(m) for m in solve(cube, max_length=20, timeout=timeout, improve=0.0).moves)
        plan = planners.get(cell.planner)(model, cube, turns, pretouch=cell.pretouch, scramble=start.scramble,
                                          **options)
    except (ValueError, AssertionError, NoSolutionError) as exc:  # no plan for this cube: a row that says so
        return _Planned(None, f"no plan: {exc}", time.perf_counter() - began)
    return _Planned(plan, None, time.perf_counter() - began)


def run_batch(batch: Batch) -> list[dict[str, Any]]:
    """Plan and execute a batch's trials (in a worker); one finished row per trial."""
    from rubikbot import montecarlo
    from rubikbot.cube import Cube

    cell = batch.cell
    backend = montecarlo.backend_for(cell.backend, cell.robot, dict(cell.options))
    rows = []
    for t in batch.trials:
        planned = montecarlo.cached_plan(("study", cell.robot, cell.planner, cell.pretouch, cell.planner_options,
                                          t.start), functools.partial(_plan, cell, t.start))
        row: dict[str, Any] = dict(cell.row)
        row.update(cube=t.cube, trial=t.trial, seed=t.seed, facelets=t.start.facelets,
                   planning_wall_s=round(planned.seconds, 6))
        if planned.plan is None:
            row.update(success=False, failure_cause=planned.error, turns_planned=0, turns_completed=0)
        else:
            report = backend.run(planned.plan, Cube.from_facelets(t.start.facelets), seed=t.seed)
            row.update(success=report.success, failure_cause=report.failure_cause or "",
                       turns_planned=report.turns_planned, turns_completed=report.turns_completed,
                       time_s=report.total_time_s, sensing_s=report.sensing_time_s, motions=report.motions,
                       primitive_moves=report.primitive_moves,
                       estimated_time_s=planned.plan.summary.estimated_time_s,
                       **{f"time_{kind}_s": report.time_by_kind.get(kind, 0.0) for kind in KINDS})
        rows.append(row)
    return rows


def preload(study: Study) -> Callable[[], None]:
    """What each worker loads once: the robots' tables, and the solver's when a cube is solved."""
    from rubikbot import montecarlo

    robots = sorted({c.robot.path or "" for c in study.cells})
    solves = any(s.turns is None for c in study.cells for s in c.cubes.cubes[:1])
    return functools.partial(montecarlo.load_tables, [r or None for r in robots], solver=solves)


def existing_rows(study: Study, results: ResultsFile) -> dict[tuple[str, int, int], dict[str, Any]]:
    """The rows already in the results file, by key; ResultsError when the file holds rows this
    study would not write (the study or a file it names changed) or the same trial twice."""
    rows = results.read()
    wanted = {cell.key: cell for cell in study.cells}
    out: dict[tuple[str, int, int], dict[str, Any]] = {}
    for row in rows:
        key = row_key(row)
        cell = wanted.get(key[0])
        if cell is None or not (0 <= key[1] < len(cell.cubes.cubes) and 0 <= key[2] < cell.trials):
            what = ", ".join(f"{k}={row.get(k)}" for k in ("planner", "robot", "error_scale", "pretouch",
                                                           "cubes", "backend", "cube", "trial"))
            raise ResultsError(f"{results.path} holds rows this study would not write ({what}): the study "
                               "file, its seed, or a profile or scramble file it names changed since; "
                               "write to a new results file")
        if key in out:
            raise ResultsError(f"{results.path}: trial {dict(zip(KEY, key))} appears twice")
        out[key] = row
    return out


def run_study(study: Study, results: ResultsFile, *, workers: int = 1, cluster: str | None = None,
              advance: Callable[[int], Any] | None = None,
              have: dict[tuple[str, int, int], dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Run the study's trials that `results` does not hold yet (`have`: its rows from
    `existing_rows`, read here if not given), appending rows as batches finish; when all are in,
    rewrite the file in the study's order. Returns every row, in that order. `advance(n)` is
    called as trials finish."""
    from rubikbot import montecarlo

    have = dict(existing_rows(study, results) if have is None else have)
    keys = trial_keys(study)
    step = advance or (lambda n: None)
    if len(have) < len(keys):
        results.open_append()
        try:
            with montecarlo.open_executor(workers, cluster, preload(study)) as executor:
                todo = batches(study, set(have), executor.workers)
                for rows in executor.imap_unordered(run_batch, todo):
                    fresh = [r for r in rows if row_key(r) not in have]
                    results.append(fresh)
                    for r in fresh:
                        have[row_key(r)] = r
                    step(len(rows))
        finally:
            results.close()
    ordered = [have[k] for k in keys]
    results.finish(ordered)
    return ordered
