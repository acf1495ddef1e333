"""PNG figures for `rubikbot simulate --plot`: a Gantt chart of both grippers' actions in one trial
and, below it, the outcome of all trials (turns completed before failure, or the execution times
when none failed).

matplotlib is an optional extra (`pip install rubikbot[plot]`); without it `MissingExtra` says so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from rubikbot.extras import MissingExtra, require

KIND_COLOURS = {
    "transit": "#9ecae1", "reposition": "#6baed6", "approach": "#fdae6b", "retreat": "#fdd0a2",
    "close": "#e6550d", "open": "#a63603", "turn": "#31a354", "reorient": "#756bb1",
    "pretouch": "#de2d26",
}


class PlotPathError(ValueError):
    """The figure cannot be written to the file named (directory, missing folder, unknown format)."""


def image_format(path: str | Path) -> str:
    """The image format a figure at `path` is written in: its suffix (png, svg, pdf, ...), PNG when
    it has none. Raises MissingExtra without matplotlib, PlotPathError for a file that cannot be
    written; call it before long work, so that a typo does not cost the results."""
    from rubikbot.files import output_problem

    problem = output_problem(path)
    if problem:
        raise PlotPathError(problem)
    pyplot()
    from matplotlib.backend_bases import FigureCanvasBase

    known = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path).suffix.lower().lstrip(".")
    if not suffix:
        return "png"
    if suffix not in known:
        raise PlotPathError(f"unsupported image format '.{suffix}' (known: {', '.join(sorted(known))})")
    return suffix


def plot_option_problem(path: str | Path) -> str | None:
    """Why `--plot PATH` cannot be honoured, as a one-line message (None if it can): matplotlib
    missing, or a file that cannot be written in a known format. For checks before long work."""
    try:
        image_format(path)
    except MissingExtra as exc:
        return str(exc)
    except PlotPathError as exc:
        return f"--plot: {exc}"
    return None


def pyplot():
    """matplotlib's pyplot on the Agg backend; MissingExtra without matplotlib."""
    matplotlib = require("matplotlib", "plot", "--plot", "matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def timeline(actions: Sequence[Any], steps: int | None = None) -> list[dict[str, Any]]:
    """Start time and duration of each action in execution order (one action at a time).

    `steps` keeps only the first `steps` actions (a trial that failed stops there).
    """
    rows = []
    clock = 0.0
    for i, a in enumerate(actions[:steps] if steps is not None else actions):
        rows.append({"index": i, "gripper": a.gripper, "kind": a.kind, "start": clock,
                     "duration": a.duration_s, "label": str(a.move) if a.kind == "turn" else ""})
        clock += a.duration_s
    return rows


def draw_outcomes(ax: Any, turns_before_failure: Sequence[int], trial_times: Sequence[float],
                  rows: Sequence[dict[str, Any]]) -> str:
    """The lower panel, whatever the trials show: the turns completed before failure when some trial
    failed; else the distribution of execution times over the trials when they differ; else (one
    trial, or trials that all took the same time) the time by action kind. Returns the panel's title."""
    if turns_before_failure:
        lo, hi = min(turns_before_failure), max(turns_before_failure)
        bins = range(lo, hi + 2) if hi - lo < 60 else 40
        ax.hist(turns_before_failure, bins=bins, color="#3182bd", edgecolor="white")
        mean = sum(turns_before_failure) / len(turns_before_failure)
        ax.axvline(mean, color="black", linestyle="--", linewidth=1)
        title = (f"turns completed before failure ({len(turns_before_failure)} failed trials, "
                 f"mean {mean:.1f})")
        ax.set_xlabel("turns completed")
        ax.set_ylabel("trials")
    elif len({round(t, 3) for t in trial_times}) >= 2:
        times = sorted(trial_times)
        mean = sum(times) / len(times)
        ax.hist(times, bins=min(40, max(5, len(times) // 5)), color="#31a354", edgecolor="white")
        ax.axvline(mean, color="black", linestyle="--", linewidth=1)
        title = (f"execution time over {len(times)} trials, none failed (mean {mean:.1f} s, "
                 f"min {times[0]:.1f} s, max {times[-1]:.1f} s)")
        ax.set_xlabel("execution time (s)")
        ax.set_ylabel("trials")
    else:
        by_kind: dict[str, float] = {}
        for r in rows:
            by_kind[r["kind"]] = by_kind.get(r["kind"], 0.0) + r["duration"]
        kinds = sorted(by_kind, key=lambda k: -by_kind[k])
        ax.barh(kinds, [by_kind[k] for k in kinds], color=[KIND_COLOURS.get(k, "grey") for k in kinds])
        ax.invert_yaxis()
        n = len(trial_times) or 1
        every = "trial 0 succeeded" if n == 1 else f"all {n} trials succeeded, each"
        title = f"time by action kind ({every} in {sum(by_kind.values()):.1f} s)"
        ax.set_xlabel("robot time (s)")
    ax.set_title(title)
    return title


def save_figure(path: str | Path, actions: Sequence[Any], report: Any, turns_before_failure: Sequence[int],
                title: str = "", trial_times: Sequence[float] = ()) -> Path:
    """One figure (PNG unless the suffix names another format, see `image_format`): the Gantt chart
    of `report`'s trial (its executed actions) above `draw_outcomes` of all trials (`trial_times`:
    each trial's execution time). Written atomically."""
    image_format(path)
    plt = pyplot()
    from matplotlib.patches import Patch

    rep = report if isinstance(report, dict) else report.to_dict()
    rows = timeline(actions, rep["steps_executed"])
    fig, (gantt, hist) = plt.subplots(2, 1, figsize=(12, 6.5), gridspec_kw={"height_ratios": [1.1, 1]})
    lanes = {"left": 1, "right": 0}
    for r in rows:
        gantt.broken_barh([(r["start"], r["duration"])], (lanes[r["gripper"]] - 0.38, 0.76),
                          facecolors=KIND_COLOURS.get(r["kind"], "grey"), edgecolors="white", linewidth=0.3)
        if r["label"] and r["duration"] > 0:
            gantt.text(r["start"] + r["duration"] / 2, lanes[r["gripper"]], r["label"], ha="center",
                       va="center", fontsize=6)
    if not rep["success"] and rows:
        end = rows[-1]["start"] + rows[-1]["duration"]
        gantt.axvline(end, color="black", linestyle="--", linewidth=1)
        gantt.text(end, 1.5, f" {rep['failure_cause']}", va="center", fontsize=8)
    gantt.set_yticks([0, 1], ["right", "left"])
    gantt.set_ylim(-0.6, 1.7)
    gantt.set_xlabel("robot time (s)")
    outcome = "success" if rep["success"] else f"failed after {rep['turns_completed']} turns"
    gantt.set_title(f"{title} trial 0: {outcome}, {rep['total_time_s']:.0f} s".strip())
    used = sorted({r["kind"] for r in rows}, key=list(KIND_COLOURS).index)
    gantt.legend(handles=[Patch(color=KIND_COLOURS[k], label=k) for k in used], ncol=len(used) or 1,
                 fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.28), frameon=False)

    draw_outcomes(hist, turns_before_failure, trial_times, rows)
    fig.tight_layout()
    return write_figure(fig, path)


def write_figure(fig: Any, path: str | Path) -> Path:
    """Save a matplotlib figure to `path` atomically, in the format of its suffix (see
    `image_format`), and close it."""
    fmt = image_format(path)
    plt = pyplot()
    from rubikbot.files import atomic_path

    out = Path(path)
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=110, format=fmt)
    finally:
        plt.close(fig)
    return out
