"""The `sequential-optimal` planner (docs/joint.md): the solver's first solution, then the cheapest motions
for that fixed face-turn sequence — an exact shortest path over the compiled transition table
(`rubikbot.motion.macro`). No re-ordering, no other solutions: the honest middle baseline between the
paper's FSM and the joint planner."""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from rubikbot.cube import Cube, Move, MoveLike
from rubikbot.motion.compiler import expand_actions
from rubikbot.motion.plan import Plan
from rubikbot.motion.planners import PlannerError
from rubikbot.motion.schedule import Schedule, ScheduleError, move_indices

OPTIONS = frozenset({"max_length", "timeout", "progress"})
"""The keyword options `plan` takes beyond the common ones."""

_PLANNERS: dict = {}


def macro_planner(model, pretouch: bool = True):
    """The memoised exact programme of a model's table (`macro.planner`)."""
    from rubikbot.motion.macro import planner

    table = model.table
    key = (id(table), pretouch)
    mp = _PLANNERS.get(key)
    if mp is None or mp.table is not table:
        mp = _PLANNERS[key] = planner(table, pretouch)
    return mp


def plan_of(name: str, model, schedule: Schedule, cube: Cube | None, scramble: str | None,
            pretouch: bool, stats: Mapping[str, Any] | None = None) -> Plan:
    """A Plan from a schedule: replay its macro steps into table edges, then into actions."""
    replay = schedule.replay
    actions, _ = expand_actions(model.table, schedule.start, replay.edges, pretouch=pretouch)
    return Plan(planner=name, robot=model.profile.name, turns=tuple(str(Move.from_index(m)) for m in replay.moves),
                actions=tuple(actions), scramble=scramble, facelets=cube.facelets if cube is not None else None,
                stats=stats or {})


def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, progress: Callable[[int, int], None] | None = None) -> Plan:
    """The cheapest motions for `turns` (default: the solver's first solution of `cube`);
    `progress(done, total)` is called as the turns are planned."""
    if turns is None:
        if cube is None:
            raise PlannerError("the sequential-optimal planner needs a cube or a sequence of turns")
        from rubikbot.solver import IMPROVE_NODES, solve

        turns = solve(cube, max_length=max_length, timeout=timeout, improve_nodes=IMPROVE_NODES).moves
    moves = move_indices(turns)
    try:
        sched = macro_planner(model, pretouch).schedule(moves, on_layer=progress)
    except ScheduleError as exc:
        raise PlannerError(str(exc)) from None
    assert sched is not None
    return plan_of("sequential-optimal", model, sched, cube, scramble, pretouch)
