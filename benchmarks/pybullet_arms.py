"""Benchmark of the pybullet backend with the whole robot (figures for docs/pybullet.md and README).

    python benchmarks/pybullet_arms.py solve  [--states 1] [--robot FILE]
        # `rubikbot simulate FACELETS --backend pybullet --trials 1 --json` on random 20-move states:
        # read right, solved, wall time of the whole command, simulated vs dry-run estimate
    python benchmarks/pybullet_arms.py errors [--trials 20 --turns 50 --workers 1] [--robot FILE]
        # 50-turn FSM plans with / without pre-touch on the arms, and the dry run on the same plans
    python benchmarks/pybullet_arms.py video  [--turns 20] [--robot FILE]
        # the same 20-turn plan executed without and with --video: extra wall time, frames read back

Prints one line per run and a summary; also the physics' own errors (arm tracking, the holding arm's
give, slip in the pads) next to the error model's sigmas. DIRECT mode; wall times are of this machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rubikbot.cube import Cube, format_moves, invert_moves

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pybullet_backend import summary_line  # noqa: E402  (the floating benchmark's summary format)


def _robot_args(args) -> list[str]:
    return (["--robot", args.robot] if args.robot else []) + ["--planner", args.planner]


def solve(args) -> None:
    walls = []
    for k in range(args.states):
        cube = Cube.from_scramble(format_moves(_random_moves(20, 7000 + k)))
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "rubikbot.cli", "simulate", cube.facelets, "--backend",
                              "pybullet", "--trials", "1", "--json", *_robot_args(args)],
                             capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if out.returncode != 0:
            print(f"state {k}: exit {out.returncode}: {out.stderr.strip()[-300:]}", flush=True)
            continue
        d = json.loads(out.stdout)
        walls.append(wall)
        read_ok = d["inspected_facelets"] == cube.facelets
        print(f"state {k}: read {'right' if read_ok else 'WRONG'}, {d['plan']['turns']} turns, success "
              f"{d['success_rate'] == 1.0} {d['failure_causes'] or ''}, final solved {d['final_facelets'] == Cube.solved().facelets}, "
              f"inspection {d['inspection_time_s']} s, simulated {d['simulated_time_s']} s vs dry-run estimate "
              f"{d['estimated_time_s']} s ({100 * (d['simulated_vs_estimate_max'] or 0):.2f} %), wall {wall:.1f} s; "
              f"robot {d.get('robot_model')}, arm tracking {d.get('arm_tracking_error_mm')} mm, holding "
              f"{d.get('holding_compliance_mm')}, slip {d.get('slip_in_pads')}", flush=True)
    if walls:
        print(f"wall per command: mean {statistics.mean(walls):.1f} s, max {max(walls):.1f} s "
              f"(target <= 300 s)")


def _random_moves(n: int, seed: int) -> str:
    from rubikbot import montecarlo

    return " ".join(montecarlo.random_turns(n, seed))


def _model(robot: str | None):
    """The profile's model on the table `plan` and `simulate` use by default: the validated one for
    a profile with kinematics (its plans then carry the arms' joint trajectories)."""
    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import load_profile

    return load_model(robot, table="rules" if load_profile(robot).kinematics is None else "validated")


def _errors_plan(model, pretouch: bool, s: int, turns: int, planner_name: str = "fsm"):
    from rubikbot.kinematics.table import ValidatedTable, attach_trajectories
    from rubikbot.motion.planners import get as planner

    seq = _random_moves(turns, s)
    cube = Cube.from_scramble(format_moves(invert_moves(seq)))
    plan = planner(planner_name)(model, cube=None, turns=seq, pretouch=pretouch)
    if isinstance(model.table, ValidatedTable):
        plan = attach_trajectories(plan, model.table)
    return cube, plan


_OPEN: dict = {}


def _errors_trial(robot: str | None, pretouch: bool, s: int, turns: int, planner_name: str):
    from rubikbot import backends
    from rubikbot.backends.pybullet.robot import robot_description
    model = _model(robot)
    cube, plan = _errors_plan(model, pretouch, s, turns, planner_name)
    b = _OPEN.get(pretouch)
    if b is None:
        b = _OPEN[pretouch] = backends.get("pybullet")(model, pretouch=pretouch,
                                                        robot=robot_description(model.profile))
        b.open()
    t0 = time.perf_counter()
    report = b.run(plan, cube, seed=s)
    e = report.extras
    ending = None
    if report.solved is False:   # what the cube looked like: the facelets, or why there were none
        ending = e.get("final_state_problem") or e.get("final_facelets")
    return (s, report.turns_completed, None if report.success else report.failure_cause,
            time.perf_counter() - t0, e.get("arm_tracking_error_mm"), e.get("holding_compliance_mm"),
            e.get("slip_in_pads"), report.failure_step, ending)


def errors(args) -> None:
    from concurrent.futures import ProcessPoolExecutor

    from rubikbot import montecarlo

    model = _model(args.robot)
    summary = []
    for pretouch in (False, True):
        t0 = time.perf_counter()
        rows = []
        jobs = [(args.robot, pretouch, s, args.turns, args.planner) for s in range(args.trials)]
        if args.workers <= 1:
            results = (_errors_trial(*j) for j in jobs)
        else:
            pool = ProcessPoolExecutor(max_workers=args.workers)
            results = pool.map(_errors_trial, *zip(*jobs))
        for s, k, cause, wall, tracking, holding, slip, step, ending in results:
            rows.append((s, k, cause.split(":")[0] if cause else None))
            print(f"pretouch={pretouch} trial {s}: {k}/{args.turns} turns, {cause or 'success'}"
                  f"{'' if step is None else f' at step {step}'}, wall {wall:.0f} s, "
                  f"tracking {tracking}, holding {holding}, slip {slip}"
                  f"{'' if ending is None else f', cube at the end: {ending}'}", flush=True)
        d_done, d_ok, d_n = [], 0, 0
        for s in range(args.trials):
            cube, plan = _errors_plan(model, pretouch, s, args.turns, args.planner)
            spec = montecarlo.TrialSpec.make("dryrun", plan, cube.facelets, args.robot, {"errors": True},
                                             table=model.table_kind)
            for r in montecarlo.run_trials(spec, args.dryrun_seeds, s):
                d_done.append(r.turns_completed)
                d_ok += r.success
                d_n += 1
        line = summary_line(f"pretouch={pretouch}: pybullet (arms, {args.planner})", rows, args.trials,
                            time.perf_counter() - t0, (d_ok, d_n, statistics.mean(d_done), args.dryrun_seeds))
        line += "; paper: about 8 turns before failure without pre-touch"
        print(line, flush=True)
        summary.append(line)
    print("summary:", *summary, sep="\n  ")


def video(args) -> None:
    from rubikbot import backends
    from rubikbot.backends.pybullet.robot import robot_description
    from rubikbot.backends.pybullet.video import read_frames

    model = _model(args.robot)
    cube, plan = _errors_plan(model, True, 3, args.turns, args.planner)
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mp4"
        cpu = {}
        for label, options in (("without", {}), ("with", {"video": path})):
            t0, c0 = time.perf_counter(), time.process_time()
            with backends.get("pybullet")(model, errors=False, robot=robot_description(model.profile),
                                      **options) as b:
                report = b.run(plan, cube, seed=0)
            walls[label] = time.perf_counter() - t0
            cpu[label] = time.process_time() - c0
            print(f"{args.turns}-turn plan {label} --video: success {report.success}, wall {walls[label]:.1f} s, "
                  f"CPU {cpu[label]:.1f} s, simulated {report.extras['simulated_time_s']} s", flush=True)
        claimed = report.extras["video"]["frames"]
        frames = read_frames(path)
        size = path.stat().st_size
    print(f"video: {claimed} frames claimed, {len(frames)} read back ({frames[0].shape[1]}x{frames[0].shape[0]}), "
          f"{size / 1e6:.1f} MB; extra wall time {walls['with'] - walls['without']:.1f} s, extra CPU time "
          f"{cpu['with'] - cpu['without']:.1f} s (target <= 30 s; on a shared machine the CPU figure is the "
          "steadier one)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["solve", "errors", "video"])
    ap.add_argument("--robot", default=None, help="robot profile (default: the PR2)")
    ap.add_argument("--planner", default="fsm", help="motion planner (default fsm)")
    ap.add_argument("--states", type=int, default=1, help="random 20-move states (solve)")
    ap.add_argument("--trials", type=int, default=20, help="trials per condition (errors)")
    ap.add_argument("--turns", type=int, default=None, help="turns per plan (errors: 50, video: 20)")
    ap.add_argument("--workers", type=int, default=1, help="processes for the errors trials")
    ap.add_argument("--dryrun-seeds", type=int, default=50, help="dry-run trials per plan (errors)")
    args = ap.parse_args()
    if args.turns is None:
        args.turns = 20 if args.what == "video" else 50
    {"solve": solve, "errors": errors, "video": video}[args.what](args)


if __name__ == "__main__":
    main()
