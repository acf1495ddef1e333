"""Planning the camera inspection: show every face to the head camera and come back to the start.

The head camera looks along +x at the cube from the robot's side, so it sees the cube face whose normal
points to world -x. A face is *visible* in a state when no gripper near the cube blocks it: no gripper
pointing +x (its palm would sit in front of the face) and none pinching along x (a finger would cover
it). The tour is the cheapest path over the compiled transition table (regrasps, handoffs and
reorientations, no face turns) that visits a visible state for each of the six faces and ends in the
start state, found by Dijkstra over (state, faces seen). Its actions are ordinary plan Actions with the
profile's durations, so the inspection is costed like any other motion.

The search takes a few seconds of CPU; `cached_inspection` keeps its result per robot model and
pre-touch setting in memory and on disk (`rubikbot.cache`, versioned by the transition table's
version and this module's source), so repeated trials and later runs do not search again.
"""

from __future__ import annotations

import json
from pathlib import Path

from rubikbot.motion.compiler import CLOSED, K_APPROACH, TransitionTable, pretouch_action, \
    status_grasp, status_mode
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.orientation import DIRECTION_INDEX, FACE_AT
from rubikbot.motion.plan import Action
from rubikbot.motion.reach import cheapest_way

_TOURS: dict[tuple, list] = {}

CAMERA_DIRECTION = DIRECTION_INDEX[(-1, 0, 0)]  # the camera sees the face whose normal points here
ALL = (1 << 6) - 1


def visible_face(table: TransitionTable, state: int) -> str | None:
    """The face the camera sees unobstructed in `state`, or None."""
    o, left, right = table.split(state)
    for s in (left, right):
        gi = status_grasp(s)
        if gi < 0:
            continue
        grasp = GRASPS[gi]
        if grasp.h == (1, 0, 0):
            return None  # the palm is in front of the face
        if status_mode(s) == CLOSED:
            if any(normal == (-1, 0, 0) for normal, _cell in grasp.footprint):
                return None  # a pad covers stickers of the face
        elif grasp.p == (1, 0, 0):
            return None  # an open finger stands in front of the face
    return FACE_AT[o][CAMERA_DIRECTION]


class InspectionError(RuntimeError):
    """No tour of the transition table shows all six faces to the camera."""


def _nearest(table: TransitionTable, start: int, goal, extra: float, max_nodes: int):
    """The cheapest way (no face turns) from `start` to another state where goal(state)."""
    way = cheapest_way(table, start, goal, pretouch_s=extra, max_states=max_nodes, leave_start=True)
    if way is None:
        raise InspectionError("no sequence of regrasps and reorientations shows all six faces to the camera")
    return way.end, list(way.path)


def plan_inspection(table: TransitionTable, pretouch: bool = True,
                    max_nodes: int = 200_000) -> list:
    """A tour as a list of steps, each an Action or the string "show F" (render face F).

    Greedy: from the start state, the cheapest way to the nearest state that shows a face not seen
    yet, repeated until all six are seen, then the cheapest way back to the start state.
    """
    start = table.start_state
    extra = table.pretouch_s if pretouch else 0.0
    steps: list = []
    seen: set[str] = set()
    f0 = visible_face(table, start)
    if f0:
        seen.add(f0)
        steps.append(f"show {f0}")
    state = start

    def emit(path):
        for s, edge in path:
            if pretouch and edge.kind == K_APPROACH:
                steps.append(pretouch_action(table, s, edge))
            steps.append(table.action(s, edge.edge))

    while len(seen) < 6:
        state, path = _nearest(table, state, lambda s: (visible_face(table, s) or "U") not in seen
                               if visible_face(table, s) else False, extra, max_nodes)
        emit(path)
        f = visible_face(table, state)
        seen.add(f)
        steps.append(f"show {f}")
    if state != start:
        state, path = _nearest(table, state, lambda s: s == start, extra, max_nodes)
        emit(path)
    return steps


def _encode(steps: list) -> list:
    return [step if isinstance(step, str) else step.to_dict() for step in steps]


def _decode(items: list) -> list:
    return [item if isinstance(item, str) else Action.from_dict(item) for item in items]


def with_trajectories(table: TransitionTable, steps: list) -> list:
    """The tour with the validated table's joint trajectory on every arm action (the arms then move
    as the motion planner checked them); unchanged for a table without kinematics."""
    from rubikbot.kinematics.table import ValidatedTable, attach_trajectories
    from rubikbot.motion.plan import Plan

    if not isinstance(table, ValidatedTable):
        return steps
    actions = [step for step in steps if not isinstance(step, str)]
    moved = iter(attach_trajectories(Plan(planner="inspection", robot=table.profile.name, turns=(),
                                          actions=tuple(actions)), table).actions)
    return [step if isinstance(step, str) else next(moved) for step in steps]


def forget_tours() -> None:
    """Forget the tours memoised in this process (the on-disk cache keeps them)."""
    _TOURS.clear()


def cached_inspection(table: TransitionTable, pretouch: bool = True, max_nodes: int = 200_000,
                      use_disk: bool = True) -> list:
    """`plan_inspection(table, pretouch)`, searched once per robot model: memoised in this process and
    stored in the on-disk cache. A cached tour is checked against the table before use (every action
    a transition from the state it is taken in, ending at the start state); if not, it is searched
    again."""
    import numpy as np

    from rubikbot.cache import PROFILE_VERSIONS, definition_hash, load_or_build

    profile = table.profile
    version = definition_hash(table.version, bool(pretouch), max_nodes, Path(__file__).read_bytes())
    key = (version,)
    steps = _TOURS.get(key)
    if steps is not None:
        return list(steps)

    def build():
        tour = _encode(plan_inspection(table, pretouch=pretouch, max_nodes=max_nodes))
        return {"tour": np.frombuffer(json.dumps(tour).encode(), dtype=np.uint8)}

    steps = None
    if use_disk:
        safe = "".join(ch if ch.isalnum() else "_" for ch in profile.name)
        kind = "" if type(table) is TransitionTable else "-validated"
        arrays = load_or_build(f"inspection-{safe}{kind}-{'pretouch' if pretouch else 'blind'}", version, build,
                               versions=PROFILE_VERSIONS)
        try:
            steps = _decode(json.loads(bytes(np.asarray(arrays["tour"], dtype=np.uint8)).decode()))
        except (KeyError, ValueError, TypeError):
            steps = None
        if steps is not None and not replays(table, steps):
            steps = None
    if steps is None:
        steps = plan_inspection(table, pretouch=pretouch, max_nodes=max_nodes)
    _TOURS[key] = steps
    return list(steps)


def replays(table: TransitionTable, steps: list) -> bool:
    """Whether the tour's actions are transitions of `table` from its start state back to it."""
    state = table.start_state
    for step in steps:
        if isinstance(step, str):
            continue
        e = table.find(state, step)
        if e is None:
            return False
        state, _ = table.next_state(state, e)
    return state == table.start_state
