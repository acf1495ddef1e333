"""Calibration of the PR2 profile against the paper: the FSM planner over random cube states.

Paper (§II): "Executing 20 cube rotations requires approximately 34 motions over a time period of 7 to
8 minutes." For N uniformly random states (default 100), each solved by the two-phase solver in at most
20 moves, plan with the FSM and print the distribution (median, p10, p90) of motions, primitive arm
moves and estimated time, each normalised to 20 face turns.

    python benchmarks/fsm_calibration.py [--n 100] [--robot FILE] [--table rules|validated] [--holder-grasps points|listed|any] [--no-pretouch] [--json]

`--table validated` plans on the kinematically validated table (the shipped one for the PR2); the
default is the rules table. Motions are also broken down into turns, reorientations and grasp changes
(handoffs and regrasps), as `rubikbot.motion.plan.count_motions` counts them, and the reorientations
set against the fewest any plan on the table needs for the same turns
(`rubikbot.motion.reach.fewest_reorientations`: none on the rules table). `--holder-grasps` is the
planner option `holder_grasps`: where the FSM's searched ways may leave the sole holder (default
`points`: at the grasp points of its fsm holder grasps; `listed`: on those grasps; `any`).

The target: about 34 motions per 20 turns (29-39) and 7-8 minutes per 20 turns.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time


def quantile(values: list[float], q: float) -> float:
    s = sorted(values)
    if not s:
        return float("nan")
    pos = q * (len(s) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="number of random states (default 100)")
    ap.add_argument("--seed", type=int, default=0, help="first seed of Cube.random (default 0)")
    ap.add_argument("--robot", default=None, help="robot profile (default: PR2)")
    ap.add_argument("--table", choices=("rules", "validated"), default="rules",
                    help="transition table: rules (default) or validated (needs a kinematics section)")
    ap.add_argument("--holder-grasps", choices=("points", "listed", "any"), default="points",
                    help="where the FSM's searched ways may leave the sole holder (planner option holder_grasps)")
    ap.add_argument("--no-pretouch", action="store_true", help="plan without pre-touch scans")
    ap.add_argument("--timeout", type=float, default=30.0, help="solver seconds per state")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    args = ap.parse_args(argv)

    from rubikbot.console import progress
    from rubikbot.cube import Cube
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.motion.reach import fewest_reorientations
    from rubikbot.motion.validate import validate
    from rubikbot.solver import solve

    model = load_model(args.robot, table=args.table)
    fsm = planners.get("fsm")
    rows = []
    solve_s = plan_s = 0.0
    with progress("FSM calibration", args.n) as advance:
        for k in range(args.n):
            cube = Cube.random(args.seed + k)
            t0 = time.perf_counter()
            turns = solve(cube, max_length=20, timeout=args.timeout).moves
            t1 = time.perf_counter()
            plan = fsm(model, cube, turns, pretouch=not args.no_pretouch, holder_grasps=args.holder_grasps)
            validate(plan, model, cube)
            t2 = time.perf_counter()
            solve_s += t1 - t0
            plan_s += t2 - t1
            s = plan.summary
            per20 = 20.0 / max(1, s.turns)
            reorients = sum(a.kind == "reorient" for a in plan.actions)
            forced = fewest_reorientations(model.table, turns)
            rows.append({"turns": s.turns, "motions": s.motions, "primitive_moves": s.primitive_moves,
                         "time_s": s.estimated_time_s, "motions_per20": s.motions * per20,
                         "primitive_per20": s.primitive_moves * per20, "minutes_per20": s.estimated_time_s * per20 / 60,
                         "reorientations_per20": reorients * per20, "fewest_reorientations_per20": forced * per20,
                         "grasp_changes_per20": (s.motions - s.turns - reorients) * per20,
                         "by_kind": dict(s.by_kind)})
            advance()

    def dist(key: str) -> dict[str, float]:
        v = [r[key] for r in rows]
        return {"median": statistics.median(v), "p10": quantile(v, 0.1), "p90": quantile(v, 0.9),
                "mean": statistics.fmean(v)}

    kinds: dict[str, float] = {}
    for r in rows:
        for kind, sec in r["by_kind"].items():
            kinds[kind] = kinds.get(kind, 0.0) + sec * 20.0 / max(1, r["turns"]) / len(rows)
    result = {
        "robot": model.name, "table": args.table, "holder_grasps": args.holder_grasps, "states": len(rows), "pretouch": not args.no_pretouch,
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "turns": dist("turns"), "motions_per_20_turns": dist("motions_per20"),
        "reorientations_per_20_turns": dist("reorientations_per20"),
        "fewest_reorientations_per_20_turns": dist("fewest_reorientations_per20"),
        "grasp_changes_per_20_turns": dist("grasp_changes_per20"),
        "primitive_moves_per_20_turns": dist("primitive_per20"), "minutes_per_20_turns": dist("minutes_per20"),
        "seconds_by_kind_per_20_turns": {k: round(v, 1) for k, v in sorted(kinds.items(), key=lambda kv: -kv[1])},
        "solver_seconds_per_state": solve_s / len(rows), "planner_ms_per_plan": 1000 * plan_s / len(rows),
        "paper": {"motions_per_20_turns": 34, "minutes_per_20_turns": [7, 8]},
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"FSM calibration: robot {result['robot']}, {result['table']} table{', holder grasps ' + args.holder_grasps}, {len(rows)} random states solved in <= 20 moves, "
          f"pre-touch {'on' if result['pretouch'] else 'off'} ({result['machine']})")
    print(f"{'per 20 face turns':<28}{'median':>9}{'p10':>9}{'p90':>9}{'mean':>9}   paper")
    for label, key, paper in (("face turns per solution", "turns", ""),
                              ("motions", "motions_per_20_turns", "~34 (29-39)"),
                              ("  reorientations", "reorientations_per_20_turns", ""),
                              ("    fewest possible", "fewest_reorientations_per_20_turns", ""),
                              ("  grasp changes", "grasp_changes_per_20_turns", ""),
                              ("primitive arm moves", "primitive_moves_per_20_turns", ""),
                              ("estimated minutes", "minutes_per_20_turns", "7-8")):
        d = result[key]
        print(f"{label:<28}{d['median']:>9.2f}{d['p10']:>9.2f}{d['p90']:>9.2f}{d['mean']:>9.2f}   {paper}")
    print("seconds by action kind per 20 turns: " + ", ".join(
        f"{k} {v}" for k, v in result["seconds_by_kind_per_20_turns"].items()))
    print(f"solver {result['solver_seconds_per_state']:.2f} s/state, FSM planner + validation "
          f"{result['planner_ms_per_plan']:.1f} ms/plan")
    return 0


if __name__ == "__main__":
    sys.exit(main())
