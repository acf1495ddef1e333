"""Benchmark: the exact turn-macro programme on the validated PR2 table and on the rules table.

    python benchmarks/table_macro.py [--states 20] [--seed 0] [--time-budget 2] [--tables validated,rules]

Per table: the class tables' load (or cold build) time, then on random states the solver's first
solution scheduled by the programme (`macro_planner(model).schedule`, the solver excluded), the
sequential-optimal and joint planners end to end, with per plan the programme's cost against the
replayed cost (they must be equal), the plans validated, and the median motions and minutes per 20
turns. Only `sequential.macro_planner` and the planner registry are used, so the rules-table part
also runs on older checkouts (a before / after comparison).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from rubikbot.cube import Cube, Move
from rubikbot.motion import planners
from rubikbot.motion.model import load_model
from rubikbot.motion.planners.sequential import macro_planner
from rubikbot.motion.validate import validate
from rubikbot.solver import solve


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def run(table: str, states: int, seed: int, budget: float) -> None:
    model = load_model(table=table)
    t0 = time.perf_counter()
    model.table
    t_table = time.perf_counter() - t0
    t0 = time.perf_counter()
    mp = macro_planner(model)
    mp.schedule([0])                           # loads (or builds) the class tables
    t_classes = time.perf_counter() - t0
    print(f"table {table}: {type(model.table).__name__} loaded in {t_table:.2f} s, programme "
          f"{type(mp).__name__}, class tables ready in {t_classes:.2f} s", flush=True)
    cubes = [Cube.random(seed + i) for i in range(states)]
    firsts = [tuple(Move.parse(x).index for x in solve(c).moves) for c in cubes]
    planners.get("joint")(model, Cube.random(10 ** 6), time_budget=0.5)     # warm the solver and pricers
    sched_s, mismatch = [], 0
    rows: dict[str, list[tuple[float, float, float]]] = {"sequential-optimal": [], "joint": []}
    for i, (cube, moves) in enumerate(zip(cubes, firsts)):
        t0 = time.perf_counter()
        sched = mp.schedule(moves)
        sched_s.append(time.perf_counter() - t0)
        if abs(sched.replayed_cost() - sched.cost) > 1e-6:
            mismatch += 1
        line = [f"state {i}: {len(moves)} turns, schedule {sched_s[-1]:.2f} s ({sched.cost:.1f} s)"]
        for name in rows:
            opts = {"time_budget": budget} if "time_budget" in planners.options(name) else {}
            t0 = time.perf_counter()
            plan = planners.get(name)(model, cube, **opts)
            dt = time.perf_counter() - t0
            validate(plan, model, cube)
            s = plan.summary
            rows[name].append((dt, 20 * s.motions / s.turns, 20 * s.estimated_time_s / s.turns / 60))
            line.append(f"{name} {dt:.2f} s -> {s.estimated_time_s:.1f} s")
        print(", ".join(line), flush=True)
    print(f"\n{states} random states (seeds {seed}-{seed + states - 1}), table {table}, joint budget {budget:g} s, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"  schedule of the first solution: median {statistics.median(sched_s):.2f} s, p90 {pct(sched_s, .9):.2f} s,"
          f" max {max(sched_s):.2f} s; programme cost != replayed cost on {mismatch} of {states}")
    for name, r in rows.items():
        print(f"  {name:20s} planning median {statistics.median(x[0] for x in r):.2f} s "
              f"(p90 {pct([x[0] for x in r], .9):.2f} s); per 20 turns: motions median "
              f"{statistics.median(x[1] for x in r):.1f}, minutes median {statistics.median(x[2] for x in r):.2f}")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-budget", type=float, default=2.0)
    ap.add_argument("--tables", default="validated,rules")
    args = ap.parse_args()
    for table in args.tables.split(","):
        run(table, args.states, args.seed, args.time_budget)


if __name__ == "__main__":
    main()
