"""Benchmark: the joint planner's plan against the best sequence in the pool of candidates it found.

    python benchmarks/joint_pool.py [--states 10] [--seed 0] [--time-budget 10] [--processes N]

It tells whether the planner loses time in choosing among its candidates (the screen, the pricers)
or in finding them (the solver's search). For each random state (PR2 profile, pre-touch) the joint
planner plans (its plan validated) and fills a pool with every candidate sequence it found
(`plan(..., candidates=...)`). Then every candidate in the pool is priced by the refine pricer
(bounded by the plan's cost, so only those that might beat it are priced to the end), and each that
beats the plan is scheduled exactly. Prints per state the plan, the pool's best exact cost, the
segment-model margin of the pool's best (how far its model cost was above the pool's best model
cost; the planner prices only candidates within `joint.MODEL_MARGIN`), and the lengths: the plan's,
the pool best's, the shortest in the pool, the first solution's. Then: on how many states the plan is the pool's best, the median of plan / pool best,
and how often the winner is among the pool's shortest sequences.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import NamedTuple

from rubikbot.cube import Cube
from rubikbot.motion import planners
from rubikbot.motion.completions import SegmentModel
from rubikbot.motion.costsearch import ExactPricer, QuickPricer
from rubikbot.motion.model import load_model
from rubikbot.motion.planners import joint
from rubikbot.motion.planners.sequential import macro_planner
from rubikbot.motion.schedule import move_indices
from rubikbot.motion.validate import validate
from rubikbot.solver.forked import can_fork


class StateRow(NamedTuple):
    """One state's figures: seconds of execution, lengths in face turns."""

    sequential_optimal_s: float
    plan_s: float
    pool_best_s: float
    pool_best_length: int
    shortest_length: int


def commuted_form(moves) -> tuple[int, ...]:
    """`moves` with each run of turns of two opposite faces in one order (the planner may do them in
    either)."""
    out = list(moves)
    changed = True
    while changed:
        changed = False
        for k in range(len(out) - 1):
            a, b = out[k] // 3, out[k + 1] // 3
            if a % 3 == b % 3 and a > b:
                out[k], out[k + 1] = out[k + 1], out[k]
                changed = True
    return tuple(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=10, help="random states (default 10)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first state (default 0)")
    ap.add_argument("--time-budget", type=float, default=10.0, help="the planner's budget in seconds (default 10)")
    ap.add_argument("--processes", type=int, choices=(1, 2), default=2 if can_fork() else 1,
                    help="processes searching the solver's candidates (default: 2 where possible)")
    args = ap.parse_args()
    if args.states < 1:
        ap.error(f"--states must be at least 1, got {args.states}")
    if not 0 < args.time_budget < float("inf"):
        ap.error(f"--time-budget must be a finite number of seconds > 0, got {args.time_budget}")
    model = load_model()
    mp = macro_planner(model, True)
    seq_opt = planners.get("sequential-optimal")
    planners.get("joint")(model, Cube.random(10 ** 6), time_budget=0.5)  # loads the tables
    fine = QuickPricer(mp, beam=joint.REFINE_BEAM, fan=joint.REFINE_FAN)
    exact = ExactPricer(mp)
    segments = SegmentModel.of(mp.table, True)
    rows = []
    for i in range(args.states):
        seed = args.seed + i
        cube = Cube.random(seed)
        base = seq_opt(model, cube).summary.estimated_time_s
        pool = joint.Candidates()
        plan = joint.plan(model, cube, time_budget=args.time_budget, processes=args.processes,
                          candidates=pool)
        validate(plan, model, cube)
        plan_s = plan.summary.estimated_time_s
        plan_turns = move_indices(plan.turns)
        t0 = time.perf_counter()
        below = [c for c in pool.moves if fine.price(c, bound=plan_s - 1e-6) < plan_s - 1e-6]
        pool_best, winner = plan_s, plan_turns
        for cand in below:
            cost = exact.price(cand, bound=pool_best - 1e-6)
            if cost < pool_best - 1e-6:
                pool_best, winner = cost, cand
        priced_s = time.perf_counter() - t0
        by_form = {commuted_form(c): c for c in pool.moves}
        winner = by_form.get(commuted_form(winner), winner)    # the plan's turns may be re-ordered
        margin = segments.cost(winner) - min(segments.cost(c) for c in pool.moves)
        lengths = sorted(len(c) for c in pool.moves)
        rows.append(StateRow(base, plan_s, pool_best, len(winner), lengths[0]))
        print(f"state {seed}: seq-opt {base:.1f} s, plan {plan_s:.1f} s ({plan_s / base:.3f}), pool best "
              f"{pool_best:.1f} s ({pool_best / base:.3f}, model margin {margin:.1f} s), {len(pool)} candidates, "
              f"{len(below)} priced below the plan; lengths: plan {len(plan_turns)}, pool best {len(winner)}, "
              f"shortest {lengths[0]}, first {len(pool.moves[0])} (pricing the pool {priced_s:.0f} s)", flush=True)
    plans = [r.plan_s for r in rows]
    bests = [r.pool_best_s for r in rows]
    bases = [r.sequential_optimal_s for r in rows]
    print()
    print(f"{args.states} states from seed {args.seed}, budget {args.time_budget:g} s, {args.processes} process(es)")
    print(f"plan is the pool's best on {sum(p <= b + 1e-6 for p, b in zip(plans, bests))} of {len(rows)} states; "
          f"where not, it is {statistics.mean([p - b for p, b in zip(plans, bests) if p > b + 1e-6] or [0.0]):.1f} s "
          "above it on average")
    print(f"joint / sequential-optimal (median of medians): plan {statistics.median(plans) / statistics.median(bases):.3f}, "
          f"pool best {statistics.median(bests) / statistics.median(bases):.3f}")
    print(f"winner among the pool's shortest sequences (shortest or one more): "
          f"{sum(r.pool_best_length <= r.shortest_length + 1 for r in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()
