"""The 16 symmetries of the cube that keep the U-D axis (group D4h), at cubie level.

Reflections need corner orientations 3..5 ("mirrored"), so this module has its own multiplication
for corners. Conjugation is `conj(x, s) = S_s * x * S_s^-1`; a symmetry class is represented by
the smallest coordinate in it, and `sym` of a raw coordinate is an s with `conj(x, s) == rep`.
"""

from __future__ import annotations

import numpy as np

N_SYM = 16

# Generators: rotation by 180 degrees about the F-B axis, by 90 degrees about the U-D axis,
# and the reflection through the R-L plane.
_S_F2 = ((5, 4, 7, 6, 1, 0, 3, 2), (0,) * 8,
         (6, 5, 4, 7, 2, 1, 0, 3, 9, 8, 11, 10), (0,) * 12)
_S_U4 = ((3, 0, 1, 2, 7, 4, 5, 6), (0,) * 8,
         (3, 0, 1, 2, 7, 4, 5, 6, 11, 8, 9, 10), (0,) * 8 + (1,) * 4)
_S_LR2 = ((1, 0, 3, 2, 5, 4, 7, 6), (3,) * 8,
          (2, 1, 0, 3, 6, 5, 4, 7, 9, 8, 11, 10), (0,) * 12)

_IDENTITY = (tuple(range(8)), (0,) * 8, tuple(range(12)), (0,) * 12)


def _corner_ori(a: int, b: int) -> int:
    """Orientation of a product: a from the left factor, b from the right (values 0..5)."""
    if a < 3 and b < 3:
        return (a + b) % 3
    if a < 3:
        return 3 + (a + b) % 3
    if b < 3:
        return 3 + (a - b) % 3
    return (a - b) % 3


def multiply(a, b):
    """Full cubie product a * b, reflections included."""
    acp, aco, aep, aeo = a
    bcp, bco, bep, beo = b
    cp = tuple(acp[j] for j in bcp)
    co = tuple(_corner_ori(aco[j], o) for j, o in zip(bcp, bco))
    ep = tuple(aep[j] for j in bep)
    eo = tuple((aeo[j] + o) & 1 for j, o in zip(bep, beo))
    return cp, co, ep, eo


def _generate():
    syms = []
    cc = _IDENTITY
    for _f2 in range(2):
        for _u4 in range(4):
            for _lr2 in range(2):
                syms.append(cc)
                cc = multiply(cc, _S_LR2)
            cc = multiply(cc, _S_U4)
        cc = multiply(cc, _S_F2)
    return tuple(syms)


SYMS = _generate()


def _inverse_index():
    inv = []
    for s in SYMS:
        for t, candidate in enumerate(SYMS):
            if multiply(s, candidate) == _IDENTITY:
                inv.append(t)
                break
        else:  # pragma: no cover - the generated set is a group
            raise AssertionError("symmetry without inverse")
    return tuple(inv)


INV = _inverse_index()


def conj(x, s: int):
    """S_s * x * S_s^-1 at cubie level."""
    return multiply(multiply(SYMS[s], x), SYMS[INV[s]])


# -- batch conjugation for numpy arrays ------------------------------------------------------------

def conj_edges(ep: np.ndarray, eo: np.ndarray, s: int):
    sep, seo = np.array(SYMS[s][2]), np.array(SYMS[s][3])
    iep, ieo = np.array(SYMS[INV[s]][2]), np.array(SYMS[INV[s]][3])
    zep, zeo = sep[ep], seo[ep] ^ eo
    return zep[:, iep], zeo[:, iep] ^ ieo[None, :]


def conj_corner_perm(cp: np.ndarray, s: int) -> np.ndarray:
    scp = np.array(SYMS[s][0])
    icp = np.array(SYMS[INV[s]][0])
    return scp[cp][:, icp]


def move_conj_table(move_cubies) -> np.ndarray:
    """conj_move[m, s]: the move index equal to S_s * m * S_s^-1."""
    table = np.empty((len(move_cubies), N_SYM), dtype=np.int64)
    lookup = {mc: i for i, mc in enumerate(move_cubies)}
    for m, mc in enumerate(move_cubies):
        for s in range(N_SYM):
            table[m, s] = lookup[conj(mc, s)]
    return table
