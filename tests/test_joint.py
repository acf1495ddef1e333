"""Joint and sequential-optimal planners: exactness against a brute force over the raw table,
validity, never worse than sequential-optimal, and the CLI (--joint, --compare, JSON)."""

from __future__ import annotations

import heapq
import json
import os

import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import Cube, Move, parse_moves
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
    the planners' compressed views."""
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


SLOW = pytest.mark.skipif(not os.environ.get("RUBIKBOT_SLOW"), reason="1.5-2 min each; RUBIKBOT_SLOW=1")


@pytest.mark.parametrize("scramble", ["R", "U2", "R L", pytest.param("R U", marks=SLOW),
                                      pytest.param("F' B2", marks=SLOW)])
def test_joint_equals_brute_force(model, scramble):
    cube = Cube.from_scramble(scramble)
    expected = brute_force(model.table, cube, len(parse_moves(scramble)))
    result = planners.get("joint")(model, cube, scramble=scramble)
    validate(result, model, cube)
    assert result.summary.estimated_time_s == pytest.approx(expected, abs=1e-6)


def test_macro_dp_matches_exact_compressed_search(model):
    from rubikbot.motion.schedule import Scheduler

    mp = macro_planner(model)
    sched = Scheduler(model.table)
    for text in ("R U F' D2 L", "U D' R2 L F B'", "F R2 B' U"):
        moves = [m.index for m in parse_moves(text)]
        for commute in (False, True):
            a = sched.search(moves, commute=commute).cost
            b = mp.schedule(moves, commute=commute)
            assert b.cost == pytest.approx(a, abs=1e-6)
            edges, _, performed = b.edges()
            assert sum(e.duration + (model.table.pretouch_s if e.kind == K_APPROACH else 0) for e in edges) \
                == pytest.approx(b.cost, abs=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_plans_valid_and_joint_not_worse(model, seed):
    cube = Cube.random(1000 + seed)
    seq = planners.get("sequential-optimal")(model, cube)
    validate(seq, model, cube)
    joint = planners.get("joint")(model, cube, time_budget=1.0)
    validate(joint, model, cube)
    assert joint.summary.estimated_time_s <= seq.summary.estimated_time_s + 1e-6
    fsm = planners.get("fsm")(model, cube)
    assert seq.summary.estimated_time_s <= fsm.summary.estimated_time_s


def test_sequential_keeps_the_given_turns(model):
    cube = Cube.from_scramble("R U2 F")
    p = planners.get("sequential-optimal")(model, cube, "F' U2 R'")
    assert p.turns == ("F'", "U2", "R'")
    validate(p, model, cube)


def test_cli_compare_json():
    r = CliRunner().invoke(main, ["plan", "R U", "--compare", "--time-budget", "0.5", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    names = [row["planner"] for row in doc["planners"]]
    assert names == ["fsm", "sequential-optimal", "joint"]
    t = {row["planner"]: row["estimated_time_s"] for row in doc["planners"]}
    assert t["joint"] <= t["sequential-optimal"] <= t["fsm"]


def test_cli_joint_json_and_errors():
    runner = CliRunner()
    r = runner.invoke(main, ["plan", "R U", "--joint", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc["planner"] == "joint" and "planner_stats" in doc
    r = runner.invoke(main, ["plan", "R U", "--joint", "--planner", "sequential-optimal"])
    assert r.exit_code == 2 and "contradicts" in r.output
    r = runner.invoke(main, ["plan", "R U", "--joint", "--time-budget", "0"])
    assert r.exit_code == 2
    r = runner.invoke(main, ["plan", "R U", "--compare"])
    assert r.exit_code == 0 and "sequential" in r.output


def test_macro_tables_cached_on_disk(model, tmp_path, monkeypatch):
    """The class tables are built once, saved under a key of the robot model, and loaded (not rebuilt)
    by a fresh planner; the loaded tables give the same schedules as the built ones."""
    from rubikbot import cache
    from rubikbot.motion.macro import MacroPlanner

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    moves = [m.index for m in parse_moves("R U F' D2 L B2 U' R2 F")]
    built = MacroPlanner(model.table)
    a = built.schedule(moves, commute=True)
    files = [p.name for p in cache.entries()]
    assert len(files) == 1 and files[0].startswith("macro-pr2-pt-") and built.cache_version() in files[0]

    def no_build(self):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(MacroPlanner, "_build_arrays", no_build)
    loaded = MacroPlanner(model.table)
    b = loaded.schedule(moves, commute=True)
    assert loaded._store is not None and b.cost == pytest.approx(a.cost, abs=1e-9)
    assert [e.edge for e in b.edges()[0]] == [e.edge for e in a.edges()[0]]
    for c in list(built._classes)[:5]:
        assert loaded._class(c).dist == built._classes[c].dist
        assert loaded._class(c).entries == built._classes[c].entries
        assert loaded._class(c).parent == built._classes[c].parent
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
    import time

    from rubikbot.motion.costsearch import QuickPricer, cost_search

    cube = Cube.from_scramble(scramble)
    quick = QuickPricer(macro_planner(model), beam=8, fan=8)
    for view in (0, 1, 2):
        found = cost_search(quick, cube, float("inf"), time.perf_counter() + 5.0, 8, view=view)
        assert found, view
        costs = [c for c, _ in found]
        assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)
        for cost, moves in found:
            assert cube.apply([Move.from_index(m) for m in moves]).is_solved()
            assert quick.price(moves) == pytest.approx(cost, abs=1e-6)
        assert len(found[-1][1]) <= len(parse_moves(scramble)) + 2


def test_joint_with_cost_guided_search_valid(model):
    cube = Cube.random(2024)
    seq = planners.get("sequential-optimal")(model, cube)
    joint = planners.get("joint")(model, cube, time_budget=1.0, cost_search_share=0.3)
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
