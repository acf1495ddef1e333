"""Joint and sequential-optimal planners: exactness against references over the raw table (a
brute-force Dijkstra for 1-2 moves, an exhaustive trie pricing for scrambles of up to 6 moves),
validity, never worse than sequential-optimal, and the CLI (--joint, --compare, JSON)."""

from __future__ import annotations

import heapq
import itertools
import json
import os
import random
from functools import lru_cache

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import example, given, settings
from hypothesis import strategies as st

from raw_reference import RawReference
from rubikbot.cli import main
from rubikbot.cube import Cube, Move, format_moves, parse_moves
from rubikbot.motion import planners
from rubikbot.motion.compiler import K_APPROACH, K_PRETOUCH, K_TURN
from rubikbot.motion.model import load_model
from rubikbot.motion.planners.sequential import macro_planner
from rubikbot.motion.validate import validate


@pytest.fixture(scope="module")
def model():
    return load_model()


def brute_force(table, cube: Cube, max_turns: int, pretouch: bool = True) -> float:
    """Reference: Dijkstra over (cube state, turns used, raw robot state) on the raw table — every
    face-turn sequence of at most `max_turns` turns and every motion schedule of it. Independent of
    the planners' compressed views. Minutes beyond two turns: the cross-check of `RawReference`."""
    extra = table.pretouch_s if pretouch else 0.0
    start = (cube.facelets, 0, table.start_state)
    best = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        cost, node = heapq.heappop(heap)
        if cost > best[node]:
            continue
        facelets, used, state = node
        if Cube.from_facelets(facelets).is_solved():
            return cost
        for e in table.successors(state):
            if e.kind == K_PRETOUCH:
                continue
            c = cost + e.duration + (extra if e.kind == K_APPROACH else 0.0)
            if e.kind == K_TURN:
                if used == max_turns:
                    continue
                nxt = (Cube.from_facelets(facelets).apply([Move.from_index(e.move)]).facelets, used + 1, e.target)
            else:
                nxt = (facelets, used, e.target)
            if c < best.get(nxt, float("inf")) - 1e-9:
                best[nxt] = c
                heapq.heappush(heap, (c, nxt))
    raise AssertionError("no plan")


# -- the exhaustive reference for short scrambles ----------------------------------------------------
#
# Two independent steps, neither using the planners' compressed views (macro, schedule, costsearch)
# nor the solver: (1) every face-turn sequence of at most B moves that solves the cube, from the cube
# model alone; (2) the exact cheapest execution of each, over the raw compiled table, all at once on
# the trie of the sequences.


@lru_cache(maxsize=None)
def near_solved(depth: int) -> dict[Cube, int]:
    """The distance to solved of every cube state at most `depth` face turns from it (a BFS)."""
    dist = {Cube.solved(): 0}
    layer = [Cube.solved()]
    for d in range(1, depth + 1):
        nxt = []
        for state in layer:
            for m in range(18):
                s2 = state.apply_indices((m,))
                if s2 not in dist:
                    dist[s2] = d
                    nxt.append(s2)
        layer = nxt
    return dist


def solving_sequences(cube: Cube, bound: int) -> list[tuple[int, ...]]:
    """Every sequence of at most `bound` face turns (move indices) that solves `cube`, no two
    consecutive turns of one face; both orders of two commuting opposite-face turns are different
    sequences, and so are same-axis detours such as ``R L R'`` for ``L``. A depth-first search from
    the cube, cut where the exact distance of the states near solved (`near_solved`, meet in the
    middle) says the moves left cannot reach solved."""
    h = max(1, bound // 2)
    near = near_solved(h)
    found: list[tuple[int, ...]] = []
    seq: list[int] = []

    def reachable(state: Cube, left: int) -> bool:
        d = near.get(state)
        return d <= left if d is not None else left > h

    def dfs(state: Cube, last_face: int) -> None:
        if state.is_solved():
            found.append(tuple(seq))
        left = bound - len(seq) - 1
        if left < 0:
            return
        for m in range(18):
            if m // 3 == last_face:
                continue
            s2 = state.apply_indices((m,))
            if reachable(s2, left):
                seq.append(m)
                dfs(s2, m // 3)
                seq.pop()

    if reachable(cube, bound):
        dfs(cube, -1)
    return found


@pytest.fixture(scope="module")
def reference(model):
    return RawReference(model.table)


_OPTIMA: dict = {}


def exhaustive_optimum(reference, cube: Cube, slack: int) -> tuple[int, int, float, tuple[int, ...]]:
    """(d = the cube's shortest solution length, B = d + slack, the optimum over every solution of at
    most B moves and every schedule of each, a sequence achieving it); memoised per test module."""
    key = (cube, slack)
    if key not in _OPTIMA:
        d = next(n for n in itertools.count() if solving_sequences(cube, n))
        seqs = solving_sequences(cube, d + slack)
        cost, seq = reference.optimum(seqs)
        _OPTIMA[key] = (d, d + slack, cost, seq)
    return _OPTIMA[key]


SLOW = pytest.mark.skipif(not os.environ.get("RUBIKBOT_SLOW"), reason="minutes; RUBIKBOT_SLOW=1")


@pytest.mark.parametrize("scramble", ["R", "U2", "R L", pytest.param("R U", marks=SLOW),
                                      pytest.param("F' B2", marks=SLOW)])
def test_joint_and_reference_equal_brute_force(model, reference, scramble):
    cube = Cube.from_scramble(scramble)
    n = len(parse_moves(scramble))
    expected = brute_force(model.table, cube, n)
    assert reference.optimum(solving_sequences(cube, n))[0] == pytest.approx(expected, abs=1e-6)
    result = planners.get("joint")(model, cube, scramble=scramble)
    validate(result, model, cube)
    assert result.summary.estimated_time_s == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("scramble, bound", [("R L", 4), ("U2 F'", 4), ("F R' U", 3), ("", 2)])
def test_solving_sequences_are_all_the_solutions(scramble, bound):
    """Against plain enumeration of every sequence of at most `bound` turns (no face twice in a row)."""
    cube = Cube.from_scramble(scramble)
    every = []
    for n in range(bound + 1):
        for seq in itertools.product(range(18), repeat=n):
            if all(a // 3 != b // 3 for a, b in zip(seq, seq[1:])) and cube.apply_indices(seq).is_solved():
                every.append(seq)
    found = solving_sequences(cube, bound)
    assert sorted(found) == sorted(every) and len(set(found)) == len(found)
    assert every  # each case has solutions


def test_reference_prices_single_sequences_like_the_exact_scheduler(model, reference):
    """A one-sequence trie costs what the exact schedule of that fixed sequence costs (no commuting)."""
    mp = macro_planner(model)
    for text in ("R U F'", "L2 B D'", "U D"):
        moves = tuple(m.index for m in parse_moves(text))
        assert reference.optimum([moves]) == (pytest.approx(mp.schedule(moves).cost, abs=1e-6), moves)
    assert reference.optimum([]) == (np.inf, None)


def _random_scramble(rng: random.Random, n: int) -> str:
    moves: list[int] = []
    while len(moves) < n:
        m = rng.randrange(18)
        if not moves or moves[-1] // 3 != m // 3:
            moves.append(m)
    return format_moves(Move.from_index(m) for m in moves)


_RNG = random.Random(4)
RANDOM_SHORT = [_random_scramble(_RNG, n) for n in (3, 4, 5, 5, 6, 6)]
EXHAUSTIVE = [
    ("R L U2 D", 0),            # two opposite-face pairs, each in either order, and a half turn
    ("U D' R2 L F B'", 0),      # three opposite pairs: 8 orders of one solution
    ("F B2 R' L2 U D", 0),
    ("U2 D2 R2 L2", 0),         # half turns only, symmetric: two axis orders that cost 70.4 s and 61.9 s
    ("L2 R B2 F2 L", 0),        # the beam prices the cheapest solution (84.4 s) at the first one's 88.2 s
    ("R U F' D2 L B2", 0),
    ("L", 2),                   # faces the start holder cannot serve (L: 17.1 s, R: 8.6 s), with the
    ("B' U2 F", 2),             # longer solutions too
    ("D' L", 2),
    ("R L", 2),
    ("U' D' R'", 2),
    *((s, 0) for s in RANDOM_SHORT),
    pytest.param("R2 L2 U2 D2 F2 B2", 0, marks=SLOW),   # 48 solutions, the solver writes 1 of 6 axis orders
    pytest.param("R L U2 D", 2, marks=SLOW),
    pytest.param("U D' R2 L F B'", 1, marks=SLOW),
    pytest.param("F' U2 R' L2", 2, marks=SLOW),
    *(pytest.param(s, 1, marks=SLOW) for s in RANDOM_SHORT[2:]),
]


@pytest.mark.parametrize("scramble, slack", EXHAUSTIVE)
def test_joint_reaches_the_exhaustive_optimum(model, reference, scramble, slack):
    """Issue 4's exhaustive check: the joint planner's cost equals the optimum over ALL solutions of
    at most B = d + slack moves (d: the shortest solution length) and all their schedules.

    Both sides search the same set of sequences: called with max_length=d and slack, the planner's
    candidates (the solver's first solution within d moves, its shorter ones, and its alternatives up
    to min(max_length + slack, shortest + slack) = B) are all among the reference's sequences, which
    also holds every order of commuting opposite-face pairs (the planner's commute=True) and every
    sequence the solver never writes (same-axis detours), so the planner can only match or exceed
    it; equality says it found the optimum. The generous time budget is no test-only branch: the
    searches for these scrambles end long before it (they are complete within the bound), it just
    leaves the exact pricing of every candidate room on a loaded machine."""
    cube = Cube.from_scramble(scramble)
    d, bound, cost, best = exhaustive_optimum(reference, cube, slack)
    result = planners.get("joint")(model, cube, scramble=scramble, max_length=d, slack=slack, time_budget=10.0)
    validate(result, model, cube)
    assert len(result.turns) <= bound and cube.apply(result.turns).is_solved()
    assert result.summary.estimated_time_s == pytest.approx(cost, abs=1e-6), \
        f"joint {' '.join(result.turns)} vs optimum {format_moves(Move.from_index(m) for m in best)}"


@pytest.mark.parametrize("scramble", ["L2 R B2 F2 L", "U2 D2 R2 L2", RANDOM_SHORT[-1]])
def test_joint_with_defaults_not_worse_than_the_shortest_solutions_optimum(model, reference, scramble):
    """With its defaults (max_length 20, slack 2, the 2 s budget) the planner also weighs longer
    solutions; it must still be at least as fast as the exhaustive optimum over the shortest ones."""
    cube = Cube.from_scramble(scramble)
    _, _, cost, _ = exhaustive_optimum(reference, cube, 0)
    result = planners.get("joint")(model, cube, scramble=scramble)
    validate(result, model, cube)
    assert result.summary.estimated_time_s <= cost + 1e-6


def reference_schedule(graph, moves, *, commute: bool = False):
    """Reference for the library's programme (`MacroPlanner`): an A* over (progress in the sequence,
    node) on the compressed graph of `schedule.py` — free nodes and raw two-hand states — with the
    cheapest possible turn per remaining move as its admissible bound. Two turns in a row (a commuted
    block's same-face neighbours) are two turn edges from a two-hand state, with no open between."""
    from rubikbot.motion.compiler import AWAY, CLOSED, K_OPEN, K_REORIENT, status, status_grasp
    from rubikbot.motion.schedule import (AWAY_CLS, N_FREE, OPENED, Blocks, Close, GoHome, Open, Progress,
                                          Reorient, Schedule, Turn, free_id, free_split, move_indices)

    t = graph.table
    nc = t.n_configs
    mv = move_indices(moves)
    prog = Progress.of(Blocks.of(mv, commute), graph.lower)
    nxt, rest = prog.nxt, prog.rest
    goal = len(nxt)
    start = t.start_state
    base = N_FREE + t.n_states
    k0 = graph.free_of(start)
    g = {k0: 0.0}
    back = {}
    heap = [(rest[0], 0.0, k0)]
    turn_edges = {}

    def relax(key, cost, p, frm, step):
        if cost < g.get(key, float("inf")) - 1e-9:
            g[key] = cost
            back[key] = (frm, step)
            heapq.heappush(heap, (cost + rest[p], cost, key))

    while heap:
        _, cost, key = heapq.heappop(heap)
        if cost > g[key]:
            continue
        p, node = divmod(key, base)
        if p == goal:
            path = []
            while key != k0:
                key, step = back[key]
                path.append(step)
            return Schedule(graph, start, tuple(reversed(path)), cost, mv)
        pk = p * base
        if node < N_FREE:
            o, yarm, gy, cls = free_split(node)
            c1 = cost + graph.pre[cls] + graph.tail
            for g2, cfg in graph.close_targets(yarm, gy):
                relax(pk + N_FREE + o * nc + cfg, c1, p, key, Close(1 - yarm, g2))
            if cls == OPENED:
                relax(key + 1, cost + graph.away_s, p, key, GoHome(1 - yarm))
            else:
                ys = status(CLOSED, gy)
                raw = t.state(o, *((ys, AWAY) if yarm == 0 else (AWAY, ys)))
                for e in t.successors(raw):
                    if e.kind == K_REORIENT:
                        o2, sl, sr = t.split(e.target)
                        relax(pk + free_id(o2, yarm, status_grasp(sr if yarm else sl), AWAY_CLS),
                              cost + e.duration, p, key, Reorient(e.edge))
        else:
            state = node - N_FREE
            if state not in turn_edges:
                turn_edges[state] = [e for e in t.successors(state) if e.kind == K_TURN]
            for e in turn_edges[state]:
                for m, p2 in nxt[p]:
                    if e.move == m:
                        relax(p2 * base + N_FREE + e.target, cost + e.duration, p2, key, Turn(e.edge))
            o, sl, sr = t.split(state)
            for e in t.successors(state):
                if e.kind == K_OPEN:
                    other = sr if e.gripper == 0 else sl
                    relax(pk + free_id(o, 1 - e.gripper, status_grasp(other), OPENED), cost + graph.open_s, p,
                          key, Open(e.gripper))
    raise AssertionError("no schedule")


@pytest.mark.parametrize("text", ["R U F' D2 L", "U D' R2 L F B'", "F R2 B' U", "L2 R L R' D B'", "D2 R2 L' R'"])
def test_macro_dp_matches_the_reference_search(model, text):
    """The programme equals the A* reference, with and without re-ordering, and the steps it returns
    replay to exactly its cost; `L2 R L R' D B'` re-ordered puts two L turns side by side (the
    programme once charged a reposition there that the replay did not contain: 87.8 s for 85.9 s,
    where turning twice without opening costs 79.3 s)."""
    mp = macro_planner(model)
    moves = [m.index for m in parse_moves(text)]
    for commute in (False, True):
        ref = reference_schedule(mp.graph, moves, commute=commute)
        assert ref.replayed_cost() == pytest.approx(ref.cost, abs=1e-6)
        b = mp.schedule(moves, commute=commute)
        assert b.cost == pytest.approx(ref.cost, abs=1e-6)
        assert b.replayed_cost() == pytest.approx(b.cost, abs=1e-6)
        assert sorted(b.turns) == sorted(moves)
    if text == "L2 R L R' D B'":
        assert mp.schedule(moves, commute=True).cost == pytest.approx(79.3, abs=1e-6)


def test_schedule_turns_are_moves(model):
    mp = macro_planner(model)
    assert mp.schedule([m.index for m in parse_moves("R U F")]).turns == (3, 0, 6)


@pytest.mark.parametrize("seed, processes", [(0, 1), (1, 1), (2, 2), (3, 2)])
def test_plans_valid_and_joint_not_worse(model, seed, processes):
    """Every plan validates and joint is never slower than sequential-optimal, with the solver's
    alternatives searched in this process alone or with a forked helper (the default on 2 cores)."""
    cube = Cube.random(1000 + seed)
    seq = planners.get("sequential-optimal")(model, cube)
    validate(seq, model, cube)
    import psutil

    before = {p.pid for p in psutil.Process().children(recursive=True)}
    joint = planners.get("joint")(model, cube, seq.turns, time_budget=1.0,   # the same first solution
                                  processes=processes)
    validate(joint, model, cube)
    assert joint.stats["candidates"] > 1
    assert {p.pid for p in psutil.Process().children(recursive=True)} <= before   # the helper is gone
    assert joint.summary.estimated_time_s <= seq.summary.estimated_time_s + 1e-6
    fsm = planners.get("fsm")(model, cube, seq.turns)
    assert seq.summary.estimated_time_s <= fsm.summary.estimated_time_s


def test_sequential_keeps_the_given_turns(model):
    cube = Cube.from_scramble("R U2 F")
    p = planners.get("sequential-optimal")(model, cube, "F' U2 R'")
    assert p.turns == ("F'", "U2", "R'")
    validate(p, model, cube)


def test_cli_compare_json():
    r = CliRunner().invoke(main, ["plan", "R U", "--compare", "--time-budget", "0.5", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    names = [row["planner"] for row in doc["planners"]]
    assert names == ["fsm", "sequential-optimal", "joint"]
    t = {row["planner"]: row["estimated_time_s"] for row in doc["planners"]}
    assert t["joint"] <= t["sequential-optimal"] <= t["fsm"]


def test_cli_joint_json_and_errors():
    runner = CliRunner()
    r = runner.invoke(main, ["plan", "R U", "--joint", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["planner"] == "joint" and "planner_stats" in doc
    r = runner.invoke(main, ["plan", "R U", "--joint", "--planner", "sequential-optimal"])
    assert r.exit_code == 2 and "contradicts" in r.output
    r = runner.invoke(main, ["plan", "R U", "--joint", "--time-budget", "0"])
    assert r.exit_code == 2
    r = runner.invoke(main, ["plan", "R U", "--compare"])
    assert r.exit_code == 0 and "sequential" in r.output


def test_cli_processes():
    """`--processes 1|2` reaches the joint planner; other counts, or a planner that takes none, are
    one-line errors (exit 2)."""
    runner = CliRunner()
    for n in ("1", "2"):
        r = runner.invoke(main, ["plan", "R U F", "--joint", "--processes", n, "--time-budget", "0.3", "--json"])
        assert r.exit_code == 0, r.output
        assert json.loads(r.stdout)["planner"] == "joint"
    for bad in ("0", "3", "x"):
        r = runner.invoke(main, ["plan", "R U", "--joint", "--processes", bad])
        assert r.exit_code == 2 and "--processes" in r.output and "Traceback" not in r.output
    r = runner.invoke(main, ["plan", "R U", "--planner", "fsm", "--processes", "2"])
    assert r.exit_code == 2 and "--processes does not apply to planner fsm" in r.output
    with pytest.raises(ValueError, match="processes must be 1 or 2"):
        planners.get("joint")(load_model(), Cube.from_scramble("R U"), processes=3)


def test_macro_tables_cached_on_disk(model, tmp_path, monkeypatch):
    """The class tables are built once, saved under a key of the robot model, and loaded (not rebuilt)
    by a fresh planner; the loaded tables give the same schedules as the built ones."""
    from rubikbot import cache
    from rubikbot.motion.macro import MacroPlanner

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    moves = [m.index for m in parse_moves("R U F' D2 L B2 U' R2 F")]
    built = MacroPlanner(model.table)
    a = built.schedule(moves, commute=True)
    files = [p.name for p in cache.entries() if p.name.startswith("macro-")]   # (alone, the motion table too)
    assert len(files) == 1 and files[0].startswith("macro-pr2-pt-") and built.cache_version() in files[0]

    def no_build(self):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(MacroPlanner, "_build_arrays", no_build)
    loaded = MacroPlanner(model.table)
    b = loaded.schedule(moves, commute=True)
    assert b.cost == pytest.approx(a.cost, abs=1e-9)
    assert [e.edge for e in b.edges()[0]] == [e.edge for e in a.edges()[0]]
    start = built.start_class()
    for c in [start] + [ex.cls for ex in built.exits(start)][:5]:
        assert loaded.entries(c) == built.entries(c)
        assert loaded.entries(c, 2) == {key: lst[:2] for key, lst in built.entries(c).items()}
        assert loaded.turn_costs(c, 2) == {key: [(e.cost, e.rotation, e.cls) for e in lst[:2]]
                                           for key, lst in built.entries(c).items()}
    # another key (no pre-touch) is a different entry
    assert MacroPlanner(model.table, pretouch=False).cache_version() != built.cache_version()


@pytest.mark.parametrize("text", ["R U F'", "U D' R2", "F R2 B' U L", "R L U2 D"])
def test_quick_pricer_bounds_and_unlimited_beam_is_exact(model, text):
    from rubikbot.motion.costsearch import QuickPricer

    mp = macro_planner(model)
    moves = [m.index for m in parse_moves(text)]
    exact = mp.cost(moves, commute=True)[0]
    wide = QuickPricer(mp, beam=10 ** 6, fan=10 ** 6).price(moves)
    assert wide == pytest.approx(exact, abs=1e-6)
    narrow = QuickPricer(mp, beam=2, fan=2)
    assert narrow.price(moves) >= exact - 1e-9
    assert narrow.price(moves, bound=exact - 1.0) == float("inf") or narrow.price(moves) < exact - 1.0


@pytest.mark.parametrize("scramble", ["R U F", "U D R L2 F B'"])
def test_cost_search_finds_priced_solutions(model, scramble):
    from rubikbot.limits import Budget
    from rubikbot.motion.costsearch import QuickPricer, cost_search

    cube = Cube.from_scramble(scramble)
    quick = QuickPricer(macro_planner(model), beam=8, fan=8)
    for view in (0, 1, 2):
        found = cost_search(quick, cube, float("inf"), Budget(5.0), 8, view=view)
        assert found, view
        costs = [c for c, _ in found]
        assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)
        for cost, moves in found:
            assert cube.apply([Move.from_index(m) for m in moves]).is_solved()
            assert quick.price(moves) == pytest.approx(cost, abs=1e-6)
        assert len(found[-1][1]) <= len(parse_moves(scramble)) + 2


def test_joint_with_cost_guided_search_valid(model):
    """Never slower than sequential-optimal on the same first solution (given as `turns`: the
    solver's 0.1 s improvement window is timed, so on a loaded machine two `solve` calls may return
    different first solutions)."""
    cube = Cube.random(2024)
    seq = planners.get("sequential-optimal")(model, cube)
    joint = planners.get("joint")(model, cube, seq.turns, time_budget=1.0, cost_search_share=0.3)
    validate(joint, model, cube)
    assert joint.summary.estimated_time_s <= seq.summary.estimated_time_s + 1e-6


@pytest.mark.parametrize("text", ["D2 R2 L' R'", "U2 D U'", "F B2 F2"])
def test_same_face_turns_brought_together_by_commuting_replay(model, text):
    """A commuted block can put two turns of one face side by side; the planners still replay and
    validate (the gripper re-closes on the pose it just opened)."""
    for name in ("joint", "sequential-optimal"):
        p = planners.get(name)(model, None, text)
        validate(p, model, Cube.from_scramble(" ".join(str(m.inverse()) for m in reversed(parse_moves(text)))))
        assert Cube.solved().apply(p.turns) == Cube.solved().apply(text)


def test_joint_prices_the_symmetric_images_of_a_symmetric_cube(model):
    """The solver returns one of a symmetric cube's equivalent solutions; the robot is not symmetric,
    so the joint planner must also price their images: on the cube-in-a-cube pattern (six
    symmetries) it is at least as fast as the exact schedule of every image of the first solution
    (without the images it gave 229.6 s; the best image costs 221.1 s)."""
    from rubikbot.solver import solve
    from rubikbot.solver.search import symmetry_move_maps

    cube = Cube.from_scramble("F L F U' R U F2 L2 U' L' B D' B' L2 U")
    maps = symmetry_move_maps(cube)
    assert len(maps) == 6
    first = [m.index for m in parse_moves(solve(cube).moves)]
    mp = macro_planner(model)
    best_image = min(mp.schedule(tuple(g[m] for m in first), commute=True).cost for g in maps)
    result = planners.get("joint")(model, cube, time_budget=2.0)
    validate(result, model, cube)
    assert result.summary.estimated_time_s <= best_image + 1e-6


# -- exact pricing, for all sequences -----------------------------------------------------------------

def check_exact_pricing(model, moves, commute: bool, pretouch: bool) -> None:
    """The programme's cost is the cost of the steps it returns replayed on the table (and of the plan
    made of them). Re-ordered, as the joint planner does with a sequence and no cube: its
    `joint_cost_s` (the programme's cost) is its plan's `estimated_time_s` (the replay's)."""
    from rubikbot.motion.planners.sequential import plan_of

    if commute:
        joint = planners.get("joint")(model, None, list(moves), pretouch=pretouch)
        assert joint.stats["joint_cost_s"] == pytest.approx(joint.summary.estimated_time_s, abs=0.01)
        assert sorted(m.index for m in parse_moves(joint.turns)) == sorted(moves)
        return
    sched = macro_planner(model, pretouch).schedule(moves)
    assert sched.replayed_cost() == pytest.approx(sched.cost, abs=0.01), format_moves(map(Move.from_index, moves))
    assert sched.turns == tuple(moves)
    p = plan_of("check", model, sched, None, None, pretouch)
    assert p.summary.estimated_time_s == pytest.approx(sched.cost, abs=0.01)


SEQUENCES = st.lists(st.integers(0, 17), min_size=1, max_size=12)


@settings(max_examples=1500, deadline=None, derandomize=True)
@given(moves=SEQUENCES, commute=st.booleans(), pretouch=st.booleans())
def test_exact_pricing_on_a_small_robot(small_model, moves, commute, pretouch):
    """Random sequences of 1-12 turns (turns of one face in a row included: `R R2`, and the ones a
    commuted block brings together), with and without re-ordering and pre-touch."""
    check_exact_pricing(small_model, moves, commute, pretouch)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(moves=SEQUENCES, commute=st.booleans(), pretouch=st.booleans())
@example(moves=[13, 3, 12, 5, 9, 17], commute=True, pretouch=True)     # L2 R L R' D B': 79.3 s, was 87.8
@example(moves=[10, 4, 14, 5], commute=True, pretouch=False)           # D2 R2 L' R'
@example(moves=[16, 15, 17, 0], commute=False, pretouch=True)          # B2 B B' U: a run of three
def test_exact_pricing_on_the_pr2(model, moves, commute, pretouch):
    check_exact_pricing(model, moves, commute, pretouch)


# -- planner options and long sequences ---------------------------------------------------------------

def test_planners_declare_their_options():
    assert "time_budget" in planners.options("joint")
    assert "time_budget" not in planners.options("fsm") | planners.options("sequential-optimal")
    with pytest.raises(planners.UnknownPlannerError):
        planners.options("nope")


def test_time_budget_only_for_planners_that_take_it():
    runner = CliRunner()
    r = runner.invoke(main, ["plan", "R U", "--planner", "fsm", "--time-budget", "3"])
    assert r.exit_code == 2 and "--time-budget does not apply to planner fsm" in r.output
    r = runner.invoke(main, ["simulate", "R U", "--planner", "sequential-optimal", "--time-budget", "3"])
    assert r.exit_code == 2 and "--time-budget does not apply to planner sequential-optimal" in r.output
    r = runner.invoke(main, ["plan", "R U", "--planner", "fsm", "--json"])       # the default is no error
    assert r.exit_code == 0, r.output
    assert "planner_stats" not in json.loads(r.stdout)


def test_long_sequences_report_progress_off_a_terminal_and_keep_the_budget():
    """200 protocol turns: a line on stderr per 10 % (CliRunner's stderr is no terminal); the joint
    planner with a tiny budget falls back to the beam after it and still makes a valid plan."""
    runner = CliRunner()
    r = runner.invoke(main, ["simulate", "--protocol", "1-200", "--planner", "sequential-optimal", "--json",
                             "--no-errors"])
    assert r.exit_code == 0, r.output
    lines = [x for x in r.stderr.splitlines() if x.startswith("planning sequential-optimal:")]
    assert [x.split(":")[1].split("%")[0].strip() for x in lines] == [str(10 * i) for i in range(1, 11)]
    r = runner.invoke(main, ["simulate", "--protocol", "1-400", "--planner", "joint", "--time-budget", "0.2",
                             "--json", "--no-errors"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["successes"] == 1 and doc["turns_planned"] == 400
