"""Solver benchmark: table build and load, time to a <= 20-move solution, length under a budget.

Runs rubikbot's solver and, when they are installed (`pip install 'rubikbot[bench]'`), Kociemba's
pure-Python `RubikTwoPhase` (module `twophase`) and the C `kociemba` package on the same uniformly
random states in this process, and prints the ratios. The states come from a seed drawn at run time
(printed; `--seed` repeats a run), so that the figures are not tuned to one set of states; the
cubes given with `--cube` (by default one a user found hard) are timed on their own. Each figure is
given in wall and in CPU time (`time.process_time`: on a shared machine the better estimate of an
idle one), with the three slowest states, the load average, and the targets (CPU: mean <= 50 ms,
p99 <= 0.5 s, max <= 1 s; warm load <= 0.5 s) marked met or not.

    python benchmarks/solver_bench.py                       # 2000 states, 100 with a 1 s budget
    python benchmarks/solver_bench.py --cold                # also time a cold table build
    python benchmarks/solver_bench.py --states 200 --budget-states 30 --json

RubikTwoPhase keeps its tables in ./twophase of the working directory (and builds them there on
first import, which takes minutes): pass --twophase-dir to point at a folder where they exist.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time


def percentile(values, q):
    ordered = sorted(values)
    k = min(len(ordered) - 1, max(0, int(round(q / 100 * (len(ordered) - 1)))))
    return ordered[k]


HARD_CUBES = ("LBBDUFRURDULURDBFUBRFDFBBRULFRLDLUDFFFDBLRLUDURDLBLRBF",)
"""A state a user found slow: every view needs a phase 1 of 10 moves, and a 20-move solution
needs 13 of them."""


def summary(times, lengths):
    return {"median_ms": 1000 * statistics.median(times), "mean_ms": 1000 * statistics.fmean(times),
            "p95_ms": 1000 * percentile(times, 95), "p99_ms": 1000 * percentile(times, 99),
            "max_ms": 1000 * max(times),
            "mean_length": statistics.fmean(lengths), "max_length": max(lengths)}


def time_cold_build():
    from rubikbot import cache
    from rubikbot.solver import tables

    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("RUBIKBOT_CACHE_DIR")
        os.environ["RUBIKBOT_CACHE_DIR"] = tmp
        try:
            started = time.perf_counter()
            cache.load_or_build(tables.TABLE_NAME, tables.version(), tables.build)
            return time.perf_counter() - started
        finally:
            if old is None:
                os.environ.pop("RUBIKBOT_CACHE_DIR")
            else:
                os.environ["RUBIKBOT_CACHE_DIR"] = old


def time_warm_load(runs=3):
    """Seconds to load the cached tables into the search's form (the import of the tables module
    included) in a fresh interpreter: the least of `runs` runs after one that warms the page cache."""
    import subprocess

    code = ("import time; t=time.perf_counter(); from rubikbot.solver import tables; tables.load(); "
            "print(time.perf_counter()-t)")
    subprocess.run([sys.executable, "-c", "from rubikbot.solver import tables; tables.load()"], check=True)
    times = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        times.append(float(out.stdout.strip()))
    return min(times)


def peers(twophase_dir):
    found = {}
    try:
        import kociemba  # noqa: F401

        # kociemba's default bound is 24 moves; ask for <= 20 like the others.
        found["kociemba"] = lambda facelets, budget: kociemba.solve(facelets, max_depth=20)
    except ImportError:
        pass
    if twophase_dir and os.path.isdir(os.path.join(twophase_dir, "twophase")):
        cwd = os.getcwd()
        os.chdir(twophase_dir)
        try:
            import io
            from contextlib import redirect_stdout

            with redirect_stdout(io.StringIO()):
                import twophase.solver as tp  # loads its tables from ./twophase
        finally:
            os.chdir(cwd)

        def run_twophase(facelets, budget, max_length=20):
            answer = tp.solve(facelets, max_length, budget)
            return answer.split("(")[0]

        found["RubikTwoPhase"] = run_twophase
    return found


def peer_moves(text):
    """Moves from a peer's answer (RubikTwoPhase prints U1/U3, kociemba U/U')."""
    return [t for t in text.split() if t]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=2000, help="random states for time-to-20")
    parser.add_argument("--budget-states", type=int, default=100, help="states for the budget run")
    parser.add_argument("--peer-states", type=int, default=1000,
                        help="the peers solve the first this many states (ratios use the same ones)")
    parser.add_argument("--budget", type=float, default=1.0, help="seconds per cube for length")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the random states (default: drawn now, and printed)")
    parser.add_argument("--cube", action="append", default=None, metavar="FACELETS",
                        help="also time this cube on its own (repeatable; default: a known hard one)")
    parser.add_argument("--cold", action="store_true", help="also time a cold table build")
    parser.add_argument("--no-peers", action="store_true", help="skip kociemba / RubikTwoPhase")
    parser.add_argument("--twophase-dir", default=os.environ.get("TWOPHASE_DIR", os.getcwd()),
                        help="folder holding RubikTwoPhase's ./twophase tables")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args(argv)

    from rubikbot.cube import Cube, parse_moves
    from rubikbot.solver import NoSolutionError, solutions, solve, tables

    if args.seed is None:
        import random

        args.seed = random.SystemRandom().randrange(1 << 32)
    print(f"seed {args.seed} (repeat with --seed {args.seed})", file=sys.stderr)
    figures = {"machine": f"{os.cpu_count()}-core {platform.machine()}, Python {platform.python_version()}",
               "seed": args.seed, "load_average_start": os.getloadavg()[0]}
    if args.cold:
        figures["cold_build_s"] = time_cold_build()
    figures["warm_load_s"] = time_warm_load()
    tables.load()

    states = [Cube.random(args.seed * 100_003 + i) for i in range(args.states)]
    def run_rubikbot(facelets, budget):
        try:
            return str(solve(facelets, 20, timeout=budget, improve=0.0))
        except NoSolutionError:      # counted at the budget and named, rather than ending the run
            print(f"rubikbot: no solution within {budget:g} s for {facelets}", file=sys.stderr)
            return None

    runners = {"rubikbot": run_rubikbot}
    if not args.no_peers:
        runners.update(peers(args.twophase_dir))

    results = {}
    per_state = {}
    unsolved: dict[str, int] = {}
    for name, run in runners.items():
        times, cpu_times, lengths = [], [], []
        for cube in (states if name == "rubikbot" else states[:args.peer_states]):
            started, cpu_started = time.perf_counter(), time.process_time()
            answer = run(cube.facelets, 60.0)
            times.append(time.perf_counter() - started)
            cpu_times.append(time.process_time() - cpu_started)
            if answer is None:
                unsolved[name] = unsolved.get(name, 0) + 1
                continue
            moves = parse_moves(peer_moves(answer))
            assert cube.apply(moves).is_solved(), (name, cube.facelets, answer)
            lengths.append(len(moves))
        results[name] = summary(times, lengths)
        # CPU seconds of this process: what the wall clock shows on an otherwise idle machine
        results[name]["cpu"] = summary(cpu_times, lengths)
        per_state[name] = (times, lengths, cpu_times)
        if name == "rubikbot":
            slowest = sorted(range(len(cpu_times)), key=cpu_times.__getitem__)[-3:][::-1]
            figures["rubikbot_slowest"] = [{"facelets": states[i].facelets, "cpu_s": cpu_times[i],
                                            "wall_s": times[i]} for i in slowest]
        print(f"{name:14s} <=20: median {results[name]['median_ms']:.1f} ms, "
              f"mean {results[name]['mean_ms']:.1f} ms, max {results[name]['max_ms']:.0f} ms, "
              f"mean length {results[name]['mean_length']:.2f}", file=sys.stderr)
    figures["to_20"] = results
    figures["unsolved_within_60s"] = unsolved

    hard = {}
    for facelets in args.cube if args.cube is not None else HARD_CUBES:
        cube = Cube.from_facelets(facelets)
        hard[facelets] = {}
        for name, run in runners.items():
            started, cpu_started = time.perf_counter(), time.process_time()
            answer = run(cube.facelets, 60.0)
            hard[facelets][name] = {"wall_s": time.perf_counter() - started,
                                    "cpu_s": time.process_time() - cpu_started}
            assert answer is None or cube.apply(parse_moves(peer_moves(answer))).is_solved(), \
                (name, facelets, answer)
    figures["cubes_s"] = hard

    budget_states = states[:args.budget_states]
    lengths = []
    for cube in budget_states:
        best = None
        for sol in solutions(cube, 20, args.budget):
            best = sol
        lengths.append(len(best) if best is not None else 21)
    figures["budget"] = {"seconds": args.budget, "states": len(budget_states),
                         "mean_length": statistics.fmean(lengths) if lengths else None,
                         "unsolved": lengths.count(21)}
    if "RubikTwoPhase" in runners and budget_states:
        tp_lengths = []
        for cube in budget_states:
            # max_length 0 cannot be reached, so RubikTwoPhase searches for the whole budget and
            # returns the shortest solution it found.
            tp_lengths.append(len(peer_moves(runners["RubikTwoPhase"](cube.facelets, args.budget, 0))))
        figures["budget"]["RubikTwoPhase_mean_length"] = statistics.fmean(tp_lengths)

    ratios = {}
    for name, res in results.items():
        if name != "rubikbot":
            n = len(per_state[name][0])
            ours = summary(per_state["rubikbot"][0][:n], per_state["rubikbot"][1][:n])
            ours_cpu = summary(per_state["rubikbot"][2][:n], per_state["rubikbot"][1][:n])
            ratios[name] = {k: res[k] / ours[k] for k in ("median_ms", "mean_ms", "max_ms")}
            ratios[name]["cpu"] = {k: res["cpu"][k] / ours_cpu[k] for k in ("median_ms", "mean_ms", "max_ms")}
            ratios[name]["states"] = n
    figures["peer_time_over_rubikbot"] = ratios
    figures["load_average_end"] = os.getloadavg()[0]
    ours = results["rubikbot"]["cpu"]
    figures["targets_cpu"] = {
        "mean <= 50 ms": ours["mean_ms"] <= 50, "p99 <= 0.5 s": ours["p99_ms"] <= 500,
        "max <= 1 s": ours["max_ms"] <= 1000, "warm load <= 0.5 s": figures["warm_load_s"] <= 0.5}

    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"machine: {figures['machine']}; seed {figures['seed']}")
    if "cold_build_s" in figures:
        print(f"cold table build: {figures['cold_build_s']:.1f} s")
    print(f"warm table load:  {figures['warm_load_s']:.2f} s (fresh process: imports, map, hash and the "
          "search's form)")
    print(f"{'solver':20s} {'states':>6s} {'median':>9s} {'mean':>9s} {'p95':>9s} {'p99':>9s} "
          f"{'max':>9s} {'mean len':>9s}")
    for name, res in results.items():
        for clock, r in (("wall", res), ("cpu", res["cpu"])):
            label = f"{name} ({clock})"
            print(f"{label:20s} {len(per_state[name][0]):6d} {r['median_ms']:7.1f}ms {r['mean_ms']:7.1f}ms "
                  f"{r['p95_ms']:7.1f}ms {r['p99_ms']:7.1f}ms {r['max_ms']:7.0f}ms {r['mean_length']:9.2f}")
    for name, count in unsolved.items():
        print(f"{name}: {count} states unsolved within 60 s (counted at 60 s)")
    print("rubikbot's slowest states (CPU): " + ", ".join(
        f"{x['facelets']} {x['cpu_s']:.2f} s" for x in figures["rubikbot_slowest"]))
    for facelets, by_solver in figures["cubes_s"].items():
        print(f"{facelets}: " + ", ".join(f"{name} {t['wall_s']:.2f} s ({t['cpu_s']:.2f} s CPU)"
                                          for name, t in by_solver.items()))
    for name, r in ratios.items():
        print(f"{name} / rubikbot time on the same {r['states']} states: median x{r['median_ms']:.2f}, "
              f"mean x{r['mean_ms']:.2f}, max x{r['max_ms']:.2f} (CPU: median x{r['cpu']['median_ms']:.2f}, "
              f"mean x{r['cpu']['mean_ms']:.2f}, max x{r['cpu']['max_ms']:.2f})")
    b = figures["budget"]
    if b["states"]:
        line = f"{b['seconds']:g} s budget over {b['states']} states: mean length {b['mean_length']:.2f}"
        if "RubikTwoPhase_mean_length" in b:
            line += f" (RubikTwoPhase {b['RubikTwoPhase_mean_length']:.2f})"
        print(line + (f", {b['unsolved']} unsolved" if b["unsolved"] else ""))
    print("targets (rubikbot, CPU time): " + ", ".join(
        f"{name} {'met' if ok else 'NOT met'}" for name, ok in figures["targets_cpu"].items()))
    print(f"load average (1 min): {figures['load_average_start']:.2f} at the start, "
          f"{figures['load_average_end']:.2f} at the end")


if __name__ == "__main__":
    main()
