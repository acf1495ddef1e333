"""The joint task-motion planner (planner `joint`; docs/joint.md, "joint").

The search runs over cube states x robot states with execution time as the cost, in stages, each a
function below (`search` runs them for a cube):

1. `solver_candidates`: the solver's first solution (and `turns`, if given), its successively shorter
   solutions, then many different solutions up to the shortest length + `slack`; for a symmetric cube
   also the images of the first and the shorter solutions under the cube's symmetries (the solver
   skips them as duplicates; the robot is not symmetric); it pauses at `SEARCH_SHARE` of the budget
   and goes on after stage 4 until only the reserve for stages 5-6 is left (`RESERVE_SHARE`,
   `RESERVE_S`, and at least room for one more exact schedule as long as the first solution's
   took: a long budget is used, not ended at three quarters); with `processes` 2 (the default
   where this process may run on a second core) a forked helper searches half of the views of the
   solver's alternatives all that time (`rubikbot.solver.forked`). The first solution is scheduled
   exactly as soon as it is screened (`FirstSchedule`, bounded by its screened price), while the
   helper searches: the plan is never slower than that schedule, i.e. than sequential-optimal, and
   its time sizes the reserve for the table at hand;
2. each candidate is priced by the segment model of `rubikbot.motion.bounds`
   (`completions.SegmentModel`), and by the robot (`Screen`, a quick look-ahead `Pricer`) only if it is
   the first or a shorter solution or within `MODEL_MARGIN` of the best model cost (measured: the
   model ranks candidates as the robot does, at a tiny fraction of the cost);
3. `Completions.run`: other phase-2 completions of the candidates' prefixes, by the model;
4. `Completions.search`: a two-phase search of the six views by the model, spread over phase-1 depths
   and views, when `MODEL_SHARE` > 0 (off by default: measured, its time does more in the solver);
   what 3 and 4 find is priced by the robot, cheapest by the model first (optionally,
   `cost_search_share` > 0, off by default, the cost-guided search adds more);
5. `refine`: the best screened are priced again by a finer pricer, cheapest first, while the budget
   lasts;
6. `exact_schedules`: the best is scheduled exactly, bounded by its price and the first solution's
   schedule, then further candidates exactly while the budget lasts — with few candidates (short
   scrambles) all of them, so the plan is the exact optimum over the candidates.

The pricers are `costsearch.Pricer`s and the candidate sources are iterators: changing either is an
edit of this file's `search`. Statistics come back on the plan (`Plan.stats`).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable, Iterator, NamedTuple

from rubikbot.cube import Cube, MoveLike
from rubikbot.limits import Budget
from rubikbot.motion.completions import Completions, SegmentModel
from rubikbot.motion.costsearch import ExactPricer, Pricer, QuickPricer, cost_search
from rubikbot.motion.macro import MacroPlanner
from rubikbot.motion.plan import Plan
from rubikbot.motion.planners.sequential import PlannerError, macro_planner, plan_of
from rubikbot.motion.schedule import Schedule, ScheduleError, move_indices

OPTIONS = frozenset({"time_budget", "max_length", "timeout", "slack", "cost_search_share", "progress",
                     "processes"})
"""The keyword options `plan` takes beyond the common ones (the CLI passes only these)."""

SCREEN_BEAM = 6         # quick pricing of every candidate: nodes expanded per turn / entries per node /
SCREEN_FAN = 16         # nodes kept
SCREEN_WIDE = 16
REFINE_BEAM = 16        # the best REFINE_TOP are priced again with a wider look-ahead beam
REFINE_FAN = 64
REFINE_TOP = 32
EXACT_ALL = 64          # with at most this many candidates, all of them exactly while the budget lasts
SEARCH_SHARE = 0.5      # share of the budget for generating and screening the solver's candidates
COMPLETION_SHARE = 0.08 # ... then for the phase-2 completions of their prefixes
MODEL_SHARE = 0.0       # ... then for the two-phase search by the segment model (measured: better
                        # given to the solver; docs/joint.md, "Where the winners come from")
SLACK = 2               # the solver's alternatives are at most this many moves longer than the shortest
                        # solution (measured: with 4, 2 s plans were 0.009 slower on average and 10 s
                        # plans the same; docs/joint.md, "How long the candidates may be")
COMPLETION_SLACK = 2    # a completion's phase 2 may be this many moves longer than the shortest
PRICE_SHARE = 0.05     # ... then for pricing what those found, cheapest by the model first
MODEL_MARGIN = 15.0     # candidates whose segment-model cost is this far above the best model cost are not priced
SHORTER_SHARE = 0.1     # ... of which the solver's shorter solutions may take this share
RESERVE_SHARE = 0.25    # after the stages above, the solver's candidates go on until this share of
RESERVE_S = 1.0         # the budget, or this many seconds, whichever is less, is left for the end
COST_SEARCH_SHARE = 0.0  # share for the cost-guided search after that (measured: no gain; docs/joint.md)
EXACT_RESERVE = 1.5     # the reserve holds at least this many times the first exact schedule's time
REFINE_RESERVE_S = 0.1  # ... and this for refining a few sequences (measured: the next one takes up to 1.3 times as long)
FINISH_S = 0.03         # left after the last optional exact schedule for making the plan (measured 18-25 ms)
INF = float("inf")


@dataclass
class JointStats:
    """What one joint planning run did (the keys of `rubikbot plan --joint --json`'s `planner_stats`)."""

    candidates: int = 0
    screened: int = 0
    refined: int = 0
    exact: int = 0
    guided_found: int = 0
    completion_prefixes: int = 0
    completions_found: int = 0
    model_skipped: int = 0
    first_solution_cost_s: float = 0.0
    joint_cost_s: float = 0.0
    planning_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


class Candidates:
    """Candidate face-turn sequences (move-index tuples) in the order found, each once."""

    def __init__(self) -> None:
        self.moves: list[tuple[int, ...]] = []
        self._seen: set[tuple[int, ...]] = set()

    def add(self, moves: Iterable[int | MoveLike] | str) -> tuple[int, ...] | None:
        """The sequence as move indices if it is new (and now added), else None."""
        key = move_indices(moves)
        if key in self._seen:
            return None
        self._seen.add(key)
        self.moves.append(key)
        return key

    def __len__(self) -> int:
        return len(self.moves)


class Screen:
    """The `keep` cheapest sequences by `pricer`, each priced against the `keep`-th best so far."""

    def __init__(self, pricer: Pricer, keep: int) -> None:
        self.pricer = pricer
        self.keep = keep
        self._heap: list[tuple[float, tuple[int, ...]]] = []     # max-heap (negated prices)
        self.screened = 0

    def offer(self, moves: tuple[int, ...]) -> None:
        self.screened += 1
        lim = -self._heap[0][0] if len(self._heap) >= self.keep else INF
        price = self.pricer.price(moves, bound=lim)
        if price < lim:
            self.push(price, moves)

    def push(self, price: float, moves: tuple[int, ...]) -> None:
        heapq.heappush(self._heap, (-price, moves))
        if len(self._heap) > self.keep:
            heapq.heappop(self._heap)

    def best_price(self) -> float:
        return min((-v for v, _ in self._heap), default=INF)

    def sequences(self) -> list[tuple[int, ...]]:
        """The kept sequences, cheapest first."""
        return [c for _, c in sorted(self._heap, reverse=True)]


# -- stages ------------------------------------------------------------------------------------------

def first_schedule(mp: MacroPlanner, moves: tuple[int, ...], budget: Budget | None = None,
                   progress: Callable[[int, int], None] | None = None) -> tuple[Schedule, float]:
    """The exact schedule of `moves` with its commuting re-orderings (once `budget`, if given, runs out:
    the beam fallback of `MacroPlanner.cost`), and the seconds it took."""
    t0 = time.perf_counter()
    try:
        best = mp.schedule(moves, commute=True, budget=budget, on_layer=progress)
    except ScheduleError as exc:
        raise PlannerError(str(exc)) from None
    assert best is not None
    return best, time.perf_counter() - t0


class SolverCandidate(NamedTuple):
    """A candidate from the solver: `alternative` if it came from `alternatives` (not the first
    solution, a shorter one or a symmetric image of those)."""

    moves: tuple[int, ...]
    alternative: bool


def solver_candidates(cube: Cube, pool: Candidates, budget: Budget, *, max_length: int, slack: int,
                      stop: Budget, processes: int = 1) -> Iterator[SolverCandidate]:
    """New candidates for `cube` as the solver finds them (see the module docstring, stage 1), until
    `stop` (which the caller may move earlier while iterating) has run out; those already in `pool`
    at the start are yielded first (with their symmetric images); the shorter solutions take at
    most SHORTER_SHARE of `budget`'s time. With `processes` 2, a forked child searches half of the
    views of `alternatives` (`rubikbot.solver.forked`) and its solutions are taken as they arrive."""
    from rubikbot.solver import alternatives, solutions
    from rubikbot.solver.forked import ForkedAlternatives
    from rubikbot.solver.search import ViewShare, symmetry_move_maps

    total = budget.remaining()
    maps = symmetry_move_maps(cube)[1:]       # a symmetric cube: the symmetric images too

    def with_images(cand: tuple[int, ...]) -> Iterator[SolverCandidate]:
        yield SolverCandidate(cand, False)
        for g in maps:
            image = pool.add(tuple(g[m] for m in cand))
            if image is not None:
                yield SolverCandidate(image, False)

    def new_alternatives(found: Iterable[Iterable[int | MoveLike]]) -> Iterator[SolverCandidate]:
        for moves in found:
            cand = pool.add(moves)
            if cand is not None:
                yield SolverCandidate(cand, True)

    shortest = min(len(c) for c in pool.moves)
    try:                      # the helper starts now, with the first solution's length bound
        helper = (ForkedAlternatives(cube, min(max_length + slack, shortest + slack),
                                     max(0.05, stop.remaining()), ViewShare(1, 2))
                  if processes > 1 else None)
    except OSError:           # no fork now (out of processes or memory): this process searches alone
        helper = None
    try:
        for cand in list(pool.moves):
            yield from with_images(cand)
        for sol in solutions(cube, max_length=min(max_length, shortest), timeout=max(0.05, SHORTER_SHARE * total)):
            cand = pool.add(sol.moves)
            if cand is not None:
                yield from with_images(cand)
            shortest = min(shortest, len(sol))
        own = alternatives(cube, max_length=min(max_length + slack, shortest + slack),
                           timeout=max(0.05, stop.remaining()), budget=stop,
                           share=ViewShare(0, 2) if helper is not None else None)
        for sol in own:
            yield from new_alternatives((sol.moves, *(helper.take() if helper is not None else ())))
        if helper is not None:
            yield from new_alternatives(helper.drain(stop.deadline))
    finally:
        if helper is not None:
            helper.close()


def guided_candidates(pricer: QuickPricer, cube: Cube, bound: float, seconds: float,
                      max_length: int) -> Iterator[tuple[float, tuple[int, ...]]]:
    """(price, sequence) from the cost-guided search on three views of the cube, `seconds` in all."""
    until = time.perf_counter() + seconds
    for view in range(3):
        share = Budget(max(0.0, (until - time.perf_counter()) / (3 - view)))
        for price, cand in cost_search(pricer, cube, bound, share, max_length, view=view):
            bound = min(bound, price)
            yield price, cand


def refine(sequences: Iterable[tuple[int, ...]], pricer: Pricer,
           budget: Budget | None = None) -> list[tuple[float, tuple[int, ...]]]:
    """(price, sequence) by a finer pricer, cheapest first; with a `budget`, the sequences in the
    order given until it has run out, the first always (a first plan on the validated PR2 table,
    whose entries are made as the pricers first read them, can reach this stage with the budget
    spent)."""
    priced = []
    for cand in sequences:
        if priced and budget is not None and budget.expired():
            break
        priced.append((pricer.price(cand), cand))
    return sorted(priced)


class FirstSchedule(NamedTuple):
    """The first solution's exact schedule (the sequential-optimal plan's), and the seconds it took."""

    moves: tuple[int, ...]
    schedule: Schedule
    seconds: float

    @classmethod
    def of(cls, moves: tuple[int, ...], exact: ExactPricer, price: float) -> "FirstSchedule":
        """Bounded by `price`, the cost of a real schedule of `moves` (a pricer's)."""
        t0 = time.perf_counter()
        sched = exact.schedule(moves, bound=price + 1e-6)
        if sched is None:         # not below its own price: only float noise could do that
            sched = exact.schedule(moves)
        assert sched is not None
        return cls(moves, sched, time.perf_counter() - t0)


def exact_schedules(first: FirstSchedule, ranked: list[tuple[float, tuple[int, ...]]], exact: ExactPricer,
                    budget: Budget, stats: JointStats, also: Iterable[tuple[int, ...]] = ()) -> Schedule:
    """The cheapest exact schedule found, from the first solution's (made before: so the plan is
    never slower than it, i.e. than sequential-optimal): the best `ranked` sequence's (bounded by
    its price, which is the cost of a real schedule, and by the best so far) whatever the budget
    says; then the other ranked sequences and `also`, each while another exact schedule (as long as
    the last one took) and FINISH_S fit in the budget."""
    best = first.schedule
    done = {first.moves}
    last_s = first.seconds
    todo = list(ranked) + [(INF, c) for c in also]
    for i, (price, cand) in enumerate(todo):
        if cand in done:
            continue
        if i >= 1 and budget.remaining() <= last_s + FINISH_S:
            break
        done.add(cand)
        stats.exact += 1
        t0 = time.perf_counter()
        sched = exact.schedule(cand, bound=min(price + 1e-6, best.cost))
        last_s = time.perf_counter() - t0
        if sched is not None and sched.cost < best.cost - 1e-9:
            best = sched
    return best


def search(mp: MacroPlanner, cube: Cube, pool: Candidates, budget: Budget, stats: JointStats, *,
           max_length: int, slack: int, cost_search_share: float = 0.0, processes: int = 1) -> Schedule:
    """The stages of the module docstring for an unsolved cube whose first solution is in `pool`."""
    total = budget.remaining()
    started = time.perf_counter()
    pricer = QuickPricer(mp, beam=SCREEN_BEAM, fan=SCREEN_FAN, wide=SCREEN_WIDE)
    screen = Screen(pricer, REFINE_TOP)
    shortest = min(len(c) for c in pool.moves)
    completions = Completions(SegmentModel.of(mp.table, mp.pretouch), cube, slack=COMPLETION_SLACK,
                              max_length=min(max_length + slack, shortest + slack), margin=MODEL_MARGIN)
    reserve = min(RESERVE_SHARE, RESERVE_S / total) if total > 0 else RESERVE_SHARE
    # The solver's candidates end when only the reserve (refining, exact schedules) is left, or
    # earlier (moved below, once the first exact schedule has been timed).
    stop = Budget((1.0 - reserve) * total)
    solver = solver_candidates(cube, pool, budget, max_length=max_length, slack=slack, stop=stop,
                               processes=processes)
    exact = ExactPricer(mp)

    def take(cand: tuple[int, ...], alternative: bool, prefixes: bool = True) -> None:
        completions.add(cand, prefixes)
        if not alternative or completions.model.cost(cand) <= completions.best + MODEL_MARGIN:
            screen.offer(cand)        # the first and the shorter solutions always (sequential-optimal's)
        else:
            stats.model_skipped += 1

    def until(share: float) -> Budget:
        """What is left of the stages' time up to `share` of the budget (never past `stop`)."""
        return Budget(max(0.0, min(started + share * total, stop.deadline) - time.perf_counter()))

    try:
        cand, alternative = next(solver)          # the first solution
        take(cand, alternative)
        # Its exact schedule first, bounded by its screened price (the helper searches meanwhile):
        # its time sizes the reserve, which holds the refining and one more exact schedule (one
        # takes 0.2-0.4 s on the validated PR2 table, 0.02-0.25 s on the rules table).
        first = FirstSchedule.of(pool.moves[0], exact, screen.best_price())
        stats.exact += 1
        end = max(reserve * total, EXACT_RESERVE * first.seconds + REFINE_RESERVE_S)
        stop.shorten(max(0.0, budget.remaining() - end))
        for cand, alternative in solver:
            take(cand, alternative)
            if stop.expired() or time.perf_counter() > started + SEARCH_SHARE * total:
                break                     # the solver goes on after the model's stages (below)
        found = completions.run(until(SEARCH_SHARE + COMPLETION_SHARE))
        stats.completion_prefixes = completions.prefixes
        if MODEL_SHARE > 0:
            found += completions.search(until(SEARCH_SHARE + COMPLETION_SHARE + MODEL_SHARE))
        pricing = until(SEARCH_SHARE + COMPLETION_SHARE + MODEL_SHARE + PRICE_SHARE)
        for _, cand in sorted(found):
            if pricing.expired():
                break
            if pool.add(cand) is not None:
                stats.completions_found += 1
                screen.offer(cand)
        for cand, alternative in solver:  # the rest of the budget but the reserve: more of the solver's
            take(cand, alternative, prefixes=False)   # (their prefixes would not be searched)
    finally:
        solver.close()                # ends the forked helper, if any
    if cost_search_share > 0 and screen.sequences():
        shortest = min(len(c) for c in pool.moves)
        for price, cand in guided_candidates(pricer, cube, screen.best_price(), cost_search_share,
                                             shortest + slack):
            stats.guided_found += 1
            if pool.add(cand) is not None:
                screen.push(price, cand)
    finer = QuickPricer(mp, beam=REFINE_BEAM, fan=REFINE_FAN)
    ranked = refine(screen.sequences(), finer, Budget(max(0.0, budget.remaining() - first.seconds)))
    stats.screened, stats.refined = screen.screened, len(ranked)
    stats.first_solution_cost_s = round(finer.price(pool.moves[0]), 3)
    return exact_schedules(first, ranked, exact, budget, stats,
                           also=pool.moves if len(pool) <= EXACT_ALL else ())


# -- the planner -------------------------------------------------------------------------------------

def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, time_budget: float = 2.0, slack: int = SLACK,
         cost_search_share: float = COST_SEARCH_SHARE,
         progress: Callable[[int, int], None] | None = None, processes: int | None = None,
         candidates: Candidates | None = None) -> Plan:
    """The fastest plan found for `cube` within `time_budget` seconds (see the module docstring).

    `turns`, when given, is one more candidate (e.g. a task plan from the command line); with no
    cube, only that sequence (and its re-orderings) is planned: exactly, unless `time_budget` runs out
    first (a sequence of thousands of turns), when the rest is planned with a narrow beam.
    `progress(done, total)` is called as the first sequence's turns are planned. `processes` (1 or 2;
    default 2 where this process may run on a second core and fork) is how many processes search the
    solver's alternatives. `candidates`, if given (empty), receives every candidate sequence the
    search found (`benchmarks/joint_pool.py` audits them).
    """
    from rubikbot.solver import IMPROVE_NODES, NoSolutionError, solve

    if processes not in (None, 1, 2) or isinstance(processes, bool):
        raise ValueError(f"processes must be 1 or 2, got {processes!r}")
    started = time.perf_counter()
    budget = Budget(time_budget)
    mp = macro_planner(model, pretouch)
    pool = Candidates() if candidates is None else candidates
    if len(pool):
        raise ValueError("the candidates to fill must be empty")
    if turns is not None:
        pool.add(turns)
    if cube is None:
        if turns is None:
            raise PlannerError("the joint planner needs a cube or a sequence of turns")
    else:
        try:
            pool.add(solve(cube, max_length=max_length, timeout=timeout, improve_nodes=IMPROVE_NODES).moves)
        except NoSolutionError as exc:
            raise PlannerError(str(exc)) from None
    if cube is None or cube.is_solved():
        best, _ = first_schedule(mp, pool.moves[0], budget if cube is None else None, progress)
        stats = JointStats(exact=1, first_solution_cost_s=round(best.cost, 3))
    else:
        stats = JointStats()
        if processes is None:
            from rubikbot.solver.forked import can_fork

            processes = 2 if can_fork() else 1
        best = search(mp, cube, pool, budget, stats, max_length=max_length, slack=slack,
                      cost_search_share=cost_search_share * time_budget, processes=processes)
    stats.candidates = len(pool)
    stats.joint_cost_s = round(best.cost, 3)
    stats.planning_s = round(time.perf_counter() - started, 3)
    return plan_of("joint", model, best, cube, scramble, pretouch, stats=stats.to_dict())
