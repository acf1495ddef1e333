"""Motion planners: a registry by name. `get(name)` returns the planner function.

A planner is a function::

    plan(model, cube, turns=None, *, pretouch=True, scramble=None, **options) -> Plan

`model` is a `rubikbot.motion.model.RobotModel`, `cube` the starting `Cube`, `turns` the task plan
(face turns; planners that choose their own face turns may ignore it, the fsm calls the solver when it
is None). With `pretouch=True` (the default) a `pretouch` action precedes every approach. Planners
never import backends. Every plan they return passes `rubikbot.motion.validate.validate`; what a
planner reports about its search is on `Plan.stats`.

Each planner module declares the keyword options its `plan` takes beyond the common ones in
`OPTIONS` (a frozenset of names, e.g. ``"time_budget"``); `options(name)` returns it, so callers pass
an option only to planners that take it.
"""

from __future__ import annotations

import importlib
from typing import Callable

PLANNERS: dict[str, str] = {
    "fsm": "rubikbot.motion.planners.fsm:plan",
    "joint": "rubikbot.motion.planners.joint:plan",
    "sequential-optimal": "rubikbot.motion.planners.sequential:plan",
}


class UnknownPlannerError(ValueError):
    """No planner of that name."""


class PlannerError(ValueError):
    """The profile cannot carry out the plan under the planner's constraints."""


def names() -> list[str]:
    return sorted(PLANNERS)


def options(name: str) -> frozenset[str]:
    """The keyword options planner `name` takes beyond the common ones (UnknownPlannerError if none
    is registered under that name)."""
    fn = get(name)
    return getattr(importlib.import_module(fn.__module__), "OPTIONS", frozenset())


def get(name: str) -> Callable:
    """The planner registered as `name`; UnknownPlannerError (a ValueError) otherwise."""
    target = PLANNERS.get(name)
    if target is None:
        raise UnknownPlannerError(f"unknown planner {name!r} (known: {', '.join(names())})")
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)
