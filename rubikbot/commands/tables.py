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
