"""The compiled transition table: determinism, caching, soundness of every edge, the search API."""

from __future__ import annotations

import random

import numpy as np
import pytest

from rubikbot.cube import Cube, Move
from rubikbot.motion import rules
from rubikbot.motion.compiler import (AWAY, CLOSED, K_REORIENT, K_TURN, cheapest_turns, compile_table,
                                      expand_actions, status_grasp, status_mode, table_version)
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.model import load_model
from rubikbot.motion.orientation import ORIENTATION_NAMES
from rubikbot.motion.plan import KINDS, Plan
from rubikbot.motion.profile import load_profile
from rubikbot.motion.validate import validate

MODEL = load_model()
TABLE = MODEL.table


def test_compiler_is_deterministic_and_cache_matches(tmp_path, monkeypatch):
    profile = load_profile()
    a = compile_table(profile, use_cache=False).arrays
    b = compile_table(profile, use_cache=False).arrays
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    built = compile_table(profile).arrays          # builds and writes the cache
    assert list(tmp_path.glob("motion-pr2-*.tables"))
    loaded = compile_table(profile).arrays         # reads it back
    for key in a:
        assert np.array_equal(loaded[key], a[key]) and np.array_equal(built[key], a[key])


def test_version_follows_the_profile():
    profile = load_profile()
    faster = profile.__class__(**{**profile.__dict__,
                                  "durations": profile.durations.__class__(
                                      **{**profile.durations.__dict__, "close_s": 0.5})})
    assert table_version(faster) != table_version(profile)


def test_every_configuration_is_valid():
    rl = MODEL.profile.rules
    left, right = MODEL.profile.arms
    for sl, sr in TABLE.configs:
        gl, gr = status_grasp(sl), status_grasp(sr)
        closed = [g for s, g in ((sl, gl), (sr, gr)) if status_mode(s) == CLOSED]
        assert closed, "the cube must be held"
        if len(closed) == 1:
            assert rules.holds_alone(GRASPS[closed[0]], rl)
        if gl >= 0:
            assert left.reaches(GRASPS[gl])
        if gr >= 0:
            assert right.reaches(GRASPS[gr])
        if gl >= 0 and gr >= 0:
            assert not rules.collides(GRASPS[gl], GRASPS[gr])


def test_turn_and_reorient_edges_obey_the_rules():
    rl = MODEL.profile.rules
    kinds = TABLE.arrays["kind"]
    assert (kinds == K_TURN).any() and (kinds == K_REORIENT).any()
    for cfg, (sl, sr) in enumerate(TABLE.configs):
        for e in range(TABLE.offsets[cfg], TABLE.offsets[cfg + 1]):
            kind, arm, target, duration, grasp, direction, angle = TABLE.edge(e)
            assert duration > 0
            mine, other = (sl, sr) if arm == 0 else (sr, sl)
            if kind == K_TURN:
                assert rules.can_turn(GRASPS[grasp], direction, rl)
                assert rules.can_hold_for_turn(GRASPS[status_grasp(other)], direction)
                assert status_mode(other) == CLOSED
            elif kind == K_REORIENT:
                assert other == AWAY and GRASPS[grasp].depth == 2 and GRASPS[grasp].span == "C"
            # only the moving gripper changes
            tl, tr = TABLE.configs[target]
            assert (tr == sr) if arm == 0 else (tl == sl)


def test_successors_map_turns_to_cube_faces():
    s = TABLE.start_state
    o, left, right = TABLE.split(s)
    assert ORIENTATION_NAMES[o] == "UF" and right == AWAY
    opts = cheapest_turns(TABLE, s, "R")
    assert opts and opts[0].edges[-1].kind == K_TURN and opts[0].edges[-1].move == Move.parse("R").index
    assert [x.cost for x in opts] == sorted(x.cost for x in opts)
    # the cheapest R from the start: the free right hand comes in and turns (no handoff needed)
    assert [KINDS[e.kind] for e in opts[0].edges] == ["transit", "approach", "close", "turn"]


def test_reorient_changes_the_face_at_a_world_position():
    s = TABLE.start_state
    reo = [e for e in TABLE.successors(s) if e.kind == K_REORIENT]
    assert reo
    names = {ORIENTATION_NAMES[e.target // TABLE.n_configs] for e in reo}
    assert "UF" not in names and len(names) == len(reo)


@pytest.mark.parametrize("seed", range(3))
def test_chained_cheapest_turns_give_valid_plans(seed):
    """A greedy sequential planner built from the public API only yields a valid plan."""
    rng = random.Random(seed)
    turns = [Move.from_index(rng.randrange(18)) for _ in range(6)]
    cube = Cube.solved().apply([m.inverse() for m in reversed(turns)])
    state = TABLE.start_state
    actions = []
    for m in turns:
        best = cheapest_turns(TABLE, state, m, k=1)[0]
        acts, state = expand_actions(TABLE, state, best.edges)
        actions += acts
    plan = Plan("greedy-test", "pr2", tuple(str(m) for m in turns), tuple(actions), facelets=cube.facelets)
    validate(plan, MODEL)
