"""Turn macros: a fast exact dynamic programme over face-turn sequences.

Between two face turns a schedule lives on *free* nodes (see `schedule.py`): one gripper holds the
cube alone, the other is just opened or at home. After every turn a gripper opens, so each layer of
the programme ("after i turns") is a set of free nodes ``(orientation, holder arm, holder grasp,
opened)`` with costs.

Free nodes are taken relative to the cube's orientation: what the robot can do from a free node does
not depend on the orientation, except that a reorientation composes a world rotation onto it and a
turn of world direction n turns whichever face lies there. So for every *class* (holder arm, holder
grasp, opened/away) one Dijkstra over the (relative rotation, class) graph — handoffs, trips home,
reorientations — gives

* ``dist``: the cheapest non-turn cost to every relative free node (used for exact dominance: node b
  is useless if some node a has ``cost(a) + dist(a -> b) <= cost(b)``), and
* ``entries[(d, k)]``: every way to turn the face that lies along world direction d *now* by k
  quarter turns, ending in a free node ``(rotation W, class)``, with its cost (including the gripper
  that opens after the turn), pruned by the same dominance rule.

A layer step is then a short loop over a few entries per node, and the layers are pruned by
dominance too. The result is exact (the same optimum as a search over the raw table; the tests check
this against a brute force), and a schedule is rebuilt as macro steps that `schedule.Schedule`
replays into table edges.
"""

from __future__ import annotations

import heapq
from typing import Sequence

from rubikbot.cube import Move, MoveLike
from rubikbot.motion.compiler import (AWAY, CLOSED, K_OPEN, K_REORIENT, K_TURN, TransitionTable, status,
                                      status_grasp)
from rubikbot.motion.grasps import N_GRASPS
from rubikbot.motion.orientation import (DIRECTION_INDEX, DIRECTIONS, NORMAL_OF, N_ORIENTATIONS,
                                         ROTATION_INDEX, ROTATIONS, apply, matmul, rotation_about)
from rubikbot.motion.schedule import AWAY_CLS, INF, OPENED, Blocks, Schedule, ScheduleError, Scheduler

NC = 2 * N_GRASPS * 2            # classes: (holder arm, holder grasp, opened/away)
COMP = tuple(tuple(ROTATION_INDEX[matmul(a, b)] for b in ROTATIONS) for a in ROTATIONS)
INV = tuple(next(j for j in range(N_ORIENTATIONS) if COMP[i][j] == 0) for i in range(N_ORIENTATIONS))
ROT_DIR = tuple(tuple(DIRECTION_INDEX[apply(r, v)] for v in DIRECTIONS) for r in ROTATIONS)
EPS = 1e-9
MACRO_VERSION = 1     # bump when the layout or meaning of the cached class tables changes


def cid_of(yarm: int, gy: int, cls: int) -> int:
    return (yarm * N_GRASPS + gy) * 2 + cls


def cid_split(c: int) -> tuple[int, int, int]:
    c, cls = divmod(c, 2)
    yarm, gy = divmod(c, N_GRASPS)
    return yarm, gy, cls


class _Class:
    __slots__ = ("dist", "parent", "entries")

    def __init__(self) -> None:
        self.dist: list[float] = []
        self.parent: list[tuple[int, tuple] | None] = []
        self.entries: dict[tuple[int, int], list[tuple[float, int, int, int, tuple]]] = {}


class MacroPlanner:
    """Exact cheapest schedules of face-turn sequences on one table (memoises per class)."""

    def __init__(self, table: TransitionTable, pretouch: bool = True) -> None:
        self.table = table
        self.sched = Scheduler(table, pretouch)
        self.pretouch = pretouch
        self._moves: dict[int, list[tuple[float, int, int, tuple]]] = {}
        self._exits: dict[int, list[tuple[float, int, int, int, tuple]]] = {}
        self._classes: dict[int, _Class] = {}
        self.open_s = self.sched.open_s
        self.lower = self.sched.lower
        self._store: dict | None = None
        self._store_tried = False

    # -- the class graph (orientation independent) -------------------------------------------------

    def _class_moves(self, c: int) -> list[tuple[float, int, int, tuple]]:
        """Non-turn macro edges of class c: (cost, world rotation, class, steps)."""
        out = self._moves.get(c)
        if out is not None:
            return out
        t, s = self.table, self.sched
        yarm, gy, cls = cid_split(c)
        x = 1 - yarm
        out = []
        exits = []
        lead = s.pre[cls] + s.tail
        kinds, grippers = t._c.kind, t._c.gripper
        for g2, cfg in s.close_targets(yarm, gy):
            close = ("close", x, g2)
            for e in range(t.offsets[cfg], t.offsets[cfg + 1]):
                kind = kinds[e]
                if kind == K_OPEN and grippers[e] == yarm:
                    out.append((lead + t._c.duration[e], 0, cid_of(x, g2, OPENED), (close, ("open", yarm))))
                elif kind == K_TURN:
                    dur = t._c.duration[e]
                    n = t._c.direction[e]
                    k = {90: 1, -90: 3, 180: 2, -180: 2}[t._c.angle[e]]
                    tc = t._c.target[e]
                    pair = t.configs[tc]
                    for e2 in range(t.offsets[tc], t.offsets[tc + 1]):
                        if kinds[e2] == K_OPEN:
                            opener = grippers[e2]
                            holder = 1 - opener
                            c2 = cid_of(holder, status_grasp(pair[holder]), OPENED)
                            exits.append((lead + dur + t._c.duration[e2], n, k, c2,
                                          (close, ("turn", e), ("open", opener))))
        if cls == OPENED:
            out.append((s.away_s, 0, cid_of(yarm, gy, AWAY_CLS), (("away", x),)))
        else:
            ys = status(CLOSED, gy)
            cfg = t.config_index.get((ys, AWAY) if yarm == 0 else (AWAY, ys))
            if cfg is not None:
                for e in range(t.offsets[cfg], t.offsets[cfg + 1]):
                    if kinds[e] == K_REORIENT:
                        r = ROTATION_INDEX[rotation_about(DIRECTIONS[t._c.direction[e]], t._c.angle[e])]
                        pair = t.configs[t._c.target[e]]
                        out.append((t._c.duration[e], r, cid_of(yarm, status_grasp(pair[yarm]), AWAY_CLS),
                                    (("reorient", e),)))
        self._moves[c] = out
        self._exits[c] = exits
        return out

    def _class(self, c0: int) -> _Class:
        cl = self._classes.get(c0)
        if cl is not None:
            return cl
        if not self._store_tried:
            self._store_tried = True
            if self.use_disk_cache:
                self._load_store()
            cl = self._classes.get(c0)
            if cl is not None:
                return cl
        if self._store is not None and c0 in self._store["row"]:
            cl = self._from_store(c0)
            self._classes[c0] = cl
            return cl
        cl = _Class()
        n = N_ORIENTATIONS * NC
        dist = [INF] * n
        parent: list = [None] * n
        dist[c0] = 0.0
        heap = [(0.0, c0)]
        settled = []
        while heap:
            d, rid = heapq.heappop(heap)
            if d > dist[rid]:
                continue
            settled.append(rid)
            w, c = divmod(rid, NC)
            for j, (cost, r, c2, _) in enumerate(self._class_moves(c)):
                rid2 = COMP[r][w] * NC + c2
                nd = d + cost
                if nd < dist[rid2] - EPS:
                    dist[rid2] = nd
                    parent[rid2] = (rid, j)
                    heapq.heappush(heap, (nd, rid2))
        cl.dist, cl.parent = dist, parent
        self._classes[c0] = cl   # dist is ready: dominance checks may use it from here on
        raw: dict[tuple[int, int], dict[int, tuple]] = {}
        for rid in settled:
            w, c = divmod(rid, NC)
            d = dist[rid]
            inv = ROT_DIR[INV[w]]
            for j, (cost, nworld, k, c2, _) in enumerate(self._exits[c]):
                best = raw.setdefault((inv[nworld], k), {})
                tkey = w * NC + c2
                old = best.get(tkey)
                if old is None or d + cost < old[0] - EPS:
                    best[tkey] = (d + cost, w, c2, rid, j)
        for key, lst in raw.items():
            cl.entries[key] = self._prune(sorted(lst.values()), 1, 2)
        return cl

    # -- the on-disk cache of the class tables -------------------------------------------------------

    use_disk_cache = True

    def start_class(self) -> int:
        t = self.table
        _, yl, yr = t.split(t.start_state)
        yarm = 0 if yr == AWAY else 1
        return cid_of(yarm, status_grasp(yl if yarm == 0 else yr), AWAY_CLS)

    def cache_version(self) -> str:
        """Hash of what the class tables depend on: the compiled table's definition (robot profile,
        start state, compiler version), pre-touch, and this module's layout version."""
        from rubikbot.cache import definition_hash
        from rubikbot.motion.compiler import table_version

        return definition_hash(MACRO_VERSION, table_version(self.table.profile), self.pretouch)

    def _build_arrays(self) -> dict:
        """Build every class reachable from the table's start class and pack them into arrays."""
        import numpy as np

        todo = [self.start_class()]
        done: set[int] = set()
        while todo:
            c = todo.pop()
            if c in done:
                continue
            done.add(c)
            cl = self._class(c)
            for lst in cl.entries.values():
                for it in lst:
                    if it[2] not in done:
                        todo.append(it[2])
        done |= set(self._classes)
        ids = sorted(done)
        n = N_ORIENTATIONS * NC
        dist = np.full((len(ids), n), np.inf)
        prid = np.full((len(ids), n), -1, dtype=np.int32)
        pj = np.full((len(ids), n), -1, dtype=np.int32)
        rows: list[tuple] = []
        offsets = [0]
        for i, c in enumerate(ids):
            cl = self._classes[c]
            dist[i] = cl.dist
            for r, par in enumerate(cl.parent):
                if par is not None:
                    prid[i, r], pj[i, r] = par
            for (d, k), lst in sorted(cl.entries.items()):
                for cost, w, c2, rid, j, *_ in lst:
                    rows.append((d * 4 + k, cost, w, c2, rid, j))
            offsets.append(len(rows))
        cols = list(zip(*rows)) if rows else [()] * 6
        return {"ids": np.array(ids, dtype=np.int32), "dist": dist, "parent_rid": prid, "parent_j": pj,
                "offsets": np.array(offsets, dtype=np.int64),
                "e_key": np.array(cols[0], dtype=np.int16), "e_cost": np.array(cols[1], dtype=np.float64),
                "e_w": np.array(cols[2], dtype=np.int16), "e_c2": np.array(cols[3], dtype=np.int32),
                "e_rid": np.array(cols[4], dtype=np.int32), "e_j": np.array(cols[5], dtype=np.int32)}

    def _load_store(self) -> None:
        """Load the class tables from the disk cache (building and saving them if absent)."""
        from rubikbot.cache import PROFILE_VERSIONS, load_or_build

        safe = "".join(ch if ch.isalnum() else "_" for ch in self.table.profile.name)
        name = f"macro-{safe}-{'pt' if self.pretouch else 'nopt'}"
        arrays = load_or_build(name, self.cache_version(), self._build_arrays, versions=PROFILE_VERSIONS)
        ids = arrays["ids"].tolist()
        self._store = {"row": {c: i for i, c in enumerate(ids)}, "arrays": arrays}

    def _from_store(self, c0: int) -> _Class:
        a = self._store["arrays"]
        i = self._store["row"][c0]
        cl = _Class()
        cl.dist = a["dist"][i].tolist()
        cl.parent = [None if r < 0 else (r, j) for r, j in zip(a["parent_rid"][i].tolist(),
                                                                a["parent_j"][i].tolist())]
        lo, hi = int(a["offsets"][i]), int(a["offsets"][i + 1])
        keys = a["e_key"][lo:hi].tolist()
        rows = zip(a["e_cost"][lo:hi].tolist(), a["e_w"][lo:hi].tolist(), a["e_c2"][lo:hi].tolist(),
                   a["e_rid"][lo:hi].tolist(), a["e_j"][lo:hi].tolist())
        for key, row in zip(keys, rows):
            cl.entries.setdefault(divmod(key, 4), []).append(row)
        return cl

    def _prune(self, items: list, wi: int, ci: int) -> list:
        """Keep items (sorted by cost at index 0; rotation at wi, class at ci) that no cheaper kept
        item dominates."""
        kept: list = []
        rows: list = []
        for it in items:
            cost, w, c = it[0], it[wi], it[ci]
            lim = cost + EPS
            for k0, kw, row in rows:
                if k0 + row[COMP[w][INV[kw]] * NC + c] <= lim:
                    break
            else:
                kept.append(it)
                rows.append((cost, w, self._class(c).dist))
        return kept

    # -- sequences ---------------------------------------------------------------------------------

    def cost(self, moves: Sequence[MoveLike], *, commute: bool = False, bound: float = INF,
             start: int | None = None, beam: int | None = None) -> tuple[float, list] | None:
        """(cheapest cost, layer back-pointers) for `moves`, or None if nothing beats `bound`.

        With `beam`, only the `beam` cheapest undominated nodes of each layer are expanded: a quick
        upper bound for screening candidate sequences (exact without it)."""
        t = self.table
        mv = tuple(m if isinstance(m, int) else (m if isinstance(m, Move) else Move.parse(str(m))).index
                   for m in moves)
        start = t.start_state if start is None else start
        f0 = self.sched.free_of(start)
        if f0 is None:
            raise ScheduleError("the macro planner starts from one gripper holding and the other at home")
        o0 = start // t.n_configs
        _, yl, yr = t.split(start)
        yarm = 0 if yr == AWAY else 1
        c0 = cid_of(yarm, status_grasp(yl if yarm == 0 else yr), AWAY_CLS)
        blocks = Blocks.of(mv, commute)
        prog, nxt, rest = _progress(blocks, self.lower)
        goal = len(prog)
        layers: list[dict[tuple[int, int], tuple[float, tuple | None]]] = [dict() for _ in range(goal + 1)]
        layers[0][(o0, c0)] = (0.0, None)
        open_s = self.open_s
        for p in range(goal):
            layer = layers[p]
            if not layer:
                continue
            items = sorted(((v[0], o, c) for (o, c), v in layer.items()), key=lambda x: x[0])
            items = self._prune(items, 1, 2)
            if beam is not None:
                items = items[:beam]
            for cost, o, c in items:
                cl = self._class(c)
                normals = NORMAL_OF[o]
                for m, p2 in nxt[p]:
                    lst = cl.entries.get((normals[m // 3], m % 3 + 1))
                    if not lst:
                        continue
                    target = layers[p2]
                    lim = bound - rest[p2] + (open_s if p2 == goal else 0.0)
                    for ecost, w, c2, rid, j in lst:
                        nc = cost + ecost
                        if nc >= lim - EPS:
                            break
                        key = (COMP[w][o], c2)
                        old = target.get(key)
                        if old is None or nc < old[0] - EPS:
                            target[key] = (nc, (p, o, c, m, rid, j))
        final = layers[goal]
        if not mv:
            return 0.0, []
        if not final:
            if bound == INF:
                raise ScheduleError("no motion schedule performs these turns with this robot profile")
            return None
        key, (cost, _) = min(final.items(), key=lambda kv: kv[1][0])
        return cost - open_s, (layers, key, goal)

    def schedule(self, moves: Sequence[MoveLike], *, commute: bool = False, bound: float = INF,
                 start: int | None = None, beam: int | None = None) -> Schedule | None:
        """The cheapest schedule of `moves` as a replayable `Schedule` (None if none beats bound)."""
        t = self.table
        start = t.start_state if start is None else start
        res = self.cost(moves, commute=commute, bound=bound, start=start, beam=beam)
        if res is None:
            return None
        cost, info = res
        mv = tuple(m if isinstance(m, int) else (m if isinstance(m, Move) else Move.parse(str(m))).index
                   for m in moves)
        if not info:
            return Schedule(self.sched, start, (), 0.0, mv)
        layers, key, p = info
        segments = []
        while p > 0:
            _, back = layers[p][key]
            pp, o, c, m, rid, j = back
            self._class_moves(rid % NC)
            steps = self._exits[rid % NC][j][4]
            cl = self._class(c)
            inner = []
            r = rid
            while cl.parent[r] is not None:
                prev, j = cl.parent[r]
                inner.append(self._class_moves(prev % NC)[j][3])
                r = prev
            inner.reverse()
            segments.append([s for st in inner for s in st] + list(steps))
            key, p = (o, c), pp
        segments.reverse()
        flat = [s for seg in segments for s in seg]
        if flat and flat[-1][0] == "open":
            flat.pop()               # no need to let go after the last turn
        return Schedule(self.sched, start, tuple(flat), cost, mv)


def _progress(blocks: Blocks, lower: dict[int, float]):
    prog: list[tuple[int, int]] = []
    pid: dict[tuple[int, int], int] = {}
    for b, blk in enumerate(blocks.blocks):
        full = (1 << len(blk)) - 1
        for mask in range(full):
            pid[(b, mask)] = len(prog)
            prog.append((b, mask))
    goal = len(prog)
    nxt: list[list[tuple[int, int]]] = []
    rest: list[float] = []
    mv = blocks.moves
    try:
        for b, mask in prog:
            blk = blocks.blocks[b]
            full = (1 << len(blk)) - 1
            opts = []
            for j, i in enumerate(blk):
                if mask & (1 << j):
                    continue
                m2 = mask | (1 << j)
                p2 = pid.get((b + 1, 0), goal) if m2 == full else pid[(b, m2)]
                opts.append((mv[i], p2))
            nxt.append(opts)
            left = [mv[i] for j, i in enumerate(blk) if not mask & (1 << j)]
            left += [mv[i] for blk2 in blocks.blocks[b + 1:] for i in blk2]
            rest.append(sum(lower[m % 3 + 1] for m in left))
    except KeyError as exc:
        raise ScheduleError(f"the profile allows no wrist roll for a turn of {exc.args[0]} quarter turns") \
            from None
    rest.append(0.0)
    return prog, nxt, rest
