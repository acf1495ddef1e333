"""The rules (docs/motion.md "Rules") as predicates on grasps (world frame), plus the grasp arithmetic of the
paper's §II that `rubikbot grasps` prints.

Every predicate is a pure function of grasps, the profile's rule parameters and world directions; the
compiler (`rubikbot.motion.compiler`) builds the explicit transition table from them.
"""

from __future__ import annotations

from typing import Any

from rubikbot.cube import FACES
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import DIRECTIONS, dot, normal_of
from rubikbot.motion.profile import ARMS, Arm, Profile, Rules


def reaches(arm: Arm, grasp: Grasp) -> bool:
    """Reach: the arm may point its gripper along this heading."""
    return grasp.heading in arm.headings


def pads_overlap(a: Grasp, b: Grasp) -> bool:
    """The two grasps' pad footprints share a sticker cell."""
    return not a.footprint.isdisjoint(b.footprint)


def palm_on_pads(a: Grasp, b: Grasp) -> bool:
    """One gripper's palm covers a cell on which the other has a pad.

    The palm of a gripper lies over the face it points into, between its fingers and within its
    grasp span (`Grasp.palm_cells`). (Read as "the whole face", this rule would forbid the paper's own
    quarter turns of F while the left hand holds from the side: after a 90-degree roll the turner's
    pads lie on the face the holder's palm looks at, but in a column the palm does not cover.)
    """
    return not a.palm_cells.isdisjoint(b.footprint) or not b.palm_cells.isdisjoint(a.footprint)


def collides(a: Grasp, b: Grasp) -> bool:
    """Collision: same heading, overlapping pads, or a palm against the other's pad face."""
    return a.heading == b.heading or pads_overlap(a, b) or palm_on_pads(a, b)


def holds_alone(grasp: Grasp, rules: Rules) -> bool:
    """Sole hold: one closed gripper alone may hold the cube only at the profile's depths (2)."""
    return grasp.depth in rules.sole_hold_depths


def layer_coords(grasp: Grasp, direction: int) -> set[int]:
    """The layers along world `direction` (+1 = the face with that normal) that the grasp touches."""
    n = DIRECTIONS[direction]
    return {dot(pos, n) for pos in grasp.touches}


def can_hold_for_turn(grasp: Grasp, direction: int) -> bool:
    """Holder for a turn of the face with world normal `direction`: touches no cubie of that layer and
    touches both other layers along the normal."""
    return layer_coords(grasp, direction) == {0, -1}


def can_turn(grasp: Grasp, direction: int, rules: Rules) -> bool:
    """Turner of the face with world normal n: points into it (h = -n) at the profile's turner depth
    and span (depth 1, centre), so it touches only that layer and turns it by a wrist roll."""
    n = DIRECTIONS[direction]
    return (grasp.h == (-n[0], -n[1], -n[2]) and grasp.depth == rules.turner_depth
            and grasp.span == rules.turner_span)


def turn_pair_ok(holder: Grasp, turner: Grasp, direction: int, rules: Rules) -> bool:
    """Hold-and-turn with these two grasps is allowed (collision-free, both roles satisfied)."""
    return (can_hold_for_turn(holder, direction) and can_turn(turner, direction, rules)
            and not collides(holder, turner))


def grasp_counts(profile: Profile) -> dict[str, Any]:
    """The grasp arithmetic of the paper's §II, then what survives each constraint of the profile.

    Ordered two-hand grasps are (left grasp, right grasp) with different headings.
    """
    left, right = profile.arms
    rules = profile.rules
    single = len(GRASPS)
    second = sum(1 for g in GRASPS if g.heading != GRASPS[0].heading)
    pairs = [(a, b) for a in GRASPS for b in GRASPS if a.heading != b.heading]
    reach = [(a, b) for a, b in pairs if reaches(left, a) and reaches(right, b)]
    no_overlap = [(a, b) for a, b in reach if not pads_overlap(a, b)]
    feasible = [(a, b) for a, b in no_overlap if not palm_on_pads(a, b)]
    per_face: dict[str, dict[str, int]] = {}
    o = profile.start.orientation
    for face in FACES:
        d = normal_of(o, face)
        left_holds = sum(1 for a, b in feasible if can_hold_for_turn(a, d) and can_turn(b, d, rules))
        right_holds = sum(1 for a, b in feasible if can_hold_for_turn(b, d) and can_turn(a, d, rules))
        per_face[face] = {"left_holds": left_holds, "right_holds": right_holds,
                          "total": left_holds + right_holds}
    return {
        "robot": profile.name,
        "single_hand": single,
        "second_hand": second,
        "two_hand": len(pairs),
        "reach": {"left": sum(reaches(left, g) for g in GRASPS), "right": sum(reaches(right, g) for g in GRASPS),
                  "two_hand": len(reach)},
        "after_pad_overlap": len(no_overlap),
        "after_palm": len(feasible),
        "two_hand_feasible": len(feasible),
        "sole_hold": sum(holds_alone(g, rules) for g in GRASPS),
        "holder_grasps_per_face": sum(can_hold_for_turn(g, 4) for g in GRASPS),
        "hold_and_turn": per_face,
        "hold_and_turn_total": sum(v["total"] for v in per_face.values()),
    }


__all__ = ["reaches", "pads_overlap", "palm_on_pads", "collides", "holds_alone", "can_hold_for_turn",
           "can_turn", "turn_pair_ok", "grasp_counts", "layer_coords", "ARMS"]
