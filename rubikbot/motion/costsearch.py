"""Robot-cost pricing of face turns inside a search (the joint planner's fast inner loop).

A *cost vector* is a short list of ``(cost, node)`` pairs: for each macro free node (``node = o * NC +
class``, see `rubikbot.motion.macro`) reached after some face turns, the cheapest time found to get
there. `QuickPricer.step` extends a vector by one face turn (or one block of two commuting
opposite-face turns, in either order) with the turn-macro entries of `MacroPlanner`, keeping only
the `beam` cheapest nodes and the `fan` cheapest entries per (face direction, amount). Every cost it
reports is the cost of a real schedule (a subset of the exact programme's options), so it is an
upper bound of the exact optimum, and a cheap one: tens of microseconds per turn.

`QuickPricer.price` prices whole sequences with a memo of block prefixes, so candidates sharing a
prefix (as the two-phase search's solutions do) share the work, and gives up on a sequence as soon as
cost so far + the cheapest possible remaining turns reaches a bound (branch and bound).
"""

from __future__ import annotations

from typing import Sequence

from rubikbot.motion.macro import COMP, NC, MacroPlanner
from rubikbot.motion.orientation import NORMAL_OF
from rubikbot.motion.schedule import Blocks

INF = float("inf")


class QuickPricer:
    """Beam-limited pricing of face-turn sequences on one `MacroPlanner`."""

    def __init__(self, mp: MacroPlanner, beam: int = 4, fan: int = 6, memo_limit: int = 200_000) -> None:
        self.mp = mp
        self.beam = beam
        self.fan = fan
        self.open_s = mp.open_s
        self.lower = [mp.lower.get(k, INF) for k in (1, 2, 3)]     # by m % 3
        self.min_turn = min(self.lower)
        self._ent: dict[int, dict[int, list[tuple[float, int, int]]]] = {}
        t = mp.table
        start = t.start_state
        self.start = [(0.0, (start // t.n_configs) * NC + mp.start_class())]
        self._memo: dict[tuple, list] = {}
        self.memo_limit = memo_limit
        self.steps = 0

    def entries(self, c: int) -> dict[int, list[tuple[float, int, int]]]:
        """Class c's turn entries, key ``direction * 4 + quarter turns``, the `fan` cheapest."""
        ent = self._ent.get(c)
        if ent is None:
            cl = self.mp._class(c)
            fan = self.fan
            ent = {d * 4 + k: [(it[0], it[1], it[2]) for it in lst[:fan]] for (d, k), lst in cl.entries.items()}
            self._ent[c] = ent
        return ent

    def step_move(self, vec: list, m: int, out: dict) -> None:
        """Merge into `out` (node -> cost) the nodes reached from `vec` by turning move m."""
        face, k = m // 3, m % 3 + 1
        get = out.get
        for cost, node in vec:
            o, c = divmod(node, NC)
            lst = self.entries(c).get(NORMAL_OF[o][face] * 4 + k)
            if not lst:
                continue
            row = COMP
            for ecost, w, c2 in lst:
                nc = cost + ecost
                key = row[w][o] * NC + c2
                old = get(key)
                if old is None or nc < old:
                    out[key] = nc
        self.steps += 1

    def _trim(self, out: dict) -> list:
        items = sorted((v, k) for k, v in out.items())
        return items[:self.beam]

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

    def price(self, moves: Sequence[int], bound: float = INF, commute: bool = True) -> float:
        """Upper bound of the cheapest execution time of `moves` (INF if it cannot beat `bound`)."""
        blocks = Blocks.of(tuple(moves), commute).blocks
        lower = self.lower
        rest = [0.0] * (len(blocks) + 1)
        for b in range(len(blocks) - 1, -1, -1):
            rest[b] = rest[b + 1] + sum(lower[moves[i] % 3] for i in blocks[b])
        memo = self._memo
        vec = self.start
        key: tuple = ()
        lim = bound + self.open_s
        for b, blk in enumerate(blocks):
            key = key + (tuple(moves[i] for i in blk),)
            nxt = memo.get(key)
            if nxt is None:
                nxt = self.step(vec, key[-1])
                if len(memo) < self.memo_limit:
                    memo[key] = nxt
            vec = nxt
            if not vec or vec[0][0] + rest[b + 1] >= lim:
                return INF
        return vec[0][0] - self.open_s


class Timeout(Exception):
    """The cost-guided search ran out of time."""


def cost_search(pricer: QuickPricer, cube, bound: float, deadline: float, max_length: int,
                phase1_slack: int = 2, per_move: float | None = None, view: int = 0):
    """A two-phase-style depth-first search over face turns that prices every node with the robot.

    Each node carries the cost vector of its prefix (`QuickPricer.step`; a move of the face opposite
    to the previous one is priced as a commuting block, in either order). Children are visited
    cheapest first, and a node is cut when its cost + (the solver's lower bound on the moves still
    needed x the cheapest turn) reaches the best cost found (`bound` at the start, e.g. the best
    screened candidate's price). Phase 1 goes to the subgroup H = <U, D, R2, L2, F2, B2> in at most
    its exact distance + `phase1_slack` moves (phase-1 distance table); phase 2 (the phase-2 tables)
    finishes within `max_length` moves in all, not necessarily by a shortest phase-2 path. Returns
    the (priced cost, move indices) of each cheaper solution found, in order, when the search is
    complete or at `deadline` (a `time.perf_counter()` value).

    `view` 1 or 2 searches the cube turned by 120 or 240 degrees about the URF-DBL diagonal (as the
    solver's views do; other face turns, other phase-1 subgroup), pricing each move as the cube's own.
    """
    import time

    from rubikbot.solver import search as S
    from rubikbot.solver.tables import PHASE2_MOVES, load

    T = load()
    twist_move, flip_move, slice_move = T.twist_move, T.flip_move, T.slice_sorted_move
    corners_move, u_move, d_move = T.corners_move, T.u_edges_move, T.d_edges_move
    ud_move, ud_conj, ud_from4 = T.ud_edges_move, T.ud_edges_conj, T.ud_edges_from_edge4
    twist_conj, fs_class, slice_fs, fs_sym = T.twist_conj, T.flipslice_class_offset, T.slice_sorted_flipslice, \
        T.flipslice_sym
    c_class, c_sym = T.corner_class, T.corner_sym
    prun1, prun2, cornslice = T.phase1_prun, T.phase2_prun, T.cornslice_prun
    p2index = {m: i for i, m in enumerate(PHASE2_MOVES)}
    next_moves = S.NEXT_MOVES
    p2moves = tuple(tuple(m for m in ms if m in p2index) for ms in next_moves)
    quarter_rflb = S.PHASE1_LAST
    lower = min(pricer.lower) + pricer.open_s if per_move is None else per_move
    open_s = pricer.open_s
    clock = time.perf_counter
    step = pricer.step
    moves: list[int] = [0] * (max_length + 1)
    vecs: list = [None] * (max_length + 2)
    vecs[0] = pricer.start
    best = [bound + open_s]          # in vector units (the last turn's opening included)
    found: list = []
    counter = [0]

    def child_vec(depth: int, m: int) -> list:
        if depth and (moves[depth - 1] // 3) % 3 == (m // 3) % 3:
            return step(vecs[depth - 1], (own[moves[depth - 1]], own[m]))
        return step(vecs[depth], (own[m],))

    def tick() -> None:
        counter[0] += 1
        if counter[0] & 63 == 0 and clock() > deadline:
            raise Timeout

    def p1_dist(tw: int, fl: int, sl: int) -> int:
        fs = slice_fs[sl] + fl
        return prun1[fs_class[fs] + twist_conj[tw * 16 + fs_sym[fs]]]

    def p2_dist(c: int, ud: int, sl: int) -> int:
        a = cornslice[c * 24 + sl]
        b = prun2[c_class[c] * 40320 + ud_conj[ud * 16 + c_sym[c]]]
        return a if a > b else b

    def phase2(c: int, ud: int, sl: int, depth: int, last: int) -> None:
        tick()
        if c == 0 and ud == 0 and sl == 0:
            cost = vecs[depth][0][0]
            if cost < best[0]:
                best[0] = cost
                found.append((cost - open_s, tuple(own[x] for x in moves[:depth])))
            return
        left = max_length - depth - 1
        kids = []
        for m in p2moves[last]:
            c2 = corners_move[c * 18 + m]
            s2 = slice_move[sl * 18 + m]
            u2 = ud_move[ud * 10 + p2index[m]]
            h = p2_dist(c2, u2, s2)
            if h > left:
                continue
            moves[depth] = m
            vec = child_vec(depth, m)
            if not vec or vec[0][0] + h * lower >= best[0]:
                continue
            kids.append((vec[0][0] + h * lower, m, c2, u2, s2, vec))
        kids.sort(key=lambda k: k[0])
        for f, m, c2, u2, s2, vec in kids:
            if f >= best[0]:
                break
            moves[depth] = m
            vecs[depth + 1] = vec
            phase2(c2, u2, s2, depth + 1, m // 3)

    def phase1(tw: int, fl: int, sl: int, c: int, ue: int, de: int, depth: int, togo: int, last: int) -> None:
        tick()
        if togo == 0:
            if depth == 0 or moves[depth - 1] in quarter_rflb:
                ud = ud_from4[ue * 24 + de % 24]
                if p2_dist(c, ud, sl) <= max_length - depth:
                    phase2(c, ud, sl, depth, last)
            return
        kids = []
        for m in next_moves[last]:
            tw2 = twist_move[tw * 18 + m]
            fl2 = flip_move[fl * 18 + m]
            s2 = slice_move[sl * 18 + m]
            h = p1_dist(tw2, fl2, s2)
            if h > togo - 1 or (togo == 1 and m not in quarter_rflb):
                continue
            moves[depth] = m
            vec = child_vec(depth, m)
            if not vec or vec[0][0] + h * lower >= best[0]:
                continue
            kids.append((vec[0][0] + h * lower, m, tw2, fl2, s2, vec))
        kids.sort(key=lambda k: k[0])
        for f, m, tw2, fl2, s2, vec in kids:
            if f >= best[0]:
                break
            moves[depth] = m
            vecs[depth + 1] = vec
            phase1(tw2, fl2, s2, corners_move[c * 18 + m], u_move[ue * 18 + m], d_move[de * 18 + m],
                   depth + 1, togo - 1, m // 3)

    s_k, s_k_inv, back = S.ROTATIONS[view]
    seen_as = s_k.multiply(cube).multiply(s_k_inv)
    own = tuple(back)
    tw, fl, sl, c = S.start_coordinates(seen_as)
    ue, de = S.start_edge4(seen_as)
    dist1 = p1_dist(tw, fl, sl)
    try:
        for togo in range(dist1, min(max_length, dist1 + phase1_slack) + 1):
            phase1(tw, fl, sl, c, ue, de, 0, togo, S.NO_FACE)
    except Timeout:
        pass
    return found
