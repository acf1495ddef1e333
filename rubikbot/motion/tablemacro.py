"""Turn macros on any table: the exact programme when arm moves differ in cost (docs/joint.md,
"Tables with per-edge durations").

`macro.MacroPlanner` compresses the free gripper: its free nodes forget the contact pose the free
gripper just opened at, and its steps are priced with the profile's constants. That is exact on a
uniform table only (`schedule.uniform`: the rule compiler's). The kinematically validated table
prices every edge by its trajectory (a transit 1.9-5.9 s, a reposition 0.2-1.0 s, ...) and lacks many
repositions and some transits, so there `TableMacroPlanner` runs the same kind of programme without
that compression:

* a *class* is a two-hand configuration right after a turn (both grippers closed) — or the start
  configuration — taken relative to the cube's orientation, as in `macro`: a node is
  (orientation, class);
* a class's *closure* is the cheapest cost from (identity rotation, class) to every raw state through
  the non-turn edges (opens, retreats, transits, repositions, approaches with their pre-touch scans,
  closes, reorientations), computed in numpy: the edges are relaxed kind by kind in the order a
  schedule takes them (Gauss-Seidel) until nothing improves;
* its *entries* per (face direction in the class's frame, quarter turns): the cheapest way to end a
  turn in each (relative rotation, class), pruned by the dominance rule of `macro` (a dominates b if
  cost(a) + dist(a's end -> b's end) <= cost(b)), with the shortest-path tree of their edges;
* a face-turn sequence is a layered programme over nodes, vectorised per layer.

A class may turn again at once (runs of one face need nothing special), the last layer is right after
the last turn, and a schedule is made of exactly the edges its entries priced (`Primitive` steps), so
its cost is the replayed cost. The class tables are cached on disk, keyed by the table's version.
"""

from __future__ import annotations

from typing import Callable, NamedTuple, Sequence

import numpy as np

from rubikbot.cube import MoveLike
from rubikbot.limits import Budget
from rubikbot.motion.compiler import (K_APPROACH, K_CLOSE, K_OPEN, K_REORIENT, K_REPOSITION, K_RETREAT, K_TRANSIT,
                                      K_TURN, TransitionTable)
from rubikbot.motion.macro import COMP, EPS, FALLBACK_BEAM, INV, ROT_DIR, TurnEntry
from rubikbot.motion.orientation import N_ORIENTATIONS, NORMAL_OF, rotate
from rubikbot.motion.plan import ANGLE_TURNS
from rubikbot.motion.schedule import (INF, Blocks, FreeGraph, Primitive, Progress, Reorient, Schedule,
                                      ScheduleError, Step, Turn, move_indices)

TABLE_MACRO_VERSION = 1   # bump when the layout or meaning of the cached class tables changes
RELAX_ORDER = (K_OPEN, K_RETREAT, K_REPOSITION, K_TRANSIT, K_REORIENT, K_TRANSIT, K_REPOSITION, K_APPROACH,
               K_CLOSE)
"""The kinds relaxed in turn in one round of a closure (the order of a handoff through home)."""
N_KEYS = 24                # entry keys: direction * 4 + quarters
COMP_A = np.array(COMP, dtype=np.int64)
INV_A = np.array(INV, dtype=np.int64)
ROT_DIR_A = np.array(ROT_DIR, dtype=np.int64)
NORMAL_A = np.array(NORMAL_OF, dtype=np.int64)


class _Group(NamedTuple):
    """Edges of one kind sorted by target, for one relaxation (source / target as raw state offsets:
    plain edges keep the orientation, reorientations are listed per orientation)."""

    src: np.ndarray
    dur: np.ndarray
    edge: np.ndarray
    tgt: np.ndarray          # per edge
    targets: np.ndarray      # distinct targets
    starts: np.ndarray       # where each target's edges start
    reorient: bool


class _Back(NamedTuple):
    """Back-pointers of a layer: previous layer, node there (-1: the start), entry row."""

    layer: np.ndarray
    node: np.ndarray
    entry: np.ndarray


class TableMacroPlanner:
    """Exact cheapest schedules of face-turn sequences on any table (the public interface of
    `macro.MacroPlanner`: `cost`, `schedule`, `entries`, `turn_costs`, `start_class`, `lower`,
    `open_s`)."""

    use_disk_cache = True

    def __init__(self, table: TransitionTable, pretouch: bool = True) -> None:
        self.table = table
        self.pretouch = pretouch
        self.graph = FreeGraph(table, pretouch)
        self.open_s = 0.0
        """What an entry costs after its turn (nothing: entries end right after the turn)."""
        n = table.n_configs
        a = table.arrays
        kind = np.asarray(a["kind"], dtype=np.int64)
        src = np.repeat(np.arange(n), np.diff(np.asarray(a["offsets"])))
        tgt = np.asarray(a["target"], dtype=np.int64)
        dur = np.asarray(a["duration"], dtype=np.float64)
        if pretouch:
            dur = dur + np.where(kind == K_APPROACH, table.pretouch_s, 0.0)
        self._n = n
        self._groups = [self._group(n, np.flatnonzero(kind == k), src, tgt, dur, np.asarray(a["direction"]),
                                    np.asarray(a["angle"]), k == K_REORIENT) for k in RELAX_ORDER]
        turns = np.flatnonzero(kind == K_TURN)
        self._turn = (turns, src[turns], tgt[turns], dur[turns], np.asarray(a["direction"], dtype=np.int64)[turns],
                      np.array([ANGLE_TURNS[int(x)] for x in np.asarray(a["angle"])[turns]], dtype=np.int64))
        self.targets = np.unique(tgt[turns])
        """The configurations right after a turn: the classes of every layer after the first."""
        self._slot = np.full(n, -1, dtype=np.int64)
        self._slot[self.targets] = np.arange(len(self.targets))
        self._arrays: dict[str, np.ndarray] | None = None
        self._extra: dict[int, dict[str, np.ndarray]] = {}    # classes outside the cache (other starts)
        self._entry_lists: dict[tuple[int, int | None], dict[int, list[TurnEntry]]] = {}
        self._turn_costs: dict[tuple[int, int], dict[int, list[tuple[float, int, int]]]] = {}

    @staticmethod
    def _group(n: int, sel: np.ndarray, src, tgt, dur, direction, angle, reorient: bool) -> _Group:
        if reorient:
            o = np.repeat(np.arange(N_ORIENTATIONS), len(sel))
            e = np.tile(sel, N_ORIENTATIONS)
            o2 = np.array([rotate(int(w), int(direction[x]), int(angle[x])) for w, x in zip(o, e)], dtype=np.int64)
            s, t = o * n + src[e], o2 * n + tgt[e]
        else:
            e, s, t = sel, src[sel], tgt[sel]
        order = np.argsort(t, kind="stable")
        e, s, t = e[order], s[order], t[order]
        starts = np.flatnonzero(np.r_[True, t[1:] != t[:-1]]) if len(t) else np.zeros(0, dtype=np.int64)
        return _Group(s, dur[e], e, t, t[starts], starts, reorient)

    # -- one class ---------------------------------------------------------------------------------

    def closure(self, cfg: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cost, parent state, parent edge) of every raw state reached from (identity, `cfg`) by
        non-turn edges; flat arrays over ``orientation * n_configs + config`` (parents -1 at the
        source and where unreached)."""
        n = self._n
        dist = np.full((N_ORIENTATIONS, n), INF)
        dist[0, cfg] = 0.0
        flat = dist.reshape(-1)
        changed = True
        while changed:
            changed = False
            for g in self._groups:
                if not len(g.src):
                    continue
                if g.reorient:
                    cand = np.minimum.reduceat(flat[g.src] + g.dur, g.starts)
                    cur = flat[g.targets]
                    better = cand < cur
                    if better.any():
                        flat[g.targets[better]] = cand[better]
                        changed = True
                else:
                    cand = np.minimum.reduceat(dist[:, g.src] + g.dur, g.starts, axis=1)
                    cur = dist[:, g.targets]
                    better = cand < cur
                    if better.any():
                        dist[:, g.targets] = np.where(better, cand, cur)
                        changed = True
        parent = np.full(flat.shape, -1, dtype=np.int64)
        via = np.full(flat.shape, -1, dtype=np.int64)
        for g in self._groups:
            if not len(g.src):
                continue
            if g.reorient:
                tight = np.flatnonzero((flat[g.src] + g.dur == flat[g.tgt]) & np.isfinite(flat[g.src]))
                parent[g.tgt[tight]] = g.src[tight]
                via[g.tgt[tight]] = g.edge[tight]
            else:
                w, j = np.nonzero((dist[:, g.src] + g.dur == dist[:, g.tgt]) & np.isfinite(dist[:, g.src]))
                parent[w * n + g.tgt[j]] = w * n + g.src[j]
                via[w * n + g.tgt[j]] = g.edge[j]
        parent[cfg] = via[cfg] = -1
        return flat, parent, via

    def _candidates(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """The cheapest turn per (entry key, end node) from a closure, ordered by key, then cost."""
        n, n_t = self._n, len(self.targets)
        edge, src, tgt, dur, direction, quarters = self._turn
        cost = flat.reshape(N_ORIENTATIONS, n)[:, src] + dur
        w, j = np.nonzero(np.isfinite(cost))
        cost = cost[w, j]
        key = ROT_DIR_A[INV_A[w], direction[j]] * 4 + quarters[j]
        end = w * n_t + self._slot[tgt[j]]
        order = np.lexsort((cost, end, key))
        if len(order):
            k, e = key[order], end[order]
            order = order[np.r_[True, (k[1:] != k[:-1]) | (e[1:] != e[:-1])]]
            order = order[np.lexsort((cost[order], key[order]))]
        return {"key": key[order], "cost": cost[order], "w": w[order], "end": self._slot[tgt[j[order]]],
                "origin": w[order] * n + src[j[order]], "exit": edge[j[order]]}

    def _pruned(self, cand: dict[str, np.ndarray], dist_t: np.ndarray, chunk: int = 256) -> dict[str, np.ndarray]:
        """The candidates that no cheaper one of the same key dominates (`dist_t[slot]`: the closure
        of target class `slot` at every relative target node). Testing against every cheaper
        candidate, kept or not, prunes the same ones: distances obey the triangle inequality."""
        n_t = len(self.targets)
        keys, cost, w, end = cand["key"], cand["cost"], cand["w"], cand["end"]
        keep = np.ones(len(keys), dtype=bool)
        bounds = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1], True]) if len(keys) else np.zeros(1, np.int64)
        for lo, hi in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
            for b0 in range(lo + 1, hi, chunk):
                b = np.arange(b0, min(b0 + chunk, hi))
                a = np.arange(lo, b[-1])
                rel = COMP_A[w[b][None, :], INV_A[w[a]][:, None]] * n_t + end[b][None, :]
                dom = (cost[a][:, None] + dist_t[end[a][:, None], rel] <= cost[b][None, :] + EPS) & \
                    (a[:, None] < b[None, :])
                keep[b[dom.any(axis=0)]] = False
        return {k: v[keep] for k, v in cand.items()}

    @staticmethod
    def _tree(parent: np.ndarray, via: np.ndarray, origins: np.ndarray,
              states: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state, parent state, edge), sorted by state, of the part of a shortest-path tree that leads
        to `origins`; the tree is given per raw state, or for the sorted `states` only."""
        def at(s: np.ndarray) -> np.ndarray:
            return s if states is None else np.searchsorted(states, s)

        need = np.zeros(len(parent), dtype=bool)
        front = np.unique(origins)
        while len(front):
            front = front[~need[at(front)]]
            need[at(front)] = True
            front = np.unique(parent[at(front)])
            front = front[front >= 0]
        idx = np.flatnonzero(need)
        return (idx if states is None else states[idx]), parent[idx], via[idx]

    # -- the class tables (cached on disk) ------------------------------------------------------------

    def cache_version(self) -> str:
        """Hash of what the class tables depend on: the table's contents, pre-touch, this layout."""
        from rubikbot.cache import definition_hash

        return definition_hash(TABLE_MACRO_VERSION, self.table.version, self.pretouch)

    def _classes(self) -> list[int]:
        """The cached classes: every configuration right after a turn, then the table's start one."""
        start = self.table.start_state % self._n
        return self.targets.tolist() + ([] if self._slot[start] >= 0 else [start])

    def _build_arrays(self, progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
        """Closures, pruned entries and their trees for every class of `_classes`, packed."""
        classes = self._classes()
        n_t = len(self.targets)
        dist_t = np.full((n_t, N_ORIENTATIONS * n_t), INF)
        found = []
        for i, cfg in enumerate(classes):
            flat, parent, via = self.closure(cfg)
            if i < n_t:
                dist_t[i] = flat.reshape(N_ORIENTATIONS, self._n)[:, self.targets].reshape(-1)
            cand = self._candidates(flat)
            found.append((cand, self._tree(parent, via, cand["origin"])))
            if progress is not None:
                progress(i + 1, 2 * len(classes))
        return self._pack(classes, dist_t, found, progress)

    def _pack(self, classes: list[int], dist_t: np.ndarray, found: list, progress) -> dict[str, np.ndarray]:
        rows = [0]
        cols: dict[str, list[np.ndarray]] = {k: [] for k in ("cost", "w", "end", "origin", "exit")}
        trees: dict[str, list[np.ndarray]] = {"state": [], "parent": [], "via": []}
        tree_off = [0]
        lower = np.full(4, INF)
        for i, (cand, (states, parent, via)) in enumerate(found):
            kept = self._pruned(cand, dist_t)
            counts = np.bincount(kept["key"], minlength=N_KEYS)
            rows.extend((rows[-1] + np.cumsum(counts)).tolist())
            for k in cols:
                cols[k].append(kept[k])
            for q in (1, 2, 3):
                sel = kept["key"] % 4 == q
                if sel.any():
                    lower[q] = min(lower[q], float(kept["cost"][sel].min()))
            # the tree's part that the kept entries use
            states, parent, via = self._tree(parent, via, kept["origin"], states)
            trees["state"].append(states)
            trees["parent"].append(parent)
            trees["via"].append(via)
            tree_off.append(tree_off[-1] + len(states))
            if progress is not None:
                progress(len(found) + i + 1, 2 * len(found))

        def cat(parts: list[np.ndarray], dtype: type) -> np.ndarray:
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

        return {"classes": np.array(classes, dtype=np.int64), "rows": np.array(rows, dtype=np.int64),
                "e_cost": cat(cols["cost"], np.float64), "e_w": cat(cols["w"], np.int8),
                "e_end": cat(cols["end"], np.int32), "e_origin": cat(cols["origin"], np.int32),
                "e_exit": cat(cols["exit"], np.int32), "dist_t": dist_t,
                "tree_off": np.array(tree_off, dtype=np.int64), "tree_state": cat(trees["state"], np.int32),
                "tree_parent": cat(trees["parent"], np.int32), "tree_via": cat(trees["via"], np.int32),
                "lower": lower}

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The packed class tables (loaded from the disk cache, else built and saved once)."""
        if self._arrays is None:
            if self.use_disk_cache:
                from rubikbot.cache import PROFILE_VERSIONS, load_or_build, notice_on_stderr

                safe = "".join(ch if ch.isalnum() else "_" for ch in self.table.profile.name)
                name = f"tablemacro-{safe}-{'pt' if self.pretouch else 'nopt'}"
                self._arrays = load_or_build(name, self.cache_version(), self._build_arrays,
                                             versions=PROFILE_VERSIONS, notify=notice_on_stderr,
                                             what=f"the turn-macro tables of the {self.table.profile.name} "
                                                  "table (once, about a minute)")
            else:
                self._arrays = self._build_arrays()
            self._index = {c: i for i, c in enumerate(self._arrays["classes"].tolist())}
        return self._arrays

    def _block(self, cfg: int) -> tuple[dict[str, np.ndarray], int]:
        """(packed arrays, class index in them) of class `cfg`; a class outside the cache (a start
        configuration that follows no turn) is built on first use."""
        a = self.arrays
        i = self._index.get(cfg)
        if i is not None:
            return a, i
        extra = self._extra.get(cfg)
        if extra is None:
            flat, parent, via = self.closure(cfg)
            cand = self._candidates(flat)
            extra = self._extra[cfg] = self._pack([cfg], a["dist_t"], [(cand, self._tree(parent, via, cand["origin"]))],
                                                  None)
        return extra, 0

    @property
    def lower(self) -> dict[int, float]:
        """An admissible bound per turn, by quarter turns: the cheapest entry of any class."""
        low = self.arrays["lower"]
        for extra in self._extra.values():
            low = np.minimum(low, extra["lower"])
        return {q: float(low[q]) for q in (1, 2, 3) if low[q] < INF}

    def start_class(self) -> int:
        return self.table.start_state % self._n

    def entries(self, c: int, limit: int | None = None) -> dict[int, list[TurnEntry]]:
        """Class c's undominated entries by `macro.entry_key` (cheapest first; the `limit` cheapest
        per key, if given); `cls` is the configuration after the turn, `origin` the relative state
        before it, `exit` the turn edge. A class has thousands: a pricer that reads a few per key
        asks for those alone (a first plan in a process made all of them, 2.6 s)."""
        out = self._entry_lists.get((c, limit))
        if out is None:
            a, rows = self._key_rows(c, limit)
            out = self._entry_lists[(c, limit)] = {
                key: [TurnEntry(*entry) for entry in zip(
                    a["e_cost"][lo:hi].astype(float).tolist(), a["e_w"][lo:hi].tolist(),
                    self.targets[a["e_end"][lo:hi]].tolist(), a["e_origin"][lo:hi].tolist(),
                    a["e_exit"][lo:hi].tolist())]
                for key, lo, hi in rows}
        return out

    def turn_costs(self, c: int, limit: int) -> dict[int, list[tuple[float, int, int]]]:
        """Class c's `limit` cheapest entries per key as (cost, rotation, cls): what the pricers
        read, made straight from the arrays (a named tuple per entry cost a first plan 0.2 s)."""
        out = self._turn_costs.get((c, limit))
        if out is None:
            a, rows = self._key_rows(c, limit)
            out = self._turn_costs[(c, limit)] = {
                key: list(zip(a["e_cost"][lo:hi].astype(float).tolist(), a["e_w"][lo:hi].tolist(),
                              self.targets[a["e_end"][lo:hi]].tolist()))
                for key, lo, hi in rows}
        return out

    def _key_rows(self, c: int, limit: int | None) -> tuple[dict[str, np.ndarray], list[tuple[int, int, int]]]:
        """The arrays that hold class c, and (key, first entry, end) of each key with entries there,
        at most `limit` entries each."""
        a, i = self._block(c)
        rows = []
        for key in range(N_KEYS):
            lo, hi = int(a["rows"][i * N_KEYS + key]), int(a["rows"][i * N_KEYS + key + 1])
            if limit is not None:
                hi = min(hi, lo + limit)
            if hi > lo:
                rows.append((key, lo, hi))
        return a, rows

    def _path(self, cfg: int, origin: int) -> list[int]:
        """The table edges from (identity, `cfg`) to relative state `origin` along the class's tree."""
        a, i = self._block(cfg)
        lo, hi = int(a["tree_off"][i]), int(a["tree_off"][i + 1])
        states = a["tree_state"][lo:hi]
        edges = []
        s = origin
        while s != cfg:
            j = lo + int(np.searchsorted(states, s))
            s = int(a["tree_parent"][j])
            edges.append(int(a["tree_via"][j]))
        edges.reverse()
        return edges

    # -- sequences ---------------------------------------------------------------------------------

    def cost(self, moves: Sequence[int | MoveLike], *, commute: bool = False, bound: float = INF,
             start: int | None = None, beam: int | None = None, budget: Budget | None = None,
             on_layer: Callable[[int, int], None] | None = None) -> tuple[float, tuple] | None:
        """(cheapest cost, back-pointers) for `moves`, or None if nothing beats `bound`; the options
        as for `macro.MacroPlanner.cost`."""
        t = self.table
        mv = move_indices(moves)
        start = t.start_state if start is None else start
        o0, c0 = divmod(start, self._n)
        first, i0 = self._block(c0)
        prog = Progress.of(Blocks.of(mv, commute), self.lower)
        if not mv:
            return 0.0, ()
        nxt, rest = prog.nxt, prog.rest
        goal = len(nxt)
        a = self.arrays
        n_t = len(self.targets)
        size = N_ORIENTATIONS * n_t
        costs: list[np.ndarray | None] = [None] * (goal + 1)
        backs: list[_Back | None] = [None] * (goal + 1)
        for p in range(goal):
            if on_layer is not None:
                on_layer(p, goal)
            if p == 0:
                block, live, here = first, np.array([o0 * n_t]), np.array([0.0])
                o, rows = np.array([o0]), np.array([i0 * N_KEYS])
            else:
                cur = costs[p]
                if cur is None:
                    continue
                live = np.flatnonzero(cur < INF)
                width = beam
                if budget is not None and budget.expired():
                    width = FALLBACK_BEAM if width is None else min(width, FALLBACK_BEAM)
                if width is not None:
                    live = self._beam(live, cur, width)
                block, here = a, cur[live]
                o, rows = live // n_t, (live % n_t) * N_KEYS
            for m, p2 in nxt[p]:
                if costs[p2] is None:
                    costs[p2] = np.full(size, INF)
                    backs[p2] = _Back(np.full(size, -1), np.full(size, -1), np.full(size, -1))
                self._expand(block, here, o, rows + NORMAL_A[o, m // 3] * 4 + m % 3 + 1,
                             live if p else np.full(1, -1), p, bound - rest[p2], costs[p2], backs[p2])
        final = costs[goal]
        if final is None or not np.isfinite(final).any():
            if bound == INF:
                raise ScheduleError("no motion schedule performs these turns with this robot profile")
            return None
        best = int(np.argmin(final))
        return float(final[best]), (costs, backs, best, goal, c0)

    @staticmethod
    def _expand(block: dict[str, np.ndarray], here: np.ndarray, o: np.ndarray, rows: np.ndarray, nodes: np.ndarray,
                layer: int, lim: float, target: np.ndarray, back: _Back) -> None:
        """Relax `target` (a layer's costs, with its back-pointers) from the nodes `nodes` (costs
        `here`, orientations `o`) by the entries of their rows in `block`."""
        lo = block["rows"][rows]
        cnt = block["rows"][rows + 1] - lo
        total = int(cnt.sum())
        if not total:
            return
        src = np.repeat(np.arange(len(rows)), cnt)
        idx = np.arange(total) + np.repeat(lo - (np.cumsum(cnt) - cnt), cnt)
        cost = here[src] + block["e_cost"][idx]
        ok = cost < lim - EPS
        if not ok.all():
            src, idx, cost = src[ok], idx[ok], cost[ok]
        n_t = target.size // N_ORIENTATIONS
        node = COMP_A[block["e_w"][idx], o[src]] * n_t + block["e_end"][idx]
        best = np.full(target.size, INF)
        np.minimum.at(best, node, cost)
        win = np.flatnonzero((cost == best[node]) & (cost < target[node] - EPS))
        at = node[win]
        target[at] = cost[win]
        back.layer[at] = layer
        back.node[at] = nodes[src[win]]
        back.entry[at] = idx[win]

    def _beam(self, live: np.ndarray, cost: np.ndarray, width: int) -> np.ndarray:
        """The `width` cheapest nodes of `live` that no cheaper kept node dominates."""
        dist_t = self.arrays["dist_t"]
        n_t = len(self.targets)
        rest = live[np.argsort(cost[live], kind="stable")]
        kept = []
        while len(rest) and len(kept) < width:
            a = rest[0]
            kept.append(a)
            rest = rest[1:]
            wa, sa = divmod(int(a), n_t)
            rel = COMP_A[rest // n_t, INV[wa]] * n_t + rest % n_t
            rest = rest[cost[a] + dist_t[sa][rel] > cost[rest] + EPS]
        return np.array(kept, dtype=np.int64)

    def schedule(self, moves: Sequence[int | MoveLike], *, commute: bool = False, bound: float = INF,
                 start: int | None = None, beam: int | None = None, budget: Budget | None = None,
                 on_layer: Callable[[int, int], None] | None = None) -> Schedule | None:
        """The cheapest schedule of `moves` as a replayable `Schedule` (None if none beats bound)."""
        t = self.table
        start = t.start_state if start is None else start
        mv = move_indices(moves)
        res = self.cost(mv, commute=commute, bound=bound, start=start, beam=beam, budget=budget, on_layer=on_layer)
        if res is None:
            return None
        cost, info = res
        if not info:
            return Schedule(self.graph, start, (), 0.0, mv)
        _, backs, node, p, c0 = info
        a = self.arrays
        kinds = t.columns.kind
        segments: list[list[Step]] = []
        while p > 0:
            back = backs[p]
            layer, prev, entry = int(back.layer[node]), int(back.node[node]), int(back.entry[node])
            block, cfg = (self._block(c0)[0], c0) if layer == 0 else (a, int(self.targets[prev % len(self.targets)]))
            edges = self._path(cfg, int(block["e_origin"][entry])) + [int(block["e_exit"][entry])]
            segments.append([Turn(e) if kinds[e] == K_TURN else Reorient(e) if kinds[e] == K_REORIENT
                             else Primitive(e) for e in edges])
            node, p = prev, layer
        segments.reverse()
        return Schedule(self.graph, start, tuple(s for seg in segments for s in seg), cost, mv)
