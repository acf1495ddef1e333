"""Move, symmetry and pruning tables of the two-phase solver: built with numpy, cached on disk.

Naming: `X_move[x * n_moves + m]` is coordinate x after move m; `X_conj[x * 16 + s]` is x conjugated
by symmetry s; `X_class`, `X_sym` give the symmetry class of a raw coordinate and the symmetry that
maps it to the class representative, `X_rep` the representative of each class.

Pruning tables hold exact distances (one byte each):
  phase1_prun[flipslice_class * N_TWIST + twist']  moves to reach H      (64430 * 2187 = 140.9 M)
  phase2_prun[corner_class * N_UD_EDGES + ud']     phase-2 moves to solve corners and U/D edges
                                                   (2768 * 40320 = 111.6 M)
  cornslice_prun[corners * 24 + slice_sorted]      phase-2 moves to solve corners and E-slice edges
where twist' and ud' are conjugated by the symmetry of the class. This is the table layout of
Kociemba's current solver, with exact depths instead of depths mod 3 so the search reads them directly.

Build: `build()` (well under a minute on two cores: the two big breadth-first searches run in
parallel processes); `load()` returns the cached tables or builds them. Nothing is built on import.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable

import numpy as np

from rubikbot import cache
from rubikbot.cube import FACES, MOVE_CUBIES
from rubikbot.solver import coords as C
from rubikbot.solver import symmetry as S

TABLE_NAME = "twophase"
TABLE_FORMAT = 2

# Phase-2 moves, as indices into the 18 moves: U U2 U' D D2 D' R2 L2 F2 B2.
PHASE2_MOVES = (0, 1, 2, 9, 10, 11, 4, 13, 7, 16)

# The search's move rules, which the endings table (below) follows too.
NO_FACE = 6
"""The face of no move: a path's start."""
# Allowed next moves after a move of face f (index 6: no previous move). Never the same face twice,
# and of two opposite faces only U before D, R before L, F before B.
NEXT_MOVES = tuple(
    tuple(m for m in range(18) if last == NO_FACE or (m // 3 != last and m // 3 != last - 3))
    for last in range(7))
# A phase-1 path must end with a quarter turn of R, F, L or B (otherwise a shorter one ends in H).
PHASE1_LAST = frozenset(m for m in range(18) if FACES[m // 3] in "RFLB" and m % 3 != 1)
N_PHASE2_MOVES = len(PHASE2_MOVES)
UNSET = 255

Progress = Callable[[str, int, int], None]

# Every array that `build()` returns and the cache stores.
STORED_TABLES = (
    "twist_move", "flip_move", "slice_sorted_move", "corners_move", "u_edges_move", "d_edges_move",
    "ud_edges_from_edge4", "ud_edges_move", "twist_conj", "ud_edges_conj",
    "flipslice_class", "flipslice_sym", "flipslice_rep", "flipslice_stabiliser",
    "corner_class", "corner_sym", "corner_rep", "corner_stabiliser",
    "cornslice_prun", "phase1_prun", "phase2_prun",
    "flipslice_distance", "phase1_near_keys", "phase1_near_moves", "phase1_mid",
    "phase1_ending_keys", "phase1_ending_offsets", "phase1_ending_paths", "phase1_ending_nodes",
)


def version() -> str:
    """Hash of what defines the tables: the format number (bump it when a table's meaning
    changes), the move and symmetry definitions, and the names of the tables; it names the cache
    entry, so a changed definition never reads a stale file."""
    return cache.definition_hash(TABLE_FORMAT, MOVE_CUBIES, S.SYMS, PHASE2_MOVES,
                                 C.SLICE_MASKS.tolist(), STORED_TABLES)


# ---------------------------------------------------------------------------------------------------
# Move tables


def _twist_move() -> np.ndarray:
    co = C.decode_twist(np.arange(C.N_TWIST))
    cp = np.tile(np.arange(8), (C.N_TWIST, 1))
    cols = [C.encode_twist(C.multiply_corners(cp, co, mc[0], mc[1])[1]) for mc in MOVE_CUBIES]
    return np.stack(cols, axis=1)


def _flip_move() -> np.ndarray:
    eo = C.decode_flip(np.arange(C.N_FLIP))
    ep = np.tile(np.arange(12), (C.N_FLIP, 1))
    cols = [C.encode_flip(C.multiply_edges(ep, eo, mc[2], mc[3])[1]) for mc in MOVE_CUBIES]
    return np.stack(cols, axis=1)


def _slice_sorted_move() -> np.ndarray:
    ep = C.decode_slice_sorted(np.arange(C.N_SLICE_SORTED))
    eo = np.zeros_like(ep)
    cols = [C.encode_slice_sorted(C.multiply_edges(ep, eo, mc[2], mc[3])[0]) for mc in MOVE_CUBIES]
    return np.stack(cols, axis=1)


def _edge4_move(first: int) -> np.ndarray:
    ep = C.decode_edge4_sorted(np.arange(C.N_SLICE_SORTED), first)
    cols = [C.encode_edge4_sorted(ep[:, np.asarray(mc[2])], first) for mc in MOVE_CUBIES]
    return np.stack(cols, axis=1)


def _ud_edges_from_edge4() -> np.ndarray:
    """ud_edges[u_edges * 24 + d_edges % 24] for cubes in H (U and D edges in places 0..7)."""
    table = np.zeros(C.N_SLICE_SORTED * C.N_PERM_4, dtype=np.int64)
    u_values = np.arange(C.N_SLICE_SORTED)
    in_ud_layers = (C.SLICE_MASKS[u_values // C.N_PERM_4] & 0xF00) == 0
    u_values = u_values[in_ud_layers]
    ep_u = C.decode_edge4_sorted(u_values, 0)
    for d_order in range(C.N_PERM_4):
        ep = ep_u.copy()
        d_places = np.argsort((ep >= 4) & (ep < 8) == 0, axis=1, kind="stable")[:, :4]
        np.put_along_axis(ep, d_places, np.broadcast_to(C.all_perms(4)[d_order] + 4, d_places.shape), 1)
        table[u_values * C.N_PERM_4 + d_order] = C.encode_ud_edges(ep)
    return table


def _corners_move(perms: np.ndarray) -> np.ndarray:
    cols = [C.encode_corners(perms[:, np.asarray(mc[0])]) for mc in MOVE_CUBIES]
    return np.stack(cols, axis=1)


def _ud_edges_move(perms: np.ndarray) -> np.ndarray:
    ep = np.concatenate([perms, np.tile(np.arange(8, 12), (len(perms), 1))], axis=1)
    cols = [C.encode_ud_edges(ep[:, np.asarray(MOVE_CUBIES[m][2])]) for m in PHASE2_MOVES]
    return np.stack(cols, axis=1)


# ---------------------------------------------------------------------------------------------------
# Symmetry tables


def _twist_conj() -> np.ndarray:
    table = np.empty((C.N_TWIST, S.N_SYM), dtype=np.int64)
    co_all = C.decode_twist(np.arange(C.N_TWIST))
    identity_perm = tuple(range(8))
    for t in range(C.N_TWIST):
        x = (identity_perm, tuple(int(v) for v in co_all[t]), tuple(range(12)), (0,) * 12)
        for s in range(S.N_SYM):
            co = S.conj(x, s)[1]
            table[t, s] = sum(co[i] * 3 ** (6 - i) for i in range(7))
    return table


def _ud_edges_conj(perms: np.ndarray) -> np.ndarray:
    ep = np.concatenate([perms, np.tile(np.arange(8, 12), (len(perms), 1))], axis=1)
    eo = np.zeros_like(ep)
    cols = [C.encode_ud_edges(S.conj_edges(ep, eo, s)[0]) for s in range(S.N_SYM)]
    return np.stack(cols, axis=1)


def _classes(conj_values: np.ndarray):
    """From conj_values[x, s] = coordinate of conj(x, s): class of x, its symmetry, the
    representatives, and each class's stabiliser as a 16-bit mask."""
    rep_of = conj_values.min(axis=1)
    sym = conj_values.argmin(axis=1)
    reps, cls = np.unique(rep_of, return_inverse=True)
    stabiliser_bits = (conj_values[reps] == reps[:, None]) @ (1 << np.arange(S.N_SYM))
    return cls, sym, reps, stabiliser_bits


def _flipslice_classes():
    # Edge orientations and slice places as 12-bit masks (bit i: place i); a symmetry permutes
    # places and may flip the edges it moves, depending only on whether they are slice edges.
    bits = np.arange(12)
    all_masks = np.arange(1 << 12)
    mask_bits = (all_masks[:, None] >> bits) & 1
    flip_to_eo = C.decode_flip(np.arange(C.N_FLIP)) @ (1 << bits)
    eo_to_flip = (mask_bits[:, :11] @ (1 << np.arange(10, -1, -1)))
    raw = np.arange(C.N_FLIPSLICE)
    eo = flip_to_eo[raw & (C.N_FLIP - 1)]
    slice_mask = C.SLICE_MASKS[raw >> 11]
    conj_values = np.empty((C.N_FLIPSLICE, S.N_SYM), dtype=np.int64)
    for s in range(S.N_SYM):
        sym, inv = S.SYMS[s], S.SYMS[S.INV[s]]
        flip_slice_edge = sym[3][8]
        flip_other_edge = sym[3][0]
        assert all(sym[3][e] == flip_slice_edge for e in range(8, 12))
        assert all(sym[3][e] == flip_other_edge for e in range(8))
        # permute[m]: mask whose bit i is bit inv.ep[i] of m.
        permute = mask_bits[:, list(inv[2])] @ (1 << bits)
        moved_slice = permute[slice_mask]
        new_eo = permute[eo] ^ (sum(b << i for i, b in enumerate(inv[3])))
        if flip_slice_edge:
            new_eo ^= moved_slice
        if flip_other_edge:
            new_eo ^= moved_slice ^ 0xFFF
        conj_values[:, s] = C.MASK_TO_SLICE[moved_slice] * C.N_FLIP + eo_to_flip[new_eo]
    return _classes(conj_values)


def _corner_classes(perms: np.ndarray):
    conj_values = np.stack([C.encode_corners(S.conj_corner_perm(perms, s)) for s in range(S.N_SYM)],
                           axis=1)
    return _classes(conj_values)


# ---------------------------------------------------------------------------------------------------
# Pruning tables: breadth-first search over symmetry-reduced coordinates


def _sym_bfs(class_move: np.ndarray, sym_move: np.ndarray, move2: np.ndarray, conj2: np.ndarray,
             stabiliser: np.ndarray, label: str, progress: Progress | None = None,
             out: np.ndarray | None = None) -> np.ndarray:
    """Exact distances over index = class * n2 + x2, where a move takes class c to
    class_move[c, m] with symmetry sym_move[c, m] and x2 to conj2[move2[x2, m], sym].
    Written into `out` (uint8, filled here) if given."""
    n_class, n_moves = class_move.shape
    n2 = move2.shape[0]
    size = n_class * n2
    depth = np.empty(size, dtype=np.uint8) if out is None else out
    depth[:] = UNSET
    depth[0] = 0
    # int32 throughout: numpy divides int32 by a constant far faster than int64.
    class_move = (class_move.astype(np.int32) * np.int32(n2)).astype(np.int32)  # premultiplied
    sym_move = sym_move.astype(np.int32)
    move2 = move2.astype(np.int32)
    conj2 = conj2.astype(np.int32)
    stabiliser = stabiliser.astype(np.int32)
    symmetric = stabiliser != 1
    n2_32 = np.int32(n2)
    chunk = 1 << 22
    done = 1
    d = 0

    def split(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        idx = idx.astype(np.int32)
        c = idx // n2_32
        return c, idx - c * n2_32

    def neighbours(c: np.ndarray, x: np.ndarray, m: int) -> np.ndarray:
        return class_move[c, m] + conj2[move2[x, m], sym_move[c, m]]

    def fill_symmetric(d_new: int) -> None:
        c, x = split(np.flatnonzero(depth == d_new))
        keep = symmetric[c]
        c, x = c[keep], x[keep]
        bits = stabiliser[c]
        for s in range(1, 16):
            sel = ((bits >> s) & 1) == 1
            if sel.any():
                idx = c[sel] * n2_32 + conj2[x[sel], s]
                idx = idx[depth[idx] == UNSET]
                depth[idx] = d_new

    while done < size:
        frontier_size = int(np.count_nonzero(depth == d))
        if frontier_size == 0:
            break
        unvisited_size = size - done
        if frontier_size < unvisited_size // 2:
            frontier = np.flatnonzero(depth == d)
            for start in range(0, len(frontier), chunk):
                c, x = split(frontier[start:start + chunk])
                for m in range(n_moves):
                    nb = neighbours(c, x, m)
                    nb = nb[depth[nb] == UNSET]
                    depth[nb] = d + 1
        else:
            unvisited = np.flatnonzero(depth == UNSET)
            for start in range(0, len(unvisited), chunk):
                part = unvisited[start:start + chunk].astype(np.int32)
                c, x = split(part)
                for m in range(n_moves):
                    if len(part) == 0:
                        break
                    hit = depth[neighbours(c, x, m)] == d
                    depth[part[hit]] = d + 1
                    miss = ~hit
                    part, c, x = part[miss], c[miss], x[miss]
        fill_symmetric(d + 1)
        d += 1
        done = size - int(np.count_nonzero(depth == UNSET))
        if progress is not None:
            progress(label, done, size)
    return depth


def _plain_bfs(move_a: np.ndarray, move_b: np.ndarray) -> np.ndarray:
    """Exact distances over index = a * n_b + b for two coordinates moved independently."""
    n_a, n_moves = move_a.shape
    n_b = move_b.shape[0]
    depth = np.full(n_a * n_b, UNSET, dtype=np.uint8)
    depth[0] = 0
    d = 0
    while True:
        frontier = np.flatnonzero(depth == d)
        if len(frontier) == 0:
            break
        a, b = np.divmod(frontier, n_b)
        for m in range(n_moves):
            nb = move_a[a, m] * n_b + move_b[b, m]
            nb = nb[depth[nb] == UNSET]
            depth[nb] = d + 1
        d += 1
    return depth


PHASE1_SIZE = 64430 * C.N_TWIST
PHASE2_SIZE = 2768 * C.N_UD_EDGES


def _phase1_prun(small: dict[str, np.ndarray], progress: Progress | None = None,
                 out: np.ndarray | None = None) -> np.ndarray:
    reps = small["flipslice_rep"]
    fl, sl = reps % C.N_FLIP, reps // C.N_FLIP
    slice_move = small["slice_sorted_move"][sl * C.N_PERM_4] // C.N_PERM_4
    raw_next = slice_move * C.N_FLIP + small["flip_move"][fl]
    class_move = small["flipslice_class"][raw_next]
    sym_move = small["flipslice_sym"][raw_next]
    return _sym_bfs(class_move, sym_move, small["twist_move"], small["twist_conj"],
                    small["flipslice_stabiliser"], "phase 1 pruning", progress, out)


def _phase2_prun(small: dict[str, np.ndarray], progress: Progress | None = None,
                 out: np.ndarray | None = None) -> np.ndarray:
    reps = small["corner_rep"]
    raw_next = small["corners_move"][reps][:, list(PHASE2_MOVES)]
    class_move = small["corner_class"][raw_next]
    sym_move = small["corner_sym"][raw_next]
    return _sym_bfs(class_move, sym_move, small["ud_edges_move"], small["ud_edges_conj"],
                    small["corner_stabiliser"], "phase 2 pruning", progress, out)


def _cornslice_prun(small: dict[str, np.ndarray]) -> np.ndarray:
    corners = small["corners_move"][:, list(PHASE2_MOVES)]
    slices = small["slice_sorted_move"][:C.N_PERM_4][:, list(PHASE2_MOVES)]
    return _plain_bfs(corners, slices)


def _build_small() -> dict[str, np.ndarray]:
    perms8 = C.all_perms(8)
    fs_class, fs_sym, fs_rep, fs_stab = _flipslice_classes()
    c_class, c_sym, c_rep, c_stab = _corner_classes(perms8)
    small = {
        "twist_move": _twist_move(),
        "flip_move": _flip_move(),
        "slice_sorted_move": _slice_sorted_move(),
        "corners_move": _corners_move(perms8),
        "u_edges_move": _edge4_move(0),
        "d_edges_move": _edge4_move(4),
        "ud_edges_from_edge4": _ud_edges_from_edge4(),
        "ud_edges_move": _ud_edges_move(perms8),
        "twist_conj": _twist_conj(),
        "ud_edges_conj": _ud_edges_conj(perms8),
        "flipslice_class": fs_class, "flipslice_sym": fs_sym, "flipslice_rep": fs_rep,
        "flipslice_stabiliser": fs_stab,
        "corner_class": c_class, "corner_sym": c_sym, "corner_rep": c_rep,
        "corner_stabiliser": c_stab,
    }
    small["cornslice_prun"] = _cornslice_prun(small)
    return small


def _compact(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Smallest integer dtype for each table (smaller cache files, faster loads)."""
    out = {}
    for key, arr in arrays.items():
        if arr.dtype in (np.uint8, np.uint64):
            out[key] = arr
            continue
        top = int(arr.max()) if arr.size else 0
        out[key] = arr.astype(np.uint16 if top < 1 << 16 else np.int32 if top < 1 << 31 else np.int64)
    return out


def die_with_parent(parent_pid: int) -> None:
    """End this worker process when the process that started it ends, however it ends (a killed
    build must not leave two searches of a gigabyte each running): on Linux the kernel sends SIGKILL
    on the parent's death (PR_SET_PDEATHSIG); everywhere, a thread watches the parent's sentinel
    pipe, which closes when the parent dies."""
    import multiprocessing
    import signal
    import sys
    import threading

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)   # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no usable libc
            pass
    if os.getppid() != parent_pid:  # the parent died before the line above
        os._exit(1)
    parent = multiprocessing.parent_process()
    if parent is not None and parent.sentinel is not None:
        from multiprocessing.connection import wait

        def watch() -> None:
            wait([parent.sentinel])
            os._exit(1)

        threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _worker(which: str, small: dict[str, np.ndarray], buffer, queue, parent_pid: int) -> None:
    import signal

    die_with_parent(parent_pid)
    # Ctrl-C is the parent's to handle: it stops this process (no traceback from each worker)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    out = np.frombuffer(buffer, dtype=np.uint8)
    report = lambda label, done, total: queue.put((label, done, total))  # noqa: E731
    if which == "phase1":
        _phase1_prun(small, report, out)
    else:
        _phase2_prun(small, report, out)
    queue.put((which, -1, -1))


def build(progress: Progress | None = None, processes: int | None = None) -> dict[str, np.ndarray]:
    """Build every table from scratch; `progress(label, done, total)` is called along the way.
    The two big breadth-first searches run in two processes when two cores are available."""
    if progress is not None:
        progress("move and symmetry tables", 0, 1)
    small = _build_small()
    if progress is not None:
        progress("move and symmetry tables", 1, 1)
    if processes is None:
        processes = min(2, os.cpu_count() or 1)
    if processes > 1:
        phase1, phase2 = _build_pruning_in_parallel(small, progress)
    else:
        phase1 = _phase1_prun(small, progress)
        phase2 = _phase2_prun(small, progress)
    tables = dict(small)
    tables["phase1_prun"] = phase1
    tables["phase2_prun"] = phase2
    tables["flipslice_distance"] = _flipslice_distance(phase1, fs_class=small["flipslice_class"])
    fs_move = _flipslice_move(small).reshape(-1, 18)
    tables["phase1_near_keys"], tables["phase1_near_moves"] = _phase1_near(fs_move, small["twist_move"])
    tables["phase1_mid"] = _phase1_mid(phase1, small, fs_move)
    tables.update(_phase1_endings(tables["phase1_near_keys"], tables["phase1_near_moves"], fs_move,
                                  small["twist_move"]))
    assert sorted(tables) == sorted(STORED_TABLES)
    return _compact(tables)


def _build_pruning_in_parallel(small, progress):
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    queue = ctx.Queue()
    buffers = {"phase1": ctx.RawArray("B", PHASE1_SIZE), "phase2": ctx.RawArray("B", PHASE2_SIZE)}
    workers = [ctx.Process(target=_worker, args=(which, small, buffers[which], queue, os.getpid()),
                           daemon=True)
               for which in buffers]
    for w in workers:
        w.start()
    finished = 0
    complete = False
    try:
        while finished < len(workers):
            try:
                label, done, total = queue.get(timeout=1.0)
            except Exception:  # queue.Empty: check that the workers are alive
                if any(w.exitcode not in (None, 0) for w in workers):
                    raise RuntimeError("a table-building process failed")
                continue
            if done < 0:
                finished += 1
            elif progress is not None:
                progress(label, done, total)
        complete = True
    finally:
        for w in workers:
            if not complete:  # interrupted or failed: stop the other search now
                w.terminate()
            w.join(timeout=5)
            if w.is_alive():
                w.terminate()
    return (np.frombuffer(buffers["phase1"], dtype=np.uint8),
            np.frombuffer(buffers["phase2"], dtype=np.uint8))


# ---------------------------------------------------------------------------------------------------
# Loaded form used by the search


@dataclass(frozen=True)
class Tables:
    """Tables in the form the pure-Python search reads fastest: flat memoryviews of the cached
    arrays (no copy, and one memory access per lookup where a list of ints takes two: the search
    spends most of its time waiting for memory), and a dict for the states near H."""

    twist_move: memoryview
    flip_move: memoryview
    slice_sorted_move: memoryview
    corners_move: memoryview
    u_edges_move: memoryview
    d_edges_move: memoryview
    ud_edges_from_edge4: memoryview
    ud_edges_move: memoryview
    twist_conj: memoryview
    ud_edges_conj: memoryview
    flipslice_row: memoryview     # uint32, flipslice_class * N_TWIST << 4 | flipslice_sym: see phase1_distance
    slice_sorted_flipslice: list  # slice_sorted -> slice * N_FLIP, the flipslice of zero flip
    flipslice_move: memoryview    # int32 [flipslice * 18 + m]: flip and slice moved at once (low 20 bits), and
                                  # the flipslice_distance of that (above): one lookup for the hottest test
    phase1_near: dict             # flipslice * N_TWIST + twist -> its closer | equal << 18 moves (NEAR_DEPTH)
    phase1_mid: memoryview        # uint64 hash table: phase1_prun entry -> its class's moves (MID_DEPTH)
    flipslice_distance: memoryview  # moves to bring flip and slice home, whatever the twist
    flipslice_stabiliser: memoryview  # per flipslice class: the symmetries that keep its representative (bit s)
    corner_class: memoryview
    corner_sym: memoryview
    phase1_prun: memoryview
    phase2_prun: memoryview
    cornslice_prun: memoryview
    phase1_ending_keys: memoryview     # the endings of the states near H: see _phase1_endings
    phase1_ending_offsets: memoryview
    phase1_ending_paths: memoryview
    phase1_ending_nodes: memoryview

    def phase1_distance(self, flipslice: int, twist: int) -> int:
        """Moves from a phase-1 state to H: the class of its flipslice coordinate (the row of
        phase1_prun) and the twist conjugated by the symmetry that maps it there, both read from
        one entry of `flipslice_row` (one memory access where two lists took three; the search
        inlines this)."""
        row = self.flipslice_row[flipslice]
        return self.phase1_prun[(row >> 4) + self.twist_conj[twist * 16 + (row & 15)]]

    def mid_moves(self, index: int) -> int:
        """The `phase1_mid` entry (closer | equal << 18 moves of the class representative) of an
        entry of phase1_prun NEAR_DEPTH + 1 to MID_DEPTH moves from H; KeyError for another entry."""
        slot = mid_slot(index)
        while True:
            entry = self.phase1_mid[slot]
            if entry >> MID_KEY_SHIFT == index + 1:
                return entry & ((1 << MID_KEY_SHIFT) - 1)
            if not entry:
                raise KeyError(index)
            slot = (slot + 1) & (MID_SLOTS - 1)

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> "Tables":
        def flat(key: str) -> memoryview:
            return memoryview(np.ascontiguousarray(a[key]).reshape(-1))

        return cls(
            twist_move=flat("twist_move"), flip_move=flat("flip_move"),
            slice_sorted_move=flat("slice_sorted_move"), corners_move=flat("corners_move"),
            u_edges_move=flat("u_edges_move"), d_edges_move=flat("d_edges_move"),
            ud_edges_from_edge4=flat("ud_edges_from_edge4"),
            ud_edges_move=flat("ud_edges_move"), twist_conj=flat("twist_conj"),
            ud_edges_conj=flat("ud_edges_conj"),
            flipslice_row=memoryview((a["flipslice_class"].astype(np.uint32) * np.uint32(C.N_TWIST) << 4)
                                     | a["flipslice_sym"].astype(np.uint32)),
            slice_sorted_flipslice=((np.arange(C.N_SLICE_SORTED) // C.N_PERM_4) * C.N_FLIP).tolist(),
            flipslice_move=memoryview(_flipslice_move(a, with_distance=True)),
            phase1_near=dict(zip(a["phase1_near_keys"].tolist(), a["phase1_near_moves"].tolist())),
            phase1_mid=flat("phase1_mid"),
            flipslice_distance=flat("flipslice_distance"),
            flipslice_stabiliser=flat("flipslice_stabiliser"),
            corner_class=flat("corner_class"),
            corner_sym=flat("corner_sym"),
            phase1_prun=memoryview(np.ascontiguousarray(a["phase1_prun"])),
            phase2_prun=memoryview(np.ascontiguousarray(a["phase2_prun"])),
            cornslice_prun=memoryview(np.ascontiguousarray(a["cornslice_prun"])),
            phase1_ending_keys=flat("phase1_ending_keys"),
            phase1_ending_offsets=flat("phase1_ending_offsets"),
            phase1_ending_paths=flat("phase1_ending_paths"),
            phase1_ending_nodes=flat("phase1_ending_nodes"),
        )


def _flipslice_move(a: dict[str, np.ndarray], with_distance: bool = False) -> np.ndarray:
    """flipslice (slice * N_FLIP + flip) after each move, flattened: one lookup in the search's
    hottest loop where the separate flip and slice tables take three; `with_distance`: the
    flipslice_distance of each value above its low 20 bits. Derived at load (18 M int32, tens of
    milliseconds, packed in place slice by slice), not stored."""
    slice_next = a["slice_sorted_move"][::C.N_PERM_4].astype(np.int32) // C.N_PERM_4  # (495, 18)
    flip_next = a["flip_move"].astype(np.int32)                                       # (2048, 18)
    table = slice_next[:, None, :] * np.int32(C.N_FLIP) + flip_next[None, :, :]
    if with_distance:
        distance = np.asarray(a["flipslice_distance"]).astype(np.int32) << 20
        for rows in table:                      # one slice at a time: small temporaries
            rows |= distance[rows]
    return table.reshape(-1)


NEAR_DEPTH = 5
"""Phase-1 states this many moves from H or fewer (95,039 raw (flipslice, twist) pairs) have their
moves listed in `Tables.phase1_near`."""


def _phase1_near(flipslice_move: np.ndarray, twist_move: np.ndarray,
                 depth: int = NEAR_DEPTH) -> tuple[np.ndarray, np.ndarray]:
    """Each raw phase-1 state (key flipslice * N_TWIST + twist) at most `depth` moves from H, and
    its moves: a bit mask of the moves that bring it one move closer to H, or'ed with the mask of
    the moves that keep its distance, shifted by 18. Near H the search reads a state's useful
    moves, and the exact distance of each successor, from here instead of testing all 18 against
    the pruning tables: there most of them lead away. A breadth-first search from H, stored with
    the tables (building it at each load took ~0.2 s)."""
    n_twist = twist_move.shape[0]

    def successors(keys: np.ndarray) -> np.ndarray:          # (len(keys), 18)
        fs, tw = np.divmod(keys, n_twist)
        return flipslice_move[fs].astype(np.int64) * n_twist + twist_move[tw]

    levels = [np.zeros(1, dtype=np.int64)]                  # H: flipslice 0, twist 0
    known = levels[0]
    for _ in range(depth):
        new = np.setdiff1d(successors(levels[-1]).ravel(), known)
        levels.append(new)
        known = np.union1d(known, new)
    keys = np.concatenate(levels)
    distance = np.concatenate([np.full(len(level), d, dtype=np.int64)
                               for d, level in enumerate(levels)])
    order = np.argsort(keys)
    keys, distance = keys[order], distance[order]
    after = successors(keys)
    where = np.minimum(np.searchsorted(keys, after), len(keys) - 1)
    after_distance = np.where(keys[where] == after, distance[where], depth + 1)
    bits = np.int64(1) << np.arange(18, dtype=np.int64)
    closer = ((after_distance == distance[:, None] - 1) * bits).sum(axis=1)
    equal = ((after_distance == distance[:, None]) * bits).sum(axis=1)
    return keys, closer | equal << 18


MID_DEPTH = 7
"""Phase-1 states more than NEAR_DEPTH and at most this many moves from H (~13 M raw states, ~0.8 M
entries of the pruning table) have their moves in `Tables.phase1_mid`."""
MID_SLOTS = 1 << 21
"""Slots of the `phase1_mid` hash table (under half of them used)."""
MID_KEY_SHIFT = 36
MID_HASH = 2654435761
MID_HASH_SHIFT = 32 - (MID_SLOTS.bit_length() - 1)


def mid_slot(index: int) -> int:
    """The first slot of `phase1_mid` to look at for an entry of the phase-1 pruning table
    (multiplicative hashing; then the next slots in turn)."""
    return ((index * MID_HASH) & 0xFFFFFFFF) >> MID_HASH_SHIFT


def _phase1_mid(phase1_prun: np.ndarray, small: dict[str, np.ndarray],
                flipslice_move: np.ndarray) -> np.ndarray:
    """A hash table (open addressing) of the phase-1 pruning table's entries NEAR_DEPTH + 1 to
    MID_DEPTH moves from H: per slot (entry + 1) << MID_KEY_SHIFT | closer | equal << 18, the
    moves of the entry's class representative that bring it closer to H and that keep its
    distance. A state of that class reads its own moves from its representative's through the
    symmetry that maps it there (`Tables.mid_moves`). Farther from H than the raw table of
    `_phase1_near` reaches, this saves the search testing each move against the pruning table
    (~8 of 18 per node there). Built with the tables (~2 s)."""
    prun = np.asarray(phase1_prun)
    entries = np.flatnonzero((prun > NEAR_DEPTH) & (prun <= MID_DEPTH))
    distance = prun[entries].astype(np.int64)
    cls, twist = np.divmod(entries, C.N_TWIST)
    rep = small["flipslice_rep"].astype(np.int64)[cls]
    fs_class = small["flipslice_class"].astype(np.int64)
    fs_sym = small["flipslice_sym"].astype(np.int64)
    twist_conj = small["twist_conj"].astype(np.int64).reshape(-1)
    bits = np.int64(1) << np.arange(18, dtype=np.int64)
    closer = np.zeros(len(entries), dtype=np.int64)
    equal = np.zeros(len(entries), dtype=np.int64)
    for m in range(18):
        fs2 = flipslice_move[rep, m].astype(np.int64)
        tw2 = small["twist_move"][twist, m].astype(np.int64)
        after = prun[fs_class[fs2] * C.N_TWIST + twist_conj[tw2 * 16 + fs_sym[fs2]]]
        closer |= np.where(after == distance - 1, bits[m], 0)
        equal |= np.where(after == distance, bits[m], 0)
    table = np.zeros(MID_SLOTS, dtype=np.uint64)
    values = ((entries + 1).astype(np.uint64) << np.uint64(MID_KEY_SHIFT)
              | closer.astype(np.uint64) | equal.astype(np.uint64) << np.uint64(18))
    used = bytearray(MID_SLOTS)
    mask = MID_SLOTS - 1
    slots = [0] * len(values)
    for i, index in enumerate(entries.tolist()):
        slot = mid_slot(index)
        while used[slot]:
            slot = (slot + 1) & mask
        used[slot] = 1
        slots[i] = slot
    table[np.array(slots, dtype=np.int64)] = values
    return table


ENDING_DEPTH = NEAR_DEPTH
"""Phase-1 moves left at which the search in bulk reads a node's endings (`_phase1_endings`)
instead of expanding the last layers: every node there is at most this many moves from H, so a
state of `phase1_near_keys`."""
ENDING_SLOTS = 1 << 18
"""Slots of the `phase1_ending_keys` hash table (about 36 % of them used)."""
ENDING_HASH = MID_HASH


def ending_slots(keys: np.ndarray) -> np.ndarray:
    """The first slot of `phase1_ending_keys` to look at for each raw phase-1 state (flipslice *
    N_TWIST + twist; multiplicative hashing, then the next slots in turn)."""
    return ((keys * ENDING_HASH) & 0xFFFFFFFF) >> (32 - (ENDING_SLOTS.bit_length() - 1))


def _phase1_endings(near_keys: np.ndarray, near_moves: np.ndarray, flipslice_move: np.ndarray,
                    twist_move: np.ndarray) -> dict[str, np.ndarray]:
    """Every phase-1 ending of ENDING_DEPTH moves from each state near H, for each face the move
    into the state may have: the paths the search walks from such a node (each move allowed after
    the one before, each state on the way no farther from H than the moves left, the last a move
    of PHASE1_LAST into H), in the search's order. A state's endings are found through a hash
    table of the states (`phase1_ending_keys`: state + 1 per slot, 0 for an empty one); a
    (slot, face) pair's endings are `phase1_ending_paths[offsets[7 * slot + face]:offsets[7 *
    slot + face + 1]]`, each the moves in five bits, the last lowest, and `phase1_ending_nodes[7
    * slot + face]` counts the nodes the search meets on the way (those ENDING_DEPTH - 1 to 1 moves
    from the end). Built with the tables from the near states' moves (~2 s)."""
    keys = np.asarray(near_keys).astype(np.int64)
    listed = np.asarray(near_moves).astype(np.int64)
    closer, equal = listed & ((1 << 18) - 1), listed >> 18
    n_twist = twist_move.shape[0]

    def successors(states: np.ndarray, moves: np.ndarray) -> np.ndarray:
        fs, tw = np.divmod(keys[states], n_twist)
        after = ((flipslice_move[fs, moves].astype(np.int64) & ((1 << 20) - 1)) * n_twist
                 + twist_move[tw, moves])
        found = np.searchsorted(keys, after)
        return np.where(keys[np.minimum(found, len(keys) - 1)] == after, found, -1)

    # Each state's distance to H: 0 for H, else one more than that of a closer successor.
    distance = np.where(keys == 0, 0, ENDING_DEPTH + 1)
    first_closer = np.log2(np.maximum(closer & -closer, 1)).astype(np.int64)
    via = successors(np.arange(len(keys)), first_closer)
    for _ in range(ENDING_DEPTH):
        distance = np.where(closer > 0, distance[via] + 1, distance)
    bits = np.int64(1) << np.arange(18, dtype=np.int64)
    follow = np.array([[m in moves for m in range(18)] for moves in NEXT_MOVES]) @ bits
    last = follow & (np.array([m in PHASE1_LAST for m in range(18)]) @ bits)
    roots = len(keys) * 7
    state, face = np.divmod(np.arange(roots, dtype=np.int64), 7)
    path = np.arange(roots, dtype=np.int64)          # the root, then five bits per move
    dist = distance[state]
    nodes = np.zeros(roots, dtype=np.int64)
    for togo in range(ENDING_DEPTH, 0, -1):
        if togo == 1:
            usable = closer[state] & last[face]      # into H (none from H itself)
        else:
            usable = np.where(dist > togo - 1, closer[state],
                              np.where(dist == togo - 1, closer[state] | equal[state], bits.sum()))
            usable &= follow[face]
        child = np.flatnonzero(usable[:, None] & bits)
        node, move = np.divmod(child, 18)
        step = np.where(closer[state[node]] >> move & 1, -1,
                        np.where(equal[state[node]] >> move & 1, 0, 1))
        state, dist = successors(state[node], move), dist[node] + step
        path, face = path[node] * 32 + move, move // 3
        if togo > 1:
            assert (state >= 0).all()
            nodes += np.bincount(path >> 5 * (ENDING_DEPTH - togo + 1), minlength=roots)
        else:
            assert (keys[state] == 0).all()
    slot_of = np.zeros(len(keys), dtype=np.int64)
    table = np.zeros(ENDING_SLOTS, dtype=np.int64)
    for i, (key, slot) in enumerate(zip(keys.tolist(), ending_slots(keys).tolist())):
        while table[slot]:
            slot = (slot + 1) & (ENDING_SLOTS - 1)
        table[slot] = key + 1
        slot_of[i] = slot
    root = path >> 5 * ENDING_DEPTH
    per_root = np.bincount(root, minlength=roots).reshape(-1, 7)
    by_slot = np.zeros((ENDING_SLOTS, 7), dtype=np.int64)
    by_slot[slot_of] = per_root
    nodes_by_slot = np.zeros((ENDING_SLOTS, 7), dtype=np.int64)
    nodes_by_slot[slot_of] = nodes.reshape(-1, 7)
    # The paths in slot order: a stable sort of the roots by slot keeps each root's in order.
    order = np.argsort((slot_of[root // 7] * 7 + root % 7), kind="stable")
    return {"phase1_ending_keys": table,
            "phase1_ending_offsets": np.concatenate([[0], np.cumsum(by_slot.reshape(-1))]),
            "phase1_ending_paths": path[order] & ((1 << 5 * ENDING_DEPTH) - 1),
            "phase1_ending_nodes": nodes_by_slot.reshape(-1)}


def _flipslice_distance(phase1_prun: np.ndarray, fs_class: np.ndarray) -> np.ndarray:
    """Phase-1 distance of each raw flipslice coordinate with flip and slice alone: the least over
    the twists of phase1_prun (a path that brings flip and slice home ends at some twist; started
    from the twist that this path takes to 0, it reaches H). A weaker bound than phase1_prun but
    one lookup; far from H it rejects most moves. Stored with the tables."""
    by_class = np.asarray(phase1_prun).reshape(-1, C.N_TWIST).min(axis=1)
    return by_class[fs_class].astype(np.uint8)


_loaded: Tables | None = None


BUILD_DESCRIPTION = "the solver tables (about 35 s on two idle cores, 3.5 GB of memory at the peak)"


def load_arrays(progress: Progress | None = None,
                notify: Callable[[str], None] | None = None) -> dict[str, np.ndarray]:
    """The cached arrays, built (and cached) first if needed. `notify(message)` hears once that a
    build starts, and where (default: a line on stderr; a build is long, and must not be silent)."""
    return _load_or_build(progress, notify, None)


def _load_or_build(progress, notify, prepare):
    return cache.load_or_build(TABLE_NAME, version(), lambda: build(progress),
                               notify=notify or cache.notice_on_stderr, what=BUILD_DESCRIPTION,
                               prepare=prepare)


def load(progress: Progress | None = None, notify: Callable[[str], None] | None = None) -> Tables:
    """The tables for the search, loaded once per process (`notify` as for `load_arrays`); the
    search's form is made while the cache entry is being checked."""
    global _loaded
    if _loaded is None:
        _loaded = _load_or_build(progress, notify, Tables.from_arrays)
    return _loaded


def rebuild(progress: Progress | None = None, notify: Callable[[str], None] | None = None) -> None:
    """Build the tables anew and replace the cached entry (an interrupted rebuild keeps the old
    one: the new tables are built in memory first, then written atomically)."""
    with cache.build_lock(TABLE_NAME, BUILD_DESCRIPTION, notify):
        (notify or cache.notice_on_stderr)(f"building {BUILD_DESCRIPTION} into "
                                   f"{cache.entry_path(TABLE_NAME, version())}")
        cache.save(TABLE_NAME, version(), build(progress))


def is_cached() -> bool:
    return cache.entry_path(TABLE_NAME, version()).exists()


def describe() -> dict[str, object]:
    path = cache.entry_path(TABLE_NAME, version())
    return {"name": TABLE_NAME, "version": version(), "path": str(path), "cached": path.exists(),
            "bytes": path.stat().st_size if path.exists() else 0}
