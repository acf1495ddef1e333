"""References over the raw table for the planners' tests, independent of the programmes' compressed
views (macro, tablemacro, schedule, costsearch): a label-correcting pricing of whole sets of
sequences (`RawReference`) and a layered Dijkstra (`layered_dijkstra`)."""

from __future__ import annotations

import heapq

import numpy as np

from rubikbot.cube import FACES
from rubikbot.motion.compiler import (K_APPROACH, K_CLOSE, K_OPEN, K_PRETOUCH, K_REORIENT, K_REPOSITION,
                                      K_RETREAT, K_TRANSIT, K_TURN)
from rubikbot.motion.orientation import FACE_AT, N_ORIENTATIONS, rotate
from rubikbot.motion.plan import ANGLE_TURNS


class RawReference:
    """Exact cheapest execution times of whole sets of face-turn sequences over the raw table.

    The sequences form a trie; each trie node holds the cheapest time to every raw state (an array
    n_configs x 24 orientations) with its sequence performed. The root starts at the table's start
    state; a node's non-turn edges (transit, reposition, approach + the pre-touch scan, close, open,
    retreat, reorient; pre-touch self-loops skipped) are relaxed to the fixed point (a
    label-correcting sweep per edge kind, vectorised over orientations); a child is the parent's
    array pushed through the turn edges whose cube-frame move (the face at the turned world
    direction in that orientation) is the child's move. A sequence's cost is the minimum of its
    node's array: right after its last turn, as the planners count it.
    """

    SWEEPS = (K_OPEN, K_RETREAT, K_TRANSIT, K_REORIENT, K_TRANSIT, K_REPOSITION, K_APPROACH, K_CLOSE)

    def __init__(self, table, pretouch: bool = True) -> None:
        a = table.arrays
        nc, no = table.n_configs, N_ORIENTATIONS
        self.nc, self.no = nc, no
        kind = a["kind"].astype(np.int64)
        src = np.repeat(np.arange(nc), np.diff(a["offsets"].astype(np.int64)))
        tgt = a["target"].astype(np.int64)
        dur = a["duration"] + np.where(kind == K_APPROACH, table.pretouch_s if pretouch else 0.0, 0.0)
        tenths = np.round(dur * 10)
        if np.allclose(tenths, dur * 10, rtol=0, atol=1e-9):
            # whole tenths of a second: exact integer sums in float32 (half the memory traffic)
            self.scale, self.dtype, dur = 10.0, np.float32, tenths
        else:
            self.scale, self.dtype = 1.0, np.float64
        self.by_kind = {}
        for k in set(self.SWEEPS) - {K_REORIENT}:
            sel = np.flatnonzero(kind == k)
            sel = sel[np.argsort(tgt[sel], kind="stable")]        # grouped by target for reduceat
            self.by_kind[k] = (src[sel], tgt[sel], dur[sel].astype(self.dtype))
        direction, angle = a["direction"].tolist(), a["angle"].tolist()
        flat_src, flat_tgt, w = [], [], []
        for e in np.flatnonzero(kind == K_REORIENT).tolist():
            for o in range(no):
                flat_src.append(src[e] * no + o)
                flat_tgt.append(tgt[e] * no + rotate(o, direction[e], angle[e]))
                w.append(dur[e])
        self.reorient = (np.array(flat_src), np.array(flat_tgt), np.array(w, dtype=self.dtype))
        turns: dict[int, tuple[list, list, list]] = {m: ([], [], []) for m in range(18)}
        for e in np.flatnonzero(kind == K_TURN).tolist():
            for o in range(no):
                m = FACES.index(FACE_AT[o][direction[e]]) * 3 + ANGLE_TURNS[angle[e]] - 1
                turns[m][0].append(src[e] * no + o)
                turns[m][1].append(tgt[e] * no + o)
                turns[m][2].append(dur[e])
        self.turns = {m: (np.array(x, dtype=np.int64), np.array(y, dtype=np.int64), np.array(z, dtype=self.dtype))
                      for m, (x, y, z) in turns.items()}
        o0, c0 = (int(x) for x in a["start"])
        self.start = c0 * no + o0

    def relax(self, dist: np.ndarray) -> None:
        """Relax all non-turn edges of `dist` (n_configs x 24, in place) to the fixed point. A sweep
        takes only the edges out of configurations changed since that sweep last started."""
        no = self.no
        flat = dist.reshape(-1)
        changed = np.where(np.isfinite(dist).any(axis=1), 0, -2)     # clock of a row's last change
        started = [-1] * len(self.SWEEPS)
        clock = 0
        while True:
            any_change = False
            for i, k in enumerate(self.SWEEPS):
                clock += 1
                since, started[i] = started[i], clock
                if k == K_REORIENT:
                    s, t, w = self.reorient
                    live = changed[s // no] >= since
                    s, t, w = s[live], t[live], w[live]
                    if not len(s):
                        continue
                    before = flat[t]
                    np.minimum.at(flat, t, flat[s] + w)
                    rows = t[flat[t] < before] // no
                else:
                    s, t, w = self.by_kind[k]
                    live = changed[s] >= since
                    if not live.any():
                        continue
                    s, t, w = s[live], t[live], w[live]
                    cand = dist[s]
                    cand += w[:, None]
                    first = np.flatnonzero(np.concatenate(([True], t[1:] != t[:-1])))
                    red = np.minimum.reduceat(cand, first, axis=0)
                    rows = t[first]
                    cur = dist[rows]
                    better = (red < cur).any(axis=1)
                    rows = rows[better]
                    dist[rows] = np.minimum(cur[better], red[better])
                if len(rows):
                    changed[rows] = clock
                    any_change = True
            if not any_change:
                return

    def optimum(self, sequences) -> tuple[float, tuple[int, ...] | None]:
        """(the cheapest execution time over `sequences` and all their schedules, a sequence that
        achieves it); (inf, None) for no sequence."""
        trie: dict = {}
        for seq in sequences:
            node = trie
            for m in seq:
                node = node.setdefault(m, {})
            node[None] = {}                      # a sequence ends here
        best: list = [np.inf, None]
        path: list[int] = []

        def visit(node: dict, dist: np.ndarray) -> None:
            if None in node:
                v = float(dist.min())
                if v < best[0]:
                    best[:] = [v, tuple(path)]
            kids = [m for m in node if m is not None]
            if not kids:
                return
            self.relax(dist)
            flat = dist.reshape(-1)
            for m in kids:
                s, t, w = self.turns[m]
                child = np.full((self.nc, self.no), np.inf, dtype=self.dtype)
                np.minimum.at(child.reshape(-1), t, flat[s] + w)
                path.append(m)
                visit(node[m], child)
                path.pop()

        root = np.full((self.nc, self.no), np.inf, dtype=self.dtype)
        root.reshape(-1)[self.start] = 0
        visit(trie, root)
        return best[0] / self.scale, best[1]


def layered_dijkstra(table, moves, pretouch: bool = True) -> float | None:
    """The cheapest time right after the last of `moves` (in this order), from the table's start: one
    Dijkstra over raw states per turn (non-turn edges inside a layer, a turn edge of the right move
    into the next); None if no schedule exists."""
    extra = table.pretouch_s if pretouch else 0.0
    layer = {table.start_state: 0.0}
    for m in moves:
        dist = dict(layer)
        heap = [(c, s) for s, c in layer.items()]
        heapq.heapify(heap)
        nxt: dict[int, float] = {}
        while heap:
            c, s = heapq.heappop(heap)
            if c > dist[s]:
                continue
            for e in table.successors(s):
                if e.kind == K_PRETOUCH:
                    continue
                nc = c + e.duration + (extra if e.kind == K_APPROACH else 0.0)
                if e.kind == K_TURN:
                    if e.move == m and nc < nxt.get(e.target, float("inf")):
                        nxt[e.target] = nc
                elif nc < dist.get(e.target, float("inf")):
                    dist[e.target] = nc
                    heapq.heappush(heap, (nc, e.target))
        layer = nxt
        if not layer:
            return None
    return min(layer.values())
