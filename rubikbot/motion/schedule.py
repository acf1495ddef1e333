"""Exact cheapest motion schedules for face-turn sequences over the compiled transition table.

The search runs on a compressed view of the table that loses no optimal schedule:

* a *free* node ``(orientation, holder arm, holder grasp, where the other gripper is)`` — one gripper
  closed and holding alone, the other either just opened at its contact pose (``OPENED``) or at home
  (``AWAY``). Every free node with the other gripper at *some* contact pose has the same costs to
  everything else, so which pose is forgotten; going back to the grasp it came from is a cycle and
  never part of a cheapest schedule;
* a *two-hand* node: a raw table state with both grippers closed (after a close, and after a turn).

Macro edges between them are the only things a schedule does between two turns: the free gripper's
trip to a grasp (retreat, reposition — or home and back if that is quicker — [pre-touch], approach,
close), a trip home, a reorientation by the sole holder, a gripper opening, and a turn. Their costs
are sums of table durations; the path is replayed on the raw table (`replay`), so every schedule is
made of table edges and passes the validator.

`Schedule` search is a Dijkstra (A* with an admissible bound: the cheapest possible turn for each
remaining face turn) over (progress in the sequence, node). Progress allows two freedoms of the task
plan: adjacent turns of opposite faces commute (``R L == L R``), so a block of two may be done in
either order; and a half turn may use any wrist roll the table has for it. A cost bound (`bound`)
makes the search give up early (branch and bound across candidate sequences).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Sequence

from rubikbot.cube import Move, MoveLike
from rubikbot.motion.compiler import (AWAY, CLOSED, K_APPROACH, K_CLOSE, K_OPEN, K_PRETOUCH, K_REORIENT,
                                      K_REPOSITION, K_RETREAT, K_TRANSIT, K_TURN, Edge, TransitionTable,
                                      status, status_grasp, status_mode)
from rubikbot.motion.grasps import N_GRASPS
from rubikbot.motion.orientation import N_ORIENTATIONS

OPENED, AWAY_CLS = 0, 1
N_FREE = N_ORIENTATIONS * 2 * N_GRASPS * 2
INF = float("inf")


class ScheduleError(ValueError):
    """No schedule exists (the profile cannot perform some turn), or the start state is unsupported."""


def _free_id(o: int, yarm: int, gy: int, cls: int) -> int:
    return ((o * 2 + yarm) * N_GRASPS + gy) * 2 + cls


def _free_split(f: int) -> tuple[int, int, int, int]:
    f, cls = divmod(f, 2)
    f, gy = divmod(f, N_GRASPS)
    o, yarm = divmod(f, 2)
    return o, yarm, gy, cls


@dataclass(frozen=True)
class Blocks:
    """A face-turn sequence cut into blocks: one move, or two commuting moves (opposite faces)."""

    moves: tuple[int, ...]
    blocks: tuple[tuple[int, ...], ...]   # move indices into `moves`

    @classmethod
    def of(cls, moves: Sequence[int], commute: bool = True) -> "Blocks":
        out: list[tuple[int, ...]] = []
        i = 0
        while i < len(moves):
            if (commute and i + 1 < len(moves) and moves[i] // 3 != moves[i + 1] // 3
                    and moves[i] // 3 % 3 == moves[i + 1] // 3 % 3):
                out.append((i, i + 1))
                i += 2
            else:
                out.append((i,))
                i += 1
        return cls(tuple(moves), tuple(out))


class Scheduler:
    """Exact cheapest schedules on one transition table (build once per table; memoises its views)."""

    def __init__(self, table: TransitionTable, pretouch: bool = True) -> None:
        self.table = table
        self.pretouch = pretouch
        d = table.profile.durations
        self.d = d
        pt = table.pretouch_s if pretouch else 0.0
        self.via_home = 2 * d.transit_s < d.reposition_s
        hop = min(d.reposition_s, 2 * d.transit_s)
        self.tail = pt + d.approach_s + d.close_s            # pre-grasp -> closed
        self.pre = (d.retreat_s + hop, d.transit_s)           # to a pre-grasp pose, by class
        self.away_s = d.retreat_s + d.transit_s
        self.open_s = d.open_s
        self._close_targets: dict[tuple[int, int], list[tuple[int, int]]] = {}
        self._turns: dict[int, list[Edge]] = {}
        rolls = {}
        for e in range(table.n_edges):
            kind, _, _, dur, _, _, angle = table.edge(e)
            if kind == K_TURN:
                k = {90: 1, -90: 3, 180: 2, -180: 2}[angle]
                rolls[k] = min(rolls.get(k, INF), dur)
        lead = min(self.pre) + self.tail
        # admissible bound per remaining move: the cheapest trip to a grasp plus the cheapest roll
        self.lower = {k: lead + r for k, r in rolls.items()}
        self.nc = table.n_configs

    # -- the compressed graph ------------------------------------------------------------------------

    def close_targets(self, yarm: int, gy: int) -> list[tuple[int, int]]:
        """(grasp g, config) for the free gripper closing on g while `yarm` holds gy — only grasps
        after which something can happen (a turn, or the holder can let go)."""
        key = (yarm, gy)
        out = self._close_targets.get(key)
        if out is not None:
            return out
        t = self.table
        out = []
        ys = status(CLOSED, gy)
        for g in range(N_GRASPS):
            pair = (status(CLOSED, g), ys) if yarm == 1 else (ys, status(CLOSED, g))
            c = t.config_index.get(pair)
            if c is None:
                continue
            useful = False
            for e in range(t.offsets[c], t.offsets[c + 1]):
                kind, arm = t._c.kind[e], t._c.gripper[e]
                if kind == K_TURN or (kind == K_OPEN and arm == yarm):
                    useful = True
                    break
            if useful:
                out.append((g, c))
        self._close_targets[key] = out
        return out

    def turn_edges(self, state: int) -> list[Edge]:
        out = self._turns.get(state)
        if out is None:
            out = [e for e in self.table.successors(state) if e.kind == K_TURN]
            self._turns[state] = out
        return out

    def free_of(self, state: int) -> int | None:
        """The free node of a raw state (one gripper closed, the other away), else None."""
        o, left, right = self.table.split(state)
        if status_mode(left) == CLOSED and right == AWAY:
            return _free_id(o, 0, status_grasp(left), AWAY_CLS)
        if status_mode(right) == CLOSED and left == AWAY:
            return _free_id(o, 1, status_grasp(right), AWAY_CLS)
        return None

    # -- search --------------------------------------------------------------------------------------

    def search(self, moves: Sequence[MoveLike], start: int | None = None, *, commute: bool = False,
               bound: float = INF) -> "Schedule | None":
        """The cheapest schedule that performs `moves` from raw state `start` (default: the table's
        start). With `commute`, adjacent opposite-face turns may be swapped. Returns None if no
        schedule costs less than `bound`; raises ScheduleError if none exists at all."""
        t = self.table
        nc = self.nc
        mv = tuple(m if isinstance(m, int) else (m if isinstance(m, Move) else Move.parse(str(m))).index
                   for m in moves)
        blocks = Blocks.of(mv, commute)
        # progress states: (block, mask of done moves in the block)
        prog: list[tuple[int, int]] = []
        pid: dict[tuple[int, int], int] = {}
        for b, blk in enumerate(blocks.blocks):
            for mask in range(1 << len(blk)) if len(blk) > 1 else (0,):
                if mask != (1 << len(blk)) - 1:
                    pid[(b, mask)] = len(prog)
                    prog.append((b, mask))
        goal = len(prog)
        # per progress: list of (move index, next progress) and the remaining lower bound
        nxt: list[list[tuple[int, int]]] = []
        rest: list[float] = []
        for b, mask in prog:
            blk = blocks.blocks[b]
            opts = []
            for j, i in enumerate(blk):
                if mask & (1 << j):
                    continue
                m2 = mask | (1 << j)
                if m2 == (1 << len(blk)) - 1:
                    p2 = pid.get((b + 1, 0), goal)
                else:
                    p2 = pid[(b, m2)]
                opts.append((mv[i], p2))
            nxt.append(opts)
            left_moves = [mv[i] for j, i in enumerate(blk) if not mask & (1 << j)]
            left_moves += [mv[i] for blk2 in blocks.blocks[b + 1:] for i in blk2]
            try:
                rest.append(sum(self.lower[m % 3 + 1] for m in left_moves))
            except KeyError as exc:
                raise ScheduleError(f"the profile allows no wrist roll for a turn of {exc.args[0]} "
                                    "quarter turns") from None
        rest.append(0.0)
        start = t.start_state if start is None else start
        if not mv:
            return Schedule(self, start, (), 0.0, mv)
        base = N_FREE + t.n_states
        f0 = self.free_of(start)
        o0, l0, r0 = t.split(start)
        if f0 is not None:
            n0 = f0
        elif status_mode(l0) == CLOSED and status_mode(r0) == CLOSED:
            n0 = N_FREE + start
        else:
            raise ScheduleError(f"cannot schedule from [{t.describe(start)}]: a gripper is neither "
                                "closed nor at home")
        k0 = n0
        g: dict[int, float] = {k0: 0.0}
        back: dict[int, tuple[int, tuple]] = {}
        heap = [(rest[0], 0.0, k0)]
        pre_cost, tail, away_s, open_s = self.pre, self.tail, self.away_s, self.open_s
        push = heapq.heappush
        pop = heapq.heappop
        succ = t.successors
        bound_eps = bound - 1e-9

        def relax(key: int, cost: float, p: int, frm: int, how: tuple) -> None:
            if cost < g.get(key, INF):
                f = cost + rest[p]
                if f < bound_eps:
                    g[key] = cost
                    back[key] = (frm, how)
                    push(heap, (f, cost, key))

        while heap:
            f, cost, key = pop(heap)
            if cost > g[key]:
                continue
            p, node = divmod(key, base)
            if p == goal:
                path = []
                while key != k0:
                    frm, how = back[key]
                    path.append(how)
                    key = frm
                path.reverse()
                return Schedule(self, start, tuple(path), cost, mv)
            pk = p * base
            if node < N_FREE:
                o, yarm, gy, cls = _free_split(node)
                c1 = cost + pre_cost[cls] + tail
                for g2, cfg in self.close_targets(yarm, gy):
                    relax(pk + N_FREE + o * nc + cfg, c1, p, key, ("close", 1 - yarm, g2))
                if cls == OPENED:
                    relax(key + 1, cost + away_s, p, key, ("away", 1 - yarm))
                else:
                    raw = t.state(o, *((status(CLOSED, gy), AWAY) if yarm == 0 else (AWAY, status(CLOSED, gy))))
                    for e in succ(raw):
                        if e.kind == K_REORIENT:
                            o2, sl, sr = t.split(e.target)
                            relax(pk + _free_id(o2, yarm, status_grasp(sr if yarm else sl), AWAY_CLS),
                                  cost + e.duration, p, key, ("reorient", e.edge))
            else:
                state = node - N_FREE
                opts = nxt[p]
                for e in self.turn_edges(state):
                    for m, p2 in opts:
                        if e.move == m:
                            relax(p2 * base + N_FREE + e.target, cost + e.duration, p2, key, ("turn", e.edge))
                o, sl, sr = t.split(state)
                for arm, other in ((0, sr), (1, sl)):
                    # `arm` opens while the other holds alone (if the table allows it)
                    cfg = state % nc
                    for e in range(t.offsets[cfg], t.offsets[cfg + 1]):
                        if t._c.kind[e] == K_OPEN and t._c.gripper[e] == arm:
                            relax(pk + _free_id(o, 1 - arm, status_grasp(other), OPENED), cost + open_s, p,
                                  key, ("open", arm))
                            break
        if bound == INF:
            raise ScheduleError("no motion schedule performs these turns with this robot profile")
        return None


class Schedule:
    """A cheapest schedule found by `Scheduler.search`: macro steps and their total cost."""

    def __init__(self, scheduler: Scheduler, start: int, steps: tuple, cost: float, moves: tuple[int, ...]):
        self.scheduler = scheduler
        self.start = start
        self.steps = steps
        self.cost = cost
        self.moves = moves

    @property
    def turns(self) -> tuple[int, ...]:
        """The move indices in the order the schedule performs them."""
        t = self.scheduler.table
        out = []
        for how in self.steps:
            if how[0] == "turn":
                kind, _, _, _, _, direction, angle = t.edge(how[1])
                out.append(how[1])
        return tuple(out)

    def edges(self) -> tuple[list[Edge], int, list[int]]:
        """Replay the macro steps on the raw table: (edges, end state, performed move indices)."""
        t = self.scheduler.table
        state = self.start
        edges: list[Edge] = []
        performed: list[int] = []

        def take(kind: int, arm: int, grasp: int | None = None, edge: int | None = None) -> None:
            nonlocal state
            for e in t.successors(state):
                if e.kind != kind or e.gripper != arm:
                    continue
                if edge is not None and e.edge != edge:
                    continue
                if grasp is not None and t._c.grasp[e.edge] != grasp:
                    continue
                edges.append(e)
                if e.kind == K_TURN:
                    performed.append(e.move)
                state = e.target
                return
            raise AssertionError(f"schedule replay: no {kind} edge for arm {arm} from [{t.describe(state)}]")

        via_home = self.scheduler.via_home
        for how in self.steps:
            op = how[0]
            if op == "close":
                _, arm, g2 = how
                s = t.split(state)[1 + arm]
                if s != AWAY:
                    take(K_RETREAT, arm)
                    if status_grasp(t.split(state)[1 + arm]) == g2:
                        # back onto the pose it just let go (after a half turn that left the grasp
                        # as it was, when a commuted block puts two turns of one face together):
                        # already at that pre-grasp pose; the schedule's cost counted a reposition
                        pass
                    elif via_home:
                        take(K_TRANSIT, arm, -1)
                        take(K_TRANSIT, arm, g2)
                    else:
                        take(K_REPOSITION, arm, g2)
                else:
                    take(K_TRANSIT, arm, g2)
                take(K_APPROACH, arm, g2)
                take(K_CLOSE, arm, g2)
            elif op == "away":
                take(K_RETREAT, how[1])
                take(K_TRANSIT, how[1], -1)
            elif op == "open":
                take(K_OPEN, how[1])
            else:  # turn / reorient: a configuration edge id
                kind = t._c.kind[how[1]]
                take(kind, t._c.gripper[how[1]], edge=how[1])
        return edges, state, performed


def schedule_cost(table: TransitionTable, edges: Sequence[Edge], pretouch: bool = True) -> float:
    """What a raw edge path costs (with a pre-touch scan before every approach when asked)."""
    extra = table.pretouch_s if pretouch else 0.0
    return sum(e.duration + (extra if e.kind == K_APPROACH else 0.0) for e in edges if e.kind != K_PRETOUCH)
