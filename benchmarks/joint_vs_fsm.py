"""Benchmark: fsm vs sequential-optimal vs joint on random states (PR2 profile), in one run.

    python benchmarks/joint_vs_fsm.py [--states 100] [--seed 0] [--time-budget 2]

Prints, per planner: median / p10 / p90 estimated execution time, motions and regrasps (grasp changes
that are not turns or reorientations) per turn, planning time median and p95; then the ratios the
README's targets name and the lower bound of `rubikbot.motion.bounds` as a share of each median.
Every plan is validated; the joint planner's CPU time, its forked helper's included (on a machine
with a spare core a second process searches half of the solver's views), is printed beside its wall
time (on a shared machine the wall time counts other processes' work). The one-off table loads (solver tables, turn-macro classes) happen before
the timed runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from rubikbot.cube import Cube
from rubikbot.motion import planners
from rubikbot.motion.bounds import cheapest_next_turn, gap_formulas, quantile_bounds, served_face_sets
from rubikbot.motion.model import load_model
from rubikbot.motion.validate import validate


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def cpu_seconds() -> float:
    """CPU time of this process and of its children that have ended (the joint planner's forked
    helper)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-budget", type=float, default=2.0)
    args = ap.parse_args()
    model = load_model()
    warm = Cube.random(10 ** 6)
    planners.get("joint")(model, warm, time_budget=0.5)     # loads solver tables and macro classes
    names = ("fsm", "sequential-optimal", "joint")
    rows = {n: [] for n in names}
    stats = []
    for i in range(args.states):
        cube = Cube.random(args.seed + i)
        for n in names:
            opts = {"time_budget": args.time_budget} if "time_budget" in planners.options(n) else {}
            t0, c0 = time.perf_counter(), cpu_seconds()
            p = planners.get(n)(model, cube, **opts)
            dt, dc = time.perf_counter() - t0, cpu_seconds() - c0
            validate(p, model, cube)
            if n == "joint":
                stats.append(dict(p.stats))
            s = p.summary
            regrasps = s.motions - s.turns - sum(1 for a in p.actions if a.kind == "reorient")
            rows[n].append((s.estimated_time_s, s.motions / s.turns, regrasps / s.turns, dt, s.turns, dc))
        print(f"state {i}: " + ", ".join(f"{n} {rows[n][-1][0]:.1f}s" for n in names), flush=True)
    print()
    print(f"{args.states} random states, robot pr2, joint time budget {args.time_budget:g} s")
    print(f"{'planner':20s} {'exec median':>11s} {'p10':>7s} {'p90':>7s} {'turns':>6s} {'motions/turn':>12s} "
          f"{'regrasps/turn':>13s} {'plan med':>8s} {'plan p95':>8s}")
    med = {}
    for n in names:
        r = rows[n]
        ex = [x[0] for x in r]
        med[n] = statistics.median(ex)
        print(f"{n:20s} {med[n]:11.1f} {pct(ex, .1):7.1f} {pct(ex, .9):7.1f} "
              f"{statistics.mean(x[4] for x in r):6.2f} {statistics.mean(x[1] for x in r):12.2f} "
              f"{statistics.mean(x[2] for x in r):13.2f} {statistics.median(x[3] for x in r):8.2f} "
              f"{pct([x[3] for x in r], .95):8.2f}")
    ratios_f = [j[0] / f[0] for j, f in zip(rows["joint"], rows["fsm"])]
    ratios_s = [j[0] / s[0] for j, s in zip(rows["joint"], rows["sequential-optimal"])]
    target = 0.93 if args.time_budget <= 2 else 0.90
    print(f"joint / sequential-optimal: median of medians {med['joint'] / med['sequential-optimal']:.3f}, "
          f"median per state {statistics.median(ratios_s):.3f} (target <= {target:.2f} at this budget)")
    print(f"joint / fsm: median of medians {med['joint'] / med['fsm']:.3f}, median per state "
          f"{statistics.median(ratios_f):.3f}")
    print(f"sequential-optimal / fsm: {med['sequential-optimal'] / med['fsm']:.3f}")
    worse = sum(r > 1 + 1e-9 for r in ratios_s)
    print(f"joint strictly faster than sequential-optimal on {sum(r < 1 - 1e-9 for r in ratios_s)} of "
          f"{len(ratios_s)} states, slower on {worse} (target 0)")
    plan_s = [x[3] for x in rows["joint"]]
    cpu_s = [x[5] for x in rows["joint"]]
    print(f"joint planning time: median {statistics.median(plan_s):.2f} s (target <= 2 s at a 2 s budget), "
          f"p95 {pct(plan_s, .95):.2f} s (target <= 5 s); CPU time (with its helper process) median {statistics.median(cpu_s):.2f} s, "
          f"p95 {pct(cpu_s, .95):.2f} s")
    print(f"joint candidates per state: median {statistics.median(x['candidates'] for x in stats):g}, "
          f"p10 {pct([x['candidates'] for x in stats], .1):g}, p90 {pct([x['candidates'] for x in stats], .9):g}; "
          f"exact schedules per state: median {statistics.median(x['exact'] for x in stats):g}")
    g = gap_formulas(model.profile, True)
    first = cheapest_next_turn(model.table, model.table.start_state, True)[0]
    b50 = quantile_bounds(g, first, served_face_sets())[0.5][0]
    print(f"lower bound on the median of any planner (rubikbot.motion.bounds): {b50:.1f} s; "
          + ", ".join(f"{n} {b50 / med[n]:.3f}" for n in names) + " (bound / median)")

if __name__ == "__main__":
    main()
