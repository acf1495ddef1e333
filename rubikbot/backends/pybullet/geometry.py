"""Pure geometry of the physical cube: lattice, face axes, facelet cells, rotations (no pybullet here).

The cube frame is fixed to the cube's hidden core. Its axes coincide with the world axes in the start
orientation of docs/motion.md, "Frames and names": U is +z, F is −x (toward the robot), R is −y, B is +x, L is +y, D is −z.
Cubies sit on the integer lattice {−1, 0, 1}³ without the origin, in units of the cubie pitch.

Facelets follow Kociemba's order: each face is read in rows from the top, as seen from outside, with the
net orientation of the facelet format (U seen from above with B at the top, D seen from below with F at
the top, the four side faces with U at the top). A face's reading frame is (`up`, `right`) with
`right = up × normal`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

FACES = "URFDLB"

#: Outward normal of each face in the cube frame.
NORMALS: dict[str, np.ndarray] = {
    "U": np.array([0, 0, 1]), "D": np.array([0, 0, -1]),
    "F": np.array([-1, 0, 0]), "B": np.array([1, 0, 0]),
    "R": np.array([0, -1, 0]), "L": np.array([0, 1, 0]),
}

#: The "up" direction of each face's 3×3 reading grid (top row first).
UPS: dict[str, np.ndarray] = {
    "U": np.array([1, 0, 0]), "D": np.array([-1, 0, 0]),
    "F": np.array([0, 0, 1]), "B": np.array([0, 0, 1]),
    "R": np.array([0, 0, 1]), "L": np.array([0, 0, 1]),
}


def right_of(face: str) -> np.ndarray:
    """The "right" direction of a face's reading grid (column order)."""
    return np.cross(UPS[face], NORMALS[face])


#: The 26 cubie lattice positions (the origin is the hidden core).
LATTICE: tuple[tuple[int, int, int], ...] = tuple(
    c for c in itertools.product((-1, 0, 1), repeat=3) if c != (0, 0, 0))


def face_of_normal(v: np.ndarray, tol: float = 0.5) -> str | None:
    """The face whose outward normal is nearest to the unit vector v (None if none within tol)."""
    best, best_dot = None, -2.0
    for f, n in NORMALS.items():
        d = float(np.dot(v, n))
        if d > best_dot:
            best, best_dot = f, d
    return best if best_dot >= 1.0 - tol else None


def facelet_cells() -> list[tuple[str, int, tuple[int, int, int]]]:
    """For each of the 54 facelets in Kociemba order: (face, index 0..8, cubie lattice position)."""
    cells = []
    for f in FACES:
        n, up, right = NORMALS[f], UPS[f], right_of(f)
        for i in range(9):
            row, col = divmod(i, 3)
            pos = n + up * (1 - row) + right * (col - 1)
            cells.append((f, i, tuple(int(v) for v in pos)))
    return cells


FACELET_CELLS = facelet_cells()


def facelet_name(k: int) -> str:
    """`U1`..`B9` for facelet index 0..53."""
    return f"{FACES[k // 9]}{k % 9 + 1}"


def layer_of(face: str) -> list[tuple[int, int, int]]:
    """The 9 lattice positions of a face's layer."""
    n = NORMALS[face]
    return [c for c in LATTICE if int(np.dot(c, n)) == 1]


def home_stickers(cell: tuple[int, int, int]) -> list[str]:
    """The faces a cubie at `cell` shows in the solved cube (1 for centres, 2 edges, 3 corners)."""
    return [f for f, n in NORMALS.items() if int(np.dot(cell, n)) == 1]


# ------------------------------------------------------------------------------------------------
# Rotations: matrices and pybullet-order quaternions (x, y, z, w).


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis by angle (radians, right hand rule)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    m = np.asarray(m, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def matrix_from_quat(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotation_angle(m: np.ndarray) -> float:
    """The angle (radians, 0..π) of a rotation matrix."""
    c = (np.trace(m) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def nearest_lattice_rotation(m: np.ndarray) -> np.ndarray:
    """The signed permutation matrix (one of the 24 proper rotations) nearest to m."""
    out = np.zeros((3, 3))
    used_rows: set[int] = set()
    # Greedy on the largest entries is exact for matrices within 45° of a lattice rotation.
    order = sorted(((abs(m[i, j]), i, j) for i in range(3) for j in range(3)), reverse=True)
    used_cols: set[int] = set()
    for _, i, j in order:
        if i in used_rows or j in used_cols:
            continue
        out[i, j] = 1.0 if m[i, j] >= 0 else -1.0
        used_rows.add(i)
        used_cols.add(j)
    if np.linalg.det(out) < 0:  # pragma: no cover - only for matrices far from any rotation
        raise ValueError("matrix is not near a proper lattice rotation")
    return out


def turn_angle(turns: int) -> float:
    """Signed rotation (radians) about a face's outward normal for `turns` clockwise quarter turns.

    Clockwise as seen from outside the face is a negative rotation about the outward normal; a half
    turn is −π (either sense gives the same lattice).
    """
    return {1: -math.pi / 2, 2: -math.pi, 3: math.pi / 2}[turns]


def facelets_from_cubies(poses: dict[tuple[int, int, int], tuple[tuple[int, int, int], np.ndarray]],
                         symbols: str = FACES) -> str:
    """The facelet string of a cube whose cubies are at lattice poses.

    `poses` maps each cubie's home cell to (current cell, rotation from its home orientation), both in
    the cube frame. The sticker a cubie shows toward a face normal n is the one that faced R⁻¹n at home.
    """
    by_cell = {cell: (home, rot) for home, (cell, rot) in poses.items()}
    if len(by_cell) != 26:
        raise ValueError("two cubies share a lattice cell")
    out = []
    for face, _i, cell in FACELET_CELLS:
        if cell not in by_cell:
            raise ValueError(f"no cubie at cell {cell}: the cube is off the lattice")
        _home, rot = by_cell[cell]
        home_dir = np.asarray(rot).T @ NORMALS[face]
        home_face = face_of_normal(home_dir, tol=0.1)
        if home_face is None:
            raise ValueError(f"cubie at {cell} is not aligned with the lattice")
        out.append(symbols[FACES.index(home_face)])
    return "".join(out)


def turned_poses(poses, face: str, turns: int):
    """Apply a face turn to lattice poses (see facelets_from_cubies) and return the new poses."""
    n = NORMALS[face]
    r = np.rint(axis_angle(n, turn_angle(turns))).astype(int)
    out = {}
    for home, (cell, rot) in poses.items():
        if int(np.dot(cell, n)) == 1:
            out[home] = (tuple(int(v) for v in r @ np.array(cell)), r @ rot)
        else:
            out[home] = (cell, rot)
    return out


def solved_poses():
    return {c: (c, np.eye(3, dtype=int)) for c in LATTICE}


def poses_from_facelets(facelets: str) -> dict[tuple[int, int, int], tuple[tuple[int, int, int], np.ndarray]]:
    """Lattice poses of the 26 cubies (home cell -> (cell, rotation)) for a facelet string in face
    letters URFDLB (the inverse of `facelets_from_cubies`)."""
    at: dict[tuple[int, int, int], dict[str, str]] = {}
    for k, (face, _i, cell) in enumerate(FACELET_CELLS):
        at.setdefault(cell, {})[face] = facelets[k]
    poses = {}
    for cell, shown in at.items():
        home = tuple(int(v) for v in sum(NORMALS[s] for s in shown.values()))
        # rotation taking each home sticker direction to where it shows now
        src = np.array([NORMALS[s] for s in shown.values()], dtype=float)
        dst = np.array([NORMALS[f] for f in shown], dtype=float)
        if len(shown) == 1:  # a centre: it never leaves its face in a face-turn cube
            rot = np.eye(3) if shown[next(iter(shown))] == next(iter(shown)) else None
            if rot is None:
                raise ValueError("centre facelets must name their own face")
        else:
            if len(shown) == 2:
                src = np.vstack([src, np.cross(src[0], src[1])])
                dst = np.vstack([dst, np.cross(dst[0], dst[1])])
            rot = np.rint(dst.T @ np.linalg.pinv(src.T)).astype(int)
        poses[home] = (cell, rot)
    return poses
