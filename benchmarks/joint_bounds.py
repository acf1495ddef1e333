"""Benchmark: a lower bound on what ANY planner can reach under the rules, against the planners' medians.

    python benchmarks/joint_bounds.py [--states 100] [--seed 0] [--robot FILE] [--no-pretouch]
                                      [--check 6] [--joint] [--json]

Why: issue 4 asks for joint <= 0.5 x fsm and <= 0.85 x sequential-optimal (medians). This script
bounds the best possible median from below, so the targets can be judged, not only measured.

The bound (valid for every plan the compiled table allows, not only for our planners):

1. Every turn needs a roll of the turner's wrist (roll_90_s for a quarter, roll_180_s for a half).
2. Between two turns of different faces with the same holder (it stays closed), the turner must open,
   retreat, move to another pre-grasp (reposition, or home and back), pre-touch, approach and close:
   at least ``gap_same`` seconds. (Its pads were on the old face; a holder grasp is never a turner
   grasp, so the holder cannot turn without opening.)
3. When the holder opens between two turns, the turner must first hold the cube alone at a
   sole-hold depth (a new grasp: another ``gap_same`` unless the turner depth may hold alone), and the
   next turn needs a closed turner again: at least ``gap_switch`` seconds.
4. A holder that stays closed can serve at most the faces `rules.can_hold_for_turn` allows for its
   grasp; the script checks that this is at most two (never opposite) faces. So a run of turns under
   one holder (a *segment*) alternates between at most two faces.
5. Counting: the number of reduced face-turn sequences of L turns, j segments and h half turns is at
   exactly (face sequences with no face twice in a row, counted by a DP) x C(L,h) 2^(L-h) powers;
   each one solves at most one state. The states whose best plan costs <= C are at most the number of sequences whose cost bound
   is <= C, so the smallest C that reaches half the 43,252,003,274,489,856,000 states bounds the
   median of the optimum over uniform random states from below. (Turn runs on one face are merged
   first; that never raises the bound.)

The gaps come from the profile's durations (general over profiles) and are checked on the compiled
table by a Dijkstra from `--check` post-turn states (the cheapest gap found must equal the formula).
The same run plans `--states` random states with fsm and sequential-optimal (and, with --joint, the
joint planner) and prints the bound as a share of their medians.
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import random
import statistics
import sys
import time

from rubikbot.cube import Cube
from rubikbot.motion import planners, rules
from rubikbot.motion.compiler import K_APPROACH, K_OPEN, K_PRETOUCH, K_TURN
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.model import load_model
from rubikbot.motion.orientation import DIRECTIONS
from rubikbot.motion.validate import validate

N_STATES = 43_252_003_274_489_856_000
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
        cfg = next(c for c in range(table.n_configs) if table.offsets[c] <= e < table.offsets[c + 1])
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


def model_cost(g: dict[str, float], first: float, plan) -> float:
    """The bound's cost model for the turns a plan performs, in the order it performs them."""
    turns = [a for a in plan.actions if a.kind == "turn"]
    if not turns:
        return 0.0
    faces = ["URFDLB".index(a.face) for a in turns]
    rolls = sum(g["half_roll_s"] if abs(a.angle) == 180 else g["quarter_roll_s"] for a in turns)
    segs = greedy_segments(faces)
    return first + rolls + (len(turns) - 1) * g["gap_same_s"] + (segs - 1) * (g["gap_switch_s"] - g["gap_same_s"])


def median_bound(g: dict[str, float], first: float, served, quantiles=(0.1, 0.5, 0.9), max_len: int = 40):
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=100, help="random states planned (0: the bound only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", default=None, help="robot profile (default: PR2)")
    ap.add_argument("--no-pretouch", action="store_true")
    ap.add_argument("--check", type=int, default=6, help="post-turn states the gaps are checked from")
    ap.add_argument("--joint", action="store_true", help="plan with the joint planner too (2 s each)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    pretouch = not args.no_pretouch
    model = load_model(args.robot)
    table = model.table
    served = served_face_sets()
    g = gap_formulas(model.profile, pretouch)
    first = cheapest_next_turn(table, table.start_state, pretouch)[0]

    t0 = time.perf_counter()
    checks = []
    for state, holder, face in post_turn_samples(table, args.check, args.seed):
        same, switch = cheapest_next_turn(table, state, pretouch, holder, face, g["gap_switch_s"] + 1.0)
        checks.append((same, switch))
        if same < g["gap_same_s"] - 1e-9 or switch < g["gap_switch_s"] - 1e-9:
            sys.exit(f"gap check failed from {table.describe(state)}: found {same:.2f} / {switch:.2f} s, "
                     f"formula {g['gap_same_s']:.2f} / {g['gap_switch_s']:.2f} s")
    check_s = time.perf_counter() - t0
    tight_same = any(abs(s - g["gap_same_s"]) < 1e-9 for s, _ in checks)
    tight_switch = any(abs(w - g["gap_switch_s"]) < 1e-9 for _, w in checks)
    bound = median_bound(g, first, served)

    names = ["fsm", "sequential-optimal"] + (["joint"] if args.joint else [])
    times = {n: [] for n in names}
    excess = {n: [] for n in names}
    if args.states:
        planners.get("sequential-optimal")(model, Cube.random(10 ** 6), pretouch=pretouch)   # warm tables
    for i in range(args.states):
        cube = Cube.random(args.seed + i)
        for n in names:
            p = planners.get(n)(model, cube, pretouch=pretouch)
            validate(p, model, cube)
            t = p.summary.estimated_time_s
            lower = model_cost(g, first, p)
            if lower > t + 1e-6:
                sys.exit(f"the cost model exceeds a real {n} plan of state {args.seed + i}: {lower:.2f} > {t:.2f} s")
            times[n].append(t)
            excess[n].append(t - lower)
    med = {n: statistics.median(v) for n, v in times.items() if v}

    result = {
        "robot": model.name, "pretouch": pretouch, "states": args.states,
        "faces_per_holder_max": max(len(s) for s in served),
        "holder_face_pairs": sum(1 for s in served if len(s) == 2),
        "first_turn_s": round(first, 3), **{k: round(v, 3) for k, v in g.items()},
        "gap_check": {"sources": len(checks), "same_min_s": round(min(s for s, _ in checks), 3),
                      "switch_min_s": round(min(w for _, w in checks), 3),
                      "formula_attained": {"same": tight_same, "switch": tight_switch},
                      "seconds": round(check_s, 1)},
        "bound_s": {f"q{int(q * 100)}": {"cost_s": round(c, 1), "turns": length, "segments": j}
                    for q, (c, length, j) in bound.items()},
        "medians_s": {n: round(v, 1) for n, v in med.items()},
        "plan_over_model_median_s": {n: round(statistics.median(v), 1) for n, v in excess.items() if v},
    }
    b50 = bound[0.5][0]
    if med:
        result["bound_over_median"] = {n: round(b50 / v, 3) for n, v in med.items()}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"robot {model.name}, pre-touch {'on' if pretouch else 'off'}")
    print(f"holder grasps serve at most {result['faces_per_holder_max']} faces "
          f"({result['holder_face_pairs']} perpendicular pairs, never opposite faces)")
    print(f"first turn from the start state >= {first:.2f} s + roll; per turn roll {g['quarter_roll_s']:.2f} s "
          f"(quarter) / {g['half_roll_s']:.2f} s (half)")
    print(f"gap between turns >= {g['gap_same_s']:.2f} s with the same holder, {g['gap_switch_s']:.2f} s when "
          f"the holder opens; checked by Dijkstra from {len(checks)} post-turn states in {check_s:.1f} s: "
          f"cheapest found {result['gap_check']['same_min_s']:.2f} / {result['gap_check']['switch_min_s']:.2f} s")
    for q, (c, length, j) in bound.items():
        print(f"lower bound on the {int(q * 100)}th percentile of the optimum over random states: {c:.1f} s "
              f"(reached first by {length} turns in {j} segments)")
    for n, v in med.items():
        print(f"{n:20s} median {v:7.1f} s over {args.states} states; bound / median = {b50 / v:.3f}; "
              f"its plans cost {statistics.median(excess[n]):.1f} s (median) above the model of their own turns")
    if "fsm" in med and "sequential-optimal" in med:
        print(f"so any planner's median is >= {b50 / med['fsm']:.3f} x fsm (target 0.5) and "
              f">= {b50 / med['sequential-optimal']:.3f} x sequential-optimal (target 0.85)")


if __name__ == "__main__":
    main()
