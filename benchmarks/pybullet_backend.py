"""Benchmark of the pybullet backend's floating-gripper scene (figures for docs/pybullet.md; not a
unit test). The scene with the whole robot is benchmarked by pybullet_arms.py.

    python benchmarks/pybullet_backend.py solve   [--trials 3]   # inspection + solve + physical run
    python benchmarks/pybullet_backend.py inspect [--trials 20]  # inspection reads the right state
    python benchmarks/pybullet_backend.py errors  [--trials 20 --turns 50 --workers 1]  # with / without
        # pre-touch, and the dry-run backend on the same plans

Prints one line per trial and a summary. DIRECT mode; wall times are of this machine.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

from rubikbot import backends
from rubikbot.cube import Cube, format_moves, invert_moves
from rubikbot.motion.model import load_model
from rubikbot.motion.planners import get as planner


def solve(args, model):
    walls, agree = [], []
    with backends.get("pybullet")(model, robot=None) as b:
        for s in range(args.trials):
            cube = Cube.random(1000 + s)
            t0 = time.perf_counter()
            b.reset(cube, seed=s)
            facelets, actions, secs = b.inspect()
            plan = planner("fsm")(model, cube=Cube.from_facelets(facelets))
            report = b.run(plan, cube, seed=s)
            wall = time.perf_counter() - t0
            sim = report.extras["simulated_time_s"]
            est = plan.summary.estimated_time_s
            walls.append(wall)
            agree.append(abs(sim - est) / est)
            print(f"trial {s}: read {'ok' if facelets == cube.facelets else 'WRONG'}, {len(plan.turns)} turns, "
                  f"success {report.success} ({report.failure_cause}), inspection {secs:.1f} s, "
                  f"simulated {sim:.1f} s vs estimate {est:.1f} s, wall {wall:.1f} s")
    print(f"wall per solve incl. inspection: mean {statistics.mean(walls):.1f} s, max {max(walls):.1f} s; "
          f"simulated vs estimate: max {100 * max(agree):.1f} %")


def inspect(args, model):
    right = 0
    with backends.get("pybullet")(model, robot=None) as b:
        for s in range(args.trials):
            cube = Cube.random(2000 + s)
            b.reset(cube, seed=s)
            try:
                facelets, _a, _s = b.inspect()
                ok = facelets == cube.facelets
            except Exception as exc:  # report, do not stop the benchmark
                ok = False
                print(f"trial {s}: {exc}")
            right += ok
    print(f"inspection read the right state {right}/{args.trials}")


def _errors_trial(pretouch: bool, s: int, turns: int) -> tuple[int, int, str | None]:
    """One physical trial of `turns` random turns (plan and seeds fixed by s); (s, turns done, cause)."""
    model = _errors_trial.model if hasattr(_errors_trial, "model") else load_model()
    _errors_trial.model = model
    cube, plan = _errors_plan(model, pretouch, s, turns)
    key = ("pb", pretouch)
    b = _OPEN.get(key)
    if b is None:
        b = _OPEN[key] = backends.get("pybullet")(model, pretouch=pretouch, robot=None)
        b.open()
    report = b.run(plan, cube, seed=s)
    return s, report.turns_completed, None if report.success else report.failure_cause


_OPEN: dict = {}


def _errors_plan(model, pretouch: bool, s: int, turns: int):
    rng = random.Random(s)
    seq = " ".join(rng.choice("URFDLB") + rng.choice(["", "'", "2"]) for _ in range(turns))
    cube = Cube.from_scramble(format_moves(invert_moves(seq)))
    return cube, planner("fsm")(model, cube=cube, turns=seq, pretouch=pretouch)


def _dryrun_figures(model, pretouch: bool, trials: int, turns: int, seeds_per_plan: int):
    """The dry-run backend (same error model) on the same plans: success share, mean turns completed."""
    from rubikbot import montecarlo

    done, ok, n = [], 0, 0
    for s in range(trials):
        cube, plan = _errors_plan(model, pretouch, s, turns)
        spec = montecarlo.TrialSpec.make("dryrun", plan, cube.facelets, None, {"errors": True})
        for r in montecarlo.run_trials(spec, seeds_per_plan, s):
            done.append(r.turns_completed)
            ok += r.success
            n += 1
    return ok, n, statistics.mean(done)


def errors(args, model):
    from concurrent.futures import ProcessPoolExecutor

    lines = []
    for pretouch in (False, True):
        t0 = time.perf_counter()
        results = []
        if args.workers <= 1:
            for s in range(args.trials):
                results.append(_errors_trial(pretouch, s, args.turns))
                _, k, cause = results[-1]
                print(f"pretouch={pretouch} trial {s}: {k}/{args.turns} turns, {cause or 'success'}",
                      flush=True)
        else:
            with ProcessPoolExecutor(max_workers=args.workers) as pool:
                for s, k, cause in pool.map(_errors_trial, [pretouch] * args.trials, range(args.trials),
                                            [args.turns] * args.trials):
                    results.append((s, k, cause))
                    print(f"pretouch={pretouch} trial {s}: {k}/{args.turns} turns, {cause or 'success'}",
                          flush=True)
        wall = time.perf_counter() - t0
        d_ok, d_n, d_mean = _dryrun_figures(model, pretouch, args.trials, args.turns, args.dryrun_seeds)
        line = summary_line(f"pretouch={pretouch}: pybullet", results, args.trials, wall,
                            (d_ok, d_n, d_mean, args.dryrun_seeds))
        print(line, flush=True)
        lines.append(line)
    print("summary:", *lines, sep="\n  ", flush=True)


def summary_line(label: str, results, trials: int, wall: float, dryrun) -> str:
    """One line: trials complete, mean turns completed and before failure, causes, and the dry run's
    figures (ok, n, mean turns completed, seeds per plan) on the same plans. `results` are
    (seed, turns completed, failure cause or None)."""
    done = [k for _, k, _ in results]
    ok = sum(c is None for _, _, c in results)
    failed = [k for _, k, c in results if c is not None]
    causes: dict[str, int] = {}
    for _, _, c in results:
        if c is not None:
            causes[c] = causes.get(c, 0) + 1
    d_ok, d_n, d_mean, seeds = dryrun
    return (f"{label} success {ok}/{trials} ({100 * ok / trials:.0f} %), "
            f"mean turns completed {statistics.mean(done):.1f}"
            + (f", mean turns before failure {statistics.mean(failed):.1f} over {len(failed)} failures"
               if failed else "")
            + f", causes {causes or '-'}, wall {wall:.0f} s; "
            f"dry run on the same plans ({seeds} seeds each): success {d_ok}/{d_n} "
            f"({100 * d_ok / d_n:.1f} %), mean turns completed {d_mean:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["solve", "inspect", "errors"])
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--turns", type=int, default=50)
    ap.add_argument("--workers", type=int, default=1, help="processes for the errors trials")
    ap.add_argument("--dryrun-seeds", type=int, default=50, help="dry-run trials per plan (errors)")
    args = ap.parse_args()
    args.trials = args.trials or {"solve": 3, "inspect": 20, "errors": 20}[args.what]
    model = load_model()
    {"solve": solve, "inspect": inspect, "errors": errors}[args.what](args, model)


if __name__ == "__main__":
    main()
