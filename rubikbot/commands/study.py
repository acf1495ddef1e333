"""`rubikbot study`: run a grid of simulation cells into a resumable results file, or summarise one."""

from __future__ import annotations

import click

from rubikbot.console import die


@click.command()
@click.argument("study_file", metavar="STUDY.yaml", required=False)
@click.option("-o", "--output", metavar="RESULTS", default=None,
              help="Results file, one row per trial: .csv, or .parquet (needs pip install 'rubikbot[parquet]'). "
                   "A rerun with the same file skips the trials it holds.")
@click.option("--cluster", metavar="ADDRESS|local", default=None,
              help="Run on the dask scheduler at ADDRESS (tcp://host:8786), or a local cluster (`local`: "
                   "--workers processes, default one per CPU). Needs pip install 'rubikbot[cluster]'.")
@click.option("--workers", type=int, default=1, show_default=True,
              help="Processes on this machine (at most one per CPU), or the size of --cluster local.")
@click.option("--summary", "summary_file", metavar="RESULTS", default=None,
              help="Print the per-cell statistics of a results file instead of running a study.")
@click.option("--plot", metavar="FILE.png", default=None,
              help="Plot success rate and time against the swept parameter (PNG, or the suffix's format; "
                   "needs matplotlib).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of the table.")
def study(study_file: str | None, output: str | None, cluster: str | None, workers: int,
          summary_file: str | None, plot: str | None, as_json: bool) -> None:
    """Run every cell of STUDY.yaml (planners x robots x error scales x pre-touch x cube sets x
    backends, `trials` per cube) and write one row per trial to RESULTS.

    The study file is checked completely before any trial runs. Rows are written as trials finish: a
    crash or Ctrl-C loses only the trials in flight, and running the same command again resumes. A
    results file whose rows this study would not write (the study, or a file it names, changed) is
    refused. The file format is in docs/study.md.

    \b
    Examples:
      rubikbot study examples/studies/noise_sweep.yaml -o noise.csv --workers 2
      rubikbot study examples/studies/planners.yaml -o planners.parquet --cluster local
      rubikbot study --summary noise.csv --plot noise.png
    """
    import os

    from rubikbot.extras import MissingExtra
    from rubikbot.study import results as results_mod

    if summary_file is not None:
        if study_file or output or cluster or workers != 1:
            die("--summary RESULTS reads a results file: give no STUDY.yaml, -o, --cluster or --workers")
        _check_plot(plot)
        results = _results_file(summary_file)
        if not results.exists():
            die(f"--summary: no results file {summary_file}")
        try:
            rows = results.read()
        except results_mod.ResultsError as exc:
            die(str(exc))
        if not rows:
            die(f"--summary: {summary_file} holds no trial yet")
        from pathlib import Path

        _report(rows, Path(summary_file).name, plot, as_json, {"results": summary_file})
        return

    if not study_file:
        die("give STUDY.yaml (and -o RESULTS), or --summary RESULTS")
    if not output:
        die("give the results file: -o RESULTS.csv or -o RESULTS.parquet")
    if workers < 1:
        die(f"--workers must be at least 1, got {workers}")
    if cluster is not None:
        from rubikbot.cluster import cluster_option

        try:
            cluster = cluster_option(cluster, workers)
        except (ValueError, MissingExtra) as exc:
            die(str(exc))
    elif workers > (os.cpu_count() or 1):
        from rubikbot.console import warn

        warn(f"--workers {workers} is more than the {os.cpu_count()} CPUs; using {os.cpu_count()}")
        workers = os.cpu_count() or 1
    try:
        results_mod.check_path(output)
    except MissingExtra as exc:
        die(str(exc))
    except results_mod.ResultsError as exc:
        die(f"-o: {exc}")
    _check_plot(plot)

    from rubikbot.console import progress, warn
    from rubikbot.montecarlo import Terminated
    from rubikbot.study import StudyError, existing_rows, load_study, run_study

    try:
        spec = load_study(study_file)
    except StudyError as exc:
        die(str(exc))
    results = results_mod.ResultsFile(output)
    try:
        have = existing_rows(spec, results)
    except results_mod.ResultsError as exc:
        die(str(exc))
    total = spec.size
    done = [len(have)]
    if have and len(have) < total:
        warn(f"{output} holds {len(have):,} of the {total:,} trials; running the other {total - len(have):,}")

    def advance_by(n: int) -> None:
        done[0] += n
        step(n)

    cluster_errors: tuple = ()
    if cluster is not None:
        from rubikbot.cluster import ClusterError

        cluster_errors = (ClusterError,)
    try:
        with progress(f"study {spec.name}: {total - len(have):,} trials", total - len(have)) as step:
            rows = run_study(spec, results, workers=workers, cluster=cluster, advance=advance_by, have=have)
    except (KeyboardInterrupt, Terminated):
        warn(f"interrupted: {min(done[0], total):,} of {total:,} trials are in {output}; run the same command "
             "again to resume")
        raise
    except cluster_errors as exc:
        die(str(exc), exit_code=1)
    except OSError as exc:
        die(f"cannot write {output}: {exc.strerror or exc}", exit_code=1)
    _report(rows, spec.name, plot, as_json, {"study": spec.name, "results": output, "trials": total,
                                             "resumed": len(have), "ran": total - len(have)})


def _results_file(path: str):
    from rubikbot.study.results import ResultsError, ResultsFile

    try:
        return ResultsFile(path)
    except ResultsError as exc:
        die(str(exc))


def _check_plot(plot: str | None) -> None:
    from rubikbot.plots import plot_option_problem

    problem = plot_option_problem(plot) if plot is not None else None
    if problem:
        die(problem)


def _report(rows, title: str, plot: str | None, as_json: bool, head: dict) -> None:
    from rubikbot.console import print_json
    from rubikbot.study.summary import render, save_plot, summarize, swept

    cells = summarize(rows)
    if as_json:
        print_json({**head, "swept": swept(cells), "cells": [c.to_dict() for c in cells]})
    else:
        render(cells, title)
    if plot is not None:
        try:
            save_plot(cells, plot, title=title)
        except OSError as exc:
            die(f"cannot write {plot}: {exc.strerror or exc}", exit_code=1)
