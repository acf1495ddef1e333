"""A lower bound on the execution time of any plan under the rules (docs/motion.md "Rules"), for every
planner (docs/joint.md, "What any planner can reach").

The bound holds for every plan the compiled table allows, not only for our planners:

1. Every turn needs a roll of the turner's wrist (roll_90_s for a quarter, roll_180_s for a half).
2. Between two turns of different faces with the same holder (it stays closed), the turner must open,
   retreat, move to another pre-grasp (reposition, or home and back), pre-touch, approach and close:
   at least ``gap_same`` seconds. (Its pads were on the old face; a holder grasp is never a turner
   grasp, so the holder cannot turn without opening.)
3. When the holder opens between two turns, the turner must first hold the cube alone at a
   sole-hold depth (a new grasp: another ``gap_same`` unless the turner depth may hold alone), and the
   next turn needs a closed turner again: at least ``gap_switch`` seconds.
4. A holder that stays closed can serve at most the faces `rules.can_hold_for_turn` allows for its
   grasp; `segment_counts` checks that this is at most two (never opposite) faces. So a run of
   turns under one holder (a *segment*) alternates between at most two faces.
5. Counting: the face-turn sequences of L turns, j segments and h half turns number exactly (face
   sequences with no face twice in a row, by segments: a DP) x C(L, h) 2^(L-h) (the powers); each
   solves exactly one state. The states whose best plan costs <= C are at most the sequences whose
   bound is <= C, so the smallest C reaching half of the 43,252,003,274,489,856,000 states bounds the
   median of the optimum over uniformly random states from below. (Runs of turns of one face are
   merged first; that never raises the bound.)

`benchmarks/joint_bounds.py` prints the bound against the planners' medians; tests/test_bounds.py
checks each piece (the gaps against the compiled table, the counting against enumeration, the model
against exact schedules).
"""

from __future__ import annotations

import bisect
import heapq
import math
import random

from rubikbot.motion import rules
from rubikbot.motion.compiler import K_APPROACH, K_OPEN, K_PRETOUCH, K_TURN
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.orientation import DIRECTIONS

N_STATES = 43_252_003_274_489_856_000
"""Reachable states of the cube."""
N_FACES = 6


def served_face_sets() -> set[frozenset[int]]:
    """The sets of world faces one holder grasp can hold for (rule 4)."""
    out = set()
    for g in GRASPS:
        s = frozenset(n for n in range(6) if rules.can_hold_for_turn(g, n))
        if s:
            out.add(s)
    return out


def gap_formulas(profile, pretouch: bool) -> dict[str, float]:
    d = profile.durations
    move = min(d.reposition_s, 2 * d.transit_s)
    regrasp = d.open_s + d.retreat_s + move + (d.pretouch_s if pretouch else 0.0) + d.approach_s + d.close_s
    turner_holds_alone = profile.rules.turner_depth in profile.rules.sole_hold_depths
    return {"gap_same_s": regrasp, "gap_switch_s": regrasp if turner_holds_alone else 2 * regrasp,
            "quarter_roll_s": min(d.roll(a) for a in profile.rules.turn_angles if abs(a) == 90),
            "half_roll_s": d.roll(180)}


def cheapest_next_turn(table, source: int, pretouch: bool, holder: int = -1, face: int = -1,
                       limit: float = math.inf) -> tuple[float, float]:
    """Cheapest time from `source` to a turn of a cube face other than `face`, roll excluded:
    (with `holder` never opening, with it opening on the way). Labels carry whether the holder opened;
    the cube face is tracked through reorients by the turn edges' moves."""
    extra = table.pretouch_s if pretouch else 0.0
    best = {(source, False): 0.0}
    heap = [(0.0, source, False)]
    found = {False: math.inf, True: math.inf}
    while heap:
        cost, state, opened = heapq.heappop(heap)
        if found[False] < math.inf and (found[True] < math.inf or holder < 0) or cost > limit:
            break
        if cost > best[(state, opened)]:
            continue
        for e in table.successors(state):
            if e.kind == K_PRETOUCH:
                continue
            if e.kind == K_TURN:
                if e.move // 3 != face:
                    found[opened] = min(found[opened], cost)
                continue
            c = cost + e.duration + (extra if e.kind == K_APPROACH else 0.0)
            op = opened or (e.kind == K_OPEN and e.gripper == holder)
            if c < best.get((e.target, op), math.inf) - 1e-9:
                best[(e.target, op)] = c
                heapq.heappush(heap, (c, e.target, op))
    return found[False], found[True]


def post_turn_samples(table, n: int, seed: int):
    """n random (state right after a turn, holder gripper, cube face turned) triples."""
    rng = random.Random(seed)
    out = []
    kinds = table.arrays["kind"]
    turn_edges = [e for e in range(table.n_edges) if kinds[e] == K_TURN]
    while len(out) < n:
        e = rng.choice(turn_edges)
        cfg = bisect.bisect_right(table.offsets, e) - 1       # the configuration edge e leaves
        state = rng.randrange(24) * table.n_configs + cfg
        edge = next(x for x in table.successors(state) if x.edge == e)
        out.append((edge.target, 1 - edge.gripper, edge.move // 3))
    return out


def segment_counts(max_len: int, served: set[frozenset[int]]) -> list[list[int]]:
    """A[L][j]: the face sequences of L turns (no face twice in a row) that need exactly j segments,
    a segment using at most two perpendicular faces (rules 4-5). Greedy cutting is optimal because a
    part of a segment is a segment, so a DP over (faces of the open segment, last face) counts them."""
    largest = max(len(s) for s in served)
    if largest > 2 or any(len(s) == 2 and sum(DIRECTIONS[d][0] + 2 * DIRECTIONS[d][1] + 4 * DIRECTIONS[d][2]
                                               for d in s) == 0 for s in served):
        raise SystemExit("a holder serves more than two faces or two opposite ones; the counting assumes not")
    opposite = lambda a, b: (a - b) % 6 == 3     # cube faces in URFDLB order
    # open segment: (first face, second face or -1), last face; value: {segments: count}
    layer = {((f, -1), f): {1: 1} for f in range(N_FACES)}
    a = [[0] * (max_len + 2) for _ in range(max_len + 1)]
    a[0][0] = 1
    for length in range(1, max_len + 1):
        for (seg, last), counts in layer.items():
            for j, c in counts.items():
                a[length][j] += c
        if length == max_len:
            break
        nxt: dict = {}
        for (seg, last), counts in layer.items():
            for f in range(N_FACES):
                if f == last:
                    continue
                if seg[1] == -1 and not opposite(seg[0], f):
                    key, extra = ((seg[0], f), f), 0
                elif f in seg:
                    key, extra = (seg, f), 0
                else:
                    key, extra = ((f, -1), f), 1
                slot = nxt.setdefault(key, {})
                for j, c in counts.items():
                    slot[j + extra] = slot.get(j + extra, 0) + c
        layer = nxt
    for length in range(1, max_len + 1):      # every face sequence is counted once
        assert sum(a[length]) == N_FACES * (N_FACES - 1) ** (length - 1)
    return a


def greedy_segments(faces) -> int:
    """The fewest segments a face sequence (cube faces as URFDLB indices) can be cut into."""
    n, seg = 0, ()
    for f in faces:
        if f in seg or (len(seg) == 1 and (seg[0] - f) % 6 != 3):
            seg = tuple(sorted(set(seg) | {f}))
            continue
        n, seg = n + 1, (f,)
    return n


def turns_cost(g: dict[str, float], first: float, faces, halves) -> float:
    """The model's lower bound for turning cube faces `faces` (URFDLB indices) in this order,
    `halves[i]` telling whether turn i is a half turn."""
    if not faces:
        return 0.0
    rolls = sum(g["half_roll_s"] if h else g["quarter_roll_s"] for h in halves)
    return (first + rolls + (len(faces) - 1) * g["gap_same_s"]
            + (greedy_segments(faces) - 1) * (g["gap_switch_s"] - g["gap_same_s"]))


def merged_turns(moves) -> list[tuple[int, int]]:
    """(cube face as URFDLB index, quarter turns 1..3) of a sequence of `Move`s with each run of turns
    of one face merged into one turn (dropped if they cancel), as the counting of rule 5 does."""
    out: list[tuple[int, int]] = []
    for m in moves:
        face = "URFDLB".index(m.face)
        if out and out[-1][0] == face:
            q = (out.pop()[1] + m.turns) % 4
            if q:
                out.append((face, q))
        else:
            out.append((face, m.turns))
    return out


def model_cost(g: dict[str, float], first: float, plan) -> float:
    """The bound's cost model for the turns a plan performs, in the order it performs them, runs of
    one face merged (two turns of one face in a row need no gap; one roll is cheaper than two)."""
    turns = merged_turns(a.move for a in plan.actions if a.kind == "turn")
    return turns_cost(g, first, [f for f, _ in turns], [q == 2 for _, q in turns])


def quantile_bounds(g: dict[str, float], first: float, served, quantiles=(0.1, 0.5, 0.9), max_len: int = 40):
    """The smallest plan costs C such that the sequences costing <= C can solve the given share of
    all states (rule 5). Also the (L, j) of the bound for the median."""
    a = segment_counts(max_len, served)
    rows = []
    for length in range(1, max_len + 1):
        for j in range(1, length + 1):
            if not a[length][j]:
                continue
            for h in range(length + 1):
                count = a[length][j] * math.comb(length, h) * 2 ** (length - h)
                cost = (first + (length - h) * g["quarter_roll_s"] + h * g["half_roll_s"]
                        + (length - 1) * g["gap_same_s"] + (j - 1) * (g["gap_switch_s"] - g["gap_same_s"]))
                rows.append((cost, count, length, j))
    rows.sort()
    out = {}
    total = 0
    it = iter(rows)
    for q in sorted(quantiles):
        need = q * N_STATES
        while total < need:
            cost, count, length, j = next(it)
            total += count
            out[q] = (cost, length, j)
    return out
