"""All terminal output of the CLI goes through here: rich tables, progress bars, one-line errors."""

from __future__ import annotations

import json
import sys
from contextlib import contextmanager
from typing import Any, Iterator, NoReturn

import click

EXIT_OK = 0
EXIT_FAILED = 1  # the input was fine but no answer was found (e.g. no solution within limits)
EXIT_BAD_INPUT = 2


class CLIError(click.ClickException):
    """A one-line error with an exit code; click prints it as `Error: message`."""

    def __init__(self, message: str, exit_code: int = EXIT_BAD_INPUT) -> None:
        super().__init__(one_line(message))
        self.exit_code = exit_code


MAX_MESSAGE_CHARS = 1000
"""Longest error message printed: a message quotes the user's input, which may be megabytes."""


def one_line(message: str) -> str:
    """`message` on one line (line breaks become spaces), cut to MAX_MESSAGE_CHARS."""
    text = " ".join(message.split("\n")).replace("\r", " ")
    return text if len(text) <= MAX_MESSAGE_CHARS else text[:MAX_MESSAGE_CHARS - 3] + "..."


def die(message: str, exit_code: int = EXIT_BAD_INPUT) -> NoReturn:
    """Stop the command with a one-line message on stderr (exit code 2 by default)."""
    raise CLIError(message, exit_code)


def stdout_console():
    from rich.console import Console

    return Console(highlight=False)


def stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def warn(message: str) -> None:
    """A warning on stderr."""
    click.echo(f"warning: {message}", err=True)


def print_json(obj: Any) -> None:
    """One JSON document on one line of stdout."""
    click.echo(json.dumps(obj, separators=(", ", ": ")))


def is_interactive() -> bool:
    return sys.stderr.isatty()


class ProgressLines:
    """`advance(n)` off a terminal: once `every_s` seconds have passed since the start or the last
    line, one line on stderr with the count, the percentage and the time so far (long work in a log
    shows that it moves; short work prints nothing)."""

    every_s = 60.0

    def __init__(self, description: str, total: int) -> None:
        import time

        self.description = description
        self.total = total
        self.done = 0
        self.clock = time.monotonic
        self.start = self.last = self.clock()

    def __call__(self, n: int = 1) -> None:
        self.done += n
        now = self.clock()
        if now - self.last < self.every_s:
            return
        self.last = now
        minutes, seconds = divmod(int(now - self.start), 60)
        click.echo(f"{self.description}: {self.done:,}/{self.total:,} ({100 * self.done // self.total} %), "
                   f"{minutes}:{seconds:02d} so far", err=True)


@contextmanager
def progress(description: str, total: int | None, enabled: bool | None = None) -> Iterator[Any]:
    """A rich progress bar on stderr when it is a terminal; off a terminal (a CI log, a pipe), a line
    on stderr at most once a minute (`ProgressLines`). `total=None` is work of unknown length (a
    pulsing bar on a terminal, nothing otherwise). Yields `advance(n=1)`.
    """
    interactive = is_interactive()
    if enabled is None:
        enabled = interactive
    if not enabled:  # no bar; lines only for a log (a bar turned off on a terminal stays silent there)
        yield ProgressLines(description, total) if total and not interactive else (lambda n=1: None)
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    if total is None:  # indeterminate work (planning): a pulsing bar and the time so far
        columns = [TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn()]
    else:
        columns = [TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                   TimeElapsedColumn(), TimeRemainingColumn()]
    with Progress(*columns, console=stderr_console(), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)
