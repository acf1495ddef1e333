"""Throughput of a dry-run study: one process vs `--workers 2` vs a local dask cluster of 2 workers.

The same 2,000 trials (a Rubiks-2000-10 protocol with pre-touch, fsm, the PR2, one cell) in the
study's own batches, run by the three executors of `rubikbot.montecarlo` in one process and
interleaved: the trials are split into segments, and each segment runs on every executor in turn
(rotating the order), so that the load of a shared machine falls on all three alike. Startup (pool
or cluster start, tables loaded in each worker) is timed apart from the steady throughput.

Scheduling overhead of the dask run: the share of worker time not spent inside the trials,
1 - (sum of the batches' own run times) / (wall time x workers), over the steady segments.

    PYTHONPATH=$PWD python benchmarks/study_throughput.py [--trials 2000] [--segments 4]

Prints one line per executor and the ratios; checks that all three wrote identical rows.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def timed_batch(batch):
    """A study batch and the seconds its trials took inside the worker."""
    from rubikbot.study.runner import run_batch

    began = time.perf_counter()
    rows = run_batch(batch)
    return rows, time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trials", type=int, default=2000)
    parser.add_argument("--turns", type=int, default=10)
    parser.add_argument("--segments", type=int, default=4)
    args = parser.parse_args()

    from rubikbot.cluster import DaskExecutor
    from rubikbot.montecarlo import InlineExecutor, ProcessExecutor
    from rubikbot.study import load_study
    from rubikbot.study.runner import batches, preload

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(f"name: bench\nseed: 1\nplanners: fsm\ncubes: [{{protocol: {args.trials}-{args.turns}}}]\n")
        study = load_study(path)
    work = batches(study, set(), workers=2)
    load = preload(study)
    print(f"{study.size:,} dry-run trials of {args.turns} turns (fsm, pre-touch, PR2) in {len(work)} batches "
          f"of up to {max(len(b.trials) for b in work)}; {os.cpu_count()} CPUs; load average at start "
          f"{os.getloadavg()[0]:.2f}")

    executors = {}
    startup = {}
    for name, make in (("one process", lambda: InlineExecutor()),
                       ("--workers 2", lambda: ProcessExecutor(2, load)),
                       ("dask local, 2 workers", lambda: DaskExecutor("local", 2, preload=load))):
        began = time.perf_counter()
        ex = make()
        if name == "one process":
            load()
        else:  # a first tiny round, so that every worker has started and loaded its tables
            list(ex.imap_unordered(timed_batch, work[:ex.workers]))
        startup[name] = time.perf_counter() - began
        executors[name] = ex

    names = list(executors)
    wall = dict.fromkeys(names, 0.0)
    busy = dict.fromkeys(names, 0.0)
    rows: dict[str, list] = {n: [] for n in names}
    per = -(-len(work) // args.segments)
    try:
        for k in range(args.segments):
            segment = work[k * per:(k + 1) * per]
            order = names[k % 3:] + names[:k % 3]
            for name in order:
                began = time.perf_counter()
                for got, seconds in executors[name].imap_unordered(timed_batch, segment):
                    rows[name].extend(got)
                    busy[name] += seconds
                wall[name] += time.perf_counter() - began
    finally:
        for ex in executors.values():
            ex.close()

    def strip(rs):
        return sorted(tuple(sorted((k, v) for k, v in r.items() if k != "planning_wall_s")) for r in rs)

    same = strip(rows[names[0]]) == strip(rows[names[1]]) == strip(rows[names[2]])
    n = study.size
    base = n / wall[names[0]]
    for name in names:
        workers = executors[name].workers
        overhead = 1.0 - busy[name] / (wall[name] * workers)
        print(f"{name:24s} startup {startup[name]:5.2f} s   {n / wall[name]:7.1f} trials/s   "
              f"x{n / wall[name] / base:4.2f} one process   worker time outside trials {overhead * 100:5.1f} %")
    dask, pool = names[2], names[1]
    print(f"dask / --workers 2 throughput: {wall[pool] / wall[dask]:.3f} (target >= 0.90); dask / one process: "
          f"{wall[names[0]] / wall[dask]:.2f} (target >= 1.7)")
    print(f"identical rows from all three: {same}; load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
