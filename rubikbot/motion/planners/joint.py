"""The joint task-motion planner (planner `joint`; DESIGN §6, the paper's §III proposal).

The search runs over cube states x robot states with execution time as the cost, in three levels:

1. candidate face-turn sequences: the solver's first solution, its successively shorter solutions
   (`solutions`), and many different solutions up to the best length + `slack` (`alternatives`) —
   longer sequences are kept when their motions are cheaper;
2. for each candidate, the exact cheapest schedule over (progress in the sequence, robot state) on the
   compiled table (`rubikbot.motion.macro`): any valid grasp, no forced return home, handoffs,
   regrasps, reorientations, either direction of a half turn the profile allows, and adjacent turns
   of opposite faces in either order (``R L == L R``);
3. anytime under `time_budget`: candidates are screened with a beam-limited (fast, upper-bound) run of
   the same programme, the most promising are re-planned exactly, and the best plan is kept.

The sequential-optimal plan (the first solution in its given order) is always a candidate, so the
joint plan is never slower than it.
"""

from __future__ import annotations

import time
from typing import Iterable

from rubikbot.cube import Cube, MoveLike, parse_moves
from rubikbot.motion.plan import Plan
from rubikbot.motion.planners.sequential import PlannerError, macro_planner, plan_of
from rubikbot.motion.schedule import ScheduleError

SCREEN_BEAM = 16
EXACT_TOP = 2

LAST_STATS: dict = {}


def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, time_budget: float = 2.0, slack: int = 2) -> Plan:
    """The fastest plan found for `cube` within `time_budget` seconds (see the module docstring).

    `turns`, when given, is one more candidate (e.g. a task plan from the command line); with no
    cube, only that sequence (and its re-orderings) is planned.
    """
    from rubikbot.solver import NoSolutionError, alternatives, solutions, solve

    started = time.perf_counter()
    deadline = started + time_budget
    mp = macro_planner(model, pretouch)
    cands: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()

    def add(moves) -> None:
        key = tuple(m.index for m in parse_moves(moves))
        if key not in seen:
            seen.add(key)
            cands.append(key)

    if turns is not None:
        add(turns)
    if cube is None:
        if turns is None:
            raise PlannerError("the joint planner needs a cube or a sequence of turns")
    else:
        try:
            first = solve(cube, max_length=max_length, timeout=timeout).moves
        except NoSolutionError as exc:
            raise PlannerError(str(exc)) from None
        add(first)
    try:
        # the sequential-optimal candidate, with its commuting re-orderings (never costlier)
        best = mp.schedule(cands[0], commute=True)
    except ScheduleError as exc:
        raise PlannerError(str(exc)) from None
    assert best is not None
    first_cost = best.cost
    screened: list[tuple[float, tuple[int, ...]]] = []
    n_screened = 0
    if cube is not None and not cube.is_solved():
        shortest = len(cands[-1])
        search_until = started + 0.45 * time_budget
        for sol in solutions(cube, max_length=min(max_length, shortest), timeout=max(0.05, 0.1 * time_budget)):
            add(sol.moves)
            shortest = min(shortest, len(sol))
        for sol in alternatives(cube, max_length=min(max_length, shortest + slack),
                                timeout=max(0.05, search_until - time.perf_counter())):
            add(sol.moves)
        # screen every candidate quickly, then plan the most promising exactly
        for cand in cands:
            if time.perf_counter() > started + 0.8 * time_budget:
                break
            res = mp.cost(cand, commute=True, beam=SCREEN_BEAM, bound=best.cost)
            n_screened += 1
            if res is not None:
                screened.append((res[0], cand))
        screened.sort()
        for _, cand in screened[:EXACT_TOP]:
            if time.perf_counter() > deadline and _ != screened[0][0]:
                break
            sched = mp.schedule(cand, commute=True, bound=best.cost)
            if sched is not None and sched.cost < best.cost - 1e-9:
                best = sched
    LAST_STATS.clear()
    LAST_STATS.update({"candidates": len(cands), "screened": n_screened, "improving": len(screened),
                       "first_solution_cost_s": round(first_cost, 3), "joint_cost_s": round(best.cost, 3),
                       "planning_s": round(time.perf_counter() - started, 3)})
    return plan_of("joint", model, best, cube, scramble, pretouch)
