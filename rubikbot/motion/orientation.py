"""World directions and the 24 orientations of the cube in the world.

World frame (docs/motion.md "Frames and names"): +x forward (away from the robot), +y to the robot's
left, +z up. A direction is one of six unit vectors, named ``"+x" "-x" "+y" "-y" "+z" "-z"`` and
indexed 0..5 in that order.

An orientation is the rotation that carries the cube frame into the world frame. The cube frame is the
world frame at the start: U at +z, F at -x (toward the robot), R at -y, L at +y, B at +x, D at -z.
Each orientation is named by the cube face that points up followed by the face toward the robot:
``"UF"`` is the start; ``"FD"`` has F up and D toward the robot. Index 0 is ``"UF"``.
"""

from __future__ import annotations

from itertools import permutations, product

from rubikbot.cube import FACES

Vec = tuple[int, int, int]

DIRECTION_NAMES: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")
DIRECTIONS: tuple[Vec, ...] = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
DIRECTION_INDEX: dict[Vec, int] = {v: i for i, v in enumerate(DIRECTIONS)}

# The paper's heading names, for reading profiles and printing.
HEADING_ALIASES: dict[str, str] = {"north": "+x", "south": "-x", "west": "+y", "east": "-y",
                                   "up": "+z", "down": "-z"}

# Outward normal of each cube face in the cube frame (= world frame at the start).
FACE_NORMALS: dict[str, Vec] = {"U": (0, 0, 1), "R": (0, -1, 0), "F": (-1, 0, 0),
                                "D": (0, 0, -1), "L": (0, 1, 0), "B": (1, 0, 0)}

Matrix = tuple[Vec, Vec, Vec]  # rows


def neg(v: Vec) -> Vec:
    return (-v[0], -v[1], -v[2])


def dot(a: Vec, b: Vec) -> int:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def apply(m: Matrix, v: Vec) -> Vec:
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


def matmul(a: Matrix, b: Matrix) -> Matrix:
    cols = tuple(zip(*b))
    return tuple(tuple(dot(row, col) for col in cols) for row in a)  # type: ignore[return-value]


def parse_direction(text: str) -> int:
    """Index of a direction given as ``+x``..``-z`` or a paper heading name; ValueError otherwise."""
    key = HEADING_ALIASES.get(text.strip().lower(), text.strip().lower())
    if key not in DIRECTION_NAMES:
        raise ValueError(f"unknown direction {text!r} (expected one of {', '.join(DIRECTION_NAMES)} "
                         f"or {', '.join(HEADING_ALIASES)})")
    return DIRECTION_NAMES.index(key)


def rotation_about(axis: Vec, degrees: int) -> Matrix:
    """The rotation by `degrees` (a multiple of 90) about `axis`, right-hand rule."""
    quarter = (degrees // 90) % 4
    m: Matrix = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    # one quarter turn about a unit axis: v -> axis x v for the perpendicular part
    cols = []
    for e in DIRECTIONS[0::2]:
        along = dot(axis, e)
        perp = tuple(c - along * a for c, a in zip(e, axis))
        q = cross(axis, perp)  # type: ignore[arg-type]
        cols.append(tuple(along * a + qc for a, qc in zip(axis, q)))
    r: Matrix = tuple(zip(*cols))  # type: ignore[assignment]
    for _ in range(quarter):
        m = matmul(r, m)
    return m


def _det(m: Matrix) -> int:
    return dot(m[0], cross(m[1], m[2]))


def _all_rotations() -> tuple[Matrix, ...]:
    found = []
    for perm in permutations(range(3)):
        for signs in product((1, -1), repeat=3):
            rows = []
            for i in range(3):
                row = [0, 0, 0]
                row[perm[i]] = signs[i]
                rows.append(tuple(row))
            m: Matrix = tuple(rows)  # type: ignore[assignment]
            if _det(m) == 1:
                found.append(m)
    identity = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    found.remove(identity)
    return (identity, *found)


ROTATIONS: tuple[Matrix, ...] = _all_rotations()
N_ORIENTATIONS = len(ROTATIONS)  # 24
ROTATION_INDEX: dict[Matrix, int] = {m: i for i, m in enumerate(ROTATIONS)}


def face_at(orientation: int, direction: int) -> str:
    """The cube face whose outward normal points along world `direction` in `orientation`."""
    return FACE_AT[orientation][direction]


def normal_of(orientation: int, face: str) -> int:
    """World direction index of `face`'s outward normal in `orientation`."""
    return NORMAL_OF[orientation][FACES.index(face)]


def _face_tables() -> tuple[tuple[str, ...], ...]:
    table = []
    for m in ROTATIONS:
        row = [""] * 6
        for face, n in FACE_NORMALS.items():
            row[DIRECTION_INDEX[apply(m, n)]] = face
        table.append(tuple(row))
    return tuple(table)


FACE_AT: tuple[tuple[str, ...], ...] = _face_tables()
NORMAL_OF: tuple[tuple[int, ...], ...] = tuple(
    tuple(row.index(f) for f in FACES) for row in FACE_AT)
ORIENTATION_NAMES: tuple[str, ...] = tuple(row[DIRECTION_INDEX[(0, 0, 1)]] + row[DIRECTION_INDEX[(-1, 0, 0)]]
                                           for row in FACE_AT)
ORIENTATION_INDEX: dict[str, int] = {name: i for i, name in enumerate(ORIENTATION_NAMES)}


def parse_orientation(name: str) -> int:
    """Index of an orientation named by (face up, face toward the robot), e.g. ``"UF"``."""
    key = name.strip().upper()
    if key not in ORIENTATION_INDEX:
        raise ValueError(f"unknown orientation {name!r}: expected the face up then the face toward "
                         "the robot, two adjacent faces such as UF, FD or RB")
    return ORIENTATION_INDEX[key]


def rotate(orientation: int, axis: int, degrees: int) -> int:
    """The orientation after rotating the whole cube by `degrees` about world direction `axis`."""
    return ROTATION_INDEX[matmul(rotation_about(DIRECTIONS[axis], degrees), ROTATIONS[orientation])]
