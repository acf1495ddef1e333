"""Calibration of the error model against the paper: turns before catastrophic failure with and
without pre-touch sensing, and the time pre-touch costs per turn.

Paper (§I): "without pre-touch sensing, the PR2 typically makes a catastrophic error after an average
of 8 moves; with pre-touch sensing, an indefinite sequence of moves is possible."

For each planner (default: fsm, and joint when it is registered), one fixed sequence of N random face
turns (default 200) is planned twice, with and without pre-touch scans, and executed on the dry-run
backend with the profile's error model, each trial from its own seed:

- without pre-touch, M_blind trials (default 500): mean / median turns before failure (target 6-10);
- with pre-touch, M_pretouch trials (default 200): share completing all N turns (target >= 95 %);
- time per turn of both plans and the overhead of pre-touch per turn.

    python benchmarks/pretouch_calibration.py [--turns 200] [--blind 500] [--pretouch 200]
        [--planners fsm,joint] [--robot FILE] [--workers 2] [--seed 0] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time


def calibrate(planner_name: str, model, robot: str | None, turns_n: int, blind_trials: int,
              pretouch_trials: int, seed: int, workers: int) -> dict:
    from rubikbot import montecarlo, stats
    from rubikbot.cube import Cube, format_moves, invert_moves
    from rubikbot.motion import planners

    planner = planners.get(planner_name)
    turns = montecarlo.random_turns(turns_n, seed)
    scramble = format_moves(invert_moves(turns))
    start = Cube.from_scramble(scramble)
    out: dict = {"planner": planner_name, "turns": turns_n}
    for label, pretouch, trials in (("blind", False, blind_trials), ("pretouch", True, pretouch_trials)):
        # no cube: every planner executes this fixed task sequence (the joint planner would otherwise
        # look for its own, shorter solution of the start cube)
        plan = planner(model, None, turns, pretouch=pretouch, scramble=scramble)
        if len(plan.turns) != turns_n or not start.apply(plan.turns).is_solved():
            raise RuntimeError(f"planner {planner_name} changed the task: {len(plan.turns)} turns")
        spec = montecarlo.TrialSpec.make("dryrun", plan, start.facelets, robot, {"errors": True})
        t0 = time.perf_counter()
        reports = montecarlo.run_trials(spec, trials, seed, workers)
        wall = time.perf_counter() - t0
        s = stats.summarize(reports)
        out[label] = {
            "trials": trials,
            "success_rate": s["success_rate"],
            "mean_turns_before_failure": s["mean_turns_before_failure"],
            "median_turns_before_failure": s["turns_before_failure"]["median"],
            "failures": s["turns_before_failure"]["failures"],
            "failure_causes": s["failure_causes"],
            "plan_seconds_per_turn": round(plan.summary.estimated_time_s / turns_n, 3),
            "plan_motions_per_turn": round(plan.summary.motions / turns_n, 3),
            "sensing_seconds_per_turn": round(plan.summary.sensing_time_s / turns_n, 3),
            "wall_s": round(wall, 1),
        }
    overhead = out["pretouch"]["plan_seconds_per_turn"] - out["blind"]["plan_seconds_per_turn"]
    out["pretouch_overhead_s_per_turn"] = round(overhead, 3)
    out["pretouch_overhead_share"] = round(overhead / out["blind"]["plan_seconds_per_turn"], 4)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--turns", type=int, default=200, help="random face turns per trial (default 200)")
    ap.add_argument("--blind", type=int, default=500, help="trials without pre-touch (default 500)")
    ap.add_argument("--pretouch", type=int, default=200, help="trials with pre-touch (default 200)")
    ap.add_argument("--planners", default="fsm,joint",
                    help="comma-separated planners; unregistered ones are reported and skipped")
    ap.add_argument("--robot", default=None, help="robot profile (default: PR2)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    args = ap.parse_args(argv)

    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model

    model = load_model(args.robot)
    results, skipped, failed = [], [], []
    for name in [p.strip() for p in args.planners.split(",") if p.strip()]:
        if name not in planners.names():
            skipped.append(name)
            continue
        try:
            results.append(calibrate(name, model, args.robot, args.turns, args.blind, args.pretouch,
                                     args.seed, args.workers))
        except Exception as exc:  # a planner that cannot plan the sequence: report it, measure the rest
            failed.append({"planner": name, "error": f"{type(exc).__name__}: {exc}"})
    doc = {"machine": f"{platform.machine()}, Python {platform.python_version()}",
           "robot": model.profile.name, "seed": args.seed, "results": results,
           "skipped_planners": skipped, "failed_planners": failed}
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"pre-touch calibration: robot {model.profile.name}, {args.turns} random turns per trial, "
          f"seed {args.seed}, {doc['machine']}")
    for r in results:
        b, p = r["blind"], r["pretouch"]
        print(f"\nplanner {r['planner']}")
        print(f"  without pre-touch ({b['trials']} trials): mean turns before failure "
              f"{b['mean_turns_before_failure']} (median {b['median_turns_before_failure']}; target 6-10, "
              f"paper ~8); success {b['success_rate'] * 100:.1f} %; causes {b['failure_causes']}; "
              f"{b['wall_s']} s wall")
        print(f"  with pre-touch ({p['trials']} trials): {p['success_rate'] * 100:.1f} % complete all "
              f"{r['turns']} turns (target >= 95 %); failures {p['failures']} {p['failure_causes']}; "
              f"{p['wall_s']} s wall")
        print(f"  plan time per turn: {b['plan_seconds_per_turn']} s without, {p['plan_seconds_per_turn']} s "
              f"with pre-touch (of which sensing {p['sensing_seconds_per_turn']} s): overhead "
              f"{r['pretouch_overhead_s_per_turn']} s per turn ({r['pretouch_overhead_share'] * 100:.1f} %)")
        print(f"  motions per turn: {b['plan_motions_per_turn']}")
    for f in failed:
        print(f"\nplanner {f['planner']}: could not plan the {args.turns}-turn sequence ({f['error']})")
    for name in skipped:
        print(f"\nplanner {name}: not registered yet (known: {', '.join(planners.names())}); skipped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
