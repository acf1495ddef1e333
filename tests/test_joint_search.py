"""The joint planner's search pieces, for all inputs (hypothesis): the segment model equals the bound's
cost model, completions and the model search return solutions at the cost they report, the
look-ahead pricer is an upper bound that `walk` reproduces, the exact programme's bound never cuts
the optimum, and the planner's plans replay at their price and are never slower than
sequential-optimal."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rubikbot.cube import Cube
from rubikbot.limits import Budget
from rubikbot.motion import planners
from rubikbot.motion.bounds import cheapest_next_turn, gap_formulas, turns_cost
from rubikbot.motion.completions import Completions, SegmentModel
from rubikbot.motion.costsearch import QuickPricer
from rubikbot.motion.model import load_model
from rubikbot.motion.planners.sequential import macro_planner
from rubikbot.motion.schedule import move_indices
from rubikbot.motion.validate import validate


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def segment_model(model):
    return SegmentModel.of(model.table)


def no_face_twice(moves: list[int]) -> list[int]:
    out: list[int] = []
    for m in moves:
        if not out or out[-1] // 3 != m // 3:
            out.append(m)
    return out


SOLVER_LIKE = st.lists(st.integers(0, 17), min_size=1, max_size=24).map(no_face_twice)


@settings(max_examples=500, deadline=None, derandomize=True)
@given(moves=SOLVER_LIKE)
def test_segment_model_is_the_bounds_cost_model(model, segment_model, moves):
    g = gap_formulas(model.profile, True)
    first = cheapest_next_turn(model.table, model.table.start_state, True)[0]
    expected = turns_cost(g, first, [m // 3 for m in moves], [m % 3 == 1 for m in moves])
    assert segment_model.cost(moves) == pytest.approx(expected, abs=1e-9)
    assert segment_model.state(moves)[0] == pytest.approx(expected, abs=1e-9)


@settings(max_examples=6, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10 ** 6))
def test_completions_and_model_search_return_priced_solutions(model, segment_model, seed):
    from rubikbot.solver import alternatives, solve

    cube = Cube.random(seed)
    first = move_indices(solve(cube, max_length=24).moves)
    comp = Completions(segment_model, cube, slack=2, max_length=len(first) + 2, margin=15.0)
    comp.add(first)
    for sol in alternatives(cube, max_length=len(first) + 2, timeout=0.3):
        comp.add(move_indices(sol.moves))
    for stage in (comp.run, comp.search):
        found = stage(Budget(0.5))
        assert comp.best <= segment_model.cost(first) + 1e-9
        for cost, moves in found:
            assert cube.apply_indices(moves).is_solved()
            assert len(moves) <= len(first) + 2
            assert all(a // 3 != b // 3 for a, b in zip(moves, moves[1:]))
            assert cost == pytest.approx(segment_model.cost(moves), abs=1e-9)
            assert cost <= comp.best + comp.margin + 1e-9


@settings(max_examples=60, deadline=None, derandomize=True)
@given(moves=SOLVER_LIKE.filter(lambda m: len(m) <= 10), beam=st.integers(1, 8), fan=st.integers(1, 16))
def test_quick_pricer_is_an_upper_bound_and_walk_agrees(model, moves, beam, fan):
    mp = macro_planner(model)
    exact = mp.cost(moves, commute=True)[0]
    pricer = QuickPricer(mp, beam=beam, fan=fan)
    price = pricer.price(moves)
    assert price >= exact - 1e-6
    walked = pricer.walk(moves)
    if price < float("inf"):
        assert walked is not None and walked[1][0][0] - pricer.open_s == pytest.approx(price, abs=1e-9)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(moves=st.lists(st.integers(0, 17), min_size=1, max_size=10), commute=st.booleans())
def test_the_exact_programmes_bound_never_cuts_the_optimum(model, moves, commute):
    """The regrasp-aware rest bound is admissible: bounded just above the optimum, the programme still
    finds it (turns of one face in a row included, where the weaker bound is used)."""
    mp = macro_planner(model)
    exact = mp.cost(moves, commute=commute)[0]
    bounded = mp.cost(moves, commute=commute, bound=exact + 1e-6)
    assert bounded is not None and bounded[0] == pytest.approx(exact, abs=1e-9)
    assert mp.cost(moves, commute=commute, bound=exact - 1e-3) is None


@settings(max_examples=5, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10 ** 6))
def test_joint_plans_replay_at_their_price_and_beat_sequential(model, seed):
    cube = Cube.random(seed)
    seq = planners.get("sequential-optimal")(model, cube)
    joint = planners.get("joint")(model, cube, seq.turns, time_budget=0.5)   # the same first solution
    validate(joint, model, cube)
    assert cube.apply(joint.turns).is_solved()
    assert joint.stats["joint_cost_s"] == pytest.approx(joint.summary.estimated_time_s, abs=0.01)
    assert joint.summary.estimated_time_s <= seq.summary.estimated_time_s + 1e-6


def test_the_candidates_a_plan_fills_solve_the_cube_and_hold_the_plans_sequence(model):
    from collections import Counter

    from rubikbot.motion.planners.joint import Candidates
    from rubikbot.solver import IMPROVE_NODES, solve

    cube = Cube.random(4242)
    pool = Candidates()
    plan = planners.get("joint")(model, cube, time_budget=0.5, candidates=pool)
    assert len(pool) == plan.stats["candidates"] > 1
    assert pool.moves[0] == move_indices(solve(cube, improve_nodes=IMPROVE_NODES).moves)
    assert all(cube.is_solved_by(c) for c in pool.moves)
    turns = Counter(move_indices(plan.turns))     # the plan may turn commuting faces in another order
    assert any(Counter(c) == turns for c in pool.moves)
    with pytest.raises(ValueError, match="empty"):
        planners.get("joint")(model, cube, time_budget=0.5, candidates=pool)


@pytest.mark.parametrize("slack", [None, 0, 3])
def test_no_candidate_is_longer_than_the_first_solution_plus_the_slack(model, slack):
    """No candidate is longer than the first solution + `slack` (SLACK by default): the alternatives
    stop at the shortest solution's length + `slack`, and the shortest is never longer than the first."""
    from rubikbot.motion.planners.joint import SLACK, Candidates

    cube = Cube.random(77)
    pool = Candidates()
    options = {} if slack is None else {"slack": slack}
    planners.get("joint")(model, cube, time_budget=0.5, candidates=pool, **options)
    allowed = len(pool.moves[0]) + (SLACK if slack is None else slack)
    assert max(len(c) for c in pool.moves) <= allowed
    if slack == 3:       # the bound is not tighter than it says
        assert max(len(c) for c in pool.moves) > len(pool.moves[0])


def test_refine_prices_in_order_until_the_budget_runs_out():
    from rubikbot.motion.planners.joint import refine

    class Length:
        def __init__(self):
            self.priced = []

        def price(self, moves, bound=float("inf")):
            self.priced.append(moves)
            return float(len(moves))

    seqs = [(1, 2, 3), (4,), (5, 6)]
    pricer = Length()
    assert refine(seqs, pricer) == [(1.0, (4,)), (2.0, (5, 6)), (3.0, (1, 2, 3))]
    pricer = Length()
    assert refine(seqs, pricer, Budget(0.0)) == [(3.0, (1, 2, 3))]      # the first one always
    assert pricer.priced == [(1, 2, 3)]
    assert len(refine(seqs, Length(), Budget(60.0))) == 3


@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10 ** 6))
def test_the_first_schedule_is_the_first_solutions_optimum_and_bounds_the_plan(model, seed):
    """Bounded by its screened price, the first solution's schedule is its exact optimum; the plan that
    `exact_schedules` returns is never slower than it, whatever the ranked sequences cost, and the
    first is not scheduled twice."""
    from rubikbot.motion.costsearch import ExactPricer
    from rubikbot.motion.planners.joint import FirstSchedule, JointStats, exact_schedules
    from rubikbot.solver import alternatives, solve

    cube = Cube.random(seed)
    mp = macro_planner(model, True)
    first = move_indices(solve(cube).moves)
    exact = ExactPricer(mp)
    price = QuickPricer(mp).price(first)
    known = FirstSchedule.of(first, exact, price)
    assert known.schedule.cost == pytest.approx(exact.schedule(first).cost, abs=1e-9) and known.seconds > 0
    assert known.schedule.cost <= price + 1e-6
    others = [move_indices(s.moves) for s in alternatives(cube, max_length=len(first) + 4, timeout=0.3)][:6]
    pricer = QuickPricer(mp, beam=16, fan=64)
    ranked = sorted((pricer.price(c), c) for c in others) or [(price, first)]
    stats = JointStats()
    plan = exact_schedules(known, ranked, exact, Budget(60.0), stats)
    assert plan.cost <= known.schedule.cost + 1e-9
    assert plan.cost == pytest.approx(min([known.schedule.cost] + [exact.schedule(c).cost for _, c in ranked]),
                                      abs=1e-9)
    assert stats.exact == len({c for _, c in ranked} - {first})
