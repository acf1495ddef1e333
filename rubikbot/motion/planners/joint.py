"""The joint task-motion planner (planner `joint`; docs/joint.md, "joint").

The search runs over cube states x robot states with execution time as the cost, in stages, each a
function below:

1. `first_schedule`: the solver's first solution (and `turns`, if given) scheduled exactly, with its
   commuting re-orderings, so the plan is never slower than sequential-optimal;
2. `solver_candidates`: candidate face-turn sequences from the solver — its successively shorter
   solutions, then many different solutions up to the shortest length + `slack` (longer ones are kept
   when their motions are cheaper); for a symmetric cube also the images of the first and the shorter
   solutions under the cube's symmetries (the solver skips them as duplicates; the robot is not
   symmetric);
3. `Screen`: every candidate is priced as it arrives by a quick `Pricer` (branch and bound against the
   `REFINE_TOP`-th best price so far); optionally (`cost_search_share` > 0, off by default: it found
   nothing the candidates did not) the cost-guided search adds more;
4. `refine`: the best screened are priced again by a finer pricer;
5. `schedule_best`: the most promising are scheduled with a beam, the winner exactly, then further
   candidates exactly (best refined first) while the budget lasts — with few candidates (short
   scrambles) that is all of them, so the plan is the exact optimum over the candidates.

The pricers are `costsearch.Pricer`s and the candidate source is an iterator: changing either is an
edit of this file's `plan`. Statistics come back on the plan (`Plan.stats`).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import asdict, dataclass
from typing import Callable, Iterable, Iterator

from rubikbot.cube import Cube, MoveLike
from rubikbot.limits import Budget
from rubikbot.motion.costsearch import ExactPricer, Pricer, QuickPricer, cost_search
from rubikbot.motion.macro import MacroPlanner
from rubikbot.motion.plan import Plan
from rubikbot.motion.planners.sequential import PlannerError, macro_planner, plan_of
from rubikbot.motion.schedule import Schedule, ScheduleError, move_indices

OPTIONS = frozenset({"time_budget", "max_length", "timeout", "slack", "cost_search_share", "progress"})
"""The keyword options `plan` takes beyond the common ones (the CLI passes only these)."""

SCREEN_BEAM = 8         # quick pricing of every candidate: nodes kept per layer / entries per turn
SCREEN_FAN = 8
REFINE_BEAM = 16        # the best REFINE_TOP are priced again with a wider beam
REFINE_TOP = 32
FINAL_TOP = 3           # ... the best FINAL_TOP of those scheduled with a FINAL_BEAM-wide beam
FINAL_BEAM = 32
EXACT_RESERVE = 0.15    # exact schedules only while this share of the budget is left
EXACT_ALL = 64          # with at most this many candidates, all of them exactly while the budget lasts
SEARCH_SHARE = 0.6      # share of the budget for generating and screening candidates
SHORTER_SHARE = 0.1     # ... of which the solver's shorter solutions may take this share
COST_SEARCH_SHARE = 0.0  # share for the cost-guided search after that (measured: no gain; docs/joint.md)
INF = float("inf")


@dataclass
class JointStats:
    """What one joint planning run did (the keys of `rubikbot plan --joint --json`'s `planner_stats`)."""

    candidates: int = 0
    screened: int = 0
    refined: int = 0
    exact: int = 0
    guided_found: int = 0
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
        return [c for _, c in self._heap]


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


def solver_candidates(cube: Cube, pool: Candidates, budget: Budget, *, max_length: int, slack: int,
                      search_share: float) -> Iterator[tuple[int, ...]]:
    """New candidates for `cube` as the solver finds them (see the module docstring, stage 2), until
    `search_share` of `budget`'s time is used; those already in `pool` at the start are yielded first
    (with their symmetric images)."""
    from rubikbot.solver import alternatives, solutions
    from rubikbot.solver.search import symmetry_move_maps

    started = time.perf_counter()
    total = budget.remaining()
    maps = symmetry_move_maps(cube)[1:]       # a symmetric cube: the symmetric images too

    def with_images(cand: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
        yield cand
        for g in maps:
            image = pool.add(tuple(g[m] for m in cand))
            if image is not None:
                yield image

    for cand in list(pool.moves):
        yield from with_images(cand)
    shortest = min(len(c) for c in pool.moves)
    solver = Budget(total)
    for sol in solutions(cube, max_length=min(max_length, shortest), timeout=max(0.05, SHORTER_SHARE * total),
                         budget=solver):
        cand = pool.add(sol.moves)
        if cand is not None:
            yield from with_images(cand)
        shortest = min(shortest, len(sol))
    until = started + search_share * total
    for sol in alternatives(cube, max_length=min(max_length + slack, shortest + slack),
                            timeout=max(0.05, until - time.perf_counter()), budget=solver):
        cand = pool.add(sol.moves)
        if cand is not None:
            yield cand


def guided_candidates(pricer: QuickPricer, cube: Cube, bound: float, seconds: float,
                      max_length: int) -> Iterator[tuple[float, tuple[int, ...]]]:
    """(price, sequence) from the cost-guided search on three views of the cube, `seconds` in all."""
    until = time.perf_counter() + seconds
    for view in range(3):
        share = Budget(max(0.0, (until - time.perf_counter()) / (3 - view)))
        for price, cand in cost_search(pricer, cube, bound, share, max_length, view=view):
            bound = min(bound, price)
            yield price, cand


def refine(sequences: Iterable[tuple[int, ...]], pricer: Pricer) -> list[tuple[float, tuple[int, ...]]]:
    """(price, sequence) by a finer pricer, cheapest first."""
    return sorted((pricer.price(c), c) for c in sequences)


def schedule_best(best: Schedule, ranked: list[tuple[int, ...]], beam: ExactPricer, exact: ExactPricer,
                  budget: Budget, reserve_s: float, exact_s: float, stats: JointStats,
                  also: list[tuple[int, ...]] = (), done: Iterable[tuple[int, ...]] = ()) -> Schedule:
    """The cheapest schedule of `best` and the `ranked` sequences: the first `FINAL_TOP` with the beam
    pricer while another fits in the budget, the winner exactly, then the others exactly (ranked
    first, then `also`), each while another exact schedule (about `exact_s` seconds) fits before
    `reserve_s` of the budget is left."""
    chosen = None
    beam_s = 0.0
    for cand in ranked[:FINAL_TOP]:
        if budget.remaining() < beam_s:
            break
        t0 = time.perf_counter()
        sched = beam.schedule(cand, bound=best.cost)
        beam_s = time.perf_counter() - t0
        if sched is not None and sched.cost < best.cost - 1e-9:
            best, chosen = sched, cand
    priced = set(done)
    todo = ([chosen] if chosen is not None else []) + list(ranked) + list(also)
    for cand in todo:
        need = 0.0 if cand is chosen else exact_s     # the winner if any time is left, others if they fit
        if budget.remaining() - need <= reserve_s:
            break
        if cand in priced:
            continue
        priced.add(cand)
        stats.exact += 1
        t0 = time.perf_counter()
        sched = exact.schedule(cand, bound=best.cost)
        exact_s = time.perf_counter() - t0
        if sched is not None and sched.cost < best.cost - 1e-9:
            best = sched
    return best


# -- the planner -------------------------------------------------------------------------------------

def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, time_budget: float = 2.0, slack: int = 4,
         cost_search_share: float = COST_SEARCH_SHARE,
         progress: Callable[[int, int], None] | None = None) -> Plan:
    """The fastest plan found for `cube` within `time_budget` seconds (see the module docstring).

    `turns`, when given, is one more candidate (e.g. a task plan from the command line); with no
    cube, only that sequence (and its re-orderings) is planned: exactly, unless `time_budget` runs out
    first (a sequence of thousands of turns), when the rest is planned with a narrow beam.
    `progress(done, total)` is called as the first sequence's turns are planned.
    """
    from rubikbot.solver import NoSolutionError, solve

    started = time.perf_counter()
    budget = Budget(time_budget)
    mp = macro_planner(model, pretouch)
    pool = Candidates()
    if turns is not None:
        pool.add(turns)
    if cube is None:
        if turns is None:
            raise PlannerError("the joint planner needs a cube or a sequence of turns")
    else:
        try:
            pool.add(solve(cube, max_length=max_length, timeout=timeout).moves)
        except NoSolutionError as exc:
            raise PlannerError(str(exc)) from None
    best, exact_s = first_schedule(mp, pool.moves[0], budget if cube is None else None, progress)
    stats = JointStats(exact=1, first_solution_cost_s=round(best.cost, 3))
    if cube is not None and not cube.is_solved():
        screen = Screen(QuickPricer(mp, beam=SCREEN_BEAM, fan=SCREEN_FAN), REFINE_TOP)
        for cand in solver_candidates(cube, pool, budget, max_length=max_length, slack=slack,
                                      search_share=SEARCH_SHARE):
            screen.offer(cand)
        if cost_search_share > 0 and screen.sequences():
            shortest = min(len(c) for c in pool.moves)
            for price, cand in guided_candidates(screen.pricer, cube, screen.best_price(),
                                                 cost_search_share * time_budget, shortest + slack):
                stats.guided_found += 1
                if pool.add(cand) is not None:
                    screen.push(price, cand)
        ranked = [c for _, c in refine(screen.sequences(), QuickPricer(mp, beam=REFINE_BEAM, fan=REFINE_BEAM))]
        stats.screened, stats.refined = screen.screened, len(ranked)
        best = schedule_best(best, ranked, ExactPricer(mp, beam=FINAL_BEAM), ExactPricer(mp), budget,
                             EXACT_RESERVE * time_budget, exact_s, stats,
                             also=pool.moves if len(pool) <= EXACT_ALL else [], done=pool.moves[:1])
    stats.candidates = len(pool)
    stats.joint_cost_s = round(best.cost, 3)
    stats.planning_s = round(time.perf_counter() - started, 3)
    return plan_of("joint", model, best, cube, scramble, pretouch, stats=stats.to_dict())
