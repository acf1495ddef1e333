"""The two-phase search in pure Python.

Phase 1 walks from the cube to the subgroup H = <U, D, R2, L2, F2, B2> along paths of a given length
(a "level", from the exact phase-1 distance upwards); each phase-1 path that ends in H with a quarter
turn of R, F, L or B is extended by an optimal phase-2 search within H. Every solution shorter than
the current bound is yielded; in "shorten" mode the bound then drops below it, so solutions come
shortest-last. Several views of the cube (three axes, the cube and its inverse, each with and
without premoves) are searched level by level, taking turns counted in search nodes
(`multi_search`); docs/solver.md describes the order.

Hot loops use flat memoryviews, bit masks of moves, local variables, and no numpy scalars; a hard
cube's search goes on in bulk, its deep nodes expanded many at a time with numpy (`BulkTables`).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Callable, Iterator, NamedTuple

import numpy as np

from rubikbot.cube import FACES, MOVE_CUBIES, Cube
from rubikbot.limits import Budget
from rubikbot.solver import coords as C
from rubikbot.solver import tables as T
from rubikbot.solver.tables import (ENDING_DEPTH, NEAR_DEPTH, NEXT_MOVES, NO_FACE, PHASE1_LAST,
                                    PHASE2_MOVES, Tables, ending_slots)

TICK_NODES = 32
"""Phase-1 nodes between two reads of the clock; a view's turn is a number of these ticks."""
TURN_TICKS = 4
"""Ticks one view searches before the next one takes its turn (about 1 ms of one core): turns are
counted in nodes, not in seconds, so that a cube gets the same first solution on any machine."""
BULK_DEPTH = 11
"""Phase-1 moves left at which a search in bulk hands a node over to numpy (see `level_searcher`)."""
BULK_ROOTS = 256
"""Nodes handed over before numpy expands them together."""
BULK_AFTER_TICKS = 1000
"""Ticks (over all the views of a cube) after which the search goes on in bulk: only the rare hard
cube, whose levels are large, pays numpy's fixed cost per call."""
BULK_AFTER_ENDS = 2000
"""...or after this many phase-2 searches in Python (a loose bound, as `alternatives` takes, makes
phase 2 most of the work, and ticks count phase-1 nodes only)."""
BULK_ENDS = 512
"""Most phase-1 ends whose phase 2 numpy searches at once."""
BULK_SLICE = 1 << 15
"""Most nodes numpy expands at once (a larger layer is split, bounding the memory and the time
between two reads of the clock)."""
NEXT_MOVES2 = tuple(
    tuple((i, m) for i, m in enumerate(PHASE2_MOVES)
          if last == NO_FACE or (m // 3 != last and m // 3 != last - 3))
    for last in range(7))


def move_mask(moves) -> int:
    """The bit mask of some move indices (bit m for move m)."""
    return sum(1 << m for m in set(moves))


ALL_MOVES = move_mask(range(18))
CLOSER = ALL_MOVES
"""The part of a `Tables.phase1_near` entry that holds the moves bringing the state closer to H
(above it, shifted by 18: the moves keeping its distance)."""
FLIPSLICE_BITS = (1 << 20) - 1
"""The part of a `Tables.flipslice_move` entry that is the flipslice coordinate (above it: its
flipslice_distance)."""
NEXT_MASKS = tuple(move_mask(moves) for moves in NEXT_MOVES)
LAST_MASKS = tuple(move_mask(m for m in moves if m in PHASE1_LAST) for moves in NEXT_MOVES)
MOVES_OF_LOW_BITS = tuple(tuple(m for m in range(9) if bits >> m & 1) for bits in range(512))
"""The moves 0-8 whose bits a 9-bit mask holds, in order (a mask's moves 9-17: the high table)."""
MOVES_OF_HIGH_BITS = tuple(tuple(m + 9 for m in range(9) if bits >> m & 1) for bits in range(512))


def start_coordinates(cube: Cube) -> tuple[int, int, int, int]:
    """(twist, flip, slice_sorted, corners) of a cube."""
    return C.cube_coordinates(*cube.cubies)[:4]


def _root_moves(cube: Cube, maybe_symmetric: bool = True) -> tuple[int, ...]:
    """First moves worth trying: for a cube that equals some of its symmetric images, first
    moves that those symmetries map onto each other lead to equivalent searches, so one of each
    orbit is enough. `maybe_symmetric` False (the caller knows that no symmetry keeps the cube,
    e.g. from its flipslice class): all 18."""
    if not maybe_symmetric:
        return NEXT_MOVES[NO_FACE]
    stabiliser = _stabiliser(cube)
    if not stabiliser:
        return NEXT_MOVES[NO_FACE]
    conj_move = _move_conj()
    return tuple(m for m in range(18) if all(conj_move[m][s] >= m for s in stabiliser))


def _stabiliser(cube: Cube) -> list[int]:
    """The symmetries (indices of `symmetry.SYMS`, the identity aside) that keep `cube`."""
    from rubikbot.solver import symmetry as S

    state = cube.cubies
    return [s for s in range(1, S.N_SYM) if S.conj(state, s) == state]


@functools.cache
def _move_conj() -> list:
    """conj_move[m][s]: move m conjugated by symmetry s (made once, when first needed)."""
    from rubikbot.solver import symmetry as S

    return S.move_conj_table(MOVE_CUBIES).tolist()


@functools.cache
def mask_conjugation() -> tuple[int, ...]:
    """Move masks of a class representative as masks of a state of its class: entry
    s * 1024 + half * 512 + bits is the mask of the state's moves m whose conjugate by symmetry s
    (the one mapping the state to the representative) is among the representative's moves
    half * 9 + (bits' set bits). The moves 0-8 and 9-17 of a mask convert separately (made once,
    when first needed)."""
    conj_move = _move_conj()
    out = []
    for s in range(len(conj_move[0])):
        state_move = {conj_move[m][s]: m for m in range(18)}   # representative's move -> state's
        for half in (0, 9):
            for bits in range(512):
                out.append(sum(1 << state_move[half + r] for r in range(9) if bits >> r & 1))
    return tuple(out)


def start_edge4(cube: Cube) -> tuple[int, int]:
    """The tracked positions-and-order coordinates of the U edges and of the D edges."""
    return C.cube_coordinates(*cube.cubies)[4:]


class Deadline(Exception):
    """Raised inside the search when its time is up."""


class LengthBound:
    """The longest solution still wanted, shared by the searches of several views of one cube."""

    __slots__ = ("length",)

    def __init__(self, length: int) -> None:
        self.length = length


def simplify(moves: tuple[int, ...]) -> tuple[int, ...]:
    """The same turns with moves of one face merged (R2 R = R', R R' = nothing), also across a
    move of the opposite face (R L R = R2 L): never longer, the same cube, and never one face twice
    in a row."""
    while True:
        merged = _merge_once(moves)
        if merged == moves:
            return merged
        moves = merged


def _merge_once(moves: tuple[int, ...]) -> tuple[int, ...]:
    out: list[int] = []
    for m in moves:
        face = m // 3
        i = len(out) - 1
        if i >= 0 and out[i] // 3 == face + 3 - 6 * (face >= 3):   # the opposite face: they commute
            i -= 1
        if i >= 0 and out[i] // 3 == face:
            turns = (out[i] % 3 + m % 3 + 2) % 4                      # quarter turns: 1, 2, 3 or 0
            if turns:
                out[i] = face * 3 + turns - 1
            else:
                del out[i]
        else:
            out.append(m)
    return tuple(out)


class ViewSearch:
    """The two-phase search of one view of a cube, one phase-1 length at a time (`level`), so that
    several views can be searched level by level; `searcher` (from `level_searcher`) is shared by
    the views of one cube.

    `premoves` (move indices, the first a quarter turn of R, F, L or B) make this the search of the
    cube with those moves done before it: a solution M of `premoves`·cube gives the solution
    M·`premoves` of the cube; the levels, lengths and bound of this search count those moves."""

    __slots__ = ("searcher", "view", "premoves", "offset", "_product", "_cube", "_start",
                 "_root_moves", "_flipslice", "phase1_distance")

    def __init__(self, searcher: "LevelSearcher", view: Cube, premoves: tuple[int, ...] = ()) -> None:
        self.searcher = searcher
        self.view = view
        self.premoves = premoves
        self.offset = len(premoves)
        self._product = premove_product(premoves)
        self._cube: Cube | None = None
        self._start: tuple[int, ...] | None = None
        self._root_moves: tuple[int, ...] | None = None
        tables = searcher.tables
        if self._product is None:
            twist, flip, slc = C.phase1_coordinates(*view.cubies)
        else:
            twist, flip, slc = C.product_phase1_coordinates(self._product, view.cubies)
        fs = tables.slice_sorted_flipslice[slc] + flip
        self._flipslice = fs
        self.phase1_distance: int = self.offset + tables.phase1_distance(fs, twist)
        """The shortest phase-1 length (the lowest level) of this search: the exact number of moves
        from the cube to H, plus the premoves."""

    @property
    def cube(self) -> Cube:
        """The searched cube: the premoves, then the view (made when first needed: most views of
        a cube never search)."""
        if self._cube is None:
            self._cube = self.view if self._product is None else self._product.multiply(self.view)
        return self._cube

    @property
    def start(self) -> tuple[int, ...]:
        """(twist, flip, slice_sorted, corners, u_edges, d_edges) of the searched cube."""
        if self._start is None:
            self._start = C.cube_coordinates(*self.cube.cubies)
        return self._start

    @property
    def symmetric(self) -> bool:
        """False if no symmetry that keeps the U-D axis keeps the searched cube (True: maybe one
        does). A cube that a symmetry keeps has a flipslice coordinate that it keeps too."""
        tables = self.searcher.tables
        return tables.flipslice_stabiliser[(tables.flipslice_row[self._flipslice] >> 4) // C.N_TWIST] != 1

    @property
    def root_moves(self) -> tuple[int, ...]:
        if self._root_moves is None:
            self._root_moves = _root_moves(self.cube, self.symmetric)
        return self._root_moves

    def solution(self, found: tuple[int, ...]) -> tuple[int, ...]:
        """The moves that solve the searched cube, from a solution that `level` yielded: the
        premoves appended, and merged with the moves before them where they can be."""
        return simplify(found + self.premoves) if self.premoves else found

    def level(self, phase1_length: int) -> Iterator[tuple[int, ...] | None]:
        """Yield move-index tuples that solve the cube with a phase 1 of exactly `phase1_length`
        moves (the premoves included), each no longer than the shared bound; `solution` turns
        them into moves of the cube. See `level_searcher`."""
        if phase1_length < self.phase1_distance or phase1_length > self.searcher.bound.length:
            return iter(())
        return self.searcher.level(self.start, self.root_moves, self.offset, phase1_length)


_PRODUCTS: dict[tuple[int, ...], Cube] = {}


def premove_product(premoves: tuple[int, ...]) -> Cube | None:
    """The cube of the moves `premoves` done in order (None for no premoves); cached."""
    if not premoves:
        return None
    product = _PRODUCTS.get(premoves)
    if product is None:
        product = Cube.solved().apply_indices(premoves)
        _PRODUCTS[premoves] = product
    return product


class LevelSearcher(NamedTuple):
    """The search functions of one cube's views: one set of tables, one length bound, one budget."""

    tables: Tables
    bound: LengthBound
    level: Callable[[tuple[int, ...], tuple[int, ...], int, int], Iterator[tuple[int, ...] | None]]


def level_searcher(tables: Tables, bound: LengthBound, budget: Budget,
                   shorten: bool = True, bulk_after_ticks: int = BULK_AFTER_TICKS,
                   bulk_after_ends: int = BULK_AFTER_ENDS) -> LevelSearcher:
    """The search of one level, shared by the views of a cube (made once per cube, not per view
    and level). `level(start, root_moves, root, phase1_length)` yields move-index tuples that solve
    the cube whose coordinates are `start` (as `cube_coordinates`) with a phase 1 of exactly
    `phase1_length` - `root` moves starting with one of `root_moves`, each no longer than
    `bound.length` - `root`: `root` moves (premoves) are already counted.

    With `shorten`, each solution lowers the shared bound below its length; without, every
    solution the two-phase search meets within the bound is yielded (distinct phase-1 paths give
    distinct solutions). Every TICK_NODES phase-1 nodes (counted over all the views) it reads the
    clock, stops if `budget.deadline` has passed (the caller may move it) or `budget.ticks` has run
    out (it spends one), and else yields None: a tick. The views take turns counted in ticks, so the solutions they meet, and their order,
    depend on the cube and the bound alone, never on the clock or the machine's load.

    After `bulk_after_ticks` ticks, or `bulk_after_ends` phase-2 searches, the search goes on in bulk: a node BULK_DEPTH phase-1 moves from
    the end of its path (or the root's successors, for a shorter level) is not searched further in
    Python but collected, and BULK_ROOTS collected nodes are expanded together, layer by layer, with
    numpy (`BulkTables.expand`): the same paths and the same nodes counted, two to three times
    faster per node; their solutions come when the batch is full (or the level ends), in the order
    of their paths.
    """
    twist_move = tables.twist_move
    slice_move = tables.slice_sorted_move
    corners_move = tables.corners_move
    ud_move = tables.ud_edges_move
    twist_conj = tables.twist_conj
    ud_conj = tables.ud_edges_conj
    fs_row = tables.flipslice_row
    fs_move = tables.flipslice_move
    slice_fs = tables.slice_sorted_flipslice
    c_class = tables.corner_class
    c_sym = tables.corner_sym
    prun1 = tables.phase1_prun
    prun2 = tables.phase2_prun
    cornslice = tables.cornslice_prun
    u_move = tables.u_edges_move
    d_move = tables.d_edges_move
    ud_from_edge4 = tables.ud_edges_from_edge4
    near = tables.phase1_near
    flipslice_bits = FLIPSLICE_BITS
    mid_moves = tables.mid_moves
    mid_depth = T.MID_DEPTH
    conj_mask = mask_conjugation()
    closer_bits, all_moves = CLOSER, ALL_MOVES
    near_depth = NEAR_DEPTH
    n_twist = C.N_TWIST
    next_masks = NEXT_MASKS
    last_masks = LAST_MASKS
    bits_low = MOVES_OF_LOW_BITS
    bits_high = MOVES_OF_HIGH_BITS
    next_moves2 = NEXT_MOVES2
    clock = time.perf_counter
    counter = 0                # phase-1 nodes so far, over all the views
    next_tick = TICK_NODES
    bulk_after = bulk_after_ticks * TICK_NODES
    phase2_runs = 0            # phase-2 searches of the Python search so far (not counted in ticks)
    bulk_depth, bulk_roots = BULK_DEPTH, BULK_ROOTS
    phase2_moves = PHASE2_MOVES
    arrays: BulkTables | None = None

    def phase2(moves: list[int], corners: int, ud: int, slc: int, depth: int, togo: int,
               last: int) -> bool:
        if togo == 0:
            return corners == 0 and ud == 0 and slc == 0
        togo -= 1
        cb = corners * 18
        sb = slc * 18
        ub = ud * 10
        for i, m in next_moves2[last]:
            c2 = corners_move[cb + m]
            s2 = slice_move[sb + m]
            if cornslice[c2 * 24 + s2] > togo:
                continue
            u2 = ud_move[ub + i]
            if prun2[c_class[c2] * 40320 + ud_conj[u2 * 16 + c_sym[c2]]] > togo:
                continue
            moves[depth] = m
            if phase2(moves, c2, u2, s2, depth + 1, togo, m // 3):
                return True
        return False

    def start_phase2(moves: list[int], root: int, corners: int, slc: int, ue: int, de: int,
                     depth: int) -> int:
        """Length of the whole solution with an optimal phase-2 continuation within the bound,
        or -1."""
        limit = bound.length - depth
        d2 = cornslice[corners * 24 + slc]
        ud = ud_from_edge4[ue * 24 + de % 24]
        d_ud = prun2[c_class[corners] * 40320 + ud_conj[ud * 16 + c_sym[corners]]]
        if d_ud > d2:
            d2 = d_ud
        last = moves[depth - 1] // 3 if depth > root else NO_FACE
        for togo2 in range(d2, limit + 1):
            if phase2(moves, corners, ud, slc, depth, togo2, last):
                return depth + togo2
        return -1

    def finish(moves: list[int], root: int, slc: int, corners: int, edges: tuple[int, int],
               depth: int, ends: int) -> list[tuple[int, ...]]:
        """Solutions whose phase 1 ends with one more move, one of the mask `ends` (moves that
        land in H); `edges` are the U and D edge coordinates of the searched cube, which phase 1
        does not carry: they are followed along the path only for an end that corners and slice
        let through. A plain function, not a generator: it runs at most phase-1 nodes."""
        nonlocal phase2_runs
        found = []
        limit = bound.length - depth - 1
        for m in bits_low[ends & 511] + bits_high[ends >> 9]:
            sl = slice_move[slc * 18 + m]
            # Most ends are too far from solved for the bound, as corners and slice show.
            c2 = corners_move[corners * 18 + m]
            if cornslice[c2 * 24 + sl] > limit:
                continue
            moves[depth] = m
            ue, de = edges
            for done in moves[root:depth + 1]:
                ue = u_move[ue * 18 + done]
                de = d_move[de * 18 + done]
            phase2_runs += 1
            length = start_phase2(moves, root, c2, sl, ue, de, depth + 1)
            if length >= 0:
                if shorten:
                    bound.length = length - 1
                found.append(tuple(moves[root:length]))
                if depth + 1 > bound.length:
                    break
                limit = bound.length - depth - 1
        return found

    def phase1(moves: list[int], root: int, twist: int, fs: int, slc: int, corners: int,
               edges: tuple[int, int], depth: int, togo: int, allowed: int,
               distance: int, batch: list, handoff: int) -> Iterator[tuple[int, ...] | None]:
        """Phase-1 paths of exactly `togo` more moves (togo >= 2, or 1 at the root) whose first
        move is in the mask `allowed`; `fs` is the flipslice coordinate, `slc` the slice_sorted
        one (only phase 2 needs the order), `distance` the state's exact distance to H. In bulk,
        nodes `handoff` moves from the end go to `batch` (the level's) instead."""
        nonlocal counter
        counter += 1
        if counter >= next_tick:
            yield from pay(0)
        togo -= 1
        if togo == 0:  # only at the root, when the cube is one move from H
            yield from finish(moves, root, slc, corners, edges, depth,
                              near[fs * n_twist + twist] & allowed & closer_bits)
            return
        tb = twist * 18
        fb = fs * 18
        if distance <= near_depth:
            # Near H: the table lists the moves that come closer or stay as close, and so gives
            # every successor's distance without the pruning table.
            listed = near[fs * n_twist + twist]
            closer = listed & closer_bits
            equal = listed >> 18
        elif distance <= mid_depth:
            # A little farther: the class representative's moves, through the symmetry.
            row = fs_row[fs]
            listed = mid_moves((row >> 4) + twist_conj[twist * 16 + (row & 15)])
            sym = (row & 15) << 10
            moves_of = listed & closer_bits
            closer = conj_mask[sym | moves_of & 511] | conj_mask[sym | 512 | moves_of >> 9]
            moves_of = listed >> 18 & closer_bits
            equal = conj_mask[sym | moves_of & 511] | conj_mask[sym | 512 | moves_of >> 9]
        else:
            closer = -1
        if closer >= 0:
            if distance > togo:
                usable = closer
            elif distance == togo:
                usable = closer | equal
            else:
                usable = all_moves
            usable &= allowed
            for m in bits_low[usable & 511] + bits_high[usable >> 9]:
                if closer >> m & 1:
                    after = distance - 1
                elif equal >> m & 1:
                    after = distance
                else:
                    after = distance + 1
                fs2 = fs_move[fb + m] & flipslice_bits
                tw = twist_move[tb + m]
                moves[depth] = m
                if togo == handoff and (counter >= bulk_after or phase2_runs >= bulk_after_ends):
                    batch.append((tuple(moves[root:depth + 1]), tw, fs2, slice_move[slc * 18 + m],
                                  corners_move[corners * 18 + m], m // 3))
                    if len(batch) >= bulk_roots:
                        yield from run_batch(batch, root, edges, depth + 1 + togo, togo)
                elif togo > 1:
                    yield from phase1(moves, root, tw, fs2, slice_move[slc * 18 + m],
                                      corners_move[corners * 18 + m], edges, depth + 1, togo,
                                      next_masks[m // 3], after, batch, handoff)
                else:
                    counter += 1
                    if after == 1:
                        ends = near[fs2 * n_twist + tw] & last_masks[m // 3]
                        if ends:
                            found = finish(moves, root, slice_move[slc * 18 + m],
                                           corners_move[corners * 18 + m], edges, depth + 1, ends)
                            if found:
                                yield from found
                if depth + togo >= bound.length:
                    # The bound dropped below this phase-1 length: no longer path can beat it.
                    return
            return
        too_far = togo + 1 << 20      # a flipslice_move entry this large: flip and slice alone are too far
        for m in bits_low[allowed & 511] + bits_high[allowed >> 9]:
            fs2 = fs_move[fb + m]
            if fs2 >= too_far:
                continue
            fs2 &= flipslice_bits
            tw = twist_move[tb + m]
            row = fs_row[fs2]
            after = prun1[(row >> 4) + twist_conj[tw * 16 + (row & 15)]]
            if after > togo:
                continue
            moves[depth] = m
            if togo == handoff and (counter >= bulk_after or phase2_runs >= bulk_after_ends):
                batch.append((tuple(moves[root:depth + 1]), tw, fs2, slice_move[slc * 18 + m],
                              corners_move[corners * 18 + m], m // 3))
                if len(batch) >= bulk_roots:
                    yield from run_batch(batch, root, edges, depth + 1 + togo, togo)
            else:
                yield from phase1(moves, root, tw, fs2, slice_move[slc * 18 + m],
                                  corners_move[corners * 18 + m], edges, depth + 1, togo,
                                  next_masks[m // 3], after, batch, handoff)
            if depth + togo >= bound.length:
                return

    def level(start: tuple[int, ...], root_moves: tuple[int, ...], root: int,
              phase1_length: int) -> Iterator[tuple[int, ...] | None]:
        twist, flip, slc, corners, ue, de = start
        fs = slice_fs[slc] + flip
        moves = [0] * 40       # moves[:root]: the premoves' places
        try:
            if phase1_length == root:
                length = start_phase2(moves, root, corners, slc, ue, de, root)
                if length >= 0:
                    if shorten:
                        bound.length = length - 1
                    yield tuple(moves[root:length])
            else:
                distance = tables.phase1_distance(fs, twist)
                batch: list = []
                handoff = min(bulk_depth, phase1_length - root - 1)
                yield from phase1(moves, root, twist, fs, slc, corners, (ue, de), root,
                                  phase1_length - root, move_mask(root_moves), distance, batch,
                                  handoff)
                if batch and phase1_length <= bound.length:
                    yield from run_batch(batch, root, (ue, de), phase1_length, handoff)
                # The last nodes of the Python search are counted without a tick (the next node
                # yields it): the level's own ticks end with it, as in bulk.
                yield from pay(0)
        except Deadline:
            return

    def pay(nodes: int) -> Iterator[None]:
        """Count `nodes` more phase-1 nodes (numpy's, or none: the Python search counts its own)
        and yield the ticks they complete, each after reading the clock and spending one of the
        budget's ticks."""
        nonlocal counter, next_tick
        counter += nodes
        while counter >= next_tick:
            next_tick += TICK_NODES
            budget.ticks -= 1
            if budget.ticks < 0 or clock() > budget.deadline:
                raise Deadline
            yield None

    def run_batch(batch: list, root: int, edges: tuple[int, int], end: int,
                  handoff: int) -> Iterator[tuple[int, ...] | None]:
        """Expand the collected nodes (`batch`, emptied here), `handoff` moves from the end of
        their paths, to phase-1 paths ending at depth `end`, and the ends that corners, slice and
        U/D edges let through to their phase 2 (BULK_ENDS at a time, reading the clock between),
        all with numpy; yield ticks and solutions as `phase1` does."""
        nonlocal arrays
        if arrays is None:
            arrays = BulkTables.for_tables(tables)
        prefixes = [entry[0] for entry in batch]
        first = bulk_start(batch, edges)
        batch.clear()
        yield from pay(len(prefixes))
        pending = [(first, handoff)]
        bulk_moves = [0] * 40
        while pending:
            layer, togo = pending.pop()
            if togo == ENDING_DEPTH:
                ending = arrays.ends_by_endings(layer, bound.length - end)
                yield from pay(ending.nodes)
                all_ends = ending.ends
            elif togo > 1:
                layer = arrays.expand(layer, togo - 1)
                yield from pay(len(layer.code))
                pending.extend((part, togo - 1) for part in reversed(layer.split(BULK_SLICE)))
                continue
            else:
                all_ends = arrays.ends(layer, bound.length - end)
            for start in range(0, len(all_ends.code), BULK_ENDS):
                if clock() > budget.deadline:
                    raise Deadline
                ends = BulkEnds(*(column[start:start + BULK_ENDS] for column in all_ends))
                lengths, phase2_codes = arrays.phase2(ends, bound.length - end)
                yield from solutions_of(ends, lengths, phase2_codes, prefixes, root, end, handoff,
                                        bulk_moves)
                if end > bound.length:
                    return

    def solutions_of(ends: "BulkEnds", lengths: np.ndarray, phase2_codes: np.ndarray,
                     prefixes: list, root: int, end: int, handoff: int,
                     bulk_moves: list[int]) -> Iterator[tuple[int, ...]]:
        """The solutions of the ends whose phase 2 `BulkTables.phase2` found, in order, each within
        the bound as it is when its turn comes (each one lowers it, when shortening)."""
        below = end - handoff            # the depth of the collected nodes
        for code, length2, code2 in zip(ends.code.tolist(), lengths.tolist(), phase2_codes.tolist()):
            if length2 < 0 or end + length2 > bound.length:
                continue        # none, or longer than a solution found since
            path = []
            for _ in range(handoff):
                path.append(code & 31)
                code >>= 5
            bulk_moves[root:below] = prefixes[code]
            bulk_moves[below:end] = reversed(path)
            for k in range(length2):
                bulk_moves[end + k] = phase2_moves[code2 >> 4 * (length2 - 1 - k) & 15]
            length = end + length2
            if shorten:
                bound.length = length - 1
            yield tuple(bulk_moves[root:length])
            if end > bound.length:
                return

    def bulk_start(batch: list, edges: tuple[int, int]) -> "BulkLayer":
        """The collected nodes as columns, their U and D edges followed along their moves from
        the searched cube's `edges`."""
        ue0, de0 = edges
        u_edges, d_edges = [], []
        for entry in batch:
            ue, de = ue0, de0
            for done in entry[0]:
                ue = u_move[ue * 18 + done]
                de = d_move[de * 18 + done]
            u_edges.append(ue)
            d_edges.append(de)
        return arrays.layer(batch, u_edges, d_edges)

    return LevelSearcher(tables, bound, level)


# ---------------------------------------------------------------------------------------------------
# Phase 1 in bulk: many nodes expanded at once with numpy


class BulkLayer(NamedTuple):
    """Phase-1 nodes as columns: their pruned coordinates, `carried` (the ones phase 1 only carries
    along for phase 2: slice_sorted, corners, U edges, D edges, each as its row's place in
    `BulkTables.carry_move`), the face of the move that led to each (NO_FACE for none), and `code`,
    the index of the collected node it grew from followed by the moves since (five bits each, the
    latest lowest)."""

    code: np.ndarray
    twist: np.ndarray
    flipslice: np.ndarray
    carried: np.ndarray        # (nodes, 4)
    face: np.ndarray

    def split(self, size: int) -> list["BulkLayer"]:
        """Consecutive parts of at most `size` nodes, in order."""
        n = len(self.code)
        if n <= size:
            return [self]
        return [BulkLayer(*(column[start:start + size] for column in self))
                for start in range(0, n, size)]


@dataclass(frozen=True)
class BulkTables:
    """The tables that `BulkLayer`s are moved with, as numpy arrays (the big ones shared with
    `Tables`, the small ones as int64 so that index arithmetic cannot overflow)."""

    flipslice_rows: np.ndarray  # [flipslice, move]: flipslice_move as rows, a node's 18 at once
    flipslice_row: np.ndarray
    phase1_prun: np.ndarray
    twist_rows: np.ndarray      # [twist, move]: twist_move as rows
    twist_conj: np.ndarray
    carry_move: np.ndarray      # the carried coordinates' move tables end to end, as places in it
    carry_offsets: np.ndarray   # where each carried coordinate's table starts in carry_move
    ud_edges_from_edge4: np.ndarray
    ud_edges_conj: np.ndarray
    corner_class: np.ndarray
    corner_sym: np.ndarray
    cornslice_prun: np.ndarray
    phase2_prun: np.ndarray
    corners_rows2: np.ndarray   # [corners, i]: after the phase-2 move PHASE2_MOVES[i]
    slice_rows2: np.ndarray     # [slice_sorted, i]: the same for slice_sorted (< 24 in H)
    ud_edges_move: np.ndarray   # [ud * 10 + i]: the same for the U-D edges
    allowed: np.ndarray         # [face of the last move, move]: may the move follow it
    ends_allowed: np.ndarray    # the same, for a last move of phase 1 (a quarter turn of R, F, L, B)
    allowed2: np.ndarray        # the same, for the phase-2 moves, by index into PHASE2_MOVES
    phase2_faces: np.ndarray    # the faces of PHASE2_MOVES
    ending_keys: np.ndarray     # the stored endings of the states near H (tables._phase1_endings)
    ending_offsets: np.ndarray
    ending_paths: np.ndarray
    ending_nodes: np.ndarray

    @classmethod
    def for_tables(cls, tables: Tables) -> "BulkTables":
        """`of(tables)`, made once per `Tables` object (a process loads its tables once; making
        them costs ~0.05-0.1 s, which a planner running many short searches would pay each time)."""
        made = _BULK_TABLES.get(id(tables))
        if made is None or made[0] is not tables:
            made = _BULK_TABLES[id(tables)] = (tables, cls.of(tables))
        return made[1]

    @classmethod
    def of(cls, tables: Tables) -> "BulkTables":
        def small(view: memoryview) -> np.ndarray:
            return np.asarray(view).astype(np.int64)

        allowed = np.zeros((7, 18), dtype=bool)
        for last, moves in enumerate(NEXT_MOVES):
            allowed[last, list(moves)] = True
        ends_allowed = allowed & np.array([m in PHASE1_LAST for m in range(18)])
        phase2_moves = np.array(PHASE2_MOVES, dtype=np.int64)
        corners_move, slice_sorted_move = small(tables.corners_move), small(tables.slice_sorted_move)
        # One gather moves all four carried coordinates: a row's place, plus the move, is the
        # place of the entry that holds the row's place after the move.
        carried = (slice_sorted_move, corners_move, small(tables.u_edges_move),
                   small(tables.d_edges_move))
        carry_offsets = np.cumsum([0] + [len(move) for move in carried[:-1]]).astype(np.int64)
        carry_move = np.concatenate([offset + move * 18 for offset, move in zip(carry_offsets, carried)])
        return cls(np.asarray(tables.flipslice_move).reshape(-1, 18),
                   np.asarray(tables.flipslice_row), np.asarray(tables.phase1_prun),
                   small(tables.twist_move).reshape(-1, 18), small(tables.twist_conj), carry_move,
                   carry_offsets, small(tables.ud_edges_from_edge4), small(tables.ud_edges_conj),
                   small(tables.corner_class), small(tables.corner_sym),
                   np.asarray(tables.cornslice_prun), np.asarray(tables.phase2_prun),
                   np.ascontiguousarray(corners_move.reshape(-1, 18)[:, phase2_moves]),
                   np.ascontiguousarray(slice_sorted_move.reshape(-1, 18)[:24, phase2_moves]),
                   small(tables.ud_edges_move), allowed, ends_allowed, allowed[:, phase2_moves],
                   phase2_moves // 3, np.asarray(tables.phase1_ending_keys),
                   np.asarray(tables.phase1_ending_offsets), np.asarray(tables.phase1_ending_paths),
                   np.asarray(tables.phase1_ending_nodes))

    def expand(self, layer: BulkLayer, togo: int) -> BulkLayer:
        """The successors of `layer`'s nodes that are at most `togo` moves from H, in path order.
        Each node's 18 flipslice successors come as one row (a row per node is read faster than a
        gather per move); the moves that may follow and whose flip and slice alone are near enough
        are picked from the rows, and only they are looked up in the pruning table. Every gather of
        the bulk search is a `take`: on layers captured from the search, 1.4-1.8 times as fast as
        the same gathers by indexing."""
        rows = self.flipslice_rows.take(layer.flipslice, axis=0)
        near = rows < (togo + 1) << 20            # flip and slice alone not too far
        near &= self.allowed.take(layer.face, axis=0)
        child = np.flatnonzero(near)              # node * 18 + move, in path order
        flipslice = rows.take(child) & FLIPSLICE_BITS
        twist = self.twist_rows.take(layer.twist, axis=0).take(child)
        row = self.flipslice_row.take(flipslice)
        distance = self.phase1_prun.take((row >> 4) + self.twist_conj.take(twist * 16 + (row & 15)))
        keep = np.flatnonzero(distance <= togo)
        child, flipslice, twist = child.take(keep), flipslice.take(keep).astype(np.int64), twist.take(keep)
        node = child // 18
        move = child - node * 18
        return BulkLayer(layer.code.take(node) * 32 + move, twist, flipslice,
                         self.carry_move.take(layer.carried.take(node, axis=0) + move[:, None]),
                         move // 3)

    def layer(self, batch: list, u_edges: list[int], d_edges: list[int]) -> BulkLayer:
        """The collected nodes: (moves so far, twist, flipslice, slice_sorted, corners, face) each,
        with their U and D edges."""
        columns = np.array([entry[1:] for entry in batch], dtype=np.int64).reshape(-1, 5)
        carried = np.column_stack((columns[:, 2], columns[:, 3], np.array(u_edges, dtype=np.int64),
                                   np.array(d_edges, dtype=np.int64)))
        return BulkLayer(np.arange(len(batch), dtype=np.int64), columns[:, 0], columns[:, 1],
                         carried * 18 + self.carry_offsets, columns[:, 4])

    def ends(self, layer: BulkLayer, limit: int) -> "BulkEnds":
        """The last moves of phase 1 from `layer`'s nodes (each one move from the end) into H whose
        corners, slice and U/D edges may be solved in at most `limit` phase-2 moves, in path order."""
        home = self.ends_allowed.take(layer.face, axis=0)
        home &= (self.flipslice_rows.take(layer.flipslice, axis=0) & FLIPSLICE_BITS) == 0
        home &= self.twist_rows.take(layer.twist, axis=0) == 0
        child = np.flatnonzero(home)
        node = child // 18
        move = child - node * 18
        carried = (self.carry_move.take(layer.carried.take(node, axis=0) + move[:, None])
                   - self.carry_offsets) // 18
        return self._within(layer.code.take(node) * 32 + move, carried[:, 0], carried[:, 1],
                            lambda kept: (carried[:, 2].take(kept), carried[:, 3].take(kept)), limit)

    def ends_by_endings(self, layer: BulkLayer, limit: int) -> "Ending":
        """What expanding `layer`, whose nodes are ENDING_DEPTH moves from the end of their paths,
        layer by layer down to one move and then `ends(..., limit)` give, read from the stored
        endings: the same ends in the same order, and the number of nodes met on the way. A node's
        endings depend on its phase-1 state and its last face alone; the carried coordinates are
        followed along each ending, corners and slice first (most endings stop there)."""
        states = layer.flipslice * C.N_TWIST + layer.twist
        slot = ending_slots(states)
        open_ = np.arange(len(slot))
        for _ in range(T.ENDING_SLOTS):
            stored = self.ending_keys.take(slot.take(open_))
            missing = np.flatnonzero(stored != states.take(open_) + 1)
            if len(missing) == 0:
                break
            if (stored.take(missing) == 0).any():
                raise RuntimeError("a phase-1 state of the bulk search has no stored endings "
                                   "(damaged tables? `rubikbot tables build --force` rebuilds them)")
            open_ = open_.take(missing)
            slot[open_] = (slot.take(open_) + 1) & (T.ENDING_SLOTS - 1)
        root = slot * 7 + layer.face
        first = self.ending_offsets.take(root).astype(np.int64)
        count = self.ending_offsets.take(root + 1) - first
        node = np.repeat(np.arange(len(root)), count)
        ending = np.arange(len(node)) + np.repeat(first - (np.cumsum(count) - count), count)
        path = self.ending_paths.take(ending).astype(np.int64)
        moves = [path >> 5 * k & 31 for k in range(ENDING_DEPTH - 1, -1, -1)]

        def follow(column: int, which: np.ndarray, along: list[np.ndarray]) -> np.ndarray:
            place = layer.carried[:, column].take(which)
            for move in along:
                place = self.carry_move.take(place + move)
            return (place - self.carry_offsets[column]) // 18

        def edges(kept: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            along = [move.take(kept) for move in moves]
            return follow(2, node.take(kept), along), follow(3, node.take(kept), along)

        code = layer.code.take(node) << 5 * ENDING_DEPTH | path
        ends = self._within(code, follow(0, node, moves), follow(1, node, moves), edges, limit)
        return Ending(ends, int(self.ending_nodes.take(root).sum()))

    def _within(self, code: np.ndarray, slc: np.ndarray, corners: np.ndarray,
                edges: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                limit: int) -> "BulkEnds":
        """Of the phase-1 ends `code` (their last move lowest) with their slice and corners in H,
        those that corners and slice, then U/D edges (`edges(kept)`: the U and D edge coordinates
        of the ends at the indices `kept`) let be solved in at most `limit` phase-2 moves."""
        near = self.cornslice_prun.take(corners * 24 + slc)
        keep = np.flatnonzero(near <= limit)
        ue, de = edges(keep)
        code, slc, corners, near = code.take(keep), slc.take(keep), corners.take(keep), near.take(keep)
        ud = self.ud_edges_from_edge4.take(ue * 24 + de % 24)
        lower = np.maximum(near, self.phase2_distance(corners, ud))
        keep = np.flatnonzero(lower <= limit)
        code = code.take(keep)
        return BulkEnds(code, corners.take(keep), slc.take(keep), ud.take(keep), (code & 31) // 3,
                        lower.take(keep).astype(np.int64))

    def phase2_distance(self, corners: np.ndarray, ud: np.ndarray) -> np.ndarray:
        return self.phase2_prun.take(self.corner_class.take(corners) * 40320
                                     + self.ud_edges_conj.take(ud * 16 + self.corner_sym.take(corners)))

    def phase2(self, ends: "BulkEnds", limit: int) -> tuple[np.ndarray, np.ndarray]:
        """For each end, the first shortest phase 2 of at most `limit` moves that the Python search
        (`start_phase2`) finds: its length (-1: none) and its moves as indices into PHASE2_MOVES,
        four bits each, the first highest. Iterative deepening as there, each depth breadth-first
        over all the ends still open, in the Python search's order of moves."""
        n = len(ends.code)
        length = np.full(n, -1, dtype=np.int64)
        found = np.zeros(n, dtype=np.int64)
        if n == 0:
            return length, found
        for togo in range(int(ends.lower.min()), limit + 1):
            start = np.flatnonzero((length < 0) & (ends.lower <= togo))
            if len(start) == 0:
                if (length >= 0).all():
                    break
                continue
            which, corners, slc, ud, face = (start, ends.corners.take(start),
                                             ends.slice_sorted.take(start), ends.ud.take(start),
                                             ends.face.take(start))
            code = np.zeros(len(start), dtype=np.int64)
            for left in range(togo - 1, -1, -1):
                corner_rows = self.corners_rows2.take(corners, axis=0)
                slice_rows = self.slice_rows2.take(slc, axis=0)
                near = self.cornslice_prun.take(corner_rows * 24 + slice_rows) <= left
                near &= self.allowed2.take(face, axis=0)
                child = np.flatnonzero(near)          # node * 10 + i, in the search's order
                node = child // 10
                i = child - node * 10
                c2, s2 = corner_rows.take(child), slice_rows.take(child)
                u2 = self.ud_edges_move.take(ud.take(node) * 10 + i)
                keep = np.flatnonzero(self.phase2_distance(c2, u2) <= left)
                node, i = node.take(keep), i.take(keep)
                if len(node) == 0:
                    break                             # no end has a phase 2 of this length
                which, corners, slc, ud = which.take(node), c2.take(keep), s2.take(keep), u2.take(keep)
                face, code = self.phase2_faces.take(i), code.take(node) * 16 + i
            else:
                # at depth `togo` every node left is solved (both exact tables at 0); the first
                # per end
                ended, first = np.unique(which, return_index=True)
                length[ended] = togo
                found[ended] = code.take(first)
        return length, found


_BULK_TABLES: dict[int, tuple[Tables, BulkTables]] = {}
"""The `BulkTables` made for each `Tables` object (kept with it, so that its id is not reused)."""


class BulkEnds(NamedTuple):
    """Phase-1 ends in H as columns: `code` as in `BulkLayer` with the last move, the phase-2
    coordinates, the face of the last move, and the phase-2 tables' lower bound on the moves left."""

    code: np.ndarray
    corners: np.ndarray
    slice_sorted: np.ndarray
    ud: np.ndarray
    face: np.ndarray
    lower: np.ndarray


class Ending(NamedTuple):
    """`BulkTables.ends_by_endings`: the ends, and the phase-1 nodes met on the way to them."""

    ends: BulkEnds
    nodes: int


# ---------------------------------------------------------------------------------------------------
# Several searches at once: the cube seen along each of its three axes, and its inverse.

# Rotation of the whole cube by 120 degrees about the URF-DBL diagonal.
_S_URF3 = ((0, 4, 5, 1, 3, 7, 6, 2), (1, 2, 1, 2, 2, 1, 2, 1),
           (1, 8, 5, 9, 3, 11, 7, 10, 0, 4, 6, 2), (1, 0, 1, 0, 1, 0, 1, 0, 1, 1, 1, 1))


def _rotations():
    """(cube transform S^k, move map back) for k = 0, 1, 2."""
    rot = Cube(*_S_URF3)
    inv = rot.inverse()
    out = []
    s_k, s_k_inv = Cube.solved(), Cube.solved()
    index_of = {Cube(*mc): i for i, mc in enumerate(MOVE_CUBIES)}
    for _ in range(3):
        # A solution M' of S c S^-1 gives the solution S^-1 M' S of c, move by move.
        back = tuple(index_of[s_k_inv.multiply(Cube(*MOVE_CUBIES[m])).multiply(s_k)]
                     for m in range(18))
        out.append((s_k, s_k_inv, back))
        s_k, s_k_inv = s_k.multiply(rot), inv.multiply(s_k_inv)
    return tuple(out)


ROTATIONS = _rotations()
MOVE_CUBES = tuple(Cube(*mc) for mc in MOVE_CUBIES)
_INVERSE_MOVE = tuple((m // 3) * 3 + 2 - m % 3 for m in range(18))


def symmetry_move_maps(cube: Cube) -> list[tuple[int, ...]]:
    """Move maps (18 move indices each; the identity first) under which every solution of `cube`
    stays a solution: if S c S^-1 = c, then S M S^-1 solves c too, move by move. S ranges over the
    group that the cube's stabilisers among the 16 UD-axis symmetries and the URF-DBL rotations
    generate. A cube without symmetry gives only the identity. The search skips such symmetric
    duplicates; a robot, not being symmetric, may price them differently."""
    from rubikbot.solver import symmetry as S

    state = cube.cubies
    conj_move = _move_conj()
    gens = [tuple(conj_move[m][s] for m in range(18)) for s in range(1, S.N_SYM) if S.conj(state, s) == state]
    gens += [back for s_k, s_k_inv, back in ROTATIONS[1:] if s_k.multiply(cube).multiply(s_k_inv) == cube]
    identity = tuple(range(18))
    group = [identity]
    known = {identity}
    for g in group:                      # grows while it is walked: the closure under the generators
        for h in gens:
            gh = tuple(h[g[m]] for m in range(18))
            if gh not in known:
                known.add(gh)
                group.append(gh)
    return group


PREMOVES = tuple((m,) for m in range(18) if FACES[m // 3] in "RFLB" and m % 3 != 1)
"""One-move premoves: quarter turns of R, F, L, B. (A move of H as the first premove gives the same
phase 1 as no premove, and its solutions are ones that the view's own phase 2 meets.)"""
PREMOVE_PAIRS = tuple(
    (first, second) for (first,) in PREMOVES for second in range(18)
    if second // 3 != first // 3
    and (second // 3 % 3 != first // 3 % 3 or ((second,) in PREMOVES and first < second)))
"""Two-move premoves: a quarter turn of R, F, L or B, then a move of another face (of the opposite
face only a quarter turn, in one order: R L is L R, and R L2 is L2 R, no better than R)."""
PAIRS_AFTER = 1
"""Levels after the first at which the views with two premoves join the search: only a cube whose
first two levels hold no solution pays for them."""


class ViewShare(NamedTuple):
    """Of the views `multi_search` would search, the ones numbered `index` modulo `count`, in the
    order they are made: `count` searches with indices 0 .. count - 1 split the views between them."""

    index: int = 0
    count: int = 1


def multi_search(tables: Tables, cube: Cube, max_length: int, budget: Budget,
                 shorten: bool = True, directions: int = 6,
                 premoves: tuple[tuple[int, ...], ...] = PREMOVES,
                 later_premoves: tuple[tuple[int, ...], ...] = PREMOVE_PAIRS,
                 later_after: int = PAIRS_AFTER,
                 bulk_after_ticks: int = BULK_AFTER_TICKS,
                 bulk_after_ends: int = BULK_AFTER_ENDS,
                 share: ViewShare = ViewShare()) -> Iterator[tuple[int, ...]]:
    """Search up to six views of the cube (three axes, each for the cube and its inverse) and, for
    each, the view with each of `premoves` done first (a solution that ends with the premoves),
    sharing one length bound; yield the solutions of `cube` they find (in `cube`'s own moves).
    The views with `later_premoves` join `later_after` levels after the first. After
    `bulk_after_ticks` ticks or `bulk_after_ends` phase-2 searches the search goes on in bulk
    (`level_searcher`). With a `share`, only that share of the views is searched.

    The searches go level by level: every view's phase-1 paths of length L (premoves count) are
    tried, taking turns of TURN_TICKS ticks, before any view tries L + 1. A level costs about 13
    times the one before, and the chance that a path of length L ends in a short enough phase 2
    depends on L, not on the view: so a view whose solution needs a longer phase 1 never holds up
    one whose solution is a level shorter, and the more views there are, the more paths a level
    holds before the search must go one deeper (min2phase's reason for premoves)."""
    if not 0 <= share.index < share.count:
        raise ValueError(f"a view share needs 0 <= index < count, got {share}")
    bound = LengthBound(max_length)
    axes = []
    for k in range(min(directions, 6)):
        s_k, s_k_inv, back = ROTATIONS[k % 3]
        inverted = k >= 3
        base = cube.inverse() if inverted else cube
        axes.append((s_k.multiply(base).multiply(s_k_inv), back, inverted))
    views: list[tuple[ViewSearch, tuple[int, ...], bool]] = []
    seen_views: set = set()
    made = 0                   # views made so far, for the share
    searcher = level_searcher(tables, bound, budget, shorten, bulk_after_ticks, bulk_after_ends)
    # Views coincide for a cube that a symmetry keeps (or turns into its inverse): then two views
    # of the six coincide, or a symmetry keeping the U-D axis keeps the flipslice coordinate of
    # one. Other cubes skip the comparisons.
    symmetric = len({view.cubies for view, _, _ in axes}) < len(axes) or any(
        ViewSearch(searcher, view).symmetric for view, _, _ in axes)

    def add_views(premove_set: tuple[tuple[int, ...], ...]) -> None:
        nonlocal made
        for view, back, inverted in axes:
            keeping = _stabiliser(view) if symmetric else []
            taken: set = set()
            for premove in premove_set:
                if keeping and premove:
                    # S (P view) S^-1 = (S P S^-1) view for a symmetry S that keeps the view: the
                    # premoves P and S P S^-1 give equivalent searches; search one of each orbit.
                    conj_move = _move_conj()
                    images = [premove_product(tuple(conj_move[m][t] for m in premove)).cubies
                              for t in keeping]
                    if any(image in taken for image in images):
                        continue
                    taken.add(premove_product(premove).cubies)
                search = ViewSearch(searcher, view, premove)
                if symmetric:
                    if search.cube.cubies in seen_views:
                        continue  # a symmetric cube looks the same from several views: search each once
                    seen_views.add(search.cube.cubies)
                made += 1
                if (made - 1) % share.count == share.index:
                    views.append((search, back, inverted))

    add_views(((),))
    add_views(premoves)
    primary = made
    seen: set[tuple[int, ...]] = set()
    shortest = max_length + 1       # with `shorten`, only solutions shorter than every earlier one
    if not views:
        return
    first_level = phase1_length = min(search.phase1_distance for search, _, _ in views)
    while phase1_length <= bound.length and not budget.expired():
        if later_premoves and phase1_length >= first_level + later_after and made == primary:
            add_views(later_premoves)
        # Within a level, the views with the least slack (level - phase-1 distance) first: their
        # paths are few and cheap, and they meet short phase-2 ends most often per node.
        by_slack: dict[int, list] = {}
        for search, back, inverted in views:
            if search.phase1_distance <= phase1_length:
                by_slack.setdefault(phase1_length - search.phase1_distance, []).append(
                    (search, back, inverted))
        for slack in sorted(by_slack):
            if phase1_length > bound.length or budget.expired():
                break
            active = [(search, search.level(phase1_length), back, inverted)
                      for search, back, inverted in by_slack[slack]]
            while active:
                for entry in list(active):
                    search, gen, back, inverted = entry
                    ticks = 0
                    while ticks < TURN_TICKS:
                        try:
                            found = next(gen)
                        except StopIteration:
                            active.remove(entry)
                            break
                        if found is None:
                            ticks += 1
                            continue
                        moves = tuple(back[m] for m in search.solution(found))
                        if inverted:
                            moves = tuple(_INVERSE_MOVE[m] for m in reversed(moves))
                        # a view may hand over a solution it found before another view lowered
                        # the bound
                        if moves not in seen and not (shorten and len(moves) >= shortest):
                            seen.add(moves)
                            if shorten:
                                shortest = len(moves)
                            yield moves
        phase1_length += 1
