"""`rubikbot solve` and `rubikbot scramble`."""

from __future__ import annotations

import sys
import time
from typing import Iterator

import click

from rubikbot.console import EXIT_BAD_INPUT, EXIT_FAILED, die, print_json
from rubikbot.params import seconds_type


def _inputs(cubes: tuple[str, ...], file: str | None) -> Iterator[str]:
    """Cube descriptions from the arguments, `-` (stdin) or --file, one per line for streams."""
    if file is not None:
        try:
            fh = open(file, "rb")
        except OSError as exc:
            die(f"cannot read {file}: {exc.strerror}")
        with fh:
            yield from _lines(fh, file)
    for cube in cubes:
        if cube == "-":
            yield from _lines(getattr(sys.stdin, "buffer", sys.stdin), "stdin")
        else:
            yield cube


def _lines(stream, name: str) -> Iterator[str]:
    """The non-empty, non-comment lines of a stream (UTF-8, a byte-order mark dropped, each line at
    most `files.MAX_LINE_CHARS` long: `-f /dev/zero` is refused, not read forever)."""
    from rubikbot.files import UnreadableFile, text_lines

    try:
        for _, line in text_lines(stream):
            text = line.strip()
            if text and not text.startswith("#"):
                yield text
    except UnreadableFile as exc:
        die(f"cannot read {name}: {exc}")


def _cube_of(text: str):
    """(the description solved, its Cube) for one input: a scramble, facelets, a line of `rubikbot
    scramble` (scramble TAB facelets) or a JSON line of `rubikbot scramble --json` or `solve --json`
    (its `facelets`, checked against its `scramble` when both are there)."""
    from rubikbot.cube import Cube, InvalidCubeError
    from rubikbot.fields import shown
    from rubikbot.files import DocumentError, parse_json

    if text.startswith("{"):
        try:
            doc = parse_json(text)
        except DocumentError as exc:
            raise InvalidCubeError(f"a line starting with '{{' must be a JSON object as printed by "
                                   f"rubikbot scramble --json ({exc})") from None
        if not isinstance(doc, dict):
            raise InvalidCubeError("a JSON line must be an object with 'facelets' or 'scramble'")
        parts = [doc[k] for k in ("facelets", "scramble") if k in doc]
        if not parts and "input" in doc:
            parts = [doc["input"]]
        if not parts or not all(isinstance(p, str) for p in parts):
            raise InvalidCubeError(f"a JSON line needs 'facelets' or 'scramble' as a string, got keys "
                                   f"{shown(sorted(map(str, doc)))}")
    else:
        parts = [p for p in text.split("\t") if p.strip()] or [text]
    cubes = [Cube.parse(p) for p in parts]
    if any(c != cubes[0] for c in cubes[1:]):
        raise InvalidCubeError(f"its {len(parts)} fields describe different cubes")
    return parts[0].strip(), cubes[0]


def table_progress(always: bool = False):
    """A context manager giving a progress callback for building the solver tables (rich bar on a
    terminal, silent otherwise; only when the tables are not cached yet unless `always`)."""
    from contextlib import contextmanager

    from rubikbot.console import is_interactive, stderr_console

    @contextmanager
    def manager():
        from rubikbot.solver import tables

        if (tables.is_cached() and not always) or not is_interactive():
            yield None
            return
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                      console=stderr_console(), transient=True) as bar:
            tasks: dict[str, int] = {}

            def report(label: str, done: int, total: int) -> None:
                if label not in tasks:
                    tasks[label] = bar.add_task(f"building {label}", total=total)
                bar.update(tasks[label], completed=done, total=total)

            yield report

    return manager()


@click.command()
@click.argument("cubes", nargs=-1, metavar="[CUBE]...")
@click.option("--file", "-f", "file", type=click.Path(dir_okay=False), default=None,
              help="Read one cube per line from this file.")
@click.option("--max-length", "-n", type=click.IntRange(0, 30), default=20, show_default=True,
              help="Longest solution accepted.")
@click.option("--timeout", "-t", type=seconds_type(0.001, min_open=False), default=10.0, show_default=True,
              help="Seconds allowed per cube (honoured to about 0.1 s).")
@click.option("--improve", type=seconds_type(0.0, min_open=False), default=0.1, show_default=True,
              help="After the first solution, keep looking this many seconds for a shorter one.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per cube per line.")
def solve(cubes: tuple[str, ...], file: str | None, max_length: int, timeout: float, improve: float,
          as_json: bool) -> None:
    """Solve each CUBE: a scramble ("R U R' U'") or a 54-symbol facelet string in URFDLB order
    (any six symbols, named by the centres; spaces between groups allowed). `-` reads one cube per
    line from stdin, where the lines of `rubikbot scramble` (with or without --json) work too:
    `rubikbot scramble -k 5 | rubikbot solve -`.

    Exit codes: 0 all solved; 1 some cube had no solution within the limits; 2 bad input.
    """
    from rubikbot.cube import InvalidCubeError, InvalidMoveError
    from rubikbot.solver import NoSolutionError, solve as solve_cube
    from rubikbot.solver import tables

    if not cubes and file is None:
        die("give at least one CUBE, '-' for stdin, or --file FILE")
    if any(not c.strip() for c in cubes):
        die("an empty CUBE: give a scramble, 54 facelets, or '-' for stdin")
    status = 0
    loaded = False
    for line in _inputs(cubes, file):
        text = line
        try:
            text, cube = _cube_of(line)
        except (InvalidCubeError, InvalidMoveError) as exc:
            status = max(status, EXIT_BAD_INPUT)
            _report_error(text, str(exc), as_json)
            continue
        if not loaded:
            with table_progress() as report:
                tables.load(report)
            loaded = True
        started = time.perf_counter()
        try:
            solution = solve_cube(cube, max_length=max_length, timeout=timeout,
                                  improve=min(improve, timeout))
        except NoSolutionError as exc:
            status = max(status, EXIT_FAILED)
            _report_error(text, str(exc), as_json)
            continue
        seconds = time.perf_counter() - started
        if as_json:
            print_json({"input": text, "facelets": cube.facelets, "solution": str(solution),
                        "length": len(solution), "seconds": round(seconds, 4)})
        else:
            click.echo(f"{solution}  ({len(solution)} moves, {seconds * 1000:.0f} ms)"
                       if sys.stdout.isatty() else str(solution))
    if status:
        sys.exit(status)


def _report_error(text: str, message: str, as_json: bool) -> None:
    """One cube's error: a JSON line on stdout with --json, else one line on stderr."""
    from rubikbot.console import one_line
    from rubikbot.fields import shown

    if as_json:
        print_json({"input": text, "error": message})
    else:
        click.echo(one_line(f"Error: {shown(text)}: {message}"), err=True)


@click.command()
@click.option("--seed", type=int, default=None, help="Seed for reproducible scrambles.")
@click.option("--count", "-k", type=click.IntRange(min=1), default=1, show_default=True,
              help="How many scrambles.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per scramble per line.")
def scramble(seed: int | None, count: int, as_json: bool) -> None:
    """Print random-state scrambles: each state is uniformly random among all 4.3e19, and the
    scramble is a move sequence that produces it (the inverse of a solution)."""
    import random

    from rubikbot.solver import NoSolutionError, random_scramble, tables

    with table_progress() as report:
        tables.load(report)
    from rubikbot import console

    rng = random.Random(seed)
    # a bar on a terminal's stderr when the scrambles go to a file or pipe (on a terminal, the lines
    # appearing are the progress, and a bar would be drawn in among them)
    bar = console.is_interactive() and not sys.stdout.isatty()
    with console.progress("scrambles", count, enabled=bar) as advance:
        for index in range(count):
            try:
                moves, cube = random_scramble(rng.getrandbits(64))
            except NoSolutionError as exc:  # pragma: no cover - 22 moves are always found quickly
                die(f"could not make a scramble: {exc}", EXIT_FAILED)
            if as_json:
                print_json({"index": index, "scramble": moves, "facelets": cube.facelets,
                            "length": len(moves.split())})
            else:
                click.echo(f"{moves}\t{cube.facelets}")
            advance()
