"""Grasp geometry, rule predicates on hand-checked cases, the paper's counts, the profile loader."""

from __future__ import annotations

import json

import pytest
import yaml
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.motion import rules
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import (DIRECTION_INDEX, FACE_AT, N_ORIENTATIONS, ORIENTATION_NAMES,
                                         normal_of, parse_orientation, rotate)
from rubikbot.motion.profile import DEFAULT_PROFILE, ProfileError, load_profile, profile_from_dict

PR2 = load_profile()
UP, DOWN = DIRECTION_INDEX[(0, 0, 1)], DIRECTION_INDEX[(0, 0, -1)]


def g(text: str) -> Grasp:
    return Grasp.parse(text)


def test_120_distinct_grasps_round_trip_ids():
    assert len(GRASPS) == 120
    assert len({x.id for x in GRASPS}) == 120
    for x in GRASPS:
        assert Grasp.parse(x.id) is x
        assert len(x.touches) == 2 * x.depth * len(x.span)
        assert len(x.footprint) == len(x.touches)


@pytest.mark.parametrize("bad", ["", "-y/r0/d2", "+w/r0/d1/C", "-y/r2/d1/C", "-y/r0/d3/C", "-y/r0/d1/X"])
def test_bad_grasp_ids_are_rejected(bad):
    with pytest.raises(ValueError):
        Grasp.parse(bad)


def test_paper_heading_names_are_accepted():
    assert Grasp.parse("east/r0/d2/C") is g("-y/r0/d2/C")


def test_touches_hand_checked():
    # left gripper pointing -y (from the robot's left), pinching along z, two rows deep, centre+(-t)
    x = g("-y/r0/d2/LC")
    assert x.t == (-1, 0, 0)
    assert x.touches == {(xx, yy, zz) for xx in (0, 1) for yy in (1, 0) for zz in (-1, 1)}
    turner = g("+x/r0/d1/C")  # pointing forward into F (normal -x), pads on U and D at the F layer
    assert turner.touches == {(-1, 0, 1), (-1, 0, -1)}


def test_fig2_holder_grasps_for_f_b_r():
    f, b, r = (normal_of(0, face) for face in "FBR")
    lc, c, cr = g("-y/r0/d2/LC"), g("-y/r0/d2/C"), g("-y/r0/d2/CR")
    assert rules.can_hold_for_turn(lc, f) and rules.can_hold_for_turn(lc, r)
    assert not rules.can_hold_for_turn(lc, b)
    assert rules.can_hold_for_turn(cr, b) and not rules.can_hold_for_turn(cr, f)
    assert rules.can_hold_for_turn(c, r) and not rules.can_hold_for_turn(c, f)
    # a one-row grasp never holds two layers of a face it is perpendicular to
    assert not rules.can_hold_for_turn(g("-y/r0/d1/C"), r)
    # pinching across F and B faces touches the F layer
    assert not rules.can_hold_for_turn(g("-y/r1/d2/LC"), f)


def test_turner_and_collision_cases():
    rl = PR2.rules
    f = normal_of(0, "F")
    holder = g("-y/r0/d2/LC")
    assert rules.can_turn(g("+x/r0/d1/C"), f, rl)
    assert not rules.can_turn(g("+x/r0/d2/C"), f, rl)
    assert not rules.can_turn(g("-x/r0/d1/C"), f, rl)
    assert rules.turn_pair_ok(holder, g("+x/r0/d1/C"), f, rl)
    # roll 1 puts the turner's pads on L, in the F column, which the holder's palm does not cover
    assert not rules.palm_on_pads(holder, g("+x/r1/d1/C"))
    assert rules.turn_pair_ok(holder, g("+x/r1/d1/C"), f, rl)
    # a pad on L in the middle column is under the palm of a centred holder
    assert rules.palm_on_pads(g("-y/r0/d2/C"), g("+x/r1/d2/C"))
    assert not rules.turn_pair_ok(g("-y/r0/d2/C"), g("+x/r0/d1/C"), f, rl)  # C holds the F layer
    # same heading always collides; overlapping pads collide
    assert rules.collides(g("-y/r0/d2/LC"), g("-y/r1/d1/C"))
    assert rules.pads_overlap(g("+x/r0/d2/C"), g("-x/r0/d2/C"))
    assert not rules.collides(holder, g("+y/r1/d2/C"))


def test_sole_hold_needs_depth_two():
    assert rules.holds_alone(g("-y/r0/d2/C"), PR2.rules)
    assert not rules.holds_alone(g("-y/r0/d1/C"), PR2.rules)


def test_rolled_grasps():
    x = g("-y/r0/d2/LC")
    assert x.rolled(180) is g("-y/r0/d2/CR")
    assert x.rolled(90).roll == 1 and x.rolled(-90).roll == 1
    assert x.rolled(90).rolled(-90) is x
    t = g("+x/r0/d1/C")
    assert t.rolled(90) is g("+x/r1/d1/C") and t.rolled(180) is t


def test_orientations():
    assert N_ORIENTATIONS == 24 and len(set(ORIENTATION_NAMES)) == 24
    assert ORIENTATION_NAMES[0] == "UF" and parse_orientation("uf") == 0
    assert "".join(FACE_AT[0][DIRECTION_INDEX[v]] for v in
                   [(0, 0, 1), (0, -1, 0), (-1, 0, 0), (0, 0, -1), (0, 1, 0), (1, 0, 0)]) == "URFDLB"
    # rotating the cube +90 about +z (seen from above, counter-clockwise) brings L toward the robot
    assert ORIENTATION_NAMES[rotate(0, UP, 90)] == "UL"
    for o in range(24):
        assert rotate(rotate(o, UP, 90), UP, -90) == o
        assert rotate(o, DOWN, 90) == rotate(o, UP, -90)
    with pytest.raises(ValueError):
        parse_orientation("UD")


def test_paper_counts():
    c = rules.grasp_counts(PR2)
    assert (c["single_hand"], c["second_hand"], c["two_hand"]) == (120, 100, 12000)
    assert c["reach"]["left"] == c["reach"]["right"] == 100
    assert c["two_hand"] >= c["reach"]["two_hand"] >= c["after_pad_overlap"] >= c["two_hand_feasible"] > 0
    # R can only be turned by the right arm (it must point +y) and L only by the left
    assert c["hold_and_turn"]["R"]["right_holds"] == 0 and c["hold_and_turn"]["R"]["left_holds"] > 0
    assert c["hold_and_turn"]["L"]["left_holds"] == 0
    assert c["holder_grasps_per_face"] == 18  # 8 from the side, 10 from the opposite face


def test_profile_loads_with_sections():
    assert PR2.name == "pr2"
    assert PR2.start.grasps == (g("-y/r0/d2/C").index, None)
    assert isinstance(PR2.error_model, type(PR2.pretouch))
    assert PR2.fsm["left"].faces == "FBR"


def _pr2_data():
    return yaml.safe_load(DEFAULT_PROFILE.read_text())


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["durations"].__setitem__("close_s", -1), "durations.close_s"),
    (lambda d: d["durations"].pop("open_s"), "durations.open_s"),
    (lambda d: d["arms"]["left"].__setitem__("headings", ["+q"]), "arms.left.headings"),
    (lambda d: d["arms"].pop("right"), "arms"),
    (lambda d: d["start"].__setitem__("left", "-y/r0/d9/C"), "start.left"),
    (lambda d: d["start"].__setitem__("left", "+y/r0/d2/C"), "start.left"),
    (lambda d: d["rules"].__setitem__("turn_angles", [45]), "rules.turn_angles"),
    (lambda d: d["fsm"]["left"].__setitem__("faces", "FB"), "fsm"),
    (lambda d: d.__setitem__("error_model", [1, 2]), "error_model"),
])
def test_bad_profiles_name_the_key(edit, key):
    data = _pr2_data()
    edit(data)
    with pytest.raises(ProfileError, match=f"my.yaml: {key}"):
        profile_from_dict(data, "my.yaml")


def test_profile_file_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ProfileError, match="bad.yaml: not valid YAML"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(tmp_path / "missing.yaml")


def test_grasps_cli_json_and_table():
    runner = CliRunner()
    result = runner.invoke(main, ["grasps", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert (data["single_hand"], data["second_hand"], data["two_hand"]) == (120, 100, 12000)
    assert data["two_hand_feasible"] == rules.grasp_counts(PR2)["two_hand_feasible"]
    result = runner.invoke(main, ["grasps"])
    assert result.exit_code == 0 and "12,000" in result.output


def test_grasps_cli_bad_robot(tmp_path):
    bad = tmp_path / "r.yaml"
    bad.write_text("name: x\n")
    result = CliRunner().invoke(main, ["grasps", "--robot", str(bad)])
    assert result.exit_code == 2
    assert "r.yaml: arms" in result.output and "Traceback" not in result.output
