"""The joint task-motion planner (planner `joint`; DESIGN §6, the paper's §III proposal).

The search runs over cube states x robot states with execution time as the cost:

1. candidate face-turn sequences: the solver's first solution, its successively shorter solutions
   (`solutions`, six views), and many different solutions up to the shortest length + `slack`
   (default 4; `alternatives`) — longer sequences are kept when their motions are cheaper; for a
   symmetric cube also the images of the first and the shorter solutions under the cube's
   symmetries, which the solver skips as duplicates but the robot prices differently (images of every
   alternative crowded out better candidates: measured on pattern cubes);
2. every candidate is priced by the robot as it arrives (`costsearch.QuickPricer`: the turn-macro
   programme with a narrow beam, sharing block prefixes between candidates, branch and bound
   against the best prices so far; about 1 ms per candidate), the best `REFINE_TOP` are priced
   again with a wider beam;
3. optionally (`cost_search_share` > 0; off by default, it found nothing the candidates did not) a
   two-phase depth-first search over face turns priced by the robot at every node
   (`costsearch.cost_search`), seeded with the best price;
4. the best few are scheduled on the compiled table (`rubikbot.motion.macro`: any valid grasp, no
   forced return home, handoffs, regrasps, reorientations, either direction of a half turn the
   profile allows, adjacent opposite-face turns in either order), the winner exactly if time is left;
5. with few candidates (at most `EXACT_ALL`: short scrambles), the others are scheduled exactly too,
   best refined first, while another exact schedule fits in the budget (a beam can overprice the
   candidate whose exact optimum is the cheapest). That is usually all of them, so the plan is the
   exact optimum over the candidates (tests/test_joint.py checks it against an exhaustive search
   over all solutions up to a length). 20-move states have hundreds of candidates and an exact
   schedule takes ~0.3 s there: they skip this step.

The sequential-optimal candidate (the first solution, with its commuting re-orderings) is always
planned exactly first, so the joint plan is never slower than it.
"""

from __future__ import annotations

import heapq
import time
from typing import Iterable

from rubikbot.cube import Cube, MoveLike, parse_moves
from rubikbot.motion.costsearch import QuickPricer, cost_search
from rubikbot.motion.plan import Plan
from rubikbot.motion.planners.sequential import PlannerError, macro_planner, plan_of
from rubikbot.motion.schedule import ScheduleError

SCREEN_BEAM = 8         # quick pricing of every candidate: nodes kept per layer / entries per turn
SCREEN_FAN = 8
REFINE_BEAM = 16        # the best REFINE_TOP are priced again with a wider beam
REFINE_TOP = 32
FINAL_TOP = 3           # ... the best FINAL_TOP of those scheduled with a FINAL_BEAM-wide beam
FINAL_BEAM = 32
EXACT_RESERVE = 0.15    # and the winner exactly if this share of the budget is left
EXACT_ALL = 64          # with at most this many candidates, all exactly while the budget lasts
SEARCH_SHARE = 0.6      # share of the budget for generating and screening candidates
COST_SEARCH_SHARE = 0.0  # share for the cost-guided search after that (measured: no gain; see docs)
INF = float("inf")

LAST_STATS: dict = {}


def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, time_budget: float = 2.0, slack: int = 4,
         cost_search_share: float = COST_SEARCH_SHARE) -> Plan:
    """The fastest plan found for `cube` within `time_budget` seconds (see the module docstring).

    `turns`, when given, is one more candidate (e.g. a task plan from the command line); with no
    cube, only that sequence (and its re-orderings) is planned.
    """
    from rubikbot.solver import NoSolutionError, alternatives, solutions, solve
    from rubikbot.solver.search import symmetry_move_maps
    from rubikbot.limits import Budget

    started = time.perf_counter()
    deadline = started + time_budget
    mp = macro_planner(model, pretouch)
    cands: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()

    def add(moves) -> bool:
        key = moves if isinstance(moves, tuple) and all(isinstance(m, int) for m in moves) \
            else tuple(m.index for m in parse_moves(moves))
        if key in seen:
            return False
        seen.add(key)
        cands.append(key)
        return True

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
        t0 = time.perf_counter()
        best = mp.schedule(cands[0], commute=True)
        exact_s = time.perf_counter() - t0      # what one exact schedule of this cube's candidates takes
    except ScheduleError as exc:
        raise PlannerError(str(exc)) from None
    assert best is not None
    first_cost = best.cost
    n_screened = 0
    n_refined = 0
    n_guided = 0
    n_exact = 1
    if cube is not None and not cube.is_solved():
        quick = QuickPricer(mp, beam=SCREEN_BEAM, fan=SCREEN_FAN)
        fine = QuickPricer(mp, beam=REFINE_BEAM, fan=REFINE_BEAM)
        top: list[tuple[float, tuple[int, ...]]] = []      # max-heap (negated) of the best screened

        def screen(cand: tuple[int, ...]) -> None:
            nonlocal n_screened
            n_screened += 1
            lim = -top[0][0] if len(top) >= REFINE_TOP else INF
            v = quick.price(cand, bound=lim)
            if v < lim:
                heapq.heappush(top, (-v, cand))
                if len(top) > REFINE_TOP:
                    heapq.heappop(top)

        maps = symmetry_move_maps(cube)[1:]       # a symmetric cube: the symmetric images too

        def take(cand: tuple[int, ...], new: bool = False) -> None:
            if new or add(cand):
                screen(cand)
                for g in maps:
                    image = tuple(g[m] for m in cand)
                    if add(image):
                        screen(image)

        for cand in list(cands):
            take(cand, new=True)
        shortest = min(len(c) for c in cands)
        dl = Budget(time_budget)
        for sol in solutions(cube, max_length=min(max_length, shortest), timeout=max(0.05, 0.1 * time_budget),
                             budget=dl):
            take(tuple(m.index for m in parse_moves(sol.moves)))
            shortest = min(shortest, len(sol))
        search_until = started + SEARCH_SHARE * time_budget
        for sol in alternatives(cube, max_length=min(max_length + slack, shortest + slack),
                                timeout=max(0.05, search_until - time.perf_counter()), budget=dl):
            cand = tuple(m.index for m in parse_moves(sol.moves))
            if add(cand):
                screen(cand)
        if cost_search_share > 0 and top:
            # the robot-cost-guided two-phase search, seeded with the best screened price
            seed = min(-v for v, _ in top)
            until = time.perf_counter() + cost_search_share * time_budget
            for view in range(3):
                view_until = time.perf_counter() + (until - time.perf_counter()) / (3 - view)
                for v, cand in cost_search(quick, cube, seed, view_until, shortest + slack, view=view):
                    n_guided += 1
                    seed = min(seed, v)
                    if add(cand):
                        heapq.heappush(top, (-v, cand))
        # refine the best screened with a wider beam, then plan the most promising exactly
        refined = sorted((fine.price(c), c) for _, c in top)
        n_refined = len(refined)
        chosen = None
        for v, cand in refined[:FINAL_TOP]:
            if time.perf_counter() > deadline and chosen is not None:
                break
            sched = mp.schedule(cand, commute=True, beam=FINAL_BEAM, bound=best.cost)
            if sched is not None and sched.cost < best.cost - 1e-9:
                best, chosen = sched, cand
        exact_until = deadline - EXACT_RESERVE * time_budget
        priced = {cands[0]}
        if chosen is not None and time.perf_counter() < exact_until:
            # the winner's exact optimum (the beam may have missed a cheaper schedule)
            n_exact += 1
            priced.add(chosen)
            sched = mp.schedule(chosen, commute=True, bound=best.cost)
            if sched is not None and sched.cost < best.cost - 1e-9:
                best = sched
        # few candidates (short scrambles): the others exactly too, best refined first, while another
        # exact schedule fits before `exact_until` — a beam can overprice the one whose exact optimum
        # is the cheapest, so that the beam stage never picks it. The first exact schedule's time is
        # the estimate until one of these (bounded by the best cost, mostly quicker) is timed.
        todo = [c for _, c in refined] + cands if len(cands) <= EXACT_ALL else []
        for cand in todo:
            t0 = time.perf_counter()
            if t0 + exact_s > exact_until:
                break
            if cand in priced:
                continue
            priced.add(cand)
            n_exact += 1
            sched = mp.schedule(cand, commute=True, bound=best.cost)
            exact_s = time.perf_counter() - t0
            if sched is not None and sched.cost < best.cost - 1e-9:
                best = sched
    LAST_STATS.clear()
    LAST_STATS.update({"candidates": len(cands), "screened": n_screened, "refined": n_refined, "exact": n_exact,
                       "guided_found": n_guided,
                       "first_solution_cost_s": round(first_cost, 3), "joint_cost_s": round(best.cost, 3),
                       "planning_s": round(time.perf_counter() - started, 3)})
    return plan_of("joint", model, best, cube, scramble, pretouch)
