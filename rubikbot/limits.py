"""Time budgets shared by the solver and the planners.

A `Budget` is a deadline on `time.perf_counter()`. Whoever holds it may move it earlier while a search
runs (the solver's `improve`, a planner ending a stage); the searches compare `deadline` in their hot
loops, so it is a plain attribute.
"""

from __future__ import annotations

import math
import time

MAX_PRIMITIVE_S = 600.0
"""Longest one primitive motion may take, in seconds: a robot profile's `durations` lie in
(0, 600], a plan action's `duration_s` in [0, 600]."""


def check_seconds(seconds: float, name: str = "seconds") -> float:
    """`seconds` as a float if it is a finite number >= 0, else ValueError naming `name`."""
    from rubikbot.fields import shown

    try:
        value = float(seconds)
    except OverflowError:  # an integer beyond the float range
        value = math.inf
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of seconds, got {shown(seconds)}") from None
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number of seconds >= 0, got {shown(seconds)}")
    return value


class Budget:
    """A deadline `seconds` from now, which may be moved earlier or set anew; and, for the solver's
    search, optionally a number of search ticks left (counted work, the same on any machine)."""

    __slots__ = ("deadline", "ticks")

    def __init__(self, seconds: float) -> None:
        self.deadline: float = time.perf_counter() + check_seconds(seconds)
        """The `time.perf_counter()` value at which the work should stop."""
        self.ticks: float = math.inf
        """Search ticks left (`rubikbot.solver.search.TICK_NODES` phase-1 nodes each): the search
        spends one per tick and stops below 0, whatever the clock says."""

    def __repr__(self) -> str:
        return f"Budget({self.remaining():.3f})"

    def remaining(self) -> float:
        """Seconds left, never below 0."""
        return max(0.0, self.deadline - time.perf_counter())

    def expired(self) -> bool:
        return self.ticks < 0 or time.perf_counter() > self.deadline

    def restart(self, seconds: float) -> None:
        """End `seconds` from now, earlier or later than before (and no tick limit)."""
        self.deadline = time.perf_counter() + check_seconds(seconds)
        self.ticks = math.inf

    def limit_ticks(self, ticks: int) -> None:
        """End after at most `ticks` more search ticks (never later than before)."""
        self.ticks = min(self.ticks, ticks)

    def shorten(self, seconds: float) -> None:
        """End at most `seconds` from now (never later than before)."""
        self.deadline = min(self.deadline, time.perf_counter() + check_seconds(seconds))
