"""`rubikbot tables build | info | clear`: the on-disk cache of generated tables."""

from __future__ import annotations

import time

import click

from rubikbot.console import print_json


@click.group()
def tables() -> None:
    """Build, inspect or clear the cached tables (solver pruning tables, robot transition tables).

    The cache lives in $RUBIKBOT_CACHE_DIR, else $XDG_CACHE_HOME/rubikbot, else ~/.cache/rubikbot.
    """


@tables.command()
@click.option("--force", is_flag=True, help="Rebuild even if the tables are cached.")
def build(force: bool) -> None:
    """Build the solver tables now (otherwise the first solve builds them)."""
    from rubikbot.commands.solve import table_progress
    from rubikbot.solver import tables as solver_tables

    started = time.perf_counter()
    was_cached = solver_tables.is_cached() and not force
    with table_progress(always=force) as report:
        if force:
            solver_tables.rebuild(report)
        else:
            solver_tables.load_arrays(report)
    seconds = time.perf_counter() - started
    info = solver_tables.describe()
    verb = "loaded" if was_cached else "built"
    click.echo(f"solver tables {verb} in {seconds:.1f} s: {info['path']} ({info['bytes'] / 1e6:.0f} MB)")


@tables.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def info(as_json: bool) -> None:
    """Show the cache directory and its entries."""
    from rubikbot import cache
    from rubikbot.solver import tables as solver_tables

    directory = cache.cache_dir()
    if directory.exists() and not directory.is_dir():
        from rubikbot.console import warn

        warn(f"the cache directory {directory} is a file: tables are rebuilt in every process")
    entries = [{"file": p.name, "bytes": p.stat().st_size} for p in cache.entries()]
    doc = {"cache_dir": str(cache.cache_dir()), "solver": solver_tables.describe(), "entries": entries}
    if as_json:
        print_json(doc)
        return
    click.echo(f"cache directory: {doc['cache_dir']}")
    solver = doc["solver"]
    click.echo(f"solver tables {solver['version']}: {'cached' if solver['cached'] else 'not built'}")
    for entry in entries:
        click.echo(f"  {entry['file']}  {entry['bytes'] / 1e6:.1f} MB")


@tables.command()
def clear() -> None:
    """Delete every cached table."""
    from rubikbot import cache

    removed = cache.clear()
    click.echo(f"removed {removed} cache entr{'y' if removed == 1 else 'ies'} from {cache.cache_dir()}")


@tables.command("validate")
@click.option("--robot", metavar="FILE", default=None, help="Robot profile YAML with a kinematics section "
              "(default: the PR2).")
@click.option("--workers", type=click.IntRange(1, 64), default=None,
              help="Processes to validate with  [default: the number of CPUs].")
@click.option("--force", is_flag=True, help="Validate again even if the table is cached.")
@click.option("--json", "as_json", is_flag=True, help="Print the validation report as one JSON document.")
def validate(robot: str | None, workers: int | None, force: bool, as_json: bool) -> None:
    """Grow the transition table from the rule compiler's candidates, keeping only the transitions
    that IK, collision checks and the arm motion planner validate (docs/kinematics.md).

    Reports, per kind of transition, how many were kept and how many removed for no IK, for a
    collision or for no collision-free path, and every grasp where the profile's hand-written reach
    lists and IK disagree. The table is cached (keyed by the profile and its URDF); `plan` and
    `simulate` use it with `--table validated`.
    """
    import os

    from rubikbot.commands.plan import checked_profile
    from rubikbot.commands.robot import validated_model

    profile = checked_profile(robot)
    if profile.kinematics is None:
        from rubikbot.console import die

        die(f"{profile.source}: the profile has no kinematics section (see docs/kinematics.md)")
    started = time.perf_counter()
    model = validated_model(profile, workers=workers or os.cpu_count() or 1, force=force)
    report = dict(model.table.report)  # type: ignore[attr-defined]
    report["load_s"] = round(time.perf_counter() - started, 3)
    if as_json:
        print_json(report)
        return
    _print_report(report)


def _print_report(report: dict) -> None:
    from rich.table import Table

    from rubikbot.console import stdout_console

    console = stdout_console()
    kept = report["kept"]
    console.print(f"validated table of {report['robot']}: {kept['configs']:,} configurations, "
                  f"{kept['edges']:,} transitions, {kept['trajectories']:,} arm trajectories "
                  f"(validation took {report['seconds']['total']:.0f} s with {report['workers']} workers; "
                  f"loaded in {report['load_s']:.2f} s)")
    t = Table(title="candidate transitions by kind")
    for col in ("kind", "kept", "no IK", "collision", "no path", "not planned"):
        t.add_column(col, justify="left" if col == "kind" else "right")
    for kind, counts in report["by_kind"].items():
        t.add_row(kind, *(f"{counts[k]:,}" for k in ("kept", "no_ik", "collision", "no_path", "not_planned")))
    console.print(t)
    for arm, r in report["reach"].items():
        console.print(f"{arm} arm: IK reaches {r['ik_reaches']} grasps, the reach list {r['rules_reach']}")
        if r["rules_only"]:
            console.print(f"  in the reach list but no IK: {', '.join(r['rules_only'])}")
        if r["ik_only"]:
            console.print(f"  reached by IK but not in the reach list: {', '.join(r['ik_only'])}")
    a = report["against_rules"]
    console.print(f"against the rules table ({a['rules_edges']:,} transitions): removed {a['removed_total']:,}, "
                  f"added {a['added_total']:,}")
