"""Benchmark of the pybullet backend (figures for docs/pybullet.md; not a unit test).

    python benchmarks/pybullet_backend.py solve   [--trials 3]   # inspection + solve + physical run
    python benchmarks/pybullet_backend.py inspect [--trials 20]  # inspection reads the right state
    python benchmarks/pybullet_backend.py errors  [--trials 20 --turns 50]  # with / without pre-touch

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
    with backends.get("pybullet")(model) as b:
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
    with backends.get("pybullet")(model) as b:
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


def errors(args, model):
    for pretouch in (False, True):
        done, ok = [], 0
        with backends.get("pybullet")(model, pretouch=pretouch) as b:
            for s in range(args.trials):
                rng = random.Random(s)
                seq = " ".join(rng.choice("URFDLB") + rng.choice(["", "'", "2"]) for _ in range(args.turns))
                cube = Cube.from_scramble(format_moves(invert_moves(seq)))
                plan = planner("fsm")(model, cube=cube, turns=seq, pretouch=pretouch)
                report = b.run(plan, cube, seed=s)
                ok += report.success
                done.append(report.turns_completed)
                print(f"pretouch={pretouch} trial {s}: {report.turns_completed}/{args.turns} turns, "
                      f"{report.failure_cause or 'success'}")
        print(f"pretouch={pretouch}: success {ok}/{args.trials}, mean turns before failure "
              f"{statistics.mean(done):.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["solve", "inspect", "errors"])
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--turns", type=int, default=50)
    args = ap.parse_args()
    args.trials = args.trials or {"solve": 3, "inspect": 20, "errors": 20}[args.what]
    model = load_model()
    {"solve": solve, "inspect": inspect, "errors": errors}[args.what](args, model)


if __name__ == "__main__":
    main()
