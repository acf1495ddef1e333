"""Single-hand grasps of a parallel-jaw gripper on the cube (docs/motion.md "Grasps", the paper's §II).

A grasp is given in the world frame: the gripper's heading ``h`` (the direction it points while
approaching), its roll (which of the two axes perpendicular to ``h`` is the pinch axis ``p``), and a
grasp point on the pad faces: depth 1 or 2 rows from the approach edge and a lateral span along
``t = h x p`` (``L`` = the -t column, ``C`` = the middle, ``R`` = the +t column, ``LC``, ``CR``).
6 headings x 2 rolls x 2 depths x 5 spans = 120 grasps, indexed 0..119 in that order.

Printable id: ``"<heading>/r<roll>/d<depth>/<span>"``, e.g. ``"-y/r0/d2/LC"``: pointing to the robot's
right (so approaching from the left), pinching along z (pads on U and D at the start), two rows deep,
covering the middle and the -t column. `Grasp.parse` reads it back.

Roll 0 pinches along the first axis of (z, x, y) that is perpendicular to the heading, roll 1 along the
second; the sign of ``p`` is always positive (a parallel jaw is symmetric under a 180-degree roll).

Cubie positions are integer vectors with coordinates -1, 0, 1 in the world frame (the cube sits at the
origin whatever its orientation, so grasp geometry does not depend on the orientation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rubikbot.motion.orientation import (DIRECTION_INDEX, DIRECTION_NAMES, DIRECTIONS, Vec, apply, cross,
                                         dot, parse_direction, rotation_about)

SPANS: dict[str, tuple[int, ...]] = {"L": (-1,), "C": (0,), "R": (1,), "LC": (-1, 0), "CR": (0, 1)}
SPAN_NAMES: tuple[str, ...] = ("L", "C", "R", "LC", "CR")
DEPTHS: tuple[int, ...] = (1, 2)
ROLLS: tuple[int, ...] = (0, 1)
N_GRASPS = 6 * 2 * 2 * 5
_MIRROR = {"L": "R", "C": "C", "R": "L", "LC": "CR", "CR": "LC"}

Cell = tuple[Vec, Vec]  # (outward normal of the face, position of the cubie carrying the sticker)


def pinch_axis(heading: Vec, roll: int) -> Vec:
    """The pinch axis p of `roll` for `heading` (a positive unit axis perpendicular to the heading)."""
    order = ((0, 0, 1), (1, 0, 0), (0, 1, 0))
    candidates = [a for a in order if dot(a, heading) == 0]
    return candidates[roll]


@dataclass(frozen=True)
class Grasp:
    """One single-hand grasp; build with `Grasp.make`, `Grasp.parse` or `GRASPS[index]`."""

    heading: int                 # direction index of h
    roll: int                    # 0 or 1
    depth: int                   # 1 or 2 rows from the approach edge
    span: str                    # one of SPAN_NAMES
    h: Vec = field(repr=False, compare=False)
    p: Vec = field(repr=False, compare=False)
    t: Vec = field(repr=False, compare=False)
    touches: frozenset[Vec] = field(repr=False, compare=False)
    """Cubies under the pads: p-coordinate +-1, h-coordinate in the `depth` layers nearest the
    approach side, t-coordinate in the span."""
    footprint: frozenset[Cell] = field(repr=False, compare=False)
    """The sticker cells the two pads cover on the faces perpendicular to p."""
    palm_cells: frozenset[Cell] = field(repr=False, compare=False)
    """The cells of the face the gripper points into that its palm covers: between the fingers
    (every p-coordinate) and within the span along t."""

    @classmethod
    def make(cls, heading: int, roll: int, depth: int, span: str) -> "Grasp":
        if heading not in range(6) or roll not in ROLLS or depth not in DEPTHS or span not in SPANS:
            raise ValueError(f"no grasp with heading {heading}, roll {roll}, depth {depth}, span {span!r}")
        h = DIRECTIONS[heading]
        p = pinch_axis(h, roll)
        t = cross(h, p)
        h_layers = (-1,) if depth == 1 else (-1, 0)
        touches = set()
        for a in (-1, 1):
            for b in h_layers:
                for c in SPANS[span]:
                    touches.add(tuple(a * pi + b * hi + c * ti for pi, hi, ti in zip(p, h, t)))
        cells = set()
        for pos in touches:
            side = dot(pos, p)
            cells.add(((side * p[0], side * p[1], side * p[2]), pos))
        palm = set()
        for a in (-1, 0, 1):
            for c in SPANS[span]:
                pos = tuple(a * pi - hi + c * ti for pi, hi, ti in zip(p, h, t))
                palm.add(((-h[0], -h[1], -h[2]), pos))
        return cls(heading, roll, depth, span, h, p, t, frozenset(touches), frozenset(cells),
                   frozenset(palm))

    @property
    def index(self) -> int:
        return ((self.heading * 2 + self.roll) * 2 + (self.depth - 1)) * 5 + SPAN_NAMES.index(self.span)

    @property
    def id(self) -> str:
        return f"{DIRECTION_NAMES[self.heading]}/r{self.roll}/d{self.depth}/{self.span}"

    @property
    def palm(self) -> Vec:
        """Outward normal of the face the palm side looks at (the face the gripper points into)."""
        return (-self.h[0], -self.h[1], -self.h[2])

    @property
    def pad_faces(self) -> tuple[Vec, Vec]:
        return self.p, (-self.p[0], -self.p[1], -self.p[2])

    @classmethod
    def parse(cls, text: str) -> "Grasp":
        """Read an id such as ``"-y/r0/d2/LC"``; ValueError naming what is wrong otherwise."""
        parts = text.strip().split("/")
        if len(parts) != 4:
            raise ValueError(f"bad grasp id {text!r}: expected heading/rN/dN/SPAN, e.g. -y/r0/d2/LC")
        heading_s, roll_s, depth_s, span = parts
        heading = parse_direction(heading_s)
        if roll_s not in ("r0", "r1"):
            raise ValueError(f"bad grasp id {text!r}: roll must be r0 or r1")
        if depth_s not in ("d1", "d2"):
            raise ValueError(f"bad grasp id {text!r}: depth must be d1 or d2")
        span = span.upper()
        if span not in SPANS:
            raise ValueError(f"bad grasp id {text!r}: span must be one of {', '.join(SPAN_NAMES)}")
        return GRASPS[cls.make(heading, int(roll_s[1]), int(depth_s[1]), span).index]

    def __str__(self) -> str:
        return self.id

    def rolled(self, degrees: int) -> "Grasp":
        """This gripper's grasp in the world after its wrist rolls by `degrees` about its heading
        while closed (the touched cubies rotate with it)."""
        r = rotation_about(self.h, degrees)
        moved = frozenset(apply(r, v) for v in self.touches)
        return BY_TOUCHES[(self.heading, self.depth, moved)]

    def mirrored(self) -> "Grasp":
        return GRASPS[Grasp.make(self.heading, self.roll, self.depth, _MIRROR[self.span]).index]


def _all() -> tuple[Grasp, ...]:
    out = []
    for heading in range(6):
        for roll in ROLLS:
            for depth in DEPTHS:
                for span in SPAN_NAMES:
                    out.append(Grasp.make(heading, roll, depth, span))
    assert all(g.index == i for i, g in enumerate(out))
    return tuple(out)


GRASPS: tuple[Grasp, ...] = _all()
BY_TOUCHES: dict[tuple[int, int, frozenset[Vec]], Grasp] = {}
for _g in GRASPS:
    # symmetric spans (C) give the same contact under both signs of p; keep the first (canonical) one
    BY_TOUCHES.setdefault((_g.heading, _g.depth, _g.touches), _g)
del _g


def grasp_index(text: str) -> int:
    return Grasp.parse(text).index


__all__ = ["Grasp", "GRASPS", "N_GRASPS", "SPANS", "SPAN_NAMES", "grasp_index", "pinch_axis",
           "DIRECTION_INDEX"]
