"""The cheapest way over a transition table's states to a state a test accepts, without a face turn
(the fsm's detours where the paper's programme does not fit the table, the inspection tour)."""

from __future__ import annotations

import heapq
from typing import Callable, NamedTuple

from rubikbot.motion.compiler import K_APPROACH, K_PRETOUCH, K_TURN, Edge, TransitionTable


class Way(NamedTuple):
    """Where a search ended and the (state, edge) pairs taken from the start to get there."""

    end: int
    path: tuple[tuple[int, Edge], ...]
    cost: float


def cheapest_way(table: TransitionTable, start: int, goal: Callable[[int], bool], *, pretouch_s: float = 0.0,
                 rank: Callable[[int], int] | None = None, slack_s: float = 0.0,
                 max_states: int | None = None, leave_start: bool = False) -> Way | None:
    """Dijkstra over `table` from `start` with no face turn, each approach costing `pretouch_s` more
    (its pre-touch scan). Of the states `goal` accepts and at most `slack_s` dearer than the cheapest
    of them, the one `rank` puts highest, the cheapest among equals (without `rank`: the cheapest).
    `leave_start`: the start itself does not count. None if no accepted state is reached (within
    `max_states` states settled, when given)."""
    best = {start: 0.0}
    back: dict[int, tuple[int, Edge]] = {}
    heap = [(0.0, start)]
    chosen: tuple[int, float, int] | None = None        # (rank, cost, state)
    cheapest = float("inf")
    while heap:
        cost, s = heapq.heappop(heap)
        if cost > best[s]:
            continue
        if cost > cheapest + slack_s:
            break
        if (s != start or not leave_start) and goal(s):
            cheapest = min(cheapest, cost)
            r = rank(s) if rank is not None else 0
            if chosen is None or r > chosen[0]:
                chosen = (r, cost, s)
            if rank is None:
                break
            continue
        if max_states is not None and len(best) > max_states:
            break
        for e in table.successors(s):
            if e.kind == K_TURN or e.kind == K_PRETOUCH:
                continue
            c = cost + e.duration + (pretouch_s if e.kind == K_APPROACH else 0.0)
            if c < best.get(e.target, float("inf")):
                best[e.target] = c
                back[e.target] = (s, e)
                heapq.heappush(heap, (c, e.target))
    if chosen is None:
        return None
    s, path = chosen[2], []
    while s in back and s != start:
        prev, e = back[s]
        path.append((prev, e))
        s = prev
    return Way(chosen[2], tuple(reversed(path)), chosen[1])
