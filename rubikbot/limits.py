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
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of seconds, got {seconds!r}") from None
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number of seconds >= 0, got {seconds!r}")
    return value


class Budget:
    """A deadline `seconds` from now, which may be moved earlier or set anew."""

    __slots__ = ("deadline",)

    def __init__(self, seconds: float) -> None:
        self.deadline: float = time.perf_counter() + check_seconds(seconds)
        """The `time.perf_counter()` value at which the work should stop."""

    def __repr__(self) -> str:
        return f"Budget({self.remaining():.3f})"

    def remaining(self) -> float:
        """Seconds left, never below 0."""
        return max(0.0, self.deadline - time.perf_counter())

    def expired(self) -> bool:
        return time.perf_counter() > self.deadline

    def restart(self, seconds: float) -> None:
        """End `seconds` from now, earlier or later than before."""
        self.deadline = time.perf_counter() + check_seconds(seconds)

    def shorten(self, seconds: float) -> None:
        """End at most `seconds` from now (never later than before)."""
        self.deadline = min(self.deadline, time.perf_counter() + check_seconds(seconds))
