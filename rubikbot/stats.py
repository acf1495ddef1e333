"""Timing statistics over many executions: backend `Report`s in, one plain summary out.

`summarize(reports)` gives a JSON-able dict (the keys of `rubikbot simulate --json`):

- `trials`, `successes`, `success_rate`;
- turns completed: `turns_completed` {mean, median, min, max} over all trials, and
  `mean_turns_before_failure` / `turns_before_failure` {mean, median, min, max, histogram} over the
  trials that failed (a trial that completes its plan is *censored*: it did not fail within it; count
  in `censored`; use long plans, e.g. `--protocol 500-200`, to measure turns before failure);
- `failure_causes` {cause: count};
- `time_s` {mean, median, p90, min, max} of total robot time per trial, and `time_s_successful` the
  same over successful trials;
- `by_kind` {kind: mean seconds per trial}; `per_turn` {time_s, motions, primitive_moves, sensing_s}
  over all executed turns (totals / turns completed);
- `sensing_s` {mean, share} time spent in pre-touch per trial and its share of the total.

`protocol(reports, m, n)` adds the Rubiks-M-N figures of Yang et al. (RA-L 2020): M trials of the
same N random face turns, accuracy (fraction of the N turns completed, mean over trials; and the share
of trials that completed all N) and speed (seconds per completed turn, turns per minute).
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any, Iterable, Mapping, Sequence


def _as_dict(report: Any) -> Mapping[str, Any]:
    if isinstance(report, Mapping):
        return report
    return report.to_dict()


def quantile(values: Sequence[float], q: float) -> float:
    """Linear-interpolation quantile (numpy's default), q in [0, 1]."""
    if not values:
        return math.nan
    s = sorted(values)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def _spread(values: Sequence[float], digits: int = 3) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "median": None, "p90": None, "min": None, "max": None}
    return {"mean": round(sum(values) / len(values), digits), "median": round(quantile(values, 0.5), digits),
            "p90": round(quantile(values, 0.9), digits), "min": round(min(values), digits),
            "max": round(max(values), digits)}


def histogram(values: Iterable[int], bins: int = 10) -> list[dict[str, int]]:
    """Counts of integer values in up to `bins` equal-width bins: [{"from", "to", "count"}] (inclusive)."""
    vals = sorted(int(v) for v in values)
    if not vals:
        return []
    lo, hi = vals[0], vals[-1]
    width = max(1, math.ceil((hi - lo + 1) / bins))
    out = []
    start = lo
    while start <= hi:
        end = start + width - 1
        out.append({"from": start, "to": end, "count": sum(start <= v <= end for v in vals)})
        start = end + 1
    return out


def summarize(reports: Iterable[Any]) -> dict[str, Any]:
    """Aggregate Reports (or their dicts) into the timing statistics described in the module doc."""
    rows = [_as_dict(r) for r in reports]
    n = len(rows)
    if n == 0:
        raise ValueError("no reports to summarize")
    ok = [r for r in rows if r["success"]]
    failed = [r for r in rows if not r["success"]]
    done = [int(r["turns_completed"]) for r in rows]
    before = [int(r["turns_completed"]) for r in failed]
    times = [float(r["total_time_s"]) for r in rows]
    kinds: dict[str, float] = {}
    for r in rows:
        for kind, secs in r["time_by_kind"].items():
            kinds[kind] = kinds.get(kind, 0.0) + float(secs)
    turns_total = sum(done)
    sensing = [float(r["sensing_time_s"]) for r in rows]

    def per_turn(total: float) -> float | None:
        return round(total / turns_total, 4) if turns_total else None

    fail_spread = _spread(before, 2)
    return {
        "trials": n,
        "successes": len(ok),
        "success_rate": round(len(ok) / n, 4),
        "turns_planned": max(int(r["turns_planned"]) for r in rows),
        "turns_completed": {k: v for k, v in _spread(done, 2).items() if k != "p90"},
        "mean_turns_before_failure": fail_spread["mean"],
        "turns_before_failure": {"failures": len(failed), "censored": len(ok),
                                 "mean": fail_spread["mean"], "median": fail_spread["median"],
                                 "min": fail_spread["min"], "max": fail_spread["max"],
                                 "histogram": histogram(before)},
        "failure_causes": dict(sorted(Counter(str(r["failure_cause"]) for r in failed).items())),
        "time_s": _spread(times, 2),
        "time_s_successful": _spread([float(r["total_time_s"]) for r in ok], 2),
        "by_kind": {k: round(v / n, 3) for k, v in sorted(kinds.items())},
        "per_turn": {
            "time_s": per_turn(sum(times)),
            "motions": per_turn(sum(int(r["motions"]) for r in rows)),
            "primitive_moves": per_turn(sum(int(r["primitive_moves"]) for r in rows)),
            "sensing_s": per_turn(sum(sensing)),
        },
        "sensing_s": {"mean": round(sum(sensing) / n, 3),
                      "share": round(sum(sensing) / sum(times), 4) if sum(times) else 0.0},
    }


def protocol(reports: Iterable[Any], m: int, n: int) -> dict[str, Any]:
    """The Rubiks-M-N figures (Yang et al. 2020): accuracy and speed over M trials of N turns."""
    rows = [_as_dict(r) for r in reports]
    if len(rows) != m:
        raise ValueError(f"Rubiks-{m}-{n} needs {m} trials, got {len(rows)}")
    done = [int(r["turns_completed"]) for r in rows]
    time = sum(float(r["total_time_s"]) for r in rows)
    turns = sum(done)
    return {
        "name": f"Rubiks-{m}-{n}",
        "m": m,
        "n": n,
        "accuracy": round(sum(d / n for d in done) / m, 4),
        "completed_all": round(sum(d == n for d in done) / m, 4),
        "seconds_per_turn": round(time / turns, 3) if turns else None,
        "turns_per_minute": round(60.0 * turns / time, 3) if time else None,
    }


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for the default z): unlike the normal
    approximation it stays inside [0, 1] and is honest at 0 or n successes and for small n."""
    if n <= 0:
        raise ValueError("a success rate needs at least one trial")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


MAX_TRIALS = 100_000
"""Most trials of one run: the reports of more would take gigabytes (and hours of dry run)."""
MAX_TURNS = 10_000
"""Most random turns of a protocol sequence (planning more takes minutes and much memory)."""


def parse_protocol(text: str) -> tuple[int, int]:
    """'M-N' (or 'Rubiks-M-N') -> (M, N); ValueError with the reason otherwise (also for M above
    MAX_TRIALS or N above MAX_TURNS)."""
    body = text.strip()
    if body.lower().startswith("rubiks-"):
        body = body[len("rubiks-"):]
    parts = body.split("-")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ValueError(f"protocol must be M-N (M trials of N random face turns), got {text!r}")
    m, n = int(parts[0]), int(parts[1])
    if m < 1 or n < 1:
        raise ValueError(f"protocol M-N needs M >= 1 and N >= 1, got {text!r}")
    if m > MAX_TRIALS:
        raise ValueError(f"protocol M-N: at most {MAX_TRIALS:,} trials, got M = {m:,}")
    if n > MAX_TURNS:
        raise ValueError(f"protocol M-N: at most {MAX_TURNS:,} turns, got N = {n:,}")
    return m, n
