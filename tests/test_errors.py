"""The error model: validation, sampling statistics, reproducibility, named failures, belief drift."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from rubikbot.motion.grasps import Grasp
from rubikbot.motion.profile import load_profile
from rubikbot.sensing import errors, pretouch as pt
from rubikbot.sensing.world import ErrorWorld


def _plain(obj):
    if hasattr(obj, "items"):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [_plain(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def section():
    return _plain(load_profile().error_model)


@pytest.fixture(scope="module")
def model(section):
    return errors.parse_error_model(section, "pr2.yaml")


def test_pr2_parameters_are_physical(model):
    assert model.cube_mm == pytest.approx(57.0)
    assert model.tolerance.layer_mm == pytest.approx((model.cubie_mm - model.pad_mm) / 2)
    assert 0 < model.approach_mm < model.transit_mm < 5.0      # millimetres, not metres
    assert model.roll_deg < model.tolerance.turn_deg < 20.0


@pytest.mark.parametrize("path, value, message", [
    (("cubie_mm",), -1, r"pr2.yaml: error_model.cubie_mm: expected a number > 0"),
    (("actuation", "transit_mm"), "big", r"error_model.actuation.transit_mm: expected a number"),
    (("slip", "turn", "position_mm"), [1, 2], r"error_model.slip.turn.position_mm: expected a non-negative"),
    (("tolerance", "layer_mm"), 30, r"error_model.tolerance.layer_mm: expected a number > 0 and <= 9.5"),
    (("sensor", "range_mm"), [50, 10], r"error_model.sensor.range_mm: expected \[near, far\]"),
    (("pad_mm",), 25, r"error_model.pad_mm: expected a pad smaller than a cubie"),
])
def test_bad_values_name_file_and_key(section, path, value, message):
    bad = copy.deepcopy(section)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(errors.SensingConfigError, match=message):
        errors.parse_error_model(bad, "pr2.yaml")


def test_missing_and_unknown_keys(section):
    bad = copy.deepcopy(section)
    del bad["slip"]["handoff"]
    with pytest.raises(errors.SensingConfigError, match=r"error_model.slip.handoff: missing"):
        errors.parse_error_model(bad, "pr2.yaml")
    bad = copy.deepcopy(section)
    bad["tolerance"]["layer"] = 3
    with pytest.raises(errors.SensingConfigError, match=r"error_model.tolerance: unknown key 'layer'"):
        errors.parse_error_model(bad, "pr2.yaml")
    with pytest.raises(errors.SensingConfigError, match="error_model: missing"):
        errors.parse_error_model(None, "pr2.yaml")


def test_sampling_statistics(model):
    rng = np.random.default_rng(5)
    transit = np.array([model.sample_transit(rng) for _ in range(4000)])
    assert transit.mean(axis=0) == pytest.approx(np.zeros(3), abs=0.1)
    assert transit.std(axis=0) == pytest.approx([model.transit_mm] * 3, rel=0.06)
    slips = [model.sample_slip("turn", rng) for _ in range(4000)]
    trans = np.array([s[0] for s in slips])
    rot = np.degrees(np.array([s[1] for s in slips]))
    assert trans.std(axis=0) == pytest.approx(model.slip["turn"].position_mm, rel=0.06)
    assert rot.std(axis=0) == pytest.approx(model.slip["turn"].rotation_deg, rel=0.06)
    rolls = np.degrees([model.sample_roll(rng) for _ in range(4000)])
    assert np.std(rolls) == pytest.approx(model.roll_deg, rel=0.06)


def test_sensor_noise_and_range(model):
    rng = np.random.default_rng(2)
    d = np.full(5000, 20.0)
    r = model.sample_readings(d, rng)
    assert np.std(r) == pytest.approx(model.sensor.noise_mm, rel=0.05)
    far = model.sample_readings(np.array([model.sensor.range_mm[1] + 10, np.nan, 0.0]), rng)
    assert np.all(np.isnan(far))


def test_same_seed_same_draws(model):
    a = [model.sample_slip("handoff", np.random.default_rng(9))[0] for _ in range(3)]
    b = [model.sample_slip("handoff", np.random.default_rng(9))[0] for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_named_failures(model):
    tol = model.tolerance
    assert model.grasp_failure(1, 0.0) is None
    assert model.grasp_failure(1, tol.layer_mm + 0.1) == errors.JAMMED_TURN
    assert model.grasp_failure(1, -tol.layer_mm - 0.1) == errors.MISSED_LAYER
    assert model.grasp_failure(2, -tol.hold_mm - 0.1) == errors.DROPPED_CUBE
    assert model.grasp_failure(2, tol.hold_mm + 5.0) is None
    assert model.turn_blocked(math.radians(tol.turn_deg + 0.5))
    assert not model.turn_blocked(math.radians(tol.turn_deg - 0.5))
    assert set(errors.FAILURE_CAUSES) == {"missed layer", "jammed turn", "dropped cube"}


HOLD = Grasp.parse("-y/r0/d2/C")     # left gripper holds from the robot's left (start of the PR2)
TURN_R = Grasp.parse("+y/r0/d1/C")   # right gripper points into R (R is at -y)


def _turn_cycle(world, pretouch):
    """One FSM-like turn of R by the right gripper; returns the first failure or None."""
    world.transit("right", TURN_R)
    if pretouch:
        world.pretouch("right")
    world.approach("right")
    return world.close("right") or world.turn("right", "R", 90) or world.open("right")


def _run(model, cfg, seed, pretouch, turns=200):
    world = ErrorWorld(model, cfg, np.random.default_rng(seed), {"left": HOLD, "right": None})
    for k in range(turns):
        failure = _turn_cycle(world, pretouch)
        world.home("right")
        if failure:
            return k, failure
    return turns, None


def test_belief_error_is_a_random_walk(model):
    """Without sensing, the cube's pose error after k slips has variance growing like k."""
    spreads = {}
    for k in (5, 20):
        finals = []
        for seed in range(300):
            world = ErrorWorld(model, None, np.random.default_rng(seed), {"left": HOLD, "right": None})
            for _ in range(k):
                world.slip("turn", "left")
            finals.append(world.cube[:3] - world.belief[:3])
        spreads[k] = np.var(np.array(finals), axis=0).sum()
    slip = np.square(model.slip["turn"].position_mm).sum() + np.square(model.drift["turn"].position_mm).sum()
    init = 3 * model.initial_position_mm ** 2
    assert spreads[5] == pytest.approx(init + 5 * slip, rel=0.2)
    assert spreads[20] == pytest.approx(init + 20 * slip, rel=0.2)


def test_pretouch_keeps_long_sequences_alive(model):
    cfg = pt.pretouch_of(load_profile())
    blind = [_run(model, cfg, s, pretouch=False, turns=60)[0] for s in range(40)]
    seeing = [_run(model, cfg, s, pretouch=True, turns=60)[0] for s in range(40)]
    assert np.mean(blind) < 30
    assert np.mean(seeing) == 60


def test_failure_causes_are_named_and_reproducible(model):
    cfg = pt.pretouch_of(load_profile())
    outcomes = [_run(model, cfg, s, pretouch=False, turns=100) for s in range(30)]
    assert {c for _, c in outcomes if c} <= set(errors.FAILURE_CAUSES)
    assert outcomes == [_run(model, cfg, s, pretouch=False, turns=100) for s in range(30)]


def test_misaligned_layer_jams_crossing_turn(model):
    world = ErrorWorld(model, None, np.random.default_rng(0), {"left": HOLD, "right": None})
    world.layers["U"] = math.radians(model.tolerance.turn_deg * 1.5)
    world.transit("right", TURN_R)
    world.grippers["right"].position = world.cube[:3].copy()   # land perfectly
    world.grippers["right"].rotation = world.cube[3:].copy()
    assert world.close("right") is None
    assert world.turn("right", "R", 90) == errors.JAMMED_TURN
    # a turn of the opposite face's axis is not blocked by U's own misalignment
    world2 = ErrorWorld(model, None, np.random.default_rng(0), {"left": HOLD, "right": None})
    world2.layers["R"] = math.radians(model.tolerance.turn_deg * 1.5)
    world2.layers["L"] = math.radians(model.tolerance.turn_deg * 1.5)
    world2.transit("right", TURN_R)
    world2.grippers["right"].position = world2.cube[:3].copy()
    world2.grippers["right"].rotation = world2.cube[3:].copy()
    assert world2.close("right") is None
    assert world2.turn("right", "R", 90) is None


def test_deep_and_shallow_landings(model):
    for shift, cause in ((+5.0, errors.JAMMED_TURN), (-5.0, errors.MISSED_LAYER)):
        world = ErrorWorld(model, None, np.random.default_rng(0), {"left": HOLD, "right": None})
        world.transit("right", TURN_R)
        g = world.grippers["right"]
        g.rotation = world.cube[3:].copy()
        # the right gripper points along +y: moving it +y pushes its pads deeper into R's layer
        g.position = world.cube[:3] + np.array([0.0, shift, 0.0])
        assert world.close("right") == cause
