"""The two-phase solver: public API, solutions verified by replay, and the tables checked cheaply
against the cubie-level model (coordinates, symmetries, move tables, pruning distances)."""

from __future__ import annotations

import itertools
import random
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from rubikbot.cube import (
    ALL_MOVES, FACES, MOVE_CUBIES, Cube, InvalidCubeError, InvalidMoveError, Move, format_moves,
    parse_moves, permutation_parity,
)
from rubikbot.solver import (
    NoSolutionError, Solution, alternatives, random_scramble, solutions, solve,
)
from rubikbot.solver import coords as C
from rubikbot.solver import symmetry as S
from rubikbot.solver import search
from rubikbot.solver import tables as T
from rubikbot.solver.tables import MID_DEPTH, NEAR_DEPTH, PHASE2_MOVES
from rubikbot.limits import Budget

SUPERFLIP = "U R2 F B R B2 R U2 L B2 R U' D' R2 F R' L B2 U2 F2"
FIXED_SEEDS = list(range(1, 21))

solver_settings = settings(max_examples=6, deadline=None,
                           suppress_health_check=[HealthCheck.too_slow])


def replays(cube: Cube, solution: Solution) -> bool:
    return cube.apply(solution.moves).is_solved()


# ---------------------------------------------------------------------------------------------------
# Public API


@pytest.mark.parametrize("seed", FIXED_SEEDS)
def test_fixed_random_states_solved(solver_tables, seed):
    cube = Cube.random(seed)
    sol = solve(cube)
    assert len(sol) <= 20
    assert replays(cube, sol)
    assert all(isinstance(m, str) for m in sol.moves)
    assert str(sol) == " ".join(sol.moves)
    # Canonical sequences: never the same face twice in a row.
    assert all(a[0] != b[0] for a, b in zip(sol.moves, sol.moves[1:]))


@solver_settings
@given(st.integers(min_value=0, max_value=2**64))
def test_random_states_solved_hypothesis(solver_tables, seed):
    cube = Cube.random(seed)
    sol = solve(cube)
    assert len(sol) <= 20
    assert replays(cube, sol)


@solver_settings
@given(st.lists(st.sampled_from([str(m) for m in ALL_MOVES]), min_size=1, max_size=30))
def test_scramble_then_solution_is_solved(solver_tables, tokens):
    sol = solve(" ".join(tokens))
    assert len(sol) <= 20
    assert Cube.from_scramble(tokens).apply(sol.moves).is_solved()


def test_solved_cube_gives_empty_solution(solver_tables):
    for cube in (Cube.solved(), Cube.solved().facelets, "", "R R'", []):
        sol = solve(cube)
        assert sol.moves == ()
        assert str(sol) == "" and len(sol) == 0
    assert solve(Cube.solved(), max_length=0).moves == ()
    assert [s.moves for s in solutions(Cube.solved())] == [()]
    assert [s.moves for s in alternatives(Cube.solved(), 5)] == [()]


@pytest.mark.parametrize("move", ALL_MOVES, ids=str)
def test_one_move_scrambles_give_the_inverse_move(solver_tables, move):
    assert solve(str(move)).moves == (str(move.inverse()),)


def test_superflip_in_twenty(solver_tables):
    cube = Cube.from_scramble(SUPERFLIP)
    # The scramble really is the superflip: every edge flipped in place, nothing else changed.
    assert cube.cp == tuple(range(8)) and cube.co == (0,) * 8
    assert cube.ep == tuple(range(12)) and cube.eo == (1,) * 12
    sol = solve(cube, timeout=120.0)
    assert replays(cube, sol)
    assert len(sol) == 20  # the superflip is at distance exactly 20


def test_symmetric_cubes(solver_tables):
    for scramble in ("U2 D2 R2 L2 F2 B2", "R2 L2 U2 D2", "U D'", "R L' U D' F B' R L'"):
        cube = Cube.from_scramble(scramble)
        sol = solve(cube)
        assert replays(cube, sol) and len(sol) <= 20


def test_improve_finds_a_short_solution(solver_tables):
    sol = solve("R U", improve=0.2)
    assert sol.moves == ("U'", "R'")
    sol = solve("R U F' L2 D", improve=0.5)
    assert len(sol) == 5 and replays(Cube.from_scramble("R U F' L2 D"), sol)


def test_target_length(solver_tables):
    scramble = "F R U' L B"
    sol = solve(scramble, target_length=5, timeout=10.0)
    assert len(sol) <= 5
    assert replays(Cube.from_scramble(scramble), sol)


def _shorter_solutions(cube, max_length=20, extra=0.7):
    """Every solution `solutions` yields until `extra` seconds after the first one."""
    budget = Budget(10.0)
    found = []
    for sol in solutions(cube, max_length=max_length, timeout=10.0, budget=budget):
        if not found:
            budget.shorten(extra)
        found.append(sol)
    return found


def test_solutions_strictly_shorter(solver_tables):
    for seed in (11, 12):
        cube = Cube.random(seed)
        found = _shorter_solutions(cube)
        assert found, "no solution at all within 10 s"
        lengths = [len(s) for s in found]
        assert lengths[0] <= 20
        assert all(a > b for a, b in zip(lengths, lengths[1:])), lengths
        assert all(replays(cube, s) for s in found)
        assert all(s.seconds <= 5.0 for s in found)


def test_solutions_of_a_short_scramble_end_optimal(solver_tables):
    found = list(solutions("R U", timeout=10.0))
    assert found[-1].moves == ("U'", "R'")
    lengths = [len(s) for s in found]
    assert all(a > b for a, b in zip(lengths, lengths[1:]))
    assert all(replays(Cube.from_scramble("R U"), s) for s in found)


def test_solutions_respect_max_length(solver_tables):
    cube = Cube.random(4)
    found = _shorter_solutions(cube, max_length=21, extra=0.3)
    assert found
    assert all(len(sol) <= 21 and replays(cube, sol) for sol in found)


def test_alternatives_distinct_and_valid(solver_tables):
    for seed, bound, at_least in ((2, 20, 3), (0, 22, 20)):
        cube = Cube.random(seed)
        found = list(itertools.islice(alternatives(cube, max_length=bound, timeout=3.0), 30))
        assert len(found) >= at_least
        moves = [s.moves for s in found]
        assert len(set(moves)) == len(moves)
        assert all(len(m) <= bound for m in moves)
        assert all(replays(cube, s) for s in found)


def test_alternatives_of_a_short_scramble(solver_tables):
    found = [s.moves for s in alternatives("R U F", max_length=5, timeout=5.0)]
    assert ("F'", "U'", "R'") in found
    assert len(set(found)) == len(found)
    assert all(len(m) <= 5 and Cube.from_scramble("R U F").apply(m).is_solved() for m in found)


def test_no_solution_for_an_impossible_bound(solver_tables):
    with pytest.raises(NoSolutionError, match=r"at most 3 moves"):
        solve(Cube.random(3), max_length=3, timeout=1.0)
    with pytest.raises(NoSolutionError):
        solve("R U F", max_length=2, timeout=1.0)
    with pytest.raises(NoSolutionError):
        solve("R", max_length=0, timeout=1.0)
    assert list(solutions("R U F", max_length=2, timeout=1.0)) == []


def test_a_complete_search_says_no_solution_exists(solver_tables):
    # Within one bound the search misses no solution, so running out of paths is a proof.
    with pytest.raises(NoSolutionError, match=r"at most 2 moves exists"):
        solve("R U F", max_length=2, timeout=30.0)
    with pytest.raises(NoSolutionError, match=r"found within 0.05 s"):
        solve(Cube.random(5), max_length=15, timeout=0.05)


def test_every_input_form(solver_tables):
    scramble = "R U2 F' L D B2"
    cube = Cube.from_scramble(scramble)
    coloured = cube.facelets.translate(str.maketrans("URFDLB", "wrgyob"))
    inputs = [cube, cube.facelets, coloured, scramble, scramble.split(),
              [Move.parse(t) for t in scramble.split()]]
    for value in inputs:
        sol = solve(value)
        assert replays(cube, sol), value


def test_bad_inputs_and_limits_raise():
    with pytest.raises(InvalidMoveError):
        solve("R U X")
    with pytest.raises(InvalidCubeError):
        solve("U" * 54)
    with pytest.raises(ValueError, match="max_length"):
        solve("R", max_length=-1)
    with pytest.raises(ValueError, match="timeout"):
        solve("R", timeout=0)
    with pytest.raises(ValueError, match="max_length"):
        next(solutions("R", max_length=1.5))


def test_random_scramble_produces_its_state(solver_tables):
    for seed in (1, 2, 3):
        moves, cube = random_scramble(seed)
        assert cube == Cube.random(seed)
        assert Cube.from_scramble(moves) == cube
        assert format_moves(moves) == moves
        assert len(moves.split()) <= 22
        assert random_scramble(seed) == (moves, cube)
    assert random_scramble(1)[1] != random_scramble(2)[1]


# ---------------------------------------------------------------------------------------------------
# Symmetries


def test_symmetry_group():
    syms = S.SYMS
    assert len(syms) == S.N_SYM == 16 == len(set(syms))
    identity = (tuple(range(8)), (0,) * 8, tuple(range(12)), (0,) * 12)
    assert syms[0] == identity
    index = {s: i for i, s in enumerate(syms)}
    for a in syms:
        for b in syms:
            assert S.multiply(a, b) in index  # closed
    for i, s in enumerate(syms):
        assert S.multiply(s, syms[S.INV[i]]) == identity
        assert S.multiply(syms[S.INV[i]], s) == identity
    # Eight rotations and eight reflections (mirrored corner orientations 3..5).
    mirrored = [all(o >= 3 for o in s[1]) for s in syms]
    assert sum(mirrored) == 8
    assert all(all(o < 3 for o in s[1]) or all(o >= 3 for o in s[1]) for s in syms)


def test_conjugated_moves_are_moves():
    lookup = {mc: i for i, mc in enumerate(MOVE_CUBIES)}
    table = S.move_conj_table(MOVE_CUBIES)
    assert table.shape == (18, 16)
    for s in range(16):
        assert sorted(table[:, s]) == list(range(18))  # a permutation of the moves
        for m, mc in enumerate(MOVE_CUBIES):
            conjugated = S.conj(mc, s)
            assert conjugated in lookup
            assert table[m, s] == lookup[conjugated]
            # The symmetries keep the U-D axis, and quarter turns stay quarter turns.
            if m // 3 in (0, 3):
                assert table[m, s] // 3 in (0, 3)
            assert (table[m, s] % 3 == 1) == (m % 3 == 1)
    assert list(table[:, 0]) == list(range(18))


def test_conjugating_a_cube_keeps_it_valid():
    rng = random.Random(5)
    for _ in range(10):
        cube = Cube.random(rng=rng)
        for s in range(16):
            c = Cube(*S.conj(cube.cubies, s))
            Cube.from_cubies(*c.cubies)  # real orientations 0..2, reachable
            back = Cube(*S.conj(c.cubies, S.INV[s]))
            assert back == cube


# ---------------------------------------------------------------------------------------------------
# Coordinates


def batch(cubes):
    return (np.array([c.cp for c in cubes]), np.array([c.co for c in cubes]),
            np.array([c.ep for c in cubes]), np.array([c.eo for c in cubes]))


def random_cubes(n, seed):
    rng = random.Random(seed)
    return [Cube.random(rng=rng) for _ in range(n)]


def random_h_cube(rng: random.Random) -> Cube:
    """A uniformly random element of H = <U, D, R2, L2, F2, B2>."""
    cp = list(range(8))
    ud = list(range(8))
    sl = list(range(8, 12))
    rng.shuffle(cp)
    rng.shuffle(ud)
    rng.shuffle(sl)
    ep = ud + sl
    if permutation_parity(cp) != permutation_parity(ep):
        ep[10], ep[11] = ep[11], ep[10]
    return Cube.from_cubies(cp, (0,) * 8, ep, (0,) * 12)


def test_orientation_coordinates_round_trip():
    values = np.arange(C.N_TWIST)
    co = C.decode_twist(values)
    assert (co.sum(axis=1) % 3 == 0).all()
    assert (C.encode_twist(co) == values).all()
    values = np.arange(C.N_FLIP)
    eo = C.decode_flip(values)
    assert (eo.sum(axis=1) % 2 == 0).all()
    assert (C.encode_flip(eo) == values).all()


@pytest.mark.parametrize("n", [4, 5, 8])
def test_permutation_ranks(n):
    perms = C.all_perms(n)
    assert (C.perm_rank(perms) == np.arange(len(perms))).all()


def test_slice_coordinates_round_trip():
    values = np.arange(C.N_SLICE_SORTED)
    ep = C.decode_slice_sorted(values)
    assert (np.sort(ep, axis=1) == np.arange(12)).all()
    assert (C.encode_slice_sorted(ep) == values).all()
    assert (C.encode_slice(ep) == values // 24).all()
    for first in (0, 4):
        ep = C.decode_edge4_sorted(values, first)
        assert (np.sort(ep, axis=1) == np.arange(12)).all()
        assert (C.encode_edge4_sorted(ep, first) == values).all()
    raw = np.arange(0, C.N_FLIPSLICE, 97)
    ep, eo = C.decode_flipslice(raw)
    assert (C.encode_slice(ep) * C.N_FLIP + C.encode_flip(eo) == raw).all()


def test_coordinates_of_the_solved_cube_are_zero():
    cp, co, ep, eo = batch([Cube.solved()])
    assert C.encode_twist(co)[0] == C.encode_flip(eo)[0] == 0
    assert C.encode_slice_sorted(ep)[0] == C.encode_corners(cp)[0] == C.encode_ud_edges(ep)[0] == 0


def test_coordinates_of_random_cubes_round_trip():
    cubes = random_cubes(200, 1)
    cp, co, ep, eo = batch(cubes)
    assert (C.decode_twist(C.encode_twist(co)) == co).all()
    assert (C.decode_flip(C.encode_flip(eo)) == eo).all()
    assert (C.all_perms(8)[C.encode_corners(cp)] == cp).all()
    # Decoding slice_sorted puts the slice edges back where they were.
    back = C.decode_slice_sorted(C.encode_slice_sorted(ep))
    assert ((back >= 8) == (ep >= 8)).all()
    assert (np.where(ep >= 8, back, -1) == np.where(ep >= 8, ep, -1)).all()


def test_batch_multiplication_matches_cube_model():
    cubes = random_cubes(20, 2)
    cp, co, ep, eo = batch(cubes)
    for m, mc in enumerate(MOVE_CUBIES):
        moved = batch([c.apply_indices([m]) for c in cubes])
        ncp, nco = C.multiply_corners(cp, co, mc[0], mc[1])
        nep, neo = C.multiply_edges(ep, eo, mc[2], mc[3])
        for got, want in zip((ncp, nco, nep, neo), moved):
            assert (got == want).all()


# ---------------------------------------------------------------------------------------------------
# Tables against the cube model (cheap: a few dozen random cubes)


def coordinates(cube: Cube) -> dict[str, int]:
    cp, co, ep, eo = batch([cube])
    return {"twist": int(C.encode_twist(co)[0]), "flip": int(C.encode_flip(eo)[0]),
            "slice_sorted": int(C.encode_slice_sorted(ep)[0]), "corners": int(C.encode_corners(cp)[0]),
            "u_edges": int(C.encode_edge4_sorted(ep, 0)[0]),
            "d_edges": int(C.encode_edge4_sorted(ep, 4)[0]),
            "ud_edges": int(C.encode_ud_edges(ep)[0]),
            "flipslice": int(C.encode_slice(ep)[0]) * C.N_FLIP + int(C.encode_flip(eo)[0])}


def in_h(cube: Cube) -> bool:
    return not any(cube.co) and not any(cube.eo) and all(e >= 8 for e in cube.ep[8:])


def phase1_distance(t, cube: Cube) -> int:
    x = coordinates(cube)
    fs = x["flipslice"]
    return t.phase1_distance(fs, x["twist"])


def phase2_distance(t, cube: Cube) -> int:
    x = coordinates(cube)
    c = x["corners"]
    return t.phase2_prun[t.corner_class[c] * C.N_UD_EDGES + t.ud_edges_conj[x["ud_edges"] * 16 + t.corner_sym[c]]]


def cornslice_distance(t, cube: Cube) -> int:
    x = coordinates(cube)
    return t.cornslice_prun[x["corners"] * 24 + x["slice_sorted"]]


def test_move_tables_agree_with_cubie_moves(solver_tables):
    t = solver_tables
    tables = {"twist": t.twist_move, "flip": t.flip_move, "slice_sorted": t.slice_sorted_move,
              "corners": t.corners_move, "u_edges": t.u_edges_move, "d_edges": t.d_edges_move}
    for cube in random_cubes(15, 3):
        x = coordinates(cube)
        assert t.slice_sorted_flipslice[x["slice_sorted"]] + x["flip"] == x["flipslice"]
        for m in range(18):
            y = coordinates(cube.apply_indices([m]))
            for name, table in tables.items():
                assert table[x[name] * 18 + m] == y[name], (name, m)


def test_phase2_tables_agree_with_cubie_moves(solver_tables):
    t = solver_tables
    rng = random.Random(4)
    for _ in range(15):
        cube = random_h_cube(rng)
        x = coordinates(cube)
        assert x["slice_sorted"] < 24
        assert t.ud_edges_from_edge4[x["u_edges"] * 24 + x["d_edges"] % 24] == x["ud_edges"]
        for i, m in enumerate(PHASE2_MOVES):
            moved = cube.apply_indices([m])
            assert in_h(moved)
            assert t.ud_edges_move[x["ud_edges"] * 10 + i] == coordinates(moved)["ud_edges"]


def test_symmetry_tables_agree_with_conjugation(solver_tables):
    t = solver_tables
    rng = random.Random(6)
    for cube in random_cubes(8, 5) + [random_h_cube(rng) for _ in range(8)]:
        x = coordinates(cube)
        conjugates = [coordinates(Cube(*S.conj(cube.cubies, s))) for s in range(16)]
        for s, y in enumerate(conjugates):
            assert t.twist_conj[x["twist"] * 16 + s] == y["twist"]
            if in_h(cube):
                assert t.ud_edges_conj[x["ud_edges"] * 16 + s] == y["ud_edges"]
        # A class is closed under symmetry, and its symmetry maps onto the smallest member.
        assert len({t.flipslice_row[y["flipslice"]] >> 4 for y in conjugates}) == 1
        assert len({t.corner_class[y["corners"]] for y in conjugates}) == 1
        fs_rep = coordinates(Cube(*S.conj(cube.cubies, t.flipslice_row[x["flipslice"]] & 15)))["flipslice"]
        assert fs_rep == min(y["flipslice"] for y in conjugates)
        c_rep = coordinates(Cube(*S.conj(cube.cubies, t.corner_sym[x["corners"]])))["corners"]
        assert c_rep == min(y["corners"] for y in conjugates)


def near_h_cubes(rng: random.Random, n: int) -> list[Cube]:
    """Cubes a few moves from H, so the pruning checks also see small distances."""
    out = []
    for _ in range(n):
        cube = random_h_cube(rng)
        out.append(cube.apply_indices([rng.randrange(18) for _ in range(rng.randrange(1, 5))]))
    return out


def test_phase1_pruning_is_a_consistent_distance(solver_tables):
    t = solver_tables
    rng = random.Random(7)
    cubes = random_cubes(12, 8) + near_h_cubes(rng, 12) + [random_h_cube(rng) for _ in range(3)]
    for cube in cubes:
        d = phase1_distance(t, cube)
        assert (d == 0) == in_h(cube)
        assert d <= 12
        neighbours = [phase1_distance(t, cube.apply_indices([m])) for m in range(18)]
        assert all(abs(n - d) <= 1 for n in neighbours), (d, neighbours)
        if d > 0:
            assert min(neighbours) == d - 1
        # Symmetric images are as far from H.
        for s in range(16):
            assert phase1_distance(t, Cube(*S.conj(cube.cubies, s))) == d


def test_moves_near_h_are_listed_with_the_distances_they_lead_to(solver_tables):
    t = solver_tables
    rng = random.Random(12)
    cubes = near_h_cubes(rng, 40) + [Cube.solved(), Cube.from_scramble("R"), Cube.from_scramble("R U F' L2 B")]
    listed = 0
    for cube in cubes:
        x = coordinates(cube)
        d = phase1_distance(t, cube)
        key = x["flipslice"] * C.N_TWIST + x["twist"]
        if d > NEAR_DEPTH:
            assert key not in t.phase1_near
            continue
        listed += 1
        moves = t.phase1_near[key]
        after = [phase1_distance(t, cube.apply_indices([m])) for m in range(18)]
        assert [m for m in range(18) if moves >> m & 1] == [m for m in range(18) if after[m] == d - 1]
        assert [m for m in range(18) if moves >> 18 + m & 1] == [m for m in range(18) if after[m] == d]
    assert listed >= 30
    assert len(t.phase1_near) == 95039     # states at most 5 moves from H, as a breadth-first search counts


def mid_cubes(rng: random.Random, n: int) -> list[Cube]:
    """Cubes 6 to 9 random moves from a random element of H (about a quarter are 6 or 7 from H)."""
    return [random_h_cube(rng).apply_indices([rng.randrange(18) for _ in range(rng.randrange(6, 10))])
            for _ in range(n)]


def test_moves_a_little_farther_from_h_come_from_the_class_representative(solver_tables):
    """phase1_mid, read through the symmetry that maps a state to its class representative (as
    the search reads it), gives the same moves as testing each against the pruning table."""
    t = solver_tables
    rng = random.Random(14)
    conj = search.mask_conjugation()
    checked = 0
    for cube in mid_cubes(rng, 200) + random_cubes(5, 15):
        x = coordinates(cube)
        d = phase1_distance(t, cube)
        row = t.flipslice_row[x["flipslice"]]
        entry = (row >> 4) + t.twist_conj[x["twist"] * 16 + (row & 15)]
        if not NEAR_DEPTH < d <= MID_DEPTH:
            with pytest.raises(KeyError):
                t.mid_moves(entry)
            continue
        checked += 1
        listed = t.mid_moves(entry)
        sym = (row & 15) << 10

        def mine(moves: int) -> list[int]:
            mask = conj[sym | moves & 511] | conj[sym | 512 | moves >> 9]
            return [m for m in range(18) if mask >> m & 1]
        after = [phase1_distance(t, cube.apply_indices([m])) for m in range(18)]
        assert mine(listed & (2 ** 18 - 1)) == [m for m in range(18) if after[m] == d - 1]
        assert mine(listed >> 18) == [m for m in range(18) if after[m] == d]
    assert checked >= 40


def test_flipslice_moves_carry_the_distance_of_where_they_lead(solver_tables):
    t = solver_tables
    for cube in random_cubes(10, 13):
        x = coordinates(cube)
        for m in range(18):
            packed = t.flipslice_move[x["flipslice"] * 18 + m]
            y = coordinates(cube.apply_indices([m]))
            assert packed & search.FLIPSLICE_BITS == y["flipslice"]
            assert packed >> 20 == t.flipslice_distance[y["flipslice"]]


def test_phase2_pruning_is_a_consistent_distance(solver_tables):
    t = solver_tables
    rng = random.Random(9)
    cubes = [random_h_cube(rng) for _ in range(15)]
    cubes += [Cube.solved().apply_indices([rng.choice(PHASE2_MOVES) for _ in range(k)]) for k in (1, 2, 3)]
    assert phase2_distance(t, Cube.solved()) == 0 == cornslice_distance(t, Cube.solved())
    assert phase2_distance(t, Cube.from_scramble("U")) == 1
    assert phase2_distance(t, Cube.from_scramble("R2 U")) == 2
    for cube in cubes:
        x = coordinates(cube)
        d2 = phase2_distance(t, cube)
        dc = cornslice_distance(t, cube)
        assert (d2 == 0) == (x["corners"] == 0 and x["ud_edges"] == 0)
        assert (dc == 0) == (x["corners"] == 0 and x["slice_sorted"] == 0)
        assert d2 <= 18 and dc <= 18
        moved = [cube.apply_indices([m]) for m in PHASE2_MOVES]
        for dist, value in ((phase2_distance, d2), (cornslice_distance, dc)):
            neighbours = [dist(t, c) for c in moved]
            assert all(abs(n - value) <= 1 for n in neighbours), (value, neighbours)
            if value > 0:
                assert min(neighbours) == value - 1
        for s in range(16):
            assert phase2_distance(t, Cube(*S.conj(cube.cubies, s))) == d2


def test_phase2_moves_are_the_h_generators():
    names = [str(Move.from_index(m)) for m in PHASE2_MOVES]
    assert names == ["U", "U2", "U'", "D", "D2", "D'", "R2", "L2", "F2", "B2"]
    assert set(FACES) == {n[0] for n in names}


@pytest.mark.parametrize("scramble,count", [("R2 L2 U2 D2 F2 B2", 48), ("U2 D2 R2 L2", 4), ("U D'", 2),
                                            ("R U F' D2 L B2", 1)])
def test_symmetry_move_maps_turn_solutions_into_solutions(scramble, count):
    from rubikbot.solver.search import symmetry_move_maps

    cube = Cube.from_scramble(scramble)
    maps = symmetry_move_maps(cube)
    assert maps[0] == tuple(range(18)) and len(set(maps)) == len(maps)
    solution = [m.index for m in reversed(parse_moves(scramble))]
    solution = [(m // 3) * 3 + 2 - m % 3 for m in solution]            # the inverse of the scramble
    images = {tuple(g[m] for m in solution) for g in maps}
    assert len(images) == count
    for image in images:
        assert cube.apply([Move.from_index(m) for m in image]).is_solved()


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10 ** 9))
def test_random_cubes_have_no_symmetry_maps(seed):
    from rubikbot.solver.search import symmetry_move_maps

    assert symmetry_move_maps(Cube.random(seed)) == [tuple(range(18))]


@pytest.mark.parametrize("scramble", ["R L'", "F B'", "U D'", "R L' U D' F B'", "U2 D2 R2 L2"])
def test_symmetric_cubes_get_shortest_solutions_strictly_shorter(solver_tables, scramble):
    """Regression: on a symmetric cube one view handed over a solution found before another view
    had lowered the bound, so `solutions` went 9, 2, 8 moves for R L' and `solve` returned the 8."""
    cube = Cube.from_scramble(scramble)
    lengths = [len(s) for s in solutions(cube, timeout=5.0)]
    assert all(a > b for a, b in zip(lengths, lengths[1:])), lengths
    assert lengths[-1] <= len(parse_moves(scramble))
    assert len(solve(cube)) <= len(parse_moves(scramble))


def test_a_first_table_build_does_not_eat_the_timeout(solver_tables, monkeypatch):
    """Regression: on a fresh machine the first solve builds the tables (~30 s); that time counted
    against `timeout`, so `solve(cube)` from Python (and the planners) raised NoSolutionError."""
    import rubikbot.solver as solver

    def slow_load():
        time.sleep(2.2)                  # longer than the timeout below
        return solver_tables

    monkeypatch.setattr(solver, "_load_tables", slow_load)
    for seed in (300, 301):                # cubes whose search passes a deadline check first
        cube = Cube.random(seed)
        # These solve in ~50 ms on a quiet machine; 2 s leaves room for a loaded CI runner (0.5 s
        # did not) while the load still takes longer than the whole timeout.
        sol = solve(cube, timeout=2.0)
        assert cube.apply(sol.moves).is_solved()


# ---------------------------------------------------------------------------------------------------
# A result that fails verification, and the first build's notice, through the CLI


def test_a_non_solution_is_one_error_and_the_batch_goes_on(solver_tables, monkeypatch, tmp_path):
    """Damaged tables can make the search hand back moves that do not solve the cube: that cube
    gets a one-line error, the other cubes of the batch are still solved, and the exit code is 1."""
    from click.testing import CliRunner

    import rubikbot.solver.search as search
    from rubikbot.cli import main

    bad = Cube.from_scramble("R U F")
    real = search.multi_search

    def damaged(tables, cube, *args, **kwargs):
        if cube == bad:
            yield (0, 3)                      # U R: not a solution of R U F
            return
        yield from real(tables, cube, *args, **kwargs)

    monkeypatch.setattr(search, "multi_search", damaged)
    batch = tmp_path / "batch.txt"
    batch.write_text("L2 D\nR U F\nB' R2\n")
    result = CliRunner().invoke(main, ["solve", "-f", str(batch)])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    lines = result.stdout.splitlines()
    assert [Cube.from_scramble(s).apply(m).is_solved() for s, m in zip(["L2 D", "B' R2"], lines)] == [True, True]
    errors = result.stderr.strip().splitlines()
    assert len(errors) == 1 and "'R U F'" in errors[0] and "U R" in errors[0], result.stderr
    with pytest.raises(NoSolutionError, match="not a solution"):   # the API: a typed error
        solve(bad)


def test_the_first_build_says_what_it_builds_and_where(solver_tables, monkeypatch, tmp_path):
    """Off a terminal a first solve used to be silent for ~36 s: it now says once, on stderr,
    that it builds the solver tables and where."""
    from click.testing import CliRunner

    from rubikbot import cache
    from rubikbot.cli import main
    from rubikbot.solver import tables

    arrays = cache.load(tables.TABLE_NAME, tables.version())   # stands in for the 35 s build
    monkeypatch.setenv("RUBIKBOT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(tables, "_loaded", None)
    monkeypatch.setattr(tables, "build", lambda progress=None: arrays)
    result = CliRunner().invoke(main, ["solve", "R U", "F2"])
    assert result.exit_code == 0, result.output
    notes = result.stderr.strip().splitlines()
    assert len(notes) == 1, result.stderr
    assert "building the solver tables" in notes[0]
    assert str(cache.entry_path(tables.TABLE_NAME, tables.version())) in notes[0]
    assert cache.entry_path(tables.TABLE_NAME, tables.version()).exists()


# ---------------------------------------------------------------------------------------------------
# The search: views with premoves, and a first solution that does not depend on the clock

HARD = "LBBDUFRURDULURDBFUBRFDFBBRULFRLDLUDFFFDBLRLUDURDLBLRBF"   # every view needs 10 phase-1 moves
# Cubes whose first solution depends on the order in which the views take turns (with turns of
# another length, another view finds one first).
DETERMINISM_SEEDS = (2, 5, 17, 24, 29, 37, 52)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=17), max_size=10))
def test_simplify_keeps_the_cube_and_never_lengthens(indices):
    from rubikbot.solver.search import simplify

    moves = tuple(indices)
    out = simplify(moves)
    assert len(out) <= len(moves)
    assert Cube.solved().apply_indices(out) == Cube.solved().apply_indices(moves)
    assert all(a // 3 != b // 3 for a, b in zip(out, out[1:]))
    assert simplify(out) == out


def test_simplify_merges_across_the_opposite_face():
    from rubikbot.solver.search import simplify

    def idx(text):
        return tuple(m.index for m in parse_moves(text))

    assert simplify(idx("R2 L2 R")) == idx("R' L2")
    assert simplify(idx("U R R'")) == idx("U")
    assert simplify(idx("U R L R'")) == idx("U L")


def test_single_cube_coordinates_match_the_batch_encoders():
    from rubikbot.solver.search import premove_product

    cubes = random_cubes(100, 7)
    cp, co, ep, eo = batch(cubes)
    want = np.stack([C.encode_twist(co), C.encode_flip(eo), C.encode_slice_sorted(ep),
                     C.encode_corners(cp), C.encode_edge4_sorted(ep, 0), C.encode_edge4_sorted(ep, 4)],
                    axis=1).tolist()
    assert [list(C.cube_coordinates(*c.cubies)) for c in cubes] == want
    pre = premove_product((3, 0))              # R, then U
    assert [C.product_phase1_coordinates(pre, c.cubies) for c in cubes] == \
        [C.phase1_coordinates(*pre.multiply(c).cubies) for c in cubes]


def test_premove_views_give_solutions_that_end_with_the_premoves(solver_tables):
    """A view with premoves P searches P·cube; its solutions M give M·P for the cube."""

    cube = Cube.random(5)
    # A loose bound (24 moves) so that one view meets a solution at its first level or the next.
    bound = search.LengthBound(24)
    searcher = search.level_searcher(solver_tables, bound, Budget(30.0), shorten=False)
    for premoves in ((3,), (12, 1), (5, 14)):            # R; L U2; R' L'
        view = search.ViewSearch(searcher, cube, premoves)
        assert view.offset == len(premoves) and view.phase1_distance >= len(premoves)
        level = view.phase1_distance
        while True:
            found = next((f for f in view.level(level) if f is not None), None)
            if found is not None:
                break
            level += 1
        moves = view.solution(found)
        assert cube.apply_indices(moves).is_solved() and len(moves) <= 24


def _level_results(tables, cube: Cube, premoves: tuple[int, ...], level: int, bound: int,
                   bulk_after: int) -> tuple[set, int]:
    """Every solution (shorten off) that one view's search of one level meets, and its ticks;
    in bulk after `bulk_after` ticks or phase-2 searches."""
    searcher = search.level_searcher(tables, search.LengthBound(bound), Budget(60.0),
                                     shorten=False, bulk_after_ticks=bulk_after,
                                     bulk_after_ends=bulk_after)
    view = search.ViewSearch(searcher, cube, premoves)
    found, ticks = set(), 0
    for item in view.level(level):
        if item is None:
            ticks += 1
        else:
            assert item not in found          # one path, one solution
            found.add(item)
    return found, ticks


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0, max_value=2**32), st.sampled_from([(), (3,), (12, 1)]),
       st.integers(min_value=1, max_value=2))
@example(seed=2255, premoves=(), slack=1)
def test_bulk_search_meets_the_same_solutions_in_the_same_ticks(solver_tables, seed, premoves,
                                                                 slack):
    """Numpy's layer-by-layer expansion (bulk_after_ticks=0: from the first node) walks the same
    phase-1 paths as the Python search: the same solutions, the same number of ticks (seed 2255:
    the Python search's last nodes complete a tick that it used to leave to the next level)."""
    cube = Cube.random(seed)
    view = search.ViewSearch(search.level_searcher(solver_tables, search.LengthBound(30),
                                                   Budget(1.0)), cube, premoves)
    level = view.phase1_distance + slack
    bound = level + 10                       # phase 2 of at most 10 moves: some ends are solutions
    python = _level_results(solver_tables, cube, premoves, level, bound, 10**9)
    bulk = _level_results(solver_tables, cube, premoves, level, bound, 0)
    assert bulk == python
    for moves in bulk[0]:
        assert cube.apply_indices(view.solution(moves)).is_solved()


def test_bulk_search_split_into_small_slices_keeps_the_paths_and_their_order(solver_tables,
                                                                            monkeypatch):
    """A layer larger than BULK_SLICE is expanded in consecutive slices, and ends get their phase 2
    BULK_ENDS at a time: with slices of 7 nodes and 3 ends the level still meets the Python
    search's solutions, in its order (the order of the paths:
    every path passes one collected node, collected in that order)."""
    cube = Cube.random(4)
    view = search.ViewSearch(search.level_searcher(solver_tables, search.LengthBound(30),
                                                   Budget(1.0)), cube)
    level = view.phase1_distance + 2

    def ordered(bulk_after):
        searcher = search.level_searcher(solver_tables, search.LengthBound(level + 10),
                                         Budget(60.0), shorten=False,
                                         bulk_after_ticks=bulk_after, bulk_after_ends=bulk_after)
        return [f for f in search.ViewSearch(searcher, cube).level(level) if f is not None]

    whole = ordered(0)
    monkeypatch.setattr(search, "BULK_SLICE", 7)
    monkeypatch.setattr(search, "BULK_ENDS", 3)
    sliced = ordered(0)
    assert len(whole) > 5 and sliced == whole == ordered(10**9)


@pytest.mark.parametrize("seed", [3, 11, 2026])
def test_bulk_multi_search_gives_short_verified_solutions(solver_tables, seed):
    """In bulk from the start, the whole search (all views, shortening) still gives solutions of at
    most 20 moves that replay, each shorter than the one before."""
    cube = Cube.random(seed)
    budget = Budget(60.0)
    budget.limit_ticks(3000)
    lengths = []
    for moves in search.multi_search(solver_tables, cube, 20, budget, bulk_after_ticks=0):
        assert cube.apply_indices(moves).is_solved()
        lengths.append(len(moves))
    assert lengths and lengths[0] <= 20 and lengths == sorted(lengths, reverse=True)
    assert len(set(lengths)) == len(lengths)


def _walked_endings(tables, state: int, face: int) -> tuple[list[int], int]:
    """By brute force over the move and pruning tables: the phase-1 paths of exactly ENDING_DEPTH
    moves from a raw phase-1 state (flipslice * N_TWIST + twist) reached by a move of `face`, each
    move allowed after the one before, each state on the way within its moves left of H and the last
    a PHASE1_LAST move into H, as codes (five bits a move, the last lowest); and the states met
    1 to ENDING_DEPTH - 1 moves from the end."""
    found, met = [], 0

    def walk(fs: int, tw: int, last: int, togo: int, code: int) -> None:
        nonlocal met
        for m in T.NEXT_MOVES[last]:
            fs2 = tables.flipslice_move[fs * 18 + m] & search.FLIPSLICE_BITS
            tw2 = tables.twist_move[tw * 18 + m]
            distance = tables.phase1_distance(fs2, tw2)
            if togo == 1:
                if distance == 0 and m in T.PHASE1_LAST:
                    found.append(code * 32 + m)
            elif distance <= togo - 1:
                met += 1
                walk(fs2, tw2, m // 3, togo - 1, code * 32 + m)

    walk(state // C.N_TWIST, state % C.N_TWIST, face, T.ENDING_DEPTH, 0)
    return found, met


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=0, max_value=95_038), st.integers(min_value=0, max_value=6))
@example(index=0, face=6)
def test_stored_endings_are_the_paths_the_search_walks(solver_tables, index, face):
    """The endings table holds, for each state near H and face, exactly the paths a brute-force walk
    over the move and pruning tables finds, in the search's order, and the nodes met on the way."""
    state = sorted(solver_tables.phase1_near)[index]     # the states within NEAR_DEPTH of H
    slot = int(T.ending_slots(np.array([state]))[0])
    while solver_tables.phase1_ending_keys[slot] != state + 1:
        assert solver_tables.phase1_ending_keys[slot] != 0
        slot = (slot + 1) % T.ENDING_SLOTS
    root = slot * 7 + face
    offsets = solver_tables.phase1_ending_offsets
    stored = list(solver_tables.phase1_ending_paths[offsets[root]:offsets[root + 1]])
    assert (stored, solver_tables.phase1_ending_nodes[root]) == _walked_endings(solver_tables, state, face)


@pytest.mark.parametrize("seed", [4, 17, 30])
def test_bulk_endings_give_what_the_layers_give(solver_tables, seed, monkeypatch):
    """Reading a node's endings ENDING_DEPTH moves from the end of its path gives the solutions that
    expanding it layer by layer gives, in the same order and in the same ticks."""
    cube = Cube.random(seed)
    view = search.ViewSearch(search.level_searcher(solver_tables, search.LengthBound(30),
                                                   Budget(1.0)), cube)
    level = view.phase1_distance + 2
    read = []
    ends_by_endings = search.BulkTables.ends_by_endings
    monkeypatch.setattr(search.BulkTables, "ends_by_endings",
                        lambda self, *a: read.append(1) or ends_by_endings(self, *a))
    with_endings = _level_results(solver_tables, cube, (), level, level + 11, 0)
    assert read and len(with_endings[0]) > 5
    monkeypatch.setattr(search, "ENDING_DEPTH", 0)          # never met: layer by layer to the end
    assert _level_results(solver_tables, cube, (), level, level + 11, 0) == with_endings


def test_bulk_search_keeps_to_a_budget_of_ticks(solver_tables):
    """A tick budget stops a search in bulk as it stops the Python one (numpy's nodes are counted
    into ticks as they are expanded)."""
    cube = Cube.from_facelets("ULDLUURDDFRFDRBDBLFLRDFRBUBRFRUDDLBUFUUFLFBBULFLRBRBLD")
    budget = Budget(60.0)
    budget.limit_ticks(50)
    searcher = search.level_searcher(solver_tables, search.LengthBound(20), budget,
                                     bulk_after_ticks=0)
    view = search.ViewSearch(searcher, cube)
    ticks = sum(item is None for item in view.level(view.phase1_distance + 2))
    assert ticks == 50 and budget.ticks < 0


class JumpyTime:
    """The `time` module with a `perf_counter` that jumps ahead by a random one of `jumps` seconds
    at each read (as a loaded machine's clock does between two reads of a search)."""

    def __init__(self, seed: int, jumps: tuple[float, ...]) -> None:
        self.offset = 0.0
        self._rng = random.Random(seed)
        self._jumps = jumps

    def perf_counter(self) -> float:
        self.offset += self._rng.choice(self._jumps)
        return time.perf_counter() + self.offset

    def __getattr__(self, name):
        return getattr(time, name)


def _solve_all(cubes):
    return [solve(cube, timeout=1e6, improve=0.0).moves for cube in cubes]


def test_first_solution_does_not_depend_on_the_clock(solver_tables, monkeypatch):
    """The views take turns counted in search nodes: a clock that jumps about (as a loaded
    machine's does) changes nothing in the solutions, only when they come."""
    import rubikbot.solver.search as search

    cubes = [Cube.random(seed) for seed in DETERMINISM_SEEDS] + [Cube.from_facelets(HARD)]
    expected = _solve_all(cubes)
    clock = JumpyTime(4, (0.0, 0.0, 0.001, 0.02, 0.3))   # never past the 1e6 s timeout
    monkeypatch.setattr(search, "time", clock)
    assert _solve_all(cubes) == expected
    assert clock.offset > 1.0             # the search did read the jumpy clock


def test_improving_for_a_count_of_nodes_does_not_depend_on_the_clock(solver_tables, monkeypatch):
    """`improve_nodes` (what the planners use) keeps looking for shorter solutions for counted work:
    a clock that jumps about, in the search and in the budget, gives the same solutions, and they
    are shorter than the first ones."""
    import rubikbot.limits as limits
    import rubikbot.solver.search as search
    from rubikbot.solver import IMPROVE_NODES

    cubes = [Cube.random(seed) for seed in DETERMINISM_SEEDS]

    def improved():
        return [solve(cube, timeout=1e6, improve_nodes=IMPROVE_NODES).moves for cube in cubes]

    expected = improved()
    assert sum(map(len, expected)) < sum(map(len, _solve_all(cubes)))
    clock = JumpyTime(9, (0.0, 0.001, 0.05, 0.5))
    monkeypatch.setattr(search, "time", clock)
    monkeypatch.setattr(limits, "time", clock)
    assert improved() == expected
    assert clock.offset > 1.0
    with pytest.raises(ValueError, match="improve_nodes must be a non-negative integer"):
        solve(cubes[0], improve_nodes=-1)


def test_first_solution_does_not_depend_on_cpu_load(solver_tables):
    """A busy thread beside the search (taking the interpreter's lock in turns with it) leaves
    every first solution as it was."""
    import threading

    cubes = [Cube.random(seed) for seed in DETERMINISM_SEEDS]
    expected = _solve_all(cubes)
    stop = threading.Event()

    def busy():
        x = 0
        while not stop.is_set():
            x = (x * 31 + 7) % 1000003

    thread = threading.Thread(target=busy, daemon=True)
    thread.start()
    try:
        assert _solve_all(cubes) == expected
    finally:
        stop.set()
        thread.join()


def test_a_timeout_is_honoured_during_a_long_search(solver_tables):
    """The clock is read every TICK_NODES nodes: a search that cannot finish (no 16-move
    solution is found quickly for this cube) stops soon after its timeout."""
    started = time.perf_counter()
    with pytest.raises(NoSolutionError, match="found within 0.3 s"):
        solve(HARD, max_length=16, timeout=0.3)
    assert time.perf_counter() - started < 3.0    # generous: a loaded CI runner
