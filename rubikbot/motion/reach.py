"""The cheapest way over a transition table's states to a state a test accepts, without a face turn
(the fsm's detours where the paper's programme does not fit the table, the inspection tour)."""

from __future__ import annotations

import heapq
import math
from typing import Callable, NamedTuple

from rubikbot.motion.compiler import K_APPROACH, K_PRETOUCH, K_REORIENT, K_TURN, Edge, TransitionTable
from rubikbot.motion.orientation import rotate


class Way(NamedTuple):
    """Where a search ended and the (state, edge) pairs taken from the start to get there."""

    end: int
    path: tuple[tuple[int, Edge], ...]
    cost: float


def _search(table: TransitionTable, start: int, goal: Callable[[int], bool], *, pretouch_s: float,
            slack_s: float, max_states: int | None, leave_start: bool, first_only: bool
            ) -> tuple[list[tuple[float, int]], dict[int, tuple[int, int]]]:
    """Dijkstra from `start` with no face turn; the (cost, state) of every accepted state at most
    `slack_s` dearer than the cheapest one, in order of cost (only the first with `first_only`), and
    the back pointers of the search (state -> previous state, configuration edge). Accepted states
    are not expanded."""
    n = table.n_configs
    offsets = table.offsets
    cols = table.columns
    kinds, targets, durations, directions, angles = cols.kind, cols.target, cols.duration, cols.direction, cols.angle
    inf = math.inf
    rotated: dict[tuple[int, int], int] = {}      # (orientation, reorient edge) -> orientation after it
    best = {start: 0.0}
    back: dict[int, tuple[int, int]] = {}         # state -> (previous state, configuration edge)
    heap = [(0.0, start)]
    accepted: list[tuple[float, int]] = []
    while heap:
        cost, s = heapq.heappop(heap)
        if cost > best[s]:
            continue
        if accepted and cost > accepted[0][0] + slack_s:
            break
        if (s != start or not leave_start) and goal(s):
            accepted.append((cost, s))
            if first_only:
                break
            continue
        if max_states is not None and len(best) > max_states:
            break
        o, cfg = divmod(s, n)
        for e in range(offsets[cfg], offsets[cfg + 1]):
            kind = kinds[e]
            if kind == K_TURN or kind == K_PRETOUCH:
                continue
            c = cost + durations[e] + (pretouch_s if kind == K_APPROACH else 0.0)
            if kind == K_REORIENT:
                turned = rotated.get((o, e))
                if turned is None:
                    turned = rotated[(o, e)] = rotate(o, directions[e], angles[e])
                target = turned * n + targets[e]
            else:
                target = o * n + targets[e]
            if c < best.get(target, inf):
                best[target] = c
                back[target] = (s, e)
                heapq.heappush(heap, (c, target))
    return accepted, back


def _edge(table: TransitionTable, state: int, e: int) -> Edge:
    """The `Edge` of configuration edge `e` taken from `state`."""
    nxt, move = table.next_state(state, e)
    kind, gripper, _, duration, _, _, _ = table.edge(e)
    return Edge(kind, gripper, nxt, duration, move, e)


def _way(table: TransitionTable, start: int, end: int, cost: float, back: dict[int, tuple[int, int]]) -> Way:
    s, path = end, []
    while s in back and s != start:
        prev, e = back[s]
        path.append((prev, _edge(table, prev, e)))
        s = prev
    return Way(end, tuple(reversed(path)), cost)


def cheapest_way(table: TransitionTable, start: int, goal: Callable[[int], bool], *, pretouch_s: float = 0.0,
                 rank: Callable[[int], int] | None = None, slack_s: float = 0.0,
                 max_states: int | None = None, leave_start: bool = False) -> Way | None:
    """Dijkstra over `table` from `start` with no face turn, each approach costing `pretouch_s` more
    (its pre-touch scan). Of the states `goal` accepts and at most `slack_s` dearer than the cheapest
    of them, the one `rank` puts highest, the cheapest among equals (without `rank`: the cheapest).
    `leave_start`: the start itself does not count. None if no accepted state is reached (within
    `max_states` states settled, when given)."""
    accepted, back = _search(table, start, goal, pretouch_s=pretouch_s, slack_s=slack_s, max_states=max_states,
                             leave_start=leave_start, first_only=rank is None)
    if not accepted:
        return None
    chosen = accepted[0]
    if rank is not None:
        top = rank(chosen[1])
        for cost, s in accepted[1:]:
            r = rank(s)
            if r > top:
                chosen, top = (cost, s), r
    return _way(table, start, chosen[1], chosen[0], back)


def ways_within(table: TransitionTable, start: int, goal: Callable[[int], bool], *, slack_s: float,
                pretouch_s: float = 0.0, max_states: int | None = None) -> list[Way]:
    """The cheapest way (as in `cheapest_way`) to each state `goal` accepts that is at most `slack_s`
    dearer than the cheapest of them, cheapest first; empty if none is reached."""
    accepted, back = _search(table, start, goal, pretouch_s=pretouch_s, slack_s=slack_s, max_states=max_states,
                             leave_start=False, first_only=False)
    return [_way(table, start, s, cost, back) for cost, s in accepted]


def unturnable_directions(table: TransitionTable) -> frozenset[int]:
    """The world directions (indices of `orientation.DIRECTIONS`) where the table turns no face: a
    face lying there must be brought elsewhere by a reorientation before it can be turned."""
    c = table.columns
    turned = {c.direction[e] for e in range(table.n_edges) if c.kind[e] == K_TURN}
    return frozenset(d for d in range(6) if d not in turned)


def fewest_reorientations(table: TransitionTable, moves, orientation: int | None = None) -> float:
    """A lower bound on the reorientations any plan on `table` needs for `moves` (turns or their text) from
    `orientation` (default: the table's start): the fewest changes of orientation, each to any of
    the 24, such that no move's face lies where the table turns none when it is turned. (A dynamic
    programme over the orientations; one reorientation turns the cube about one axis, so real plans
    may need more.) Infinite if a move's face cannot be turned in any orientation."""
    from rubikbot.cube import parse_moves
    from rubikbot.motion.orientation import N_ORIENTATIONS, normal_of

    dead = unturnable_directions(table)
    start = table.split(table.start_state)[0] if orientation is None else orientation
    fewest = [0 if o == start else 1 for o in range(N_ORIENTATIONS)]
    for move in parse_moves(moves):
        floor = min(fewest)
        # stay where the face can be turned, or change once (from the cheapest) to such an orientation
        fewest = [min(f, floor + 1) if normal_of(o, move.face) not in dead else math.inf
                  for o, f in enumerate(fewest)]
    return min(fewest)
