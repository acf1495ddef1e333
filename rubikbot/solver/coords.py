"""Coordinates of the two-phase algorithm, encoded and decoded for whole batches with numpy.

A batch of cubes is a pair of integer arrays: corners `cp, co` of shape (N, 8) and edges `ep, eo` of
shape (N, 12), in the "is replaced by" convention of `rubikbot.cube`. Every coordinate is 0 on the
solved cube. The encoder of each coordinate is its definition; decoders enumerate every value once.

Phase 1 (reach the subgroup H = <U, D, R2, L2, F2, B2>):
  twist         corner orientations                    N_TWIST = 3^7 = 2187
  flip          edge orientations                      N_FLIP = 2^11 = 2048
  slice_sorted  places and order of the 4 E-slice edges N_SLICE_SORTED = 12*11*10*9 = 11880
                (slice = slice_sorted // 24, the places only, N_SLICE = 495; 0 <=> edges in the slice)
Phase 2 (solve within H):
  corners       corner permutation                     N_CORNERS = 8! = 40320
  ud_edges      permutation of the 8 U- and D-layer edges N_UD_EDGES = 8! = 40320
  slice_sorted  < 24 in H: the order of the E-slice edges
"""

from __future__ import annotations

from itertools import combinations, permutations
from math import factorial

import numpy as np

N_TWIST = 2187
N_FLIP = 2048
N_SLICE = 495
N_PERM_4 = 24
N_SLICE_SORTED = N_SLICE * N_PERM_4
N_CORNERS = 40320
N_UD_EDGES = 40320
N_FLIPSLICE = N_FLIP * N_SLICE

SLICE_EDGES = (8, 9, 10, 11)  # FR FL BL BR

_POW3 = 3 ** np.arange(6, -1, -1)
_POW2 = 2 ** np.arange(10, -1, -1)


# -- orientation coordinates ----------------------------------------------------------------------

def encode_twist(co: np.ndarray) -> np.ndarray:
    return co[:, :7] @ _POW3


def decode_twist(values: np.ndarray) -> np.ndarray:
    digits = (values[:, None] // _POW3[None, :]) % 3
    last = (-digits.sum(axis=1)) % 3
    return np.concatenate([digits, last[:, None]], axis=1).astype(np.int64)


def encode_flip(eo: np.ndarray) -> np.ndarray:
    return eo[:, :11] @ _POW2


def decode_flip(values: np.ndarray) -> np.ndarray:
    bits = (values[:, None] >> np.arange(10, -1, -1)[None, :]) & 1
    last = bits.sum(axis=1) & 1
    return np.concatenate([bits, last[:, None]], axis=1).astype(np.int64)


# -- permutation ranks ------------------------------------------------------------------------------

def perm_rank(perm: np.ndarray) -> np.ndarray:
    """Lexicographic rank of each row of `perm` (rows are permutations of 0..n-1)."""
    n = perm.shape[1]
    later_smaller = (perm[:, None, :] < perm[:, :, None]) & np.triu(np.ones((n, n), bool), 1)[None]
    lehmer = later_smaller.sum(axis=2)
    weights = np.array([factorial(n - 1 - i) for i in range(n)])
    return lehmer @ weights


def all_perms(n: int) -> np.ndarray:
    """Every permutation of 0..n-1, row r having rank r."""
    return np.array(list(permutations(range(n))), dtype=np.int64)


def encode_corners(cp: np.ndarray) -> np.ndarray:
    return perm_rank(cp)


def encode_ud_edges(ep: np.ndarray) -> np.ndarray:
    """Rank of the U/D-edge permutation; meaningful when edges 0..7 are in places 0..7."""
    return perm_rank(ep[:, :8])


# -- E-slice edges ----------------------------------------------------------------------------------

def _slice_masks() -> tuple[np.ndarray, np.ndarray]:
    """The 495 place sets as 12-bit masks; the solved one (places 8..11) has index 0."""
    masks = sorted((sum(1 << p for p in c) for c in combinations(range(12), 4)),
                   key=lambda m: (m != 0xF00, m))
    mask_to_slice = np.full(1 << 12, -1, dtype=np.int64)
    mask_to_slice[np.array(masks)] = np.arange(len(masks))
    return np.array(masks, dtype=np.int64), mask_to_slice


SLICE_MASKS, MASK_TO_SLICE = _slice_masks()
_PERM4 = all_perms(4)


def encode_slice_sorted(ep: np.ndarray) -> np.ndarray:
    """slice * 24 + rank of the order in which the slice edges stand, read by increasing place."""
    is_slice = ep >= 8
    mask = is_slice @ (1 << np.arange(12))
    place_order = np.argsort(~is_slice, axis=1, kind="stable")[:, :4]
    order = np.take_along_axis(ep, place_order, axis=1) - 8
    return MASK_TO_SLICE[mask] * N_PERM_4 + perm_rank(order)


def encode_edge4_sorted(ep: np.ndarray, first: int) -> np.ndarray:
    """Like slice_sorted, for the four edges first..first+3 (U edges: 0, D edges: 4).
    Not 0 on the solved cube; only used as a tracked intermediate value."""
    in_group = (ep >= first) & (ep < first + 4)
    mask = in_group @ (1 << np.arange(12))
    place_order = np.argsort(~in_group, axis=1, kind="stable")[:, :4]
    order = np.take_along_axis(ep, place_order, axis=1) - first
    return MASK_TO_SLICE[mask] * N_PERM_4 + perm_rank(order)


def decode_edge4_sorted(values: np.ndarray, first: int) -> np.ndarray:
    """Edge arrays with the four edges first..first+3 placed as coded; other places get the
    other edges in increasing order."""
    masks = SLICE_MASKS[values // N_PERM_4]
    orders = _PERM4[values % N_PERM_4] + first
    in_group = ((masks[:, None] >> np.arange(12)[None, :]) & 1).astype(bool)
    others = np.array([e for e in range(12) if not first <= e < first + 4])
    group_rank = np.clip(np.cumsum(in_group, axis=1) - 1, 0, 3)
    other_rank = np.clip(np.cumsum(~in_group, axis=1) - 1, 0, 7)
    return np.where(in_group, np.take_along_axis(orders, group_rank, axis=1), others[other_rank])


def encode_slice(ep: np.ndarray) -> np.ndarray:
    return MASK_TO_SLICE[(ep >= 8) @ (1 << np.arange(12))]


def decode_slice_sorted(values: np.ndarray) -> np.ndarray:
    """Edge arrays (N, 12) with the slice edges placed as coded and edges 0..7 in order elsewhere."""
    masks = SLICE_MASKS[values // N_PERM_4]
    orders = _PERM4[values % N_PERM_4] + 8
    ep = np.empty((len(values), 12), dtype=np.int64)
    is_slice = ((masks[:, None] >> np.arange(12)[None, :]) & 1).astype(bool)
    # Fill slice places in increasing order with the coded order, other places with 0..7.
    slice_rank = np.cumsum(is_slice, axis=1) - 1
    other_rank = np.cumsum(~is_slice, axis=1) - 1
    ep[:] = np.where(is_slice, np.take_along_axis(orders, np.clip(slice_rank, 0, 3), axis=1), other_rank)
    return ep


def decode_flipslice(values: np.ndarray) -> np.ndarray:
    """Edge arrays (N, 12) ep and eo for raw flipslice = slice * N_FLIP + flip."""
    ep = decode_slice_sorted((values >> 11) * N_PERM_4)
    eo = decode_flip(values & (N_FLIP - 1))
    return ep, eo


# -- batch multiplication -----------------------------------------------------------------------------

def multiply_corners(cp, co, bcp, bco):
    """(cp, co) * b for a batch on the left and one cubie state b on the right (no mirrors)."""
    bcp = np.asarray(bcp)
    return cp[:, bcp], (co[:, bcp] + np.asarray(bco)[None, :]) % 3


def multiply_edges(ep, eo, bep, beo):
    bep = np.asarray(bep)
    return ep[:, bep], eo[:, bep] ^ np.asarray(beo)[None, :]


# -- one cube at a time (the search's start, without numpy's per-call overhead) ---------------------

def _rank(perm) -> int:
    """Lexicographic rank of one permutation of 0..n-1 (as `perm_rank` for one row)."""
    n = len(perm)
    rank = 0
    for i in range(n):
        p = perm[i]
        rank = rank * (n - i) + sum(1 for q in perm[i + 1:] if q < p)
    return rank


_MASK_TO_SLICE_LIST = MASK_TO_SLICE.tolist()


def _edge4(ep, first: int) -> int:
    mask = 0
    order = []
    for place, edge in enumerate(ep):
        if first <= edge < first + 4:
            mask |= 1 << place
            order.append(edge - first)
    return _MASK_TO_SLICE_LIST[mask] * N_PERM_4 + _rank(order)


def phase1_coordinates(cp, co, ep, eo) -> tuple[int, int, int]:
    """(twist, flip, slice_sorted) of one cube."""
    twist = 0
    for o in co[:7]:
        twist = twist * 3 + o
    flip = 0
    for o in eo[:11]:
        flip = flip * 2 + o
    return twist, flip, _edge4(ep, 8)


def cube_coordinates(cp, co, ep, eo) -> tuple[int, int, int, int, int, int]:
    """(twist, flip, slice_sorted, corners, u_edges, d_edges) of one cube, as the batch encoders
    give them (u_edges and d_edges: `encode_edge4_sorted` with first 0 and 4)."""
    return phase1_coordinates(cp, co, ep, eo) + (_rank(cp), _edge4(ep, 0), _edge4(ep, 4))


def product_phase1_coordinates(a, b) -> tuple[int, int, int]:
    """(twist, flip, slice_sorted) of the product a * b of two cubes (objects with cp, co, ep, eo),
    without making the product."""
    aco, aep, aeo = a.co, a.ep, a.eo
    bcp, bco, bep, beo = b
    twist = 0
    for i in range(7):
        twist = twist * 3 + (aco[bcp[i]] + bco[i]) % 3
    flip = 0
    for i in range(11):
        flip = flip * 2 + (aeo[bep[i]] ^ beo[i])
    return twist, flip, _edge4([aep[j] for j in bep], 8)
