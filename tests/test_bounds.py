"""The lower bound of `rubikbot.motion.bounds`: each rule checked against the compiled table, the
counting against plain enumeration, and the cost model against exact schedules and real plans."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rubikbot.cube import Cube, Move
from rubikbot.motion import bounds, planners
from rubikbot.motion.model import load_model
from rubikbot.motion.validate import validate


@pytest.fixture(scope="module")
def model():
    return load_model()


def opposite(a: int, b: int) -> bool:
    return (a - b) % 6 == 3


def fewest_segments(faces) -> int:
    """Reference: the fewest cuts into runs that use one face or two perpendicular faces, by trying
    every cut."""
    n = len(faces)
    best = n
    for mask in range(1 << max(0, n - 1)):
        segs, start, ok = 1, 0, True
        for i in range(1, n + 1):
            if i == n or mask >> (i - 1) & 1:
                used = set(faces[start:i])
                if len(used) > 2 or (len(used) == 2 and opposite(*used)):
                    ok = False
                    break
                if i < n:
                    segs += 1
                start = i
        if ok:
            best = min(best, segs)
    return best if n else 0


def test_a_holder_serves_at_most_two_perpendicular_faces():
    served = bounds.served_face_sets()
    assert max(len(s) for s in served) == 2
    pairs = [s for s in served if len(s) == 2]
    assert len(pairs) == 12                      # every perpendicular pair of world directions
    for s in pairs:
        a, b = (bounds.DIRECTIONS[d] for d in s)
        assert sum(x * y for x, y in zip(a, b)) == 0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 5), min_size=0, max_size=9))
def test_greedy_cutting_is_optimal(faces):
    faces = [f for i, f in enumerate(faces) if i == 0 or f != faces[i - 1]]
    assert bounds.greedy_segments(faces) == fewest_segments(faces)


def test_segment_counts_match_enumeration():
    counts = bounds.segment_counts(6, bounds.served_face_sets())
    for length in range(1, 7):
        seen = [0] * (length + 2)
        for faces in itertools.product(range(6), repeat=length):
            if any(a == b for a, b in zip(faces, faces[1:])):
                continue
            seen[bounds.greedy_segments(faces)] += 1
        assert counts[length][:length + 1] == seen[:length + 1]


def test_gap_formulas_are_the_cheapest_gaps_on_the_table(model):
    g = bounds.gap_formulas(model.profile, pretouch=True)
    assert (g["gap_same_s"], g["gap_switch_s"]) == pytest.approx((8.5, 17.0))
    table = model.table
    found = []
    for state, holder, face in bounds.post_turn_samples(table, 4, seed=0):
        same, switch = bounds.cheapest_next_turn(table, state, True, holder, face, g["gap_switch_s"] + 1)
        assert same >= g["gap_same_s"] - 1e-9 and switch >= g["gap_switch_s"] - 1e-9
        found.append((same, switch))
    assert min(s for s, _ in found) == pytest.approx(g["gap_same_s"])
    assert min(w for _, w in found) == pytest.approx(g["gap_switch_s"])
    assert bounds.cheapest_next_turn(table, table.start_state, True)[0] == pytest.approx(6.6)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.integers(0, 17), min_size=1, max_size=7))
@example([10, 14, 4, 5])        # D2 L' R2 R': two turns of R in a row, turned without opening between
def test_no_exact_schedule_beats_the_model(model, moves):
    """Every plan of a sequence costs at least the model of the turns it performs (here: the exact
    cheapest schedule), also when turns of one face follow each other (the model merges them)."""
    turns = [str(Move.from_index(m)) for m in moves]
    cube = Cube.solved().apply([Move.from_index(m).inverse() for m in reversed(moves)])
    g = bounds.gap_formulas(model.profile, pretouch=True)
    first = bounds.cheapest_next_turn(model.table, model.table.start_state, True)[0]
    plan = planners.get("sequential-optimal")(model, cube, turns)
    validate(plan, model, cube)
    assert bounds.model_cost(g, first, plan) <= plan.summary.estimated_time_s + 1e-6


def test_model_merges_runs_of_one_face():
    assert bounds.merged_turns(Move.parse(t) for t in "D2 L' R2 R'".split()) == [(3, 2), (4, 3), (1, 1)]
    assert bounds.merged_turns(Move.parse(t) for t in "R L L' R".split()) == [(1, 2)]
    assert bounds.merged_turns(Move.parse(t) for t in "U U'".split()) == []


def test_real_plans_of_random_states_respect_the_model(model):
    g = bounds.gap_formulas(model.profile, pretouch=True)
    first = bounds.cheapest_next_turn(model.table, model.table.start_state, True)[0]
    for seed in range(2):
        cube = Cube.random(300 + seed)
        for name in ("fsm", "sequential-optimal"):
            plan = planners.get(name)(model, cube)
            assert bounds.model_cost(g, first, plan) <= plan.summary.estimated_time_s + 1e-6


def test_quantile_bounds_are_ordered_and_below_real_plans(model):
    g = bounds.gap_formulas(model.profile, pretouch=True)
    q = bounds.quantile_bounds(g, 6.6, bounds.served_face_sets())
    assert q[0.1][0] <= q[0.5][0] <= q[0.9][0]
    assert q[0.5][0] == pytest.approx(238.0, abs=0.05)      # the figure README quotes
    # the bound sits below the median of real plans (it bounds every planner's median)
    costs = sorted(planners.get("sequential-optimal")(model, Cube.random(400 + s)).summary.estimated_time_s
                   for s in range(5))
    assert q[0.5][0] < costs[2]
