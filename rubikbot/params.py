"""click parameter types shared by the commands.

`FiniteFloat` (and `seconds_type`, a time budget) refuses nan and inf, which click's own
`FloatRange` lets through (`nan >= 0` is false, so no bound rejects it, and `--timeout nan` would
search without an end).
`Choice`s of planners and backends come from their registries, which import no planner or backend
module, so `--help` stays instant.
"""

from __future__ import annotations

import math
from typing import Any

import click


class FiniteFloat(click.FloatRange):
    """A finite float within optional bounds; nan, inf and -inf are refused with a one-line error."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        number = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return super().convert(number, param, ctx)


def seconds_type(minimum: float = 0.0, min_open: bool = True) -> FiniteFloat:
    """A time budget: finite seconds above `minimum` (or from it, without `min_open`)."""
    return FiniteFloat(min=minimum, min_open=min_open)


def planner_choice() -> click.Choice:
    """The registered motion planners."""
    from rubikbot.motion import planners

    return click.Choice(planners.names())


def backend_choice() -> click.Choice:
    """The registered execution backends."""
    from rubikbot import backends

    return click.Choice(backends.names())
