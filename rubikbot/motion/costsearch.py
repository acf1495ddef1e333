"""Pricing face-turn sequences by the robot's execution time (the joint planner's inner loop;
docs/joint.md, "joint").

A `Pricer` answers one question: what does this face-turn sequence cost the robot, if it can beat a
bound? Two kinds:

* `ExactPricer`: the exact programme of `rubikbot.motion.macro` (or, with a beam, an upper bound of
  it that is still the cost of a real schedule); it also returns the `Schedule`.
* `QuickPricer`: a *cost vector* per prefix — a short list of ``(cost, node)`` pairs, one per macro
  free node (``node = o * NC + class``) reached after some face turns, with the cheapest time found
  to get there (the `wide` cheapest nodes). `QuickPricer.step` extends a vector by one face turn (or
  one block of two commuting opposite-face turns, in either order): it expands the `beam` nodes that
  are cheapest *with the turn* (cost so far + the node's cheapest way to make this turn: a one-turn
  look-ahead, so that a node cheap now but badly placed for the turn is not expanded), each by its
  `fan` cheapest entries for the turn. The look-ahead matters because many entries tie (a dozen
  grasps at one cost) and differ only at a later turn: measured on 40 solver solutions, beam 6 /
  fan 16 with look-ahead prices 0.4 s above the exact optimum on average (2.7 ms a sequence), where
  the cheapest 8 nodes x 8 entries without it were 16 s above (1 ms) and 16 x 16 were 2.2 s above
  (3 ms). Every price is the cost of a real schedule, so it is an upper bound of the exact optimum.
  Prefixes are memoised, so candidates sharing one (as the two-phase search's solutions do) share
  the work, and a sequence is given up as soon as cost so far + the cheapest possible remaining
  turns reaches the bound (branch and bound). Two turns of one face side by side (only a re-ordered
  user sequence has them, never a solver solution) are priced with an opening between them: an
  upper bound there even with an unlimited beam.

`cost_search` is a two-phase depth-first search over face turns that carries a cost vector along each
node (measured, off by default: docs/joint.md).
"""

from __future__ import annotations

from typing import Iterator, Protocol, Sequence

from rubikbot.limits import Budget
from rubikbot.motion.macro import COMP, NC, MacroPlanner
from rubikbot.motion.orientation import NORMAL_OF
from rubikbot.motion.schedule import Blocks, Schedule

INF = float("inf")


class Pricer(Protocol):
    """What a face-turn sequence (move indices) costs the robot, in seconds until right after its
    last turn; INF if it cannot beat `bound`. Adjacent opposite-face turns may be done in either order."""

    def price(self, moves: Sequence[int], bound: float = INF) -> float: ...


class ExactPricer:
    """The exact programme (`beam=None`) or its beam-limited upper bound, as a `Pricer`."""

    def __init__(self, mp: MacroPlanner, beam: int | None = None) -> None:
        self.mp = mp
        self.beam = beam

    def price(self, moves: Sequence[int], bound: float = INF) -> float:
        res = self.mp.cost(moves, commute=True, bound=bound, beam=self.beam)
        return INF if res is None else res[0]

    def schedule(self, moves: Sequence[int], bound: float = INF) -> Schedule | None:
        """The schedule behind `price` (None if it cannot beat `bound`)."""
        return self.mp.schedule(moves, commute=True, bound=bound, beam=self.beam)


class QuickPricer:
    """Beam-limited pricing of face-turn sequences with shared prefixes on one `MacroPlanner`."""

    def __init__(self, mp: MacroPlanner, beam: int = 6, fan: int = 16, wide: int | None = None,
                 memo_limit: int = 200_000) -> None:
        self.mp = mp
        self.beam = beam
        self.fan = fan
        self.wide = max(64, 4 * beam) if wide is None else wide
        self.open_s = mp.open_s
        self.lower = [mp.lower.get(k, INF) for k in (1, 2, 3)]     # by m % 3
        self.min_turn = min(self.lower)
        self._ent: dict[int, dict[int, list[tuple[float, int, int]]]] = {}
        t = mp.table
        self.start = [(0.0, (t.start_state // t.n_configs) * NC + mp.start_class())]
        self._memo: dict[tuple, list] = {}
        self.memo_limit = memo_limit
        self.steps = 0

    def entries(self, c: int) -> dict[int, list[tuple[float, int, int]]]:
        """Class c's turn entries by `macro.entry_key`, the `fan` cheapest, as (cost, rotation, class)."""
        ent = self._ent.get(c)
        if ent is None:
            ent = self._ent[c] = self.mp.turn_costs(c, self.fan)
        return ent

    def step_move(self, vec: list, m: int, out: dict) -> None:
        """Merge into `out` (node -> cost) the nodes reached from `vec` by turning move m: the `beam`
        nodes of `vec` cheapest with the turn, each by its `fan` cheapest entries."""
        face, k = m // 3, m % 3 + 1
        entries = self.entries
        ranked = []
        for cost, node in vec:
            o, c = divmod(node, NC)
            lst = entries(c).get(NORMAL_OF[o][face] * 4 + k)
            if lst:
                ranked.append((cost + lst[0][0], cost, o, lst))
        if len(ranked) > self.beam:
            ranked.sort()
            del ranked[self.beam:]
        get = out.get
        for _, cost, o, lst in ranked:
            for ecost, w, c2 in lst:
                nc = cost + ecost
                key = COMP[w][o] * NC + c2
                old = get(key)
                if old is None or nc < old:
                    out[key] = nc
        self.steps += 1

    def _trim(self, out: dict) -> list:
        return sorted((v, k) for k, v in out.items())[:self.wide]

    def step(self, vec: list, block: Sequence[int]) -> list:
        """The vector after a block (one move, or two commuting moves in either order)."""
        out: dict[int, float] = {}
        if len(block) == 1:
            self.step_move(vec, block[0], out)
        else:
            a, b = block
            for x, y in ((a, b), (b, a)):
                mid: dict[int, float] = {}
                self.step_move(vec, x, mid)
                self.step_move(self._trim(mid), y, out)
        return self._trim(out)

    def price(self, moves: Sequence[int], bound: float = INF) -> float:
        """Upper bound of the cheapest execution time of `moves` (INF if it cannot beat `bound`)."""
        blocks = Blocks.of(tuple(moves), True).blocks
        lower = self.lower
        rest = [0.0] * (len(blocks) + 1)
        for b in range(len(blocks) - 1, -1, -1):
            rest[b] = rest[b + 1] + sum(lower[moves[i] % 3] for i in blocks[b])
        lim = bound + self.open_s
        vec = self.start
        for b, (_, vec) in enumerate(self._vectors(moves, blocks)):
            if not vec or vec[0][0] + rest[b + 1] >= lim:
                return INF
        return vec[0][0] - self.open_s

    def _vectors(self, moves: Sequence[int], blocks) -> Iterator[tuple[list, list]]:
        """(vector before, vector after) each block, memoised by prefix."""
        memo = self._memo
        vec = self.start
        key: tuple = ()
        for blk in blocks:
            key = key + (tuple(moves[i] for i in blk),)
            nxt = memo.get(key)
            if nxt is None:
                nxt = self.step(vec, key[-1])
                if len(memo) < self.memo_limit:
                    memo[key] = nxt
            yield vec, nxt
            vec = nxt

    def walk(self, moves: Sequence[int]) -> tuple[list, list, bool] | None:
        """(vector before the last block, vector after all of `moves`, whether the last block is a
        pair): what a search that extends `moves` one turn at a time needs to price as `price`
        does; None if the robot cannot do them."""
        blocks = Blocks.of(tuple(moves), True).blocks
        before = vec = self.start
        for before, vec in self._vectors(moves, blocks):
            if not vec:
                return None
        return before, vec, bool(blocks) and len(blocks[-1]) == 2


class _Timeout(Exception):
    """The cost-guided search ran out of time."""


class _CostSearch:
    """The state of one `cost_search` run (see there)."""

    def __init__(self, pricer: QuickPricer, bound: float, budget: Budget, max_length: int, per_move: float,
                 own: tuple[int, ...]) -> None:
        from rubikbot.solver import search as S
        from rubikbot.solver.tables import PHASE2_MOVES, load

        self.T = load()
        self.S = S
        self.p2index = {m: i for i, m in enumerate(PHASE2_MOVES)}
        self.p2moves = tuple(tuple(m for m in ms if m in self.p2index) for ms in S.NEXT_MOVES)
        self.pricer = pricer
        self.budget = budget
        self.max_length = max_length
        self.per_move = per_move
        self.own = own
        self.moves: list[int] = [0] * (max_length + 1)
        self.vecs: list = [None] * (max_length + 2)
        self.vecs[0] = pricer.start
        self.best = bound + pricer.open_s      # in vector units (the last turn's opening included)
        self.found: list[tuple[float, tuple[int, ...]]] = []
        self.nodes = 0

    def child_vec(self, depth: int, m: int) -> list:
        own, moves = self.own, self.moves
        if depth and (moves[depth - 1] // 3) % 3 == (m // 3) % 3:
            return self.pricer.step(self.vecs[depth - 1], (own[moves[depth - 1]], own[m]))
        return self.pricer.step(self.vecs[depth], (own[m],))

    def tick(self) -> None:
        self.nodes += 1
        if self.nodes & 63 == 0 and self.budget.expired():
            raise _Timeout

    def p1_dist(self, tw: int, fl: int, sl: int) -> int:
        T = self.T
        fs = T.slice_sorted_flipslice[sl] + fl
        return T.phase1_distance(fs, tw)

    def p2_dist(self, c: int, ud: int, sl: int) -> int:
        T = self.T
        a = T.cornslice_prun[c * 24 + sl]
        b = T.phase2_prun[T.corner_class[c] * 40320 + T.ud_edges_conj[ud * 16 + T.corner_sym[c]]]
        return a if a > b else b

    def phase2(self, c: int, ud: int, sl: int, depth: int, last: int) -> None:
        self.tick()
        T, moves = self.T, self.moves
        if c == 0 and ud == 0 and sl == 0:
            cost = self.vecs[depth][0][0]
            if cost < self.best:
                self.best = cost
                self.found.append((cost - self.pricer.open_s, tuple(self.own[x] for x in moves[:depth])))
            return
        left = self.max_length - depth - 1
        kids = []
        for m in self.p2moves[last]:
            c2 = T.corners_move[c * 18 + m]
            s2 = T.slice_sorted_move[sl * 18 + m]
            u2 = T.ud_edges_move[ud * 10 + self.p2index[m]]
            h = self.p2_dist(c2, u2, s2)
            if h > left:
                continue
            moves[depth] = m
            vec = self.child_vec(depth, m)
            if vec and vec[0][0] + h * self.per_move < self.best:
                kids.append((vec[0][0] + h * self.per_move, m, c2, u2, s2, vec))
        kids.sort(key=lambda k: k[0])
        for f, m, c2, u2, s2, vec in kids:
            if f >= self.best:
                break
            moves[depth] = m
            self.vecs[depth + 1] = vec
            self.phase2(c2, u2, s2, depth + 1, m // 3)

    def phase1(self, tw: int, fl: int, sl: int, c: int, ue: int, de: int, depth: int, togo: int,
               last: int) -> None:
        self.tick()
        T, S, moves = self.T, self.S, self.moves
        if togo == 0:
            if depth == 0 or moves[depth - 1] in S.PHASE1_LAST:
                ud = T.ud_edges_from_edge4[ue * 24 + de % 24]
                if self.p2_dist(c, ud, sl) <= self.max_length - depth:
                    self.phase2(c, ud, sl, depth, last)
            return
        kids = []
        for m in S.NEXT_MOVES[last]:
            tw2 = T.twist_move[tw * 18 + m]
            fl2 = T.flip_move[fl * 18 + m]
            s2 = T.slice_sorted_move[sl * 18 + m]
            h = self.p1_dist(tw2, fl2, s2)
            if h > togo - 1 or (togo == 1 and m not in S.PHASE1_LAST):
                continue
            moves[depth] = m
            vec = self.child_vec(depth, m)
            if vec and vec[0][0] + h * self.per_move < self.best:
                kids.append((vec[0][0] + h * self.per_move, m, tw2, fl2, s2, vec))
        kids.sort(key=lambda k: k[0])
        for f, m, tw2, fl2, s2, vec in kids:
            if f >= self.best:
                break
            moves[depth] = m
            self.vecs[depth + 1] = vec
            self.phase1(tw2, fl2, s2, T.corners_move[c * 18 + m], T.u_edges_move[ue * 18 + m],
                        T.d_edges_move[de * 18 + m], depth + 1, togo - 1, m // 3)


def cost_search(pricer: QuickPricer, cube, bound: float, budget: Budget, max_length: int,
                phase1_slack: int = 2, per_move: float | None = None, view: int = 0
                ) -> list[tuple[float, tuple[int, ...]]]:
    """A two-phase-style depth-first search over face turns that prices every node with the robot.

    Each node carries the cost vector of its prefix (`QuickPricer.step`; a move of the face opposite
    to the previous one is priced as a commuting block, in either order). Children are visited
    cheapest first, and a node is cut when its cost + (the solver's lower bound on the moves still
    needed x `per_move`, default the cheapest turn) reaches the best cost found (`bound` at the start,
    e.g. the best screened candidate's price). Phase 1 goes to the subgroup H = <U, D, R2, L2, F2, B2>
    in at most its exact distance + `phase1_slack` moves; phase 2 finishes within `max_length` moves
    in all, not necessarily by a shortest phase-2 path. Returns the (priced cost, move indices) of
    each cheaper solution found, in order, when the search is complete or `budget` runs out.

    `view` 1 or 2 searches the cube turned by 120 or 240 degrees about the URF-DBL diagonal (as the
    solver's views do; other face turns, other phase-1 subgroup), pricing each move as the cube's own.
    """
    from rubikbot.solver import search as S

    s_k, s_k_inv, back = S.ROTATIONS[view]
    seen_as = s_k.multiply(cube).multiply(s_k_inv)
    run = _CostSearch(pricer, bound, budget, max_length,
                      min(pricer.lower) + pricer.open_s if per_move is None else per_move, tuple(back))
    tw, fl, sl, c = S.start_coordinates(seen_as)
    ue, de = S.start_edge4(seen_as)
    dist1 = run.p1_dist(tw, fl, sl)
    try:
        for togo in range(dist1, min(max_length, dist1 + phase1_slack) + 1):
            run.phase1(tw, fl, sl, c, ue, de, 0, togo, S.NO_FACE)
    except _Timeout:
        pass
    return run.found
