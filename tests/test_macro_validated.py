"""The exact programme on tables that are not uniform (rubikbot/motion/tablemacro.py; docs/joint.md,
"Tables with per-edge durations").

The validated PR2 table takes minutes to build, so the tests run on what makes it different from the
rules table, at the same code paths: a table derived from a small rules table with every edge's
duration perturbed and many repositions and some transits deleted. The oracle is a plain layered
Dijkstra over the raw table, independent of the programme's classes, closures and entries.
"""

from __future__ import annotations

import itertools
import random

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from raw_reference import RawReference, layered_dijkstra
from rubikbot.cube import Cube, Move, format_moves
from rubikbot.motion import planners
from rubikbot.motion.compiler import K_PRETOUCH, K_REPOSITION, K_TRANSIT, TransitionTable
from rubikbot.motion.macro import MacroPlanner, NotUniform, planner
from rubikbot.motion.model import RobotModel, load_model
from rubikbot.motion.planners.sequential import macro_planner, plan_of
from rubikbot.motion.schedule import Blocks, ScheduleError, uniform
from rubikbot.motion.tablemacro import TableMacroPlanner
from rubikbot.motion.validate import validate


class EditedTable(TransitionTable):
    """A rules table with edited edges (its own version, so caches derived from it are its own)."""

    def __init__(self, base: TransitionTable, keep: np.ndarray, scale: np.ndarray, name: str) -> None:
        a = base.arrays
        src = np.repeat(np.arange(base.n_configs), np.diff(a["offsets"]))
        arrays = dict(a)
        for k in ("kind", "gripper", "target", "grasp", "direction", "angle"):
            arrays[k] = a[k][keep]
        arrays["duration"] = (a["duration"] * scale)[keep]
        arrays["offsets"] = np.r_[0, np.cumsum(np.bincount(src[keep], minlength=base.n_configs))].astype(np.int32)
        super().__init__(base.profile, arrays)
        self._name = name

    @property
    def version(self) -> str:
        return f"edited-{self._name}-{super().version}"


def edited(base: TransitionTable, seed: int, drop_reposition: float, drop_transit: float,
           spread: float) -> EditedTable:
    """Per-edge durations x uniform(1 - spread, 1 + spread) (turns and gripper actions too; the
    pre-touch dwell stays the profile's), and the given shares of repositions and transits deleted."""
    rng = np.random.default_rng(seed)
    kind = base.arrays["kind"]
    keep = np.ones(len(kind), dtype=bool)
    keep[(kind == K_REPOSITION) & (rng.random(len(kind)) < drop_reposition)] = False
    keep[(kind == K_TRANSIT) & (rng.random(len(kind)) < drop_transit)] = False
    scale = np.where(kind == K_PRETOUCH, 1.0, rng.uniform(1 - spread, 1 + spread, len(kind)))
    return EditedTable(base, keep, scale, f"{seed}-{drop_reposition}-{drop_transit}-{spread}")


@pytest.fixture(scope="module")
def edited_model(small_model):
    """The small robot's table with durations x 0.5-1.5, 70 % of the repositions and 10 % of the
    transits deleted; its programme's class tables built once, in memory."""
    table = edited(small_model.table, 7, 0.7, 0.1, 0.5)
    model = RobotModel.with_table(small_model.profile, "rules", table)
    macro_planner(model).use_disk_cache = False      # memoised per model: the tests share its tables
    return model


def orders(moves, commute: bool) -> list[tuple[int, ...]]:
    """`moves`, or every order of it that swaps commuting blocks (opposite faces side by side)."""
    if not commute:
        return [tuple(moves)]
    blocks = Blocks.of(tuple(moves), True).blocks
    return [tuple(moves[i] for blk, flip in zip(blocks, flips) for i in (blk[::-1] if flip else blk))
            for flips in itertools.product((False, True), repeat=len(blocks))]


@pytest.fixture(scope="module")
def oracle(edited_model):
    """The raw table's exact pricing of the edited table (tests/raw_reference.py)."""
    return RawReference(edited_model.table)


def test_uniform_tells_the_rules_tables_from_edited_ones(small_model):
    full = load_model().table
    assert uniform(full) and uniform(small_model.table)
    assert isinstance(planner(full), MacroPlanner)
    base = small_model.table
    assert not uniform(edited(base, 1, 0.0, 0.0, 0.2))        # durations differ per edge
    one = np.ones(base.n_edges, dtype=bool)
    one[int(np.flatnonzero(base.arrays["kind"] == K_REPOSITION)[0])] = False
    assert not uniform(EditedTable(base, one, np.ones(base.n_edges), "one-reposition"))   # an edge missing
    with pytest.raises(NotUniform):
        MacroPlanner(edited(base, 1, 0.0, 0.0, 0.2))
    assert isinstance(planner(edited(base, 1, 0.0, 0.0, 0.2)), TableMacroPlanner)


def test_the_two_references_agree(edited_model, oracle):
    """The raw-table references cross-checked: label-correcting sweeps and a layered Dijkstra."""
    table = edited_model.table
    for text in ("R U F2", "L2 R L R'", "B2 B B'", "D"):
        moves = [Move.parse(x).index for x in text.split()]
        assert oracle.optimum([moves])[0] == pytest.approx(layered_dijkstra(table, moves), abs=1e-9)


SEQUENCES = st.lists(st.integers(0, 17), min_size=1, max_size=8)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(moves=SEQUENCES, commute=st.booleans())
@example(moves=[13, 3, 12, 5, 9, 17], commute=True)     # L2 R L R' D B': a commuted block puts two L together
@example(moves=[16, 15, 17, 0], commute=False)          # B2 B B' U: a run of three turns of one face
def test_programme_equals_the_raw_oracle_and_its_replay(edited_model, oracle, moves, commute):
    """On the edited table, for random sequences: the programme's optimum is the oracle's (over every
    order of the commuting blocks when re-ordering), the schedule it returns replays on the table at
    exactly that cost, and its plan validates."""
    mp = macro_planner(edited_model)
    want, _ = oracle.optimum(orders(moves, commute))
    text = format_moves(map(Move.from_index, moves))
    if want == float("inf"):
        with pytest.raises(ScheduleError):
            mp.schedule(moves, commute=commute)
        return
    sched = mp.schedule(moves, commute=commute)
    assert sched.cost == pytest.approx(want, abs=1e-9), text
    assert sched.replayed_cost() == pytest.approx(sched.cost, abs=1e-9), text
    assert sched.turns in orders(moves, commute)
    plan = plan_of("sequential-optimal", edited_model, sched, None, None, True)
    assert plan.summary.estimated_time_s == pytest.approx(sched.cost, abs=0.01)
    validate(plan, edited_model, Cube.solved(), require_solved=False)


@pytest.mark.parametrize("seed", [0, 1])
def test_without_pretouch_and_other_edits(small_model, seed):
    """Other edits (all transits kept, every reposition gone / a few kept), without pre-touch."""
    table = edited(small_model.table, 100 + seed, (1.0, 0.3)[seed], 0.0, 0.3)
    mp = TableMacroPlanner(table, pretouch=False)
    mp.use_disk_cache = False
    reference = RawReference(table, pretouch=False)
    rng = random.Random(seed)
    for _ in range(6):
        moves = [rng.randrange(18) for _ in range(rng.randint(1, 8))]
        want, _ = reference.optimum([moves])
        sched = mp.schedule(moves)
        assert sched.cost == pytest.approx(want, abs=1e-9)
        assert sched.replayed_cost() == pytest.approx(want, abs=1e-9)


def test_beam_and_bound_are_upper_bounds_of_real_schedules(edited_model):
    mp = macro_planner(edited_model)
    moves = [Move.parse(x).index for x in "R U F' D2 L B2 U' R2".split()]
    exact = mp.schedule(moves)
    for beam in (1, 4, 32):
        s = mp.schedule(moves, beam=beam)
        assert s.cost >= exact.cost - 1e-9
        assert s.replayed_cost() == pytest.approx(s.cost, abs=1e-9)
    assert mp.cost(moves, bound=exact.cost - 0.5) is None
    assert mp.cost(moves, bound=exact.cost + 0.5)[0] == pytest.approx(exact.cost, abs=1e-9)


def test_quick_pricer_and_joint_planner_on_an_edited_table(edited_model):
    """The joint planner's pricers read the same entries: unlimited, the quick pricer is exact; the
    joint plan validates, solves the cube and is not slower than sequential-optimal's."""
    from rubikbot.motion.costsearch import QuickPricer

    mp = macro_planner(edited_model)
    moves = [Move.parse(x).index for x in "R U F' D2 L".split()]
    exact = mp.cost(moves, commute=True)[0]
    assert QuickPricer(mp, beam=10 ** 6, fan=10 ** 6).price(moves) == pytest.approx(exact, abs=1e-9)
    assert QuickPricer(mp, beam=2, fan=2).price(moves) >= exact - 1e-9
    cube = Cube.random(3)
    seq = planners.get("sequential-optimal")(edited_model, cube)
    joint = planners.get("joint")(edited_model, cube, seq.turns, time_budget=0.5)   # the same first solution
    validate(joint, edited_model)
    validate(seq, edited_model)
    assert joint.summary.estimated_time_s <= seq.summary.estimated_time_s + 1e-6
    assert joint.stats["joint_cost_s"] == pytest.approx(joint.summary.estimated_time_s, abs=0.01)


def test_class_tables_cached_on_disk(small_model, tmp_path, monkeypatch):
    """Built once under a key of the table's version, then loaded by a fresh planner: same entries,
    same schedules; another table (another version) has another entry."""
    from rubikbot import cache

    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    table = edited(small_model.table, 11, 0.8, 0.1, 0.4)
    moves = [Move.parse(x).index for x in "R U F' D2 L".split()]
    built = TableMacroPlanner(table)
    a = built.schedule(moves)
    # (run alone, the test also caches the small model's compiled table: only the class tables count)
    files = [p.name for p in cache.entries() if p.name.startswith("tablemacro-")]
    assert len(files) == 1 and files[0].startswith("tablemacro-pr2_two_headings-pt-")
    assert built.cache_version() in files[0]

    def no_build(self, progress=None):
        raise AssertionError("rebuilt although cached")

    monkeypatch.setattr(TableMacroPlanner, "_build_arrays", no_build)
    loaded = TableMacroPlanner(table)
    b = loaded.schedule(moves)
    assert b.cost == a.cost and b.steps == a.steps
    assert loaded.entries(loaded.start_class()) == built.entries(built.start_class())
    for limit in (1, 3, 16):        # the cheapest few per key, as a pricer asks: the full lists' heads
        full = loaded.entries(loaded.start_class())
        assert loaded.entries(loaded.start_class(), limit) == {key: lst[:limit] for key, lst in full.items()}
        # what the pricers read: the same entries' (cost, rotation, cls)
        assert loaded.turn_costs(loaded.start_class(), limit) == {
            key: [(e.cost, e.rotation, e.cls) for e in lst[:limit]] for key, lst in full.items()}
    assert TableMacroPlanner(edited(small_model.table, 12, 0.8, 0.1, 0.4)).cache_version() != built.cache_version()
