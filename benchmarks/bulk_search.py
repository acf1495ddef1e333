"""Benchmark: the solver's search for different solutions, as the joint planner runs it, per second.

    python benchmarks/bulk_search.py [--states 6] [--seed 0] [--ticks 150000] [--json]

Per random state: the solver's first solution (as the planners take it), then `multi_search` without
shortening up to that length + 4, all views, stopped by a budget of ticks (`--ticks`, each
`TICK_NODES` phase-1 nodes: the same work on any machine) instead of seconds. Most of that search runs
in bulk (`BulkTables`: numpy expanding many phase-1 nodes at once, then their phase 2). It prints, per
state and in all, the solutions met, the wall and CPU seconds, and phase-1 nodes per CPU second. The
same ticks give the same solutions on every machine and version of the search that walks the same
paths, so two versions' times on one machine compare their speed alone.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

from rubikbot.cube import Cube
from rubikbot.limits import Budget
from rubikbot.solver import IMPROVE_NODES, solve
from rubikbot.solver import search, tables


def run_state(solver_tables, seed: int, ticks: int) -> dict:
    cube = Cube.random(seed)
    first = solve(cube, improve_nodes=IMPROVE_NODES)
    budget = Budget(24 * 3600.0)
    budget.limit_ticks(ticks)
    wall, cpu = time.perf_counter(), time.process_time()
    found = sum(1 for _ in search.multi_search(solver_tables, cube, len(first) + 4, budget,
                                               shorten=False))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"seed": seed, "first_length": len(first), "solutions": found, "wall_s": wall,
            "cpu_s": cpu, "nodes_per_cpu_s": ticks * search.TICK_NODES / cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=6, help="random states (default 6)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first state (default 0)")
    parser.add_argument("--ticks", type=int, default=150_000,
                        help=f"ticks of {search.TICK_NODES} phase-1 nodes per state (default 150000)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    if args.states < 1 or args.ticks < 1:
        parser.error("--states and --ticks must be at least 1")
    solver_tables = tables.load()
    rows = []
    for seed in range(args.seed, args.seed + args.states):
        row = run_state(solver_tables, seed, args.ticks)
        rows.append(row)
        if not args.json:
            print(f"seed {seed}: {row['solutions']} solutions (first {row['first_length']} moves) in "
                  f"{row['wall_s']:.2f} s wall, {row['cpu_s']:.2f} s CPU, "
                  f"{row['nodes_per_cpu_s'] / 1e6:.2f} M nodes per CPU second", flush=True)
    cpu = sum(row["cpu_s"] for row in rows)
    total = {"states": len(rows), "ticks": args.ticks, "solutions": sum(r["solutions"] for r in rows),
             "wall_s": sum(r["wall_s"] for r in rows), "cpu_s": cpu,
             "nodes_per_cpu_s": len(rows) * args.ticks * search.TICK_NODES / cpu,
             "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
             "load_average": os.getloadavg()[0]}
    if args.json:
        print(json.dumps({"states": rows, "total": total}, indent=2))
        return
    print(f"all: {total['solutions']} solutions in {total['wall_s']:.2f} s wall, {cpu:.2f} s CPU, "
          f"{total['nodes_per_cpu_s'] / 1e6:.2f} M nodes per CPU second "
          f"({total['machine']}; load average {total['load_average']:.2f})")


if __name__ == "__main__":
    main()
