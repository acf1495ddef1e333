"""Turn macros: the exact dynamic programme over face-turn sequences (docs/joint.md).

`planner(table)` gives the programme of a table: `MacroPlanner` (this module) on a uniform table
(`schedule.uniform`, the rule compiler's), `tablemacro.TableMacroPlanner` on any other (the
kinematically validated one). Between two face turns a schedule lives on *free* nodes (see `schedule.py`): one gripper holds the
cube alone, the other is just opened or at home. After a turn a gripper opens, so each layer of the
programme ("after i turns") is a set of free nodes ``(orientation, holder arm, holder grasp,
opened)`` with costs.

Free nodes are taken relative to the cube's orientation: what the robot can do from a free node does
not depend on the orientation, except that a reorientation composes a world rotation onto it and a
turn of world direction n turns whichever face lies there. So for every *class* (holder arm, holder
grasp, opened/away) one Dijkstra over the (relative rotation, class) graph — handoffs, trips home,
reorientations — gives

* ``dist``: the cheapest non-turn cost to every relative free node (used for exact dominance: node b
  is useless if some node a has ``cost(a) + dist(a -> b) <= cost(b)``), and
* ``entries[entry_key(d, k)]``: every way to turn the face that lies along world direction d *now*
  by k quarter turns, ending in a free node ``(rotation W, class)``, with its cost (including the
  gripper that opens after the turn), pruned by the same dominance rule;
* ``runs`` (built when a sequence needs them): the same for two or more turns of one face in a row by
  one turner that does not open in between (a task sequence such as ``R R2``, or a commuted block
  putting two turns of one face side by side: ``R L2 | L R'`` from ``L2 R L R'``); re-closing on the
  pose just left would cost a retreat, an approach and a close more than turning again.

A layer step is a short loop over a few entries per node, and the layers are pruned by dominance too.
The result is exact: the same optimum as a search over the raw table (tests/test_joint.py checks it
against an A* over the compressed graph, a brute force and an exhaustive trie over the raw table),
and the cost of the steps it returns replayed on the table.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Callable, NamedTuple, Sequence

from rubikbot.cube import MoveLike
from rubikbot.limits import Budget
from rubikbot.motion.compiler import AWAY, CLOSED, K_OPEN, K_REORIENT, K_TURN, N_STATUS, TransitionTable, status, \
    status_grasp
from rubikbot.motion.grasps import N_GRASPS
from rubikbot.motion.orientation import (DIRECTION_INDEX, DIRECTIONS, NORMAL_OF, N_ORIENTATIONS,
                                         ROTATION_INDEX, ROTATIONS, apply, matmul, rotation_about)
from rubikbot.motion.plan import ANGLE_TURNS
from rubikbot.motion.schedule import (AWAY_CLS, INF, OPENED, Blocks, Close, FreeGraph, GoHome, Open,
                                      Progress, Reorient, Schedule, ScheduleError, Step, Turn, move_indices,
                                      uniform)

if TYPE_CHECKING:
    from rubikbot.motion.tablemacro import TableMacroPlanner

N_CLASSES = 2 * N_GRASPS * 2     # classes: (holder arm, holder grasp, opened/away)
NC = N_STATUS * N_STATUS         # more than the classes of any planner: a node is orientation * NC + class
COMP = tuple(tuple(ROTATION_INDEX[matmul(a, b)] for b in ROTATIONS) for a in ROTATIONS)
INV = tuple(next(j for j in range(N_ORIENTATIONS) if COMP[i][j] == 0) for i in range(N_ORIENTATIONS))
ROT_DIR = tuple(tuple(DIRECTION_INDEX[apply(r, v)] for v in DIRECTIONS) for r in ROTATIONS)
EPS = 1e-9
MACRO_VERSION = 1     # bump when the layout or meaning of the cached class tables changes
FALLBACK_BEAM = 8     # nodes per layer once a `budget` has run out


def cid_of(yarm: int, gy: int, cls: int) -> int:
    """The class number of (holder arm, holder grasp, OPENED or AWAY_CLS)."""
    return (yarm * N_GRASPS + gy) * 2 + cls


def cid_split(c: int) -> tuple[int, int, int]:
    c, cls = divmod(c, 2)
    yarm, gy = divmod(c, N_GRASPS)
    return yarm, gy, cls


def entry_key(direction: int, quarters: int) -> int:
    """The key of the entries that turn the face along world `direction` by `quarters` (1..3)."""
    return direction * 4 + quarters


class ClassMove(NamedTuple):
    """A non-turn macro edge out of a class: a handoff, a trip home or a reorientation."""

    cost: float
    rotation: int       # the world rotation it composes onto the free node (reorientations)
    cls: int
    steps: tuple[Step, ...]


class TurnExit(NamedTuple):
    """Out of a class: close, one or two turns of the face along world `direction`, a gripper opens."""

    cost: float
    direction: int
    quarters: tuple[int, ...]   # of each turn: (k,) or (k1, k2)
    cls: int                    # the class after the opening
    steps: tuple[Step, ...]


class TurnEntry(NamedTuple):
    """One undominated way to turn from a class's start: reach relative node `origin` (rotation * N_CLASSES +
    class) by class moves, then take exit `exit` of that class; ends in (`rotation`, `cls`)."""

    cost: float
    rotation: int
    cls: int
    origin: int
    exit: int


class _Class:
    __slots__ = ("dist", "parent", "entries", "runs", "dist_array")

    def __init__(self) -> None:
        self.dist: list[float] = []
        self.parent: list[tuple[int, int] | None] = []     # (previous relative node, class move index)
        self.entries: dict[int, list[TurnEntry]] = {}
        self.runs: dict[tuple[int, tuple[int, ...]], list[TurnEntry]] = {}   # built on demand
        self.dist_array = None                                   # dist as a numpy array, for runs


class _Back(NamedTuple):
    """A layer's back-pointer: from layer `layer`, node (o, c), by one of the single-turn entries, or
    of the runs of `quarters` if not empty (the entry is stored beside it)."""

    layer: int
    o: int
    c: int
    quarters: tuple[int, ...]


def planner(table: TransitionTable, pretouch: bool = True) -> "MacroPlanner | TableMacroPlanner":
    """The exact programme for `table`: `MacroPlanner` on a uniform table (`schedule.uniform`: the
    rule compiler's), else `tablemacro.TableMacroPlanner` (per-edge durations, missing edges)."""
    try:
        return MacroPlanner(table, pretouch)
    except NotUniform:
        from rubikbot.motion.tablemacro import TableMacroPlanner

        return TableMacroPlanner(table, pretouch)


class NotUniform(ScheduleError):
    """The table is not uniform: the compressed programme would misprice it (`planner` chooses)."""


class MacroPlanner:
    """Exact cheapest schedules of face-turn sequences on one uniform table (memoises per class);
    `planner` chooses between this and `tablemacro.TableMacroPlanner`."""

    use_disk_cache = True

    def __init__(self, table: TransitionTable, pretouch: bool = True) -> None:
        if not uniform(table):
            raise NotUniform("the compressed turn-macro programme is exact on uniform tables only: "
                                "use rubikbot.motion.macro.planner(table)")
        self.table = table
        self.graph = FreeGraph(table, pretouch)
        self.pretouch = pretouch
        self._moves: dict[int, list[ClassMove]] = {}
        self._exits: dict[int, list[TurnExit]] = {}
        self._run_exits: dict[tuple[int, tuple[int, ...]], list[TurnExit]] = {}
        self._partials: dict[tuple[int, tuple[int, ...]], list] = {}
        self._run_table: dict[tuple[int, tuple[int, ...]], tuple] = {}
        self._comp = None
        self._classes: dict[int, _Class] = {}
        self._turn_costs: dict[tuple[int, int], dict[int, list[tuple[float, int, int]]]] = {}
        self.open_s = self.graph.open_s
        self.lower = self.graph.lower
        self._store: dict | None = None
        self._store_tried = False

    # -- the class graph (orientation independent) -------------------------------------------------

    def class_moves(self, c: int) -> list[ClassMove]:
        """The non-turn macro edges of class c (memoised; their order is part of the cache layout)."""
        out = self._moves.get(c)
        if out is not None:
            return out
        t, g = self.table, self.graph
        cols = t.columns
        yarm, gy, cls = cid_split(c)
        x = 1 - yarm
        out = []
        exits = []
        lead = g.pre[cls] + g.tail
        for g2, cfg in g.close_targets(yarm, gy):
            close = Close(x, g2)
            for e in t.edge_range(cfg):
                kind = cols.kind[e]
                if kind == K_OPEN and cols.gripper[e] == yarm:
                    out.append(ClassMove(lead + cols.duration[e], 0, cid_of(x, g2, OPENED), (close, Open(yarm))))
                elif kind == K_TURN:
                    n, quarters = cols.direction[e], (ANGLE_TURNS[cols.angle[e]],)
                    for cost, c2, steps in self._opens(cols.target[e]):
                        exits.append(TurnExit(lead + cols.duration[e] + cost, n, quarters, c2,
                                              (close, Turn(e)) + steps))
        if cls == OPENED:
            out.append(ClassMove(g.away_s, 0, cid_of(yarm, gy, AWAY_CLS), (GoHome(x),)))
        else:
            ys = status(CLOSED, gy)
            cfg = t.config_index.get((ys, AWAY) if yarm == 0 else (AWAY, ys))
            if cfg is not None:
                for e in t.edge_range(cfg):
                    if cols.kind[e] == K_REORIENT:
                        r = ROTATION_INDEX[rotation_about(DIRECTIONS[cols.direction[e]], cols.angle[e])]
                        pair = t.configs[cols.target[e]]
                        out.append(ClassMove(cols.duration[e], r, cid_of(yarm, status_grasp(pair[yarm]), AWAY_CLS),
                                             (Reorient(e),)))
        self._moves[c] = out
        self._exits[c] = exits
        return out

    def _opens(self, cfg: int) -> list[tuple[float, int, tuple[Step, ...]]]:
        """(cost, class after, steps) of each gripper opening in two-hand configuration `cfg`."""
        t = self.table
        cols = t.columns
        pair = t.configs[cfg]
        out = []
        for e in t.edge_range(cfg):
            if cols.kind[e] == K_OPEN:
                opener = cols.gripper[e]
                holder = 1 - opener
                out.append((cols.duration[e], cid_of(holder, status_grasp(pair[holder]), OPENED), (Open(opener),)))
        return out

    def exits(self, c: int) -> list[TurnExit]:
        """The single-turn exits of class c."""
        self.class_moves(c)
        return self._exits[c]

    def run_exits(self, c: int, quarters: tuple[int, ...]) -> list[TurnExit]:
        """The exits of class c that turn one face len(quarters) >= 2 times in a row with the same
        turner, by these quarter turns, then open (memoised)."""
        key = (c, quarters)
        out = self._run_exits.get(key)
        if out is None:
            out = []
            for cost, steps, cfg, direction in self._run_partials(c, quarters):
                for open_s, c2, opening in self._opens(cfg):
                    out.append(TurnExit(cost + open_s, direction, quarters, c2, steps + opening))
            self._run_exits[key] = out
        return out

    def _run_partials(self, c: int, quarters: tuple[int, ...]) -> list[tuple[float, tuple[Step, ...], int, int]]:
        """(cost, steps, two-hand configuration, world direction) after closing and turning one face
        by `quarters` in a row, before anyone opens."""
        key = (c, quarters)
        out = self._partials.get(key)
        if out is not None:
            return out
        t, cols = self.table, self.table.columns
        out = []
        if len(quarters) == 1:
            lead = self.graph.pre[cid_split(c)[2]] + self.graph.tail
            seen: set[tuple[Step, Step]] = set()
            for ex in self.exits(c):
                close, turn = ex.steps[0], ex.steps[1]
                if ex.quarters == quarters and (close, turn) not in seen:
                    seen.add((close, turn))
                    out.append((lead + cols.duration[turn.edge], (close, turn), cols.target[turn.edge], ex.direction))
        else:
            for cost, steps, cfg, direction in self._run_partials(c, quarters[:-1]):
                turner = cols.gripper[steps[-1].edge]
                for e in t.edge_range(cfg):
                    if (cols.kind[e] == K_TURN and cols.gripper[e] == turner and cols.direction[e] == direction
                            and ANGLE_TURNS[cols.angle[e]] == quarters[-1]):
                        out.append((cost + cols.duration[e], steps + (Turn(e),), cols.target[e], direction))
        self._partials[key] = out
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
        n = N_ORIENTATIONS * N_CLASSES
        dist = [INF] * n
        parent: list = [None] * n
        dist[c0] = 0.0
        heap = [(0.0, c0)]
        while heap:
            d, rid = heapq.heappop(heap)
            if d > dist[rid]:
                continue
            w, c = divmod(rid, N_CLASSES)
            for j, mv in enumerate(self.class_moves(c)):
                rid2 = COMP[mv.rotation][w] * N_CLASSES + mv.cls
                nd = d + mv.cost
                if nd < dist[rid2] - EPS:
                    dist[rid2] = nd
                    parent[rid2] = (rid, j)
                    heapq.heappush(heap, (nd, rid2))
        cl.dist, cl.parent = dist, parent
        self._classes[c0] = cl   # dist is ready: dominance checks may use it from here on
        cl.entries = self._entries(cl, self.exits)
        return cl

    def _entries(self, cl: _Class, exits_of: Callable[[int], list[TurnExit]]) -> dict[int, list[TurnEntry]]:
        """The undominated turn entries of a class whose Dijkstra is `cl.dist`, over `exits_of`."""
        raw: dict[int, dict[int, TurnEntry]] = {}
        for rid, d in enumerate(cl.dist):
            if d == INF:
                continue
            w, c = divmod(rid, N_CLASSES)
            inv = ROT_DIR[INV[w]]
            for j, ex in enumerate(exits_of(c)):
                # the key in the class's own frame: the direction seen from rotation w
                best = raw.setdefault(entry_key(inv[ex.direction], ex.quarters[0]), {})
                tkey = w * N_CLASSES + ex.cls
                old = best.get(tkey)
                if old is None or d + ex.cost < old.cost - EPS:
                    best[tkey] = TurnEntry(d + ex.cost, w, ex.cls, rid, j)
        return {key: self._prune(sorted(lst.values())) for key, lst in raw.items()}

    def entries(self, c: int, limit: int | None = None) -> dict[int, list[TurnEntry]]:
        """Class c's undominated single-turn entries by `entry_key` (cheapest first; the `limit`
        cheapest per key, if given)."""
        entries = self._class(c).entries
        return entries if limit is None else {key: lst[:limit] for key, lst in entries.items()}

    def turn_costs(self, c: int, limit: int) -> dict[int, list[tuple[float, int, int]]]:
        """Class c's `limit` cheapest entries per key as (cost, rotation, cls): what the pricers read
        (made once per class and limit: each plan's pricers read them again)."""
        out = self._turn_costs.get((c, limit))
        if out is None:
            out = self._turn_costs[(c, limit)] = {
                key: [(it.cost, it.rotation, it.cls) for it in lst]
                for key, lst in self.entries(c, limit).items()}
        return out

    def runs(self, c0: int, direction: int, quarters: tuple[int, ...]) -> list[TurnEntry]:
        """Class c0's entries that turn the face along `direction` (in the class's frame) len(quarters)
        >= 2 times in a row without opening between, cheapest first (built on first use, not cached on
        disk; one per end node, pruned by dominance against the cheapest few)."""
        import numpy as np

        cl = self._class(c0)
        key = (direction, quarters)
        out = cl.runs.get(key)
        if out is not None:
            return out
        src, tgt, cost, exit_ = self._run_rows(direction, quarters)
        if cl.dist_array is None:
            cl.dist_array = np.asarray(cl.dist)
        total = cl.dist_array[src] + cost
        live = np.flatnonzero(np.isfinite(total))
        order = live[np.lexsort((total[live], tgt[live]))]
        if len(order):
            order = order[np.concatenate(([True], tgt[order][1:] != tgt[order][:-1]))]   # cheapest per end
            order = order[np.argsort(total[order], kind="stable")]
            order = self._prune_array(order, total, tgt)
        out = [TurnEntry(float(total[i]), int(tgt[i]) // N_CLASSES, int(tgt[i]) % N_CLASSES, int(src[i]), int(exit_[i]))
               for i in order.tolist()]
        cl.runs[key] = out
        return out

    def _prune_array(self, order, total, tgt, rounds: int = 8):
        """`order` (indices sorted by `total`) without the items that one of the `rounds` cheapest
        kept items dominates (exact dominance, as `_prune`, against fewer items)."""
        import numpy as np

        comp, inv = self._comp_array()
        kept = 0
        while kept < min(rounds, len(order)):
            a = order[kept]
            wa, ca = int(tgt[a]) // N_CLASSES, int(tgt[a]) % N_CLASSES
            row = self._class(ca).dist_array
            if row is None:
                row = self._class(ca).dist_array = np.asarray(self._class(ca).dist)
            rest = order[kept + 1:]
            w, c = tgt[rest] // N_CLASSES, tgt[rest] % N_CLASSES
            dominated = total[a] + row[comp[w, inv[wa]] * N_CLASSES + c] <= total[rest] + EPS
            order = np.concatenate((order[:kept + 1], rest[~dominated]))
            kept += 1
        return order

    def _comp_array(self):
        import numpy as np

        if self._comp is None:
            self._comp = (np.array(COMP, dtype=np.int64), np.array(INV, dtype=np.int64))
        return self._comp

    def _run_rows(self, direction: int, quarters: tuple[int, ...]):
        """Every run exit of every relative node (rotation w, class c) that turns the face along
        `direction` of the frame it starts from, as arrays (origin node, end node, cost, exit index)."""
        import numpy as np

        key = (direction, quarters)
        rows = self._run_table.get(key)
        if rows is None:
            src, tgt, cost, exit_ = [], [], [], []
            for c in range(N_CLASSES):
                yarm, gy, _ = cid_split(c)
                if not self.graph.close_targets(yarm, gy):
                    continue
                by_direction: dict[int, list[int]] = {}
                for j, ex in enumerate(self.run_exits(c, quarters)):
                    by_direction.setdefault(ex.direction, []).append(j)
                if not by_direction:
                    continue
                exits = self.run_exits(c, quarters)
                for w in range(N_ORIENTATIONS):
                    for j in by_direction.get(ROT_DIR[w][direction], ()):
                        src.append(w * N_CLASSES + c)
                        tgt.append(w * N_CLASSES + exits[j].cls)
                        cost.append(exits[j].cost)
                        exit_.append(j)
            rows = self._run_table[key] = (np.array(src, dtype=np.int64), np.array(tgt, dtype=np.int64),
                                           np.array(cost, dtype=np.float64), np.array(exit_, dtype=np.int64))
        return rows

    # -- the on-disk cache of the class tables -------------------------------------------------------

    def start_class(self) -> int:
        t = self.table
        _, yl, yr = t.split(t.start_state)
        yarm = 0 if yr == AWAY else 1
        return cid_of(yarm, status_grasp(yl if yarm == 0 else yr), AWAY_CLS)

    def cache_version(self) -> str:
        """Hash of what the class tables depend on: the transition table (rules or validated, with
        its profile), pre-touch, and this module's layout version."""
        from rubikbot.cache import definition_hash

        return definition_hash(MACRO_VERSION, self.table.version, self.pretouch)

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
                todo.extend(it.cls for it in lst if it.cls not in done)
        done |= set(self._classes)
        ids = sorted(done)
        n = N_ORIENTATIONS * N_CLASSES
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
            for key, lst in sorted(cl.entries.items()):
                rows.extend((key, *it) for it in lst)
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
        assert self._store is not None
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
            cl.entries.setdefault(key, []).append(TurnEntry(*row))
        return cl

    def _prune(self, items: list) -> list:
        """Keep the items (sorted by cost; each with .cost, .rotation, .cls or a (cost, rotation,
        class) tuple) that no cheaper kept item dominates."""
        kept: list = []
        rows: list = []
        for it in items:
            cost, w, c = it[0], it[1], it[2]
            lim = cost + EPS
            for k0, kw, row in rows:
                if k0 + row[COMP[w][INV[kw]] * N_CLASSES + c] <= lim:
                    break
            else:
                kept.append(it)
                rows.append((cost, w, self._class(c).dist))
        return kept

    # -- sequences ---------------------------------------------------------------------------------

    def cost(self, moves: Sequence[int | MoveLike], *, commute: bool = False, bound: float = INF,
             start: int | None = None, beam: int | None = None, budget: Budget | None = None,
             on_layer: Callable[[int, int], None] | None = None) -> tuple[float, tuple] | None:
        """(cheapest cost, back-pointers) for `moves`, or None if nothing beats `bound`.

        With `beam`, only the `beam` cheapest undominated nodes of each layer are expanded: a quick
        upper bound (exact without it). Once `budget` has run out, the remaining layers keep
        `FALLBACK_BEAM` nodes (the result is then an upper bound too). `on_layer(done, total)` is
        called after each layer (progress of long sequences)."""
        t = self.table
        mv = move_indices(moves)
        start = t.start_state if start is None else start
        if self.graph.free_of(start) is None:
            raise ScheduleError("the macro planner starts from one gripper holding and the other at home")
        o0 = start // t.n_configs
        _, yl, yr = t.split(start)
        yarm = 0 if yr == AWAY else 1
        c0 = cid_of(yarm, status_grasp(yl if yarm == 0 else yr), AWAY_CLS)
        g = self.graph
        prog = Progress.of(Blocks.of(mv, commute), self.lower, g.lower_after, g.opening, g.rolls)
        nxt, rest = prog.nxt, prog.rest
        goal = len(nxt)
        layers: list[dict[tuple[int, int], tuple]] = [dict() for _ in range(goal + 1)]   # (cost, _Back, entry)
        layers[0][(o0, c0)] = (0.0, None, None)
        open_s = self.open_s
        for p in range(goal):
            layer = layers[p]
            if on_layer is not None:
                on_layer(p, goal)
            if not layer:
                continue
            items = sorted((v[0], o, c) for (o, c), v in layer.items())
            width = beam
            if budget is not None and budget.expired():
                width = FALLBACK_BEAM if width is None else min(width, FALLBACK_BEAM)
            if width is not None:
                # a beam keeps the cheapest undominated nodes (without a beam, expanding the dominated
                # ones costs less than finding them)
                items = self._prune(items)[:width]
            for cost, o, c in items:
                cl = self._class(c)
                normals = NORMAL_OF[o]
                for m, p2 in nxt[p]:
                    d = normals[m // 3]
                    lst = cl.entries.get(entry_key(d, m % 3 + 1))
                    if lst:
                        self._relax(layers[p2], lst, cost, o, bound - rest[p2] + (open_s if p2 == goal else 0.0),
                                    _Back(p, o, c, ()))
                    for quarters, p3 in _same_face_runs(nxt, m, p2):
                        lst = self.runs(c, d, quarters)
                        if lst:
                            self._relax(layers[p3], lst, cost, o, bound - rest[p3] + (open_s if p3 == goal else 0.0),
                                        _Back(p, o, c, quarters))
        if not mv:
            return 0.0, ()
        final = layers[goal]
        if not final:
            if bound == INF:
                raise ScheduleError("no motion schedule performs these turns with this robot profile")
            return None
        key, (cost, _, _) = min(final.items(), key=lambda kv: kv[1][0])
        return cost - open_s, (layers, key, goal)

    @staticmethod
    def _relax(target: dict, entries: list[TurnEntry], cost: float, o: int, lim: float, back: _Back) -> None:
        for ent in entries:
            nc = cost + ent.cost
            if nc >= lim - EPS:
                break
            key = (COMP[ent.rotation][o], ent.cls)
            old = target.get(key)
            if old is None or nc < old[0] - EPS:
                target[key] = (nc, back, ent)

    def schedule(self, moves: Sequence[int | MoveLike], *, commute: bool = False, bound: float = INF,
                 start: int | None = None, beam: int | None = None, budget: Budget | None = None,
                 on_layer: Callable[[int, int], None] | None = None) -> Schedule | None:
        """The cheapest schedule of `moves` as a replayable `Schedule` (None if none beats bound);
        the options as for `cost`."""
        t = self.table
        start = t.start_state if start is None else start
        mv = move_indices(moves)
        res = self.cost(mv, commute=commute, bound=bound, start=start, beam=beam, budget=budget,
                        on_layer=on_layer)
        if res is None:
            return None
        cost, info = res
        if not info:
            return Schedule(self.graph, start, (), 0.0, mv)
        layers, key, p = info
        segments = []
        while p > 0:
            _, back, ent = layers[p][key]
            origin = ent.origin % N_CLASSES
            exits = self.run_exits(origin, back.quarters) if back.quarters else self.exits(origin)
            steps = exits[ent.exit].steps
            cl = self._class(back.c)
            inner: list[tuple[Step, ...]] = []
            r = ent.origin
            while cl.parent[r] is not None:
                prev, j = cl.parent[r]
                inner.append(self.class_moves(prev % N_CLASSES)[j].steps)
                r = prev
            inner.reverse()
            segments.append([s for st in inner for s in st] + list(steps))
            key, p = (back.o, back.c), back.layer
        segments.reverse()
        flat = [s for seg in segments for s in seg]
        if flat and isinstance(flat[-1], Open):
            flat.pop()               # no need to let go after the last turn
        return Schedule(self.graph, start, tuple(flat), cost, mv)


def _same_face_runs(nxt: list[list[tuple[int, int]]], m: int, p2: int) -> list[tuple[tuple[int, ...], int]]:
    """(quarter turns, progress node after) of every run of two or more turns of move m's face that
    starts with m (reaching progress node p2) in the progress graph `nxt`."""
    out: list[tuple[tuple[int, ...], int]] = []
    stack = [((m % 3 + 1,), p2)]
    goal = len(nxt)
    while stack:
        quarters, q = stack.pop()
        if len(quarters) > 1:
            out.append((quarters, q))
        if q < goal:
            stack.extend((quarters + (m2 % 3 + 1,), q2) for m2, q2 in nxt[q] if m2 // 3 == m // 3)
    return out
