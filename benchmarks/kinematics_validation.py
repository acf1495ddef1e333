"""Benchmark: the kinematically validated PR2 table and the planners on it, against the rules table.

    python benchmarks/kinematics_validation.py [--cold] [--ship] [--workers 2] [--states 100]
                                               [--joint-states 20] [--robot FILE] [--time-budget 1]

Prints: the cold validation time (with --cold: validated from scratch in a temporary cache folder,
then copied into the real cache; with --ship also into the package's shipped tables, replacing the
profile's older ones), the warm load time, what validation removed and added against the
rules, the IK round-trip error of every kept pose, and for FSM / sequential-optimal (on --states
random states) and joint (on --joint-states) the median motions and minutes per 20 face turns with
pre-touch, on the rules table and on the validated table, with the joint/FSM and
joint/sequential-optimal ratios on both. Every plan is validated against its table.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import tempfile
import time


def per20(plans):
    motions = [p.summary.motions * 20 / max(1, p.summary.turns) for p in plans]
    minutes = [p.summary.estimated_time_s / 60 * 20 / max(1, p.summary.turns) for p in plans]
    return statistics.median(motions), statistics.median(minutes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cold", action="store_true", help="validate from scratch (minutes)")
    ap.add_argument("--ship", action="store_true", help="with --cold: put the table into the package")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--states", type=int, default=100)
    ap.add_argument("--joint-states", type=int, default=20)
    ap.add_argument("--time-budget", type=float, default=1.0)
    ap.add_argument("--robot", default=None)
    args = ap.parse_args()

    from rubikbot import cache
    from rubikbot.console import progress
    from rubikbot.kinematics.table import load_cached
    from rubikbot.kinematics.validate import FaceUnreachable
    from rubikbot.kinematics.table import validated_table as build_table

    def validated_table(profile, **kw):
        try:
            return build_table(profile, **kw)
        except FaceUnreachable as exc:   # cached all the same; report it and measure what there is
            print(f"note: {exc}")
    from rubikbot.kinematics.validate import cache_name, validated_version
    from rubikbot.motion.profile import load_profile

    profile = load_profile(args.robot)
    if args.cold:
        real = os.environ.get("RUBIKBOT_CACHE_DIR")
        with tempfile.TemporaryDirectory() as tmp:
            os.environ["RUBIKBOT_CACHE_DIR"] = tmp
            started = time.perf_counter()
            validated_table(profile, workers=args.workers, progress=progress, force=True)  # not the shipped file
            cold = time.perf_counter() - started
            src = cache.entry_path(cache_name(profile), validated_version(profile))
            if real is None:
                del os.environ["RUBIKBOT_CACHE_DIR"]
            else:
                os.environ["RUBIKBOT_CACHE_DIR"] = real
            dst = cache.entry_path(cache_name(profile), validated_version(profile))
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            if args.ship:
                from rubikbot.kinematics.table import shipped_path

                target = shipped_path(profile)
                target.parent.mkdir(exist_ok=True)
                for old in target.parent.glob(f"{cache_name(profile)}-*.tables"):
                    old.unlink()
                shutil.copyfile(src, target)
                print(f"shipped: {target}")
        print(f"cold validation: {cold:.0f} s with {args.workers} workers ({os.cpu_count()} CPUs; other work "
              f"running beside)")
    else:
        validated_table(profile, workers=args.workers, progress=progress)
    started = time.perf_counter()
    table = load_cached(profile)
    warm = time.perf_counter() - started
    assert table is not None
    report = table.report
    print(f"warm load: {warm * 1000:.0f} ms; validation recorded {report['seconds']} s")
    print(f"kept {report['kept']['configs']:,} configurations, {report['kept']['edges']:,} transitions, "
          f"{report['kept']['trajectories']:,} trajectories ({report['moves_planned_by_rrt']} moves needed "
          "RRT-Connect)")
    for kind, counts in report["by_kind"].items():
        print(f"  {kind:10s} " + "  ".join(f"{k} {v:,}" for k, v in counts.items()))
    a = report["against_rules"]
    print(f"against the rules table ({a['rules_edges']:,}): removed {a['removed_total']:,} {a['removed']}, "
          f"added {a['added_total']:,} {a['added']}")
    for arm, r in report["reach"].items():
        print(f"  {arm}: IK reaches {r['ik_reaches']} grasps (reach list {r['rules_reach']}); "
              f"list-only {len(r['rules_only'])}, IK-only {len(r['ik_only'])}")

    # IK round trip of every kept pose
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.motion.grasps import GRASPS

    kin = profile.kinematics
    robot = load_robot(kin)
    worst = [0.0, 0.0]
    for arm in ("left", "right"):
        ik = ArmIK(robot, arm)
        for g in GRASPS:
            for mode, along in ((1, -kin.pregrasp_m), (2, 0.0)):
                q = table.configuration(arm, 3 * g.index + mode)
                if q is not None:
                    e = min((ik.error(q, tool_pose(kin, kin.arm(arm), g, along=along, flip=f)) for f in (0, 1)),
                            key=lambda x: x.position_m)
                    worst = [max(worst[0], e.position_m * 1000), max(worst[1], math.degrees(e.angle_rad))]
    print(f"IK round trip, worst over every kept pose: {worst[0]:.4f} mm, {worst[1]:.4f} deg (target 1 mm, 0.5 deg)")

    # planners on both tables
    from rubikbot.cube import Cube
    from rubikbot.motion import planners
    from rubikbot.motion.model import RobotModel
    from rubikbot.motion.validate import validate

    models = {"rules": RobotModel(profile), "validated": RobotModel.with_table(profile, "validated", table)}
    planners.get("joint")(models["rules"], Cube.random(10 ** 6), time_budget=0.5)   # loads solver tables
    medians = {}
    for kind, model in models.items():
        for name in ("fsm", "sequential-optimal", "joint"):
            n = args.joint_states if name == "joint" else args.states
            plans = []
            started = time.perf_counter()
            try:
                for i in range(n):
                    cube = Cube.random(i)
                    opts = {"time_budget": args.time_budget} if name == "joint" else {}
                    p = planners.get(name)(model, cube, pretouch=True, **opts)
                    validate(p, model, cube)
                    plans.append(p)
            except Exception as exc:  # a table that cannot serve the planner: say so and go on
                print(f"{kind:9s} {name:18s} cannot plan: {type(exc).__name__}: {exc}")
                continue
            motions, minutes = per20(plans)
            medians[(kind, name)] = (motions, minutes, plans)
            print(f"{kind:9s} {name:18s} {n:4d} states: per 20 turns median {motions:5.1f} motions, "
                  f"{minutes:5.2f} min   ({time.perf_counter() - started:.0f} s)", flush=True)
    for kind in models:
        if any((kind, n) not in medians for n in ("fsm", "sequential-optimal", "joint")):
            continue
        j = args.joint_states
        fsm = statistics.median(p.summary.estimated_time_s for p in medians[(kind, "fsm")][2][:j])
        seq = statistics.median(p.summary.estimated_time_s for p in medians[(kind, "sequential-optimal")][2][:j])
        jt = statistics.median(p.summary.estimated_time_s for p in medians[(kind, "joint")][2])
        print(f"{kind:9s} joint/fsm {jt / fsm:.3f}, joint/sequential-optimal {jt / seq:.3f} (first {j} states)")
    print(f"speed scale {kin.speed_scale:g} of the URDF velocity limits (set once in the profile)")


if __name__ == "__main__":
    main()
