"""Benchmark: a lower bound on what ANY planner can reach under the rules, against the planners' medians.

    python benchmarks/joint_bounds.py [--states 100] [--seed 0] [--robot FILE] [--no-pretouch]
                                      [--check 6] [--joint] [--json]

Why: the targets on the planners' medians (README, docs/joint.md) can be judged, not only measured,
when the best possible median is bounded from below.

The bound and its five rules are in `rubikbot.motion.bounds` (tests: tests/test_bounds.py).

The gaps come from the profile's durations (general over profiles) and are checked on the compiled
table by a Dijkstra from `--check` post-turn states (the cheapest gap found must equal the formula).
The same run plans `--states` random states with fsm and sequential-optimal (and, with --joint, the
joint planner) and prints the bound as a share of their medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from rubikbot.cube import Cube
from rubikbot.motion import planners
from rubikbot.motion.bounds import cheapest_next_turn, gap_formulas, model_cost, post_turn_samples, \
    quantile_bounds, served_face_sets
from rubikbot.motion.model import load_model
from rubikbot.motion.validate import validate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=100, help="random states planned (0: the bound only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", default=None, help="robot profile (default: PR2)")
    ap.add_argument("--no-pretouch", action="store_true")
    ap.add_argument("--check", type=int, default=6, help="post-turn states the gaps are checked from")
    ap.add_argument("--joint", action="store_true", help="plan with the joint planner too (2 s each)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    pretouch = not args.no_pretouch
    model = load_model(args.robot)
    table = model.table
    served = served_face_sets()
    g = gap_formulas(model.profile, pretouch)
    first = cheapest_next_turn(table, table.start_state, pretouch)[0]

    t0 = time.perf_counter()
    checks = []
    for state, holder, face in post_turn_samples(table, args.check, args.seed):
        same, switch = cheapest_next_turn(table, state, pretouch, holder, face, g["gap_switch_s"] + 1.0)
        checks.append((same, switch))
        if same < g["gap_same_s"] - 1e-9 or switch < g["gap_switch_s"] - 1e-9:
            sys.exit(f"gap check failed from {table.describe(state)}: found {same:.2f} / {switch:.2f} s, "
                     f"formula {g['gap_same_s']:.2f} / {g['gap_switch_s']:.2f} s")
    check_s = time.perf_counter() - t0
    tight_same = any(abs(s - g["gap_same_s"]) < 1e-9 for s, _ in checks)
    tight_switch = any(abs(w - g["gap_switch_s"]) < 1e-9 for _, w in checks)
    bound = quantile_bounds(g, first, served)

    names = ["fsm", "sequential-optimal"] + (["joint"] if args.joint else [])
    times = {n: [] for n in names}
    excess = {n: [] for n in names}
    if args.states:
        planners.get("sequential-optimal")(model, Cube.random(10 ** 6), pretouch=pretouch)   # warm tables
    for i in range(args.states):
        cube = Cube.random(args.seed + i)
        for n in names:
            p = planners.get(n)(model, cube, pretouch=pretouch)
            validate(p, model, cube)
            t = p.summary.estimated_time_s
            lower = model_cost(g, first, p)
            if lower > t + 1e-6:
                sys.exit(f"the cost model exceeds a real {n} plan of state {args.seed + i}: {lower:.2f} > {t:.2f} s")
            times[n].append(t)
            excess[n].append(t - lower)
    med = {n: statistics.median(v) for n, v in times.items() if v}

    result = {
        "robot": model.name, "pretouch": pretouch, "states": args.states,
        "faces_per_holder_max": max(len(s) for s in served),
        "holder_face_pairs": sum(1 for s in served if len(s) == 2),
        "first_turn_s": round(first, 3), **{k: round(v, 3) for k, v in g.items()},
        "gap_check": {"sources": len(checks), "same_min_s": round(min(s for s, _ in checks), 3),
                      "switch_min_s": round(min(w for _, w in checks), 3),
                      "formula_attained": {"same": tight_same, "switch": tight_switch},
                      "seconds": round(check_s, 1)},
        "bound_s": {f"q{int(q * 100)}": {"cost_s": round(c, 1), "turns": length, "segments": j}
                    for q, (c, length, j) in bound.items()},
        "medians_s": {n: round(v, 1) for n, v in med.items()},
        "plan_over_model_median_s": {n: round(statistics.median(v), 1) for n, v in excess.items() if v},
    }
    b50 = bound[0.5][0]
    if med:
        result["bound_over_median"] = {n: round(b50 / v, 3) for n, v in med.items()}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"robot {model.name}, pre-touch {'on' if pretouch else 'off'}")
    print(f"holder grasps serve at most {result['faces_per_holder_max']} faces "
          f"({result['holder_face_pairs']} perpendicular pairs, never opposite faces)")
    print(f"first turn from the start state >= {first:.2f} s + roll; per turn roll {g['quarter_roll_s']:.2f} s "
          f"(quarter) / {g['half_roll_s']:.2f} s (half)")
    print(f"gap between turns >= {g['gap_same_s']:.2f} s with the same holder, {g['gap_switch_s']:.2f} s when "
          f"the holder opens; checked by Dijkstra from {len(checks)} post-turn states in {check_s:.1f} s: "
          f"cheapest found {result['gap_check']['same_min_s']:.2f} / {result['gap_check']['switch_min_s']:.2f} s")
    for q, (c, length, j) in bound.items():
        print(f"lower bound on the {int(q * 100)}th percentile of the optimum over random states: {c:.1f} s "
              f"(reached first by {length} turns in {j} segments)")
    for n, v in med.items():
        print(f"{n:20s} median {v:7.1f} s over {args.states} states; bound / median = {b50 / v:.3f}; "
              f"its plans cost {statistics.median(excess[n]):.1f} s (median) above the model of their own turns")
    if "fsm" in med and "sequential-optimal" in med:
        print(f"so any planner's median is >= {b50 / med['fsm']:.3f} x fsm (target 0.5) and "
              f">= {b50 / med['sequential-optimal']:.3f} x sequential-optimal (target 0.85)")


if __name__ == "__main__":
    main()
