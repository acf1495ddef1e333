"""Planning the camera inspection: show every face to the head camera and come back to the start.

The head camera looks along +x at the cube from the robot's side, so it sees the cube face whose normal
points to world -x. A face is *visible* in a state when no gripper near the cube blocks it: no gripper
pointing +x (its palm would sit in front of the face) and none pinching along x (a finger would cover
it). The tour is the cheapest path over the compiled transition table (regrasps, handoffs and
reorientations, no face turns) that visits a visible state for each of the six faces and ends in the
start state, found by Dijkstra over (state, faces seen). Its actions are ordinary plan Actions with the
profile's durations, so the inspection is costed like any other motion.
"""

from __future__ import annotations

import heapq

from rubikbot.cube import FACES
from rubikbot.motion.compiler import CLOSED, K_APPROACH, K_PRETOUCH, K_TURN, TransitionTable, \
    _pretouch_action, status_grasp, status_mode
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.orientation import DIRECTION_INDEX, FACE_AT
from rubikbot.motion.plan import Action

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
    """Dijkstra over states (no face turns) from `start` to the first state where goal(state)."""
    best = {start: 0.0}
    back: dict[int, tuple[int, object]] = {}
    heap = [(0.0, 0, start)]
    tie = 1
    while heap:
        cost, _, s = heapq.heappop(heap)
        if cost > best.get(s, float("inf")):
            continue
        if s != start and goal(s):
            path = []
            cur = s
            while cur != start:
                prev, edge = back[cur]
                path.append((prev, edge))
                cur = prev
            return s, path[::-1]
        if len(best) > max_nodes:
            break
        for edge in table.successors(s):
            if edge.kind in (K_TURN, K_PRETOUCH):
                continue
            c = cost + edge.duration + (extra if edge.kind == K_APPROACH else 0.0)
            if c < best.get(edge.target, float("inf")):
                best[edge.target] = c
                back[edge.target] = (s, edge)
                heapq.heappush(heap, (c, tie, edge.target))
                tie += 1
    raise InspectionError("no sequence of regrasps and reorientations shows all six faces to the camera")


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
                steps.append(_pretouch_action(table, s, edge))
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
