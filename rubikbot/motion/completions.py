"""Phase-2 completions chosen by the segment model (the joint planner's second candidate source;
docs/joint.md, "Completions").

A candidate from the solver is a phase-1 path into the subgroup H = <U, D, R2, L2, F2, B2> of one of
the cube's three axes, then one shortest phase-2 path. Many other phase-2 paths finish the same
prefix, and the robot prices them very differently. `Completions` takes the prefixes of candidates
(for each axis, the shortest one that ends in H: `Completions.add`) and runs on each a depth-first
phase-2 search priced by the lower-bound model of `rubikbot.motion.bounds` (`SegmentModel`: a wrist
roll per turn, the gap between two turns, and the larger gap where the holder must change because
the next face is not one of the two perpendicular faces the current holder can serve):

* prefixes are taken cheapest lower bound first (model cost of the prefix + `per_move` x the phase-2
  tables' lower bound on the moves still needed), children cheapest first;
* a node is cut when its model cost + `per_move` x the moves still needed exceeds the best model
  cost found so far + `margin`; every completion within that is collected (the model is a lower
  bound of the robot's price, not its equal, so the near-best by the model are all worth pricing);
* a phase-2 part may be up to `slack` moves longer than the shortest (a longer sequence with fewer
  holder changes can be faster).

`Completions.search` does the same over phase 1 too: a two-phase search of the six views (three
axes, of the cube and of its inverse: a sequence and its reverse cost the same in the model), spread
over phase-1 lengths and views.

Measured (docs/joint.md): over the solver's candidates of a state the model and the robot's price
correlate at 0.65-0.74, and the robot's best was the model's best in 4 of 4 states, while pricing by
the robot inside the search costs ~30 times as much per node.
"""

from __future__ import annotations

import heapq
from typing import NamedTuple, Sequence

from rubikbot.limits import Budget

INF = float("inf")
INVERSE = tuple((m // 3) * 3 + 2 - m % 3 for m in range(18))
"""The inverse of each move index."""


class SegmentModel:
    """The bound's cost model of a face-turn sequence, turn by turn (`bounds.turns_cost`): a state is
    (cost so far, open segment), the segment a small number (`segment_faces`), and `step` a table
    lookup."""

    def __init__(self, first_s: float, gap_s: float, switch_extra_s: float, quarter_s: float,
                 half_s: float) -> None:
        self.first_s = first_s
        """Before the first turn (its roll excluded)."""
        self.gap_s = gap_s
        """Between two turns under one holder."""
        self.switch_extra_s = switch_extra_s
        """Added when the holder must change (a new segment)."""
        self.quarter_s, self.half_s = quarter_s, half_s
        segments: list[tuple[int, ...]] = [()] + [(f,) for f in range(6)] + [
            (a, b) for a in range(6) for b in range(a + 1, 6) if (a - b) % 6 != 3]
        self.segment_faces = tuple(segments)
        """The faces (URFDLB indices) of each segment number; 0 is the empty start."""
        index = {seg: i for i, seg in enumerate(segments)}
        table = []
        for seg in segments:
            row = []
            for m in range(18):
                f, roll = m // 3, half_s if m % 3 == 1 else quarter_s
                if not seg:
                    row.append((index[(f,)], first_s + roll))
                elif f in seg or (len(seg) == 1 and (seg[0] - f) % 6 != 3):
                    row.append((index[tuple(sorted(set(seg) | {f}))], gap_s + roll))
                else:
                    row.append((index[(f,)], gap_s + switch_extra_s + roll))
            table.append(tuple(row))
        self.table = tuple(table)
        """table[segment][m] = (segment after turning move m, the cost it adds)."""
        self.per_move = gap_s + min(quarter_s, half_s)
        """The least any turn after the first adds."""

    @classmethod
    def of(cls, table, pretouch: bool = True) -> "SegmentModel":
        from rubikbot.motion.bounds import cheapest_next_turn, gap_formulas

        g = gap_formulas(table.profile, pretouch)
        first = cheapest_next_turn(table, table.start_state, pretouch)[0]
        return cls(first, g["gap_same_s"], g["gap_switch_s"] - g["gap_same_s"], g["quarter_roll_s"],
                   g["half_roll_s"])

    def cost(self, moves: Sequence[int]) -> float:
        """The model cost of a sequence with no face twice in a row."""
        seg, cost = 0, 0.0
        for m in moves:
            seg, add = self.table[seg][m]
            cost += add
        return cost

    def state(self, moves: Sequence[int]) -> tuple[float, int]:
        """(cost, segment) after `moves`."""
        seg, cost = 0, 0.0
        for m in moves:
            seg, add = self.table[seg][m]
            cost += add
        return cost, seg


class Frame(NamedTuple):
    """One of the six views of the solver (an axis, of the cube or of its inverse): `own[m]` is the
    cube move of view move m, `view[m]` the inverse map; a solution found in an `inverted` view is
    reversed and inverted to solve the cube."""

    own: tuple[int, ...]
    view: tuple[int, ...]
    inverted: bool


class Prefix(NamedTuple):
    """A candidate's moves up to where the cube enters H of one axis, with the phase-2 coordinates
    there (in that axis's view)."""

    moves: tuple[int, ...]
    axis: int
    corners: int
    ud_edges: int
    slice_sorted: int
    distance: int
    """The phase-2 tables' lower bound on the moves still needed."""


class _Timeout(Exception):
    """The completion search ran out of time."""


class Completions:
    """Phase-2 completions of candidate prefixes for one cube, by the segment model."""

    def __init__(self, model: SegmentModel, cube, slack: int = 2, max_length: int = 30,
                 margin: float = 12.0) -> None:
        from rubikbot.solver import search as S
        from rubikbot.solver.tables import PHASE2_MOVES, load

        self.T = load()
        self.model = model
        self.per_move = model.per_move
        self.slack = slack
        self.max_length = max_length
        self.margin = margin
        self.S = S
        self.frames = []
        self.starts = []
        for inverted in (False, True):
            base = cube.inverse() if inverted else cube
            for to_view, from_view, own in S.ROTATIONS:
                view = [0] * 18
                for vm, m in enumerate(own):
                    view[m] = vm
                self.frames.append(Frame(tuple(own), tuple(view), inverted))
                seen_as = to_view.multiply(base).multiply(from_view)
                self.starts.append(S.start_coordinates(seen_as) + S.start_edge4(seen_as))
        # phase-2 moves (index in the phase-2 tables, view move) after a view move of face f (6: none)
        p2 = {m: i for i, m in enumerate(PHASE2_MOVES)}
        self.next2 = tuple(tuple((p2[m], m) for m in ms if m in p2) for ms in S.NEXT_MOVES)
        self._seen: set[tuple[int, tuple[int, ...]]] = set()
        self._queue: list[tuple[float, int, Prefix, float, int]] = []
        self.best = INF            # the cheapest model cost of a complete sequence seen
        self.found: dict[tuple[int, ...], float] = {}
        self.nodes = 0
        self.prefixes = 0
        self._budget: Budget | None = None

    # -- prefixes ------------------------------------------------------------------------------------

    def prefixes_of(self, moves: Sequence[int]) -> list[Prefix]:
        """For each axis where `moves` enters H before its end, the shortest prefix that does (move
        indices of the cube's own frame)."""
        T = self.T
        out = []
        for axis, (frame, start) in enumerate(zip(self.frames[:3], self.starts[:3])):
            tw, fl, sl, c, ue, de = start
            view = frame.view
            for i in range(len(moves)):
                if tw == 0 and fl == 0 and sl < 24:
                    ud = T.ud_edges_from_edge4[ue * 24 + de % 24]
                    out.append(Prefix(tuple(moves[:i]), axis, c, ud, sl, self.p2_distance(c, ud, sl)))
                    break
                m = view[moves[i]]
                tw, fl, sl = T.twist_move[tw * 18 + m], T.flip_move[fl * 18 + m], T.slice_sorted_move[sl * 18 + m]
                c, ue, de = T.corners_move[c * 18 + m], T.u_edges_move[ue * 18 + m], T.d_edges_move[de * 18 + m]
        return out

    def p2_distance(self, c: int, ud: int, sl: int) -> int:
        T = self.T
        a = T.cornslice_prun[c * 24 + sl]
        b = T.phase2_prun[T.corner_class[c] * 40320 + T.ud_edges_conj[ud * 16 + T.corner_sym[c]]]
        return a if a > b else b

    def add(self, moves: Sequence[int], prefixes: bool = True) -> int:
        """Queue the new prefixes of a solution, unless `prefixes` is false (how many were new); its
        model cost counts as found."""
        self.best = min(self.best, self.model.cost(moves))
        new = 0
        if not prefixes:
            return new
        for pre in self.prefixes_of(moves):
            key = (pre.axis, pre.moves)
            if key in self._seen:
                continue
            self._seen.add(key)
            cost, seg = self.model.state(pre.moves)
            heapq.heappush(self._queue, (cost + pre.distance * self.per_move, len(self._seen), pre, cost, seg))
            new += 1
        return new

    def pending(self) -> int:
        return len(self._queue)

    # -- the search ----------------------------------------------------------------------------------

    def run(self, budget: Budget) -> list[tuple[float, tuple[int, ...]]]:
        """Search the queued prefixes, cheapest lower bound first, until none can come within
        `margin` of the best model cost or `budget` runs out; (model cost, moves) of every new
        completion within `margin` of the best, cheapest first."""
        self._budget = budget
        before = set(self.found)
        try:
            while self._queue and self._queue[0][0] <= self.best + self.margin:
                _, _, pre, cost, seg = heapq.heappop(self._queue)
                self.prefixes += 1
                frame = self.frames[pre.axis]
                last = frame.view[pre.moves[-1]] // 3 if pre.moves else 6
                limit = min(self.max_length - len(pre.moves), pre.distance + self.slack)
                self._dfs(frame, pre.corners, pre.ud_edges, pre.slice_sorted, limit, last, list(pre.moves),
                          cost, seg)
        except _Timeout:
            pass
        lim = self.best + self.margin
        return sorted((cost, moves) for moves, cost in self.found.items() if moves not in before and cost <= lim)

    def search(self, budget: Budget, phase1_slack: int = 2) -> list[tuple[float, tuple[int, ...]]]:
        """A two-phase search of the cube's six views priced by the model: phase-1 paths of each
        length from the view's exact phase-1 distance to `phase1_slack` more, each view and length
        in turn with an equal share of what is left of `budget`, every path into H completed by the
        phase-2 search of `run` (cut at the best model cost + `margin`). Returns what `run` does."""
        S = self.S
        before = set(self.found)
        slices = []
        for level in range(phase1_slack + 1):
            for v, (tw, fl, sl, c, ue, de) in enumerate(self.starts):
                d1 = self.p1_distance(tw, fl, sl)
                if d1 + level <= self.max_length:
                    slices.append((v, d1 + level))
        for i, (v, togo) in enumerate(slices):
            share = budget.remaining() / (len(slices) - i)
            self._budget = Budget(share)
            tw, fl, sl, c, ue, de = self.starts[v]
            try:
                self._phase1(self.frames[v], tw, fl, sl, c, ue, de, togo, S.NO_FACE, [], 0.0, 0)
            except _Timeout:
                pass
            if budget.expired():
                break
        lim = self.best + self.margin
        return sorted((cost, moves) for moves, cost in self.found.items() if moves not in before and cost <= lim)

    def p1_distance(self, tw: int, fl: int, sl: int) -> int:
        T = self.T
        fs = T.slice_sorted_flipslice[sl] + fl
        return T.phase1_distance(fs, tw)

    def _phase1(self, frame: Frame, tw: int, fl: int, sl: int, c: int, ue: int, de: int, togo: int,
                last: int, moves: list, cost: float, seg: int) -> None:
        self.nodes += 1
        if self.nodes & 255 == 0 and self._budget.expired():
            raise _Timeout
        T, S, own, trans, per_move = self.T, self.S, frame.own, self.model.table, self.per_move
        if togo == 0:
            ud = T.ud_edges_from_edge4[ue * 24 + de % 24]
            d2 = self.p2_distance(c, ud, sl)
            limit = min(self.max_length - len(moves), d2 + self.slack)
            if d2 <= limit and cost + d2 * per_move <= self.best + self.margin:
                self._dfs(frame, c, ud, sl, limit, last, moves, cost, seg)
            return
        kids = []
        rest = (togo - 1) * per_move
        for m in S.NEXT_MOVES[last]:
            if togo == 1 and m not in S.PHASE1_LAST:
                continue
            tw2, fl2, sl2 = T.twist_move[tw * 18 + m], T.flip_move[fl * 18 + m], T.slice_sorted_move[sl * 18 + m]
            if self.p1_distance(tw2, fl2, sl2) > togo - 1:
                continue
            seg2, add = trans[seg][own[m]]
            f = cost + add + rest
            if f <= self.best + self.margin:
                kids.append((f, m, tw2, fl2, sl2, seg2, cost + add))
        self._descend(kids, moves, own, lambda f, m, tw2, fl2, sl2, seg2, cost2: self._phase1(
            frame, tw2, fl2, sl2, T.corners_move[c * 18 + m], T.u_edges_move[ue * 18 + m],
            T.d_edges_move[de * 18 + m], togo - 1, m // 3, moves, cost2, seg2))

    def _descend(self, kids: list[tuple], moves: list, own: tuple[int, ...], visit) -> None:
        """Visit the children (model lower bound, view move, ...) cheapest first while they can come
        within `margin` of the best, with the child's move appended to `moves`."""
        kids.sort(key=lambda k: k[0])
        for kid in kids:
            if kid[0] > self.best + self.margin:
                break
            moves.append(own[kid[1]])
            visit(*kid)
            moves.pop()

    def _dfs(self, frame: Frame, c: int, ud: int, sl: int, left: int, last: int, moves: list,
             cost: float, seg: int) -> None:
        self.nodes += 1
        if self.nodes & 255 == 0 and self._budget.expired():
            raise _Timeout
        if c == 0 and ud == 0 and sl == 0:
            key = tuple(INVERSE[m] for m in reversed(moves)) if frame.inverted else tuple(moves)
            if key not in self.found:
                self.found[key] = cost
                self.best = min(self.best, cost)
            return
        if left == 0:
            return
        T, own, trans, per_move = self.T, frame.own, self.model.table, self.per_move
        left -= 1
        lim = self.best + self.margin
        kids = []
        for i, m in self.next2[last]:
            c2 = T.corners_move[c * 18 + m]
            s2 = T.slice_sorted_move[sl * 18 + m]
            h = T.cornslice_prun[c2 * 24 + s2]
            if h > left:
                continue
            u2 = T.ud_edges_move[ud * 10 + i]
            h2 = T.phase2_prun[T.corner_class[c2] * 40320 + T.ud_edges_conj[u2 * 16 + T.corner_sym[c2]]]
            if h2 > left:
                continue
            seg2, add = trans[seg][own[m]]
            f = cost + add + (h if h > h2 else h2) * per_move
            if f <= lim:
                kids.append((f, m, c2, u2, s2, seg2, cost + add))
        self._descend(kids, moves, own, lambda f, m, c2, u2, s2, seg2, cost2: self._dfs(
            frame, c2, u2, s2, left, m // 3, moves, cost2, seg2))
