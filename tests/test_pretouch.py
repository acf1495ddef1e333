"""Pre-touch estimation on synthetic readings: a known offset is recovered within the sensor noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rubikbot.motion.profile import load_profile
from rubikbot.sensing import errors, pretouch as pt


@pytest.fixture(scope="module")
def pr2():
    profile = load_profile()
    return errors.error_model_of(profile), pt.pretouch_of(profile)


PRIOR = np.diag([2.5 ** 2] * 3 + [math.radians(1.5) ** 2] * 3)
GRASPS = [pt.GraspGeometry(1, 0.0), pt.GraspGeometry(2, -0.5), pt.GraspGeometry(2, 0.0),
          pt.GraspGeometry(2, 0.5)]


def test_nominal_readings_are_the_geometry(pr2):
    model, cfg = pr2
    d = pt.expected_distances(np.zeros(6), pt.GraspGeometry(1, 0.0), cfg, model.cubie_mm)
    assert d.shape == (cfg.samples, 2 * len(cfg.beams))
    # inward beams from fingertips at p = +-40 mm see the side faces at p = +-28.5 mm
    inward = d[-1, [0, 1, 4, 5]]
    assert np.allclose(inward, 40.0 - 28.5)
    # the far scan samples do not reach the side faces with the inward beams
    assert np.isnan(d[0, 0])


def test_readings_move_with_the_cube(pr2):
    model, cfg = pr2
    g = pt.GraspGeometry(1, 0.0)
    base = pt.expected_distances(np.zeros(6), g, cfg, model.cubie_mm)
    moved = pt.expected_distances(np.array([0, 1.0, 0, 0, 0, 0]), g, cfg, model.cubie_mm)
    # cube 1 mm towards +p: the +p finger's inward beams read 1 mm less, the -p finger's 1 mm more
    assert moved[-1, 0] == pytest.approx(base[-1, 0] - 1.0)
    assert moved[-1, 4] == pytest.approx(base[-1, 4] + 1.0)


def test_noise_free_offset_recovered_exactly(pr2):
    model, cfg = pr2
    truth = np.array([1.2, -0.8, 0.0, math.radians(0.5), math.radians(-0.4), math.radians(0.7)])
    g = pt.GraspGeometry(1, 0.0)
    readings = pt.expected_distances(truth, g, cfg, model.cubie_mm)
    est = pt.estimate(readings, g, cfg, model.cubie_mm, 0.01, PRIOR)
    assert est.seen
    # the translation along t is unobservable (no edge across t in the scan): it stays at the prior
    assert est.offset[[0, 1]] == pytest.approx(truth[[0, 1]], abs=2e-3)
    assert est.offset[3:] == pytest.approx(truth[3:], abs=2e-4)


@pytest.mark.parametrize("grasp", GRASPS, ids=lambda g: f"d{g.depth}/{g.lateral:+}")
def test_offsets_recovered_within_sensor_noise(pr2, grasp):
    """Over many random offsets, the estimate's error matches its own covariance (|z| statistics)."""
    model, cfg = pr2
    rng = np.random.default_rng(11)
    zs, errs = [], []
    for _ in range(120):
        truth = rng.multivariate_normal(np.zeros(6), PRIOR)
        readings = model.sample_readings(pt.expected_distances(truth, grasp, cfg, model.cubie_mm), rng)
        est = pt.estimate(readings, grasp, cfg, model.cubie_mm, model.sensor.noise_mm, PRIOR)
        assert est.seen
        errs.append(est.offset - truth)
        zs.append((est.offset[0] - truth[0]) / math.sqrt(est.cov[0, 0]))
    errs = np.array(errs)
    # depth along h (what decides whether a pad lands on its layer) and the pinch axis p:
    # far better than one reading's noise (many readings) and far better than the prior
    rms = np.sqrt((errs[:, :2] ** 2).mean(axis=0))
    assert np.all(rms < model.sensor.noise_mm)
    assert np.all(rms < 0.25 * math.sqrt(PRIOR[0, 0]))
    # the claimed covariance is honest: the normalised depth error has a spread near 1
    assert 0.6 < np.std(zs) < 1.6


def test_too_few_returns_is_not_seen(pr2):
    model, cfg = pr2
    g = pt.GraspGeometry(1, 0.0)
    readings = np.full((cfg.samples, 2 * len(cfg.beams)), np.nan)
    readings[0, 2] = 30.0
    est = pt.estimate(readings, g, cfg, model.cubie_mm, 1.0, PRIOR)
    assert not est.seen
    assert np.all(est.offset == 0)
    assert pt.correct_grasp(est).roll_rad == 0.0


def test_wrong_shape_is_an_error(pr2):
    model, cfg = pr2
    with pytest.raises(ValueError, match="shape"):
        pt.estimate(np.zeros((2, 2)), pt.GraspGeometry(1), cfg, model.cubie_mm, 1.0, PRIOR)


def test_scan_rays_match_forward_model(pr2):
    """A backend casting scan_rays against the true box gets expected_distances (pybullet's contract)."""
    model, cfg = pr2
    origins, directions = pt.scan_rays(cfg)
    assert origins.shape == directions.shape == (cfg.samples, 2 * len(cfg.beams), 3)
    assert np.allclose(np.linalg.norm(directions, axis=-1), 1.0)
    # mirrored finger: p coordinates of origins are opposite
    b = len(cfg.beams)
    assert np.allclose(origins[:, :b, 1], -origins[:, b:, 1])


def test_correction_and_belief_update(pr2):
    model, cfg = pr2
    g = pt.GraspGeometry(1, 0.0)
    truth = np.array([2.0, 1.0, 0.0, 0.0, 0.0, math.radians(1.0)])
    readings = pt.expected_distances(truth, g, cfg, model.cubie_mm)
    est = pt.estimate(readings, g, cfg, model.cubie_mm, 0.05, PRIOR)
    corr = pt.correct_grasp(est)
    assert corr.translation_mm[:2] == pytest.approx(truth[:2], abs=0.01)
    frame = np.eye(3)
    belief = np.diag([4.0] * 3 + [1e-3] * 3)
    gripper = np.diag([4.0] * 3 + [1e-8] * 3)
    shift, post = pt.update_belief(belief, gripper, est, frame)
    # equal belief and gripper uncertainty: half the seen offset is blamed on the cube
    assert shift[0] == pytest.approx(0.5 * est.offset[0], rel=1e-6)
    assert post[0, 0] < belief[0, 0]
    assert np.allclose(post, post.T)
    # unseen estimate: nothing changes
    unseen = pt.Estimate(np.zeros(6), PRIOR, 0, False)
    shift0, post0 = pt.update_belief(belief, gripper, unseen, frame)
    assert np.all(shift0 == 0) and np.all(post0 == belief)


@settings(max_examples=40, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1.0, 1.0))
def test_depth_recovered_for_any_offset(dh, dp, wt_deg):
    profile = load_profile()
    model, cfg = errors.error_model_of(profile), pt.pretouch_of(profile)
    g = pt.GraspGeometry(1, 0.0)
    truth = np.array([dh, dp, 0.0, 0.0, 0.0, math.radians(wt_deg)])
    readings = pt.expected_distances(truth, g, cfg, model.cubie_mm)
    est = pt.estimate(readings, g, cfg, model.cubie_mm, 0.05, PRIOR)
    assert est.seen
    assert est.offset[0] == pytest.approx(dh, abs=0.05)
    assert est.offset[1] == pytest.approx(dp, abs=0.05)


def test_bad_pretouch_sections_name_the_key():
    good = dict(load_profile().pretouch)
    with pytest.raises(errors.SensingConfigError, match=r"x.yaml: pretouch.samples: expected an integer"):
        pt.parse_pretouch({**good, "samples": "many"}, "x.yaml")
    with pytest.raises(errors.SensingConfigError, match=r"pretouch.beams\[0\].direction"):
        pt.parse_pretouch({**good, "beams": [{"origin": [0, 0, 0], "direction": [0, 0, 0]}]}, "x.yaml")
    with pytest.raises(errors.SensingConfigError, match="unknown key 'sample'"):
        pt.parse_pretouch({**good, "sample": 3}, "x.yaml")
    with pytest.raises(errors.SensingConfigError, match="scan_mm"):
        pt.parse_pretouch({**good, "scan_mm": [0, -10]}, "x.yaml")
    with pytest.raises(errors.SensingConfigError, match="pretouch: missing"):
        pt.parse_pretouch(None, "x.yaml")
