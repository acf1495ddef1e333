"""Per-cell statistics of a study's rows, and the figure of success rate and time against the swept
parameter (`rubikbot study --summary RESULTS [--plot FILE]`).

For each cell: trials, successes, the success rate with its 95 % Wilson interval, mean turns
completed before failure (over the failed trials), the 10th / 50th / 90th percentiles of the
simulated time per trial (successful trials; a failed one stops early), and the mean planning wall
time per cube.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

PARAMETERS = ("planner", "robot", "error_scale", "pretouch", "cubes", "backend")
"""The columns that name a cell."""


@dataclass(frozen=True)
class CellSummary:
    parameters: Mapping[str, Any]
    trials: int
    successes: int
    success_rate: float
    interval: tuple[float, float]
    """95 % Wilson interval of the success rate."""
    failures: int
    mean_turns_before_failure: float | None
    time_s: Mapping[str, float | None]
    """p10, p50, p90 of the simulated time of the successful trials."""
    planning_wall_s: float | None
    """Mean planner wall time per planned cube."""

    def to_dict(self) -> dict[str, Any]:
        return {**self.parameters, "trials": self.trials, "successes": self.successes,
                "success_rate": round(self.success_rate, 4),
                "success_interval_95": [round(v, 4) for v in self.interval], "failures": self.failures,
                "mean_turns_before_failure": self.mean_turns_before_failure, "time_s": dict(self.time_s),
                "planning_wall_s": self.planning_wall_s}


def summarize(rows: Iterable[Mapping[str, Any]]) -> list[CellSummary]:
    """One summary per cell, in the order the cells first appear in `rows`."""
    from rubikbot.stats import quantile, wilson_interval

    groups: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(row["cell"], []).append(row)
    out = []
    for members in groups.values():
        n = len(members)
        ok = sum(bool(r["success"]) for r in members)
        failed = [int(r["turns_completed"]) for r in members if not r["success"]]
        times = [float(r["time_s"]) for r in members if r["success"] and r["time_s"] is not None]
        planning: dict[tuple[int, Any], float] = {}
        for r in members:
            if r["planning_wall_s"] is not None:
                planning[(r["cube"], r["facelets"])] = float(r["planning_wall_s"])
        out.append(CellSummary(
            parameters={p: members[0][p] for p in PARAMETERS}, trials=n, successes=ok, success_rate=ok / n,
            interval=wilson_interval(ok, n), failures=len(failed),
            mean_turns_before_failure=round(sum(failed) / len(failed), 2) if failed else None,
            time_s={f"p{q}": (round(quantile(times, q / 100), 3) if times else None) for q in (10, 50, 90)},
            planning_wall_s=round(sum(planning.values()) / len(planning), 4) if planning else None))
    return out


def swept(cells: Sequence[CellSummary]) -> list[str]:
    """The parameters that take more than one value over the cells."""
    return [p for p in PARAMETERS if len({c.parameters[p] for c in cells}) > 1]


def _label(parameter: str, value: Any) -> str:
    if parameter == "pretouch":
        return f"pre-touch {'on' if value else 'off'}"
    if parameter == "error_scale":
        return f"{value:g}x errors"
    return str(value)


def _cell_label(parameter: str, value: Any) -> str:
    if parameter == "pretouch":
        return "on" if value else "off"
    if parameter == "error_scale":
        return f"{value:g}x"
    return str(value)


def save_plot(cells: Sequence[CellSummary], path: str | Path, title: str = "") -> Path:
    """Success rate (with its 95 % interval) and median time (p10-p90 bars) against the swept
    parameter (the error scale when it is swept, else the first swept one), one line per
    combination of the other swept parameters. Written atomically in the suffix's format."""
    from rubikbot.plots import pyplot, write_figure

    plt = pyplot()
    varying = swept(cells)
    x_param = "error_scale" if "error_scale" in varying else (varying[0] if varying else "planner")
    others = [p for p in varying if p != x_param]
    numeric = x_param == "error_scale"
    seen = list(dict.fromkeys(c.parameters[x_param] for c in cells))  # categories in the study's order
    xs = sorted(seen) if numeric else seen
    series: dict[tuple, list[CellSummary]] = {}
    for c in cells:
        series.setdefault(tuple(c.parameters[p] for p in others), []).append(c)
    fig, (rate_ax, time_ax) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    width = 0.6 / max(1, len(series))
    for k, (combo, members) in enumerate(series.items()):
        members = sorted(members, key=lambda c: xs.index(c.parameters[x_param]))
        if numeric:
            pos = [float(c.parameters[x_param]) for c in members]
        else:
            pos = [xs.index(c.parameters[x_param]) + (k - (len(series) - 1) / 2) * width for c in members]
        label = ", ".join(_label(p, v) for p, v in zip(others, combo)) or None
        rates = [c.success_rate for c in members]
        err = [[max(0.0, r - c.interval[0]) for r, c in zip(rates, members)],
               [max(0.0, c.interval[1] - r) for r, c in zip(rates, members)]]
        style = "-o" if numeric else "o"
        line = rate_ax.errorbar(pos, rates, yerr=err, fmt=style, capsize=3, label=label, markersize=4)
        timed = [(p, c) for p, c in zip(pos, members) if c.time_s["p50"] is not None]
        if timed:
            mid = [c.time_s["p50"] for _, c in timed]
            terr = [[max(0.0, m - c.time_s["p10"]) for m, (_, c) in zip(mid, timed)],
                    [max(0.0, c.time_s["p90"] - m) for m, (_, c) in zip(mid, timed)]]
            time_ax.errorbar([p for p, _ in timed], mid, yerr=terr, fmt=style, capsize=3, markersize=4,
                             color=line[0].get_color())
    rate_ax.set_ylim(-0.03, 1.03)
    rate_ax.set_ylabel("success rate (95 % Wilson interval)")
    rate_ax.grid(alpha=0.3)
    if any(series.keys()) and len(series) > 1:
        rate_ax.legend(fontsize=8)
    time_ax.set_ylabel("simulated time of successful trials (s)\nmedian, p10-p90")
    time_ax.grid(alpha=0.3)
    time_ax.set_xlabel("error scale (x the profile's sigmas)" if numeric else x_param)
    if not numeric:
        time_ax.set_xticks(range(len(xs)), [_label(x_param, v) for v in xs])
    n = sum(c.trials for c in cells)
    rate_ax.set_title(f"{title}: {len(cells)} cells, {n:,} trials".strip(": "))
    fig.tight_layout()
    return write_figure(fig, path)


def render(cells: Sequence[CellSummary], title: str) -> None:
    """The per-cell table on stdout."""
    from rich.table import Table

    from rubikbot.console import stdout_console

    varying = swept(cells) or ["planner"]
    fixed = [f"{p} {_cell_label(p, cells[0].parameters[p])}" for p in PARAMETERS if p not in varying] \
        if cells else []
    from rich import box

    table = Table(title=f"{title} ({', '.join(fixed)})" if fixed else title, show_header=True, box=box.SIMPLE,
                  padding=(0, 1))
    for p in varying:
        table.add_column({"error_scale": "scale", "pretouch": "touch"}.get(p, p))
    for head in ("trials", "success, 95 % CI", "turns to fail", "time s: p50, p10-p90", "plan s"):
        table.add_column(head, justify="right")

    def num(v: float | None, unit: str = "", digits: int = 1) -> str:
        return "-" if v is None else f"{v:,.{digits}f}{unit}"

    for c in cells:
        lo, hi = c.interval
        t = c.time_s
        table.add_row(*(_cell_label(p, c.parameters[p]) for p in varying), f"{c.trials:,}",
                      f"{c.success_rate * 100:.1f} % {lo * 100:.0f}-{hi * 100:.0f}",
                      num(c.mean_turns_before_failure),
                      "-" if t["p50"] is None else f"{t['p50']:,.0f}, {t['p10']:,.0f}-{t['p90']:,.0f}",
                      num(c.planning_wall_s, "", 2))
    console = stdout_console()
    if not console.is_terminal:  # a file or pipe: no reason to fold the rows into 80 columns
        console.width = 160
    console.print(table)
