"""Benchmark: the first joint plan in a fresh process, as `rubikbot plan --joint` makes it.

    python benchmarks/first_plan.py [--states 10] [--seed 0] [--time-budget 2] [--table validated]

Each state is planned in a new Python process (the disk caches warm, nothing in memory: what each
command-line call pays), with the library calls the command makes: the model with its table, then
the joint planner. Per state: the planner's `planning_s` against the budget, and the time of its
stages that a first plan pays for most — the solver's first solution (its tables loaded), the
refining pricer and the exact schedules (the first solution's and the best sequence's, at least).
The median and p90 of each follow.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

from rubikbot.stats import quantile

CHILD = r"""
import json, sys, time
from rubikbot.cube import Cube
from rubikbot.motion import planners
from rubikbot.motion.model import load_model
import rubikbot.motion.planners.joint as joint
import rubikbot.solver as solver

seed, budget, table = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
spent = {}


def timed(name, func):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
    return wrapper


joint.refine = timed("refine", joint.refine)
joint.ExactPricer.schedule = timed("exact", joint.ExactPricer.schedule)
solver.solve = timed("solve", solver.solve)
t0 = time.perf_counter()
model = load_model(table=table)
model.table
loaded = time.perf_counter() - t0
plan = planners.get("joint")(model, Cube.random(seed), time_budget=budget)
print(json.dumps({"load": loaded, "planning": plan.stats["planning_s"], "cost": plan.summary.estimated_time_s,
                  **spent}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-budget", type=float, default=2.0)
    ap.add_argument("--table", choices=["validated", "rules"], default="validated")
    args = ap.parse_args()
    rows = []
    for seed in range(args.seed, args.seed + args.states):
        out = subprocess.run([sys.executable, "-c", CHILD, str(seed), str(args.time_budget), args.table],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"state {seed}: planning {row['planning']:.2f} s (model load {row['load']:.2f} s, not counted), "
              f"solver's first solution {row['solve']:.2f} s, refine {row['refine']:.2f} s, "
              f"exact schedules {row['exact']:.2f} s -> {row['cost']:.1f} s", flush=True)
    print(f"\n{args.states} states (seeds {args.seed}-{args.seed + args.states - 1}), table {args.table}, "
          f"budget {args.time_budget:g} s, each the first plan of a fresh process")
    for key in ("planning", "solve", "refine", "exact"):
        xs = [r[key] for r in rows]
        print(f"  {key:9s} median {statistics.median(xs):.2f} s, p90 {quantile(xs, 0.9):.2f} s")


if __name__ == "__main__":
    main()
