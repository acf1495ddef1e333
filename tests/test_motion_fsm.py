"""The FSM planner (paper constraints 1-4) and the validator rejecting corrupted plans."""

from __future__ import annotations

import dataclasses
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rubikbot.cube import ALL_MOVES, Cube, invert_moves
from rubikbot.motion import planners
from rubikbot.motion.planners import PlannerError
from rubikbot.motion.model import load_model
from rubikbot.motion.plan import Action, Plan
from rubikbot.motion.validate import ValidationError, validate

MODEL = load_model()
FSM = planners.get("fsm")


def scrambled(seed: int, n: int = 20):
    rng = random.Random(seed)
    scramble = [str(rng.choice(ALL_MOVES)) for _ in range(n)]
    return Cube.from_scramble(scramble), invert_moves(scramble), " ".join(scramble)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from(ALL_MOVES), min_size=1, max_size=25))
def test_fsm_plans_are_valid(moves):
    cube = Cube.solved().apply(invert_moves(moves))
    plan = FSM(MODEL, cube, moves)
    validate(plan, MODEL)
    assert plan.turns == tuple(str(m) for m in moves)
    assert plan.summary.turns == len(moves)


def test_fsm_constraints():
    cube, turns, scramble = scrambled(7)
    plan = FSM(MODEL, cube, turns, scramble=scramble)
    holders = {f: arm for arm, spec in MODEL.profile.fsm.items() for f in spec.faces}
    table = MODEL.table
    state = table.start_state
    for i, a in enumerate(plan.actions):
        assert a.kind != "reorient"                       # constraint 3
        if a.kind == "turn":
            other = "left" if a.gripper == "right" else "right"
            assert holders[a.face] == other               # constraint 4
            assert a.grasp.endswith("/d1/C")              # constraint 2: turner at the face centre
            # constraint 1: the turner goes home right after the turn
            assert [x.kind for x in plan.actions[i + 1:i + 4]] == ["open", "retreat", "transit"]
            assert plan.actions[i + 3].grasp is None
        e = table.find(state, a)
        state, _ = table.next_state(state, e)
    assert plan.summary.motions >= len(turns)


def test_pretouch_is_an_option():
    cube, turns, _ = scrambled(3, 8)
    with_scan = FSM(MODEL, cube, turns)
    without = FSM(MODEL, cube, turns, pretouch=False)
    n_approach = sum(a.kind == "approach" for a in with_scan.actions)
    assert sum(a.kind == "pretouch" for a in with_scan.actions) == n_approach > 0
    assert not any(a.kind == "pretouch" for a in without.actions)
    assert with_scan.summary.estimated_time_s == pytest.approx(
        without.summary.estimated_time_s + n_approach * MODEL.profile.durations.pretouch_s)
    for i, a in enumerate(with_scan.actions):
        if a.kind == "approach":
            assert with_scan.actions[i - 1].kind == "pretouch"
    validate(without, MODEL)


def _rebuild(plan: Plan, actions) -> Plan:
    turns = tuple(str(a.move) for a in actions if a.kind == "turn")
    return dataclasses.replace(plan, actions=tuple(actions), turns=turns)


def test_validator_rejects_a_missing_handoff():
    cube, turns, _ = scrambled(11)
    plan = FSM(MODEL, cube, turns)
    acts = list(plan.actions)
    # the first handoff: a close that is not followed by a turn of the same gripper
    i = next(i for i, a in enumerate(acts) if a.kind == "close" and acts[i + 1].kind != "turn")
    start = max(j for j in range(i) if acts[j].kind == "transit" and acts[j].gripper == acts[i].gripper)
    end = next(j for j in range(i, len(acts)) if acts[j].kind == "transit" and acts[j].grasp is None)
    with pytest.raises(ValidationError) as err:
        validate(_rebuild(plan, acts[:start] + acts[end + 1:]), MODEL)
    assert err.value.step is not None


def test_validator_rejects_a_turn_without_a_holder():
    # the start holder lets go before the right hand turns R: the open leaves the cube unsupported
    plan = FSM(MODEL, Cube.from_scramble("R'"), ["R"], pretouch=False)
    acts = list(plan.actions)
    t = next(i for i, a in enumerate(acts) if a.kind == "turn")
    bad = acts[:t] + [Action("left", "open", "-y/r0/d2/C", duration_s=0.9)] + acts[t:]
    with pytest.raises(ValidationError, match=f"step {t}"):
        validate(_rebuild(plan, bad), MODEL)
    # a turn with nobody holding (the turner alone) is not in the table either
    lone = [Action("right", "transit", "+y/r0/d1/C", duration_s=2.3)]
    with pytest.raises(ValidationError):
        validate(_rebuild(plan, lone), MODEL, Cube.solved(), require_solved=False)


def test_validator_rejects_a_wrong_final_state_and_wrong_durations():
    cube, turns, _ = scrambled(5, 6)
    plan = FSM(MODEL, cube, turns)
    with pytest.raises(ValidationError, match="do not solve"):
        validate(dataclasses.replace(plan, facelets=None), MODEL, Cube.from_scramble("R U"))
    with pytest.raises(ValidationError, match="facelets are not the given cube"):
        validate(plan, MODEL, Cube.from_scramble("R U"))
    acts = list(plan.actions)
    acts[0] = dataclasses.replace(acts[0], duration_s=acts[0].duration_s + 1)
    with pytest.raises(ValidationError, match="step 0"):
        validate(_rebuild(plan, acts), MODEL, cube)
    with pytest.raises(ValidationError, match="robot"):
        validate(dataclasses.replace(plan, robot="other"), MODEL, cube)


def test_handoff_via_an_intermediate_grasp():
    """When every holder grasp of the next arm collides with the current hold, the FSM hands over on
    an intermediate grasp and regrasps."""
    import yaml

    from rubikbot.motion.model import RobotModel
    from rubikbot.motion.profile import DEFAULT_PROFILE, profile_from_dict

    data = yaml.safe_load(DEFAULT_PROFILE.read_text())
    data["start"]["left"] = "+z/r0/d2/C"   # from below, pads on F and B over the middle column
    model = RobotModel(profile_from_dict(data, "below.yaml"))
    plan = FSM(model, Cube.from_scramble("U'"), ["U"])
    validate(plan, model)
    assert plan.summary.motions == 3   # handoff, regrasp, turn


def test_validator_checks_reorient_orientation():
    from rubikbot.motion.compiler import K_REORIENT

    table = MODEL.table
    s = table.start_state
    edge = next(e for e in table.successors(s) if e.kind == K_REORIENT)
    good = table.action(s, edge.edge)
    assert table.find(s, good) == edge.edge
    assert table.find(s, dataclasses.replace(good, orientation="UF")) is None


def _without(table, drop):
    """A copy of `table` without the configuration edges `drop(edge id)` names."""
    import numpy as np

    from rubikbot.motion.compiler import TransitionTable

    a = table.arrays
    keep = np.array([not drop(e) for e in range(table.n_edges)])
    counts = np.add.reduceat(keep.astype(np.int64), a["offsets"][:-1]) if table.n_edges else []
    # reduceat gives the sum from each offset to the next; a configuration without edges repeats
    counts = np.where(np.diff(a["offsets"]) == 0, 0, counts)
    arrays = {k: (v[keep] if v.shape[:1] == (table.n_edges,) else v) for k, v in a.items()}
    arrays["offsets"] = np.concatenate([[0], np.cumsum(counts)]).astype(a["offsets"].dtype)
    return TransitionTable(table.profile, arrays)


@pytest.fixture(scope="module")
def far_face_model():
    """The PR2 rules table without any turn of the face pointing away from the robot (+x), the way
    the real PR2's validated table has none (its wrist cannot point back at it)."""
    from rubikbot.motion.compiler import K_TURN
    from rubikbot.motion.model import RobotModel

    t = MODEL.table
    c = t.columns
    table = _without(t, lambda e: c.kind[e] == K_TURN and c.direction[e] == 0)
    return RobotModel.with_table(MODEL.profile, "rules", table)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.sampled_from(ALL_MOVES), min_size=1, max_size=12))
def test_fsm_reorients_for_a_face_no_turner_reaches(far_face_model, moves):
    """Constraint 3 gives way only where the table cannot turn a face where it lies: the plan is
    valid on the sparser table, and a face that lay at +x was brought elsewhere by a reorientation."""
    cube = Cube.solved().apply(invert_moves(moves))
    plan = FSM(far_face_model, cube, moves)
    validate(plan, far_face_model)
    assert plan.turns == tuple(str(m) for m in moves)
    if any(m.face == "B" for m in moves):       # B lies at +x in the PR2's start orientation
        assert any(a.kind == "reorient" for a in plan.actions)


def test_fsm_on_the_rules_table_never_reorients():
    cube, turns, scramble = scrambled(11)
    assert not any(a.kind == "reorient" for a in FSM(MODEL, cube, turns).actions)


@pytest.fixture(scope="module")
def validated_model():
    return load_model(None, table="validated")


def test_fewest_reorientations_counts_the_far_face():
    from rubikbot.motion.reach import fewest_reorientations, unturnable_directions

    table = load_model(None, table="validated").table
    assert unturnable_directions(table) == {0}                 # +x: no PR2 wrist points back at it
    assert unturnable_directions(MODEL.table) == frozenset()
    assert fewest_reorientations(table, "R U F' L2 D") == 0    # B never turned: none needed
    assert fewest_reorientations(table, "B") == 1
    assert fewest_reorientations(table, "F B F' B2 R") == 1    # one orientation with neither at +x
    assert fewest_reorientations(MODEL.table, "B F B") == 0


@pytest.mark.parametrize("holder_grasps, most_extra", [("listed", 6), ("points", 6), ("any", 2)])
def test_fsm_on_the_validated_table_reorients_about_as_little_as_the_far_face_forces(validated_model, holder_grasps,
                                                                                      most_extra):
    """On the PR2's validated table (no turn of the +x face) every plan is valid and needs at least
    the reorientations the turns force. Over six sequences the FSM needs at most one more than that
    bound per sequence when its ways end on its holder grasps or their grasp points, at most two more
    in all when they may end on any serving grasp; none where no face is ever turned at +x and
    exactly one for a lone B."""
    from rubikbot.motion.reach import fewest_reorientations

    def reorientations(plan):
        return sum(a.kind == "reorient" for a in plan.actions)

    extra = 0
    for seed in range(6):
        cube, turns, scramble = scrambled(100 + seed, 18)
        plan = FSM(validated_model, cube, turns, scramble=scramble, holder_grasps=holder_grasps)
        validate(plan, validated_model, cube)
        forced = fewest_reorientations(validated_model.table, turns)
        assert reorientations(plan) >= forced
        extra += reorientations(plan) - forced
    assert extra <= most_extra
    for turns, expected in (("R U F' L2 D R2 U' F", 0), ("B", 1), ("U B", 1)):
        cube = Cube.solved().apply(invert_moves(turns.split()))
        plan = FSM(validated_model, cube, turns, holder_grasps=holder_grasps)
        validate(plan, validated_model, cube)
        assert reorientations(plan) == expected, turns


def test_fsm_holder_grasps_must_be_a_known_policy():
    cube = Cube.from_scramble("R")
    with pytest.raises(PlannerError, match="holder_grasps must be one of points, listed, any"):
        FSM(MODEL, cube, "R'", holder_grasps="paper")
