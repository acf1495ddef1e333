"""The cube model: move algebra, facelet strings, random states, and every class of invalid input."""

from __future__ import annotations

import random
from collections import Counter

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rubikbot.cube import (
    ALL_MOVES, CORNERS, EDGES, FACES, MOVE_CUBIES, Cube, CornerTwistError, DuplicateCentreError,
    DuplicatePieceError, EdgeFlipError, ImpossiblePieceError, InvalidCubeError, InvalidMoveError,
    Move, ParityError, WrongLengthError, WrongSymbolsError, as_cube, format_moves, invert_moves,
    looks_like_moves, parse_moves, permutation_parity, stickers,
)

SOLVED = "".join(f * 9 for f in FACES)

move_tokens = st.sampled_from([str(m) for m in ALL_MOVES])
move_sequences = st.lists(move_tokens, max_size=40)
seeds = st.integers(min_value=0, max_value=2**63)


def order(moves: str) -> int:
    """Smallest k > 0 with moves^k the identity."""
    cube = Cube.solved()
    for k in range(1, 5000):
        cube = cube.apply(moves)
        if cube.is_solved():
            return k
    raise AssertionError(f"{moves!r} has no order below 5000")


def with_stickers(changes: dict[int, str], base: str = SOLVED) -> str:
    """`base` with the 0-based facelet positions in `changes` set to the given letters."""
    chars = list(base)
    for pos, letter in changes.items():
        chars[pos] = letter
    return "".join(chars)


# ---------------------------------------------------------------------------------------------------
# Moves: parse, format, invert


@pytest.mark.parametrize("token, face, turns, text", [
    ("R", "R", 1, "R"), ("R'", "R", 3, "R'"), ("R2", "R", 2, "R2"),
    ("R2'", "R", 2, "R2"), ("R3", "R", 3, "R'"), ("R1", "R", 1, "R"),
    ("R\u2019", "R", 3, "R'"), ("B\u2019", "B", 3, "B'"), ("U3", "U", 3, "U'"), ("D2'", "D", 2, "D2"),
])
def test_move_tokens_parse_and_format(token, face, turns, text):
    move = Move.parse(token)
    assert move == Move(face, turns)
    assert str(move) == text
    assert Move.parse(str(move)) == move
    assert parse_moves(token) == (move,)


def test_every_move_round_trips_through_text_and_index():
    assert len(ALL_MOVES) == 18 == len(set(ALL_MOVES))
    for i, move in enumerate(ALL_MOVES):
        assert move.index == i
        assert Move.from_index(i) == move
        assert Move.parse(str(move)) == move
        assert move.inverse().inverse() == move
        assert move.inverse().face == move.face
        assert (move.turns + move.inverse().turns) % 4 == 0
    assert str(Move("R", 3)) == "R'"
    assert Move.parse("R2").index == 4
    assert [Move.parse(f).axis for f in "URFDLB"] == [0, 1, 2, 0, 1, 2]


def test_format_normalises_alternative_spellings():
    assert format_moves(parse_moves("R2' U3 F1 B\u2019 L,D2")) == "R2 U' F B' L D2"
    assert format_moves(["R", Move("U", 3), "F2"]) == "R U' F2"
    assert parse_moves("  R   U  ") == (Move("R", 1), Move("U", 1))
    assert parse_moves("") == ()
    assert format_moves([]) == ""


@given(move_sequences)
def test_format_parse_round_trip(tokens):
    text = " ".join(tokens)
    moves = parse_moves(text)
    assert [str(m) for m in moves] == tokens
    assert format_moves(moves) == text
    assert parse_moves(format_moves(moves)) == moves


@pytest.mark.parametrize("text, token, position", [
    ("R U X F", "X", 3),
    ("Q", "Q", 1),
    ("R U R' U' r", "r", 5),
    ("R4", "R4", 1),
    ("R U RR", "RR", 3),
    ("F2 B'' D", "B''", 2),
])
def test_unknown_token_names_token_and_position(text, token, position):
    with pytest.raises(InvalidMoveError) as info:
        parse_moves(text)
    assert info.value.token == token
    assert info.value.position == position
    message = str(info.value)
    assert repr(token) in message
    assert f"position {position}" in message
    assert isinstance(info.value, ValueError)


def test_unknown_token_in_a_list_and_in_cube_apply():
    with pytest.raises(InvalidMoveError, match=r"'Z2' at position 2"):
        parse_moves(["R", "Z2", "U"])
    with pytest.raises(InvalidMoveError, match=r"position 4"):
        Cube.solved().apply("R U F x")
    with pytest.raises(InvalidMoveError):
        Cube.parse("R U W")


def test_invalid_move_values():
    with pytest.raises(InvalidMoveError):
        Move("X", 1)
    with pytest.raises(InvalidMoveError):
        Move("R", 0)
    with pytest.raises(InvalidMoveError):
        Move("R", 4)
    with pytest.raises(InvalidMoveError):
        Move("RU", 1)
    with pytest.raises(InvalidMoveError):
        Move.parse("")


def test_invert_moves():
    assert format_moves(invert_moves("R U2 F'")) == "F U2 R'"
    assert invert_moves("") == ()
    assert invert_moves([Move("L", 1)]) == (Move("L", 3),)


# ---------------------------------------------------------------------------------------------------
# Move algebra at cubie level


@pytest.mark.parametrize("moves, expected", [
    ("R", 4), ("R2", 2), ("R U R' U'", 6), ("R U", 105), ("R2 U2", 6), ("U D", 4), ("U D'", 4),
    ("F R' F' R", 6), ("R U2 D' B D'", 1260), ("", 1),
])
def test_orders_of_sequences(moves, expected):
    assert order(moves) == expected


def test_quarter_turns_match_kociemba_facelets():
    # Known facelet strings of single turns in Kociemba's URFDLB layout.
    assert Cube.from_scramble("U").facelets == (
        "UUUUUUUUU" "BBBRRRRRR" "RRRFFFFFF" "DDDDDDDDD" "FFFLLLLLL" "LLLBBBBBB")
    assert Cube.from_scramble("R").facelets == (
        "UUFUUFUUF" "RRRRRRRRR" "FFDFFDFFD" "DDBDDBDDB" "LLLLLLLLL" "UBBUBBUBB")
    assert Cube.from_scramble("F").facelets == (
        "UUUUUULLL" "URRURRURR" "FFFFFFFFF" "RRRDDDDDD" "LLDLLDLLD" "BBBBBBBBB")


def test_each_face_turn_moves_only_its_layer():
    for face in FACES:
        after = Cube.from_scramble(face).facelets
        changed = {i for i in range(54) if after[i] != SOLVED[i]}
        assert len(changed) == 12, face  # the 12 side stickers of the layer
        assert all(after[i] == SOLVED[i] for i in range(54) if SOLVED[i] == face)


def test_move_table_is_consistent_with_repeated_quarter_turns():
    for face in FACES:
        q = Cube.solved().apply(face)
        assert Cube.from_scramble(f"{face}2") == q.apply(face)
        assert Cube.from_scramble(f"{face}'") == q.apply(face).apply(face)
        assert Cube(*MOVE_CUBIES[Move(face, 1).index]) == q
    assert Cube.solved().apply("R U R'") != Cube.solved()


@given(move_sequences)
def test_sequence_then_inverse_is_solved(tokens):
    cube = Cube.solved().apply(tokens)
    assert cube.apply(invert_moves(tokens)).is_solved()


@given(move_sequences)
def test_cube_inverse_equals_inverse_sequence(tokens):
    cube = Cube.from_scramble(tokens)
    assert cube.inverse() == Cube.from_scramble(invert_moves(tokens))
    assert cube.multiply(cube.inverse()).is_solved()
    assert cube.inverse().multiply(cube).is_solved()


@given(move_sequences, move_sequences)
def test_apply_is_composition(a, b):
    assert Cube.from_scramble(a + b) == Cube.from_scramble(a).multiply(Cube.from_scramble(b))
    assert Cube.from_scramble(a).apply(b) == Cube.from_scramble(a + b)


@given(seeds)
def test_random_state_inverse(seed):
    cube = Cube.random(seed)
    inv = cube.inverse()
    assert cube.multiply(inv).is_solved()
    assert inv.inverse() == cube


# ---------------------------------------------------------------------------------------------------
# Facelets


def test_solved_cube_facelets():
    assert Cube.solved().facelets == SOLVED
    assert Cube.from_facelets(SOLVED).is_solved()
    assert str(Cube.solved()) == SOLVED
    assert eval(repr(Cube.solved()), {"Cube": Cube}) == Cube.solved()


@given(seeds)
def test_facelet_round_trip_random_states(seed):
    cube = Cube.random(seed)
    facelets = cube.facelets
    assert len(facelets) == 54
    assert Counter(facelets) == Counter(SOLVED)
    assert [facelets[i] for i in (4, 13, 22, 31, 40, 49)] == list(FACES)
    assert Cube.from_facelets(facelets) == cube
    assert Cube.parse(facelets) == cube


@given(move_sequences)
def test_facelet_round_trip_scrambles(tokens):
    cube = Cube.from_scramble(tokens)
    assert Cube.from_facelets(cube.facelets) == cube
    assert Cube.parse(cube.facelets) == cube
    if tokens:
        assert Cube.parse(" ".join(tokens)) == cube


@given(seeds, st.permutations("WRGYOB"))
def test_colour_strings_with_any_six_symbols(seed, colours):
    cube = Cube.random(seed)
    colour_of = dict(zip(FACES, colours))
    coloured = "".join(colour_of[f] for f in cube.facelets)
    assert Cube.from_facelets(coloured) == cube
    assert Cube.from_facelets(coloured.lower()) == cube
    assert Cube.parse(coloured) == cube


def test_colour_string_examples():
    wrgyob = SOLVED.translate(str.maketrans("URFDLB", "WRGYOB"))
    assert Cube.from_facelets(wrgyob).is_solved()
    assert Cube.from_facelets(SOLVED.lower()).is_solved()
    r = Cube.from_scramble("R U")
    assert Cube.from_facelets(r.facelets.translate(str.maketrans("URFDLB", "wrgyob"))) == r
    # Digits and punctuation are symbols too.
    assert Cube.from_facelets(r.facelets.translate(str.maketrans("URFDLB", "123#*!"))) == r


def test_facelets_in_six_groups_with_spaces():
    cube = Cube.from_scramble("R U F'")
    f = cube.facelets
    grouped = " ".join(f[i:i + 9] for i in range(0, 54, 9))
    assert Cube.from_facelets(grouped) == cube
    assert Cube.parse(grouped) == cube
    assert not looks_like_moves(grouped)
    assert looks_like_moves("R U R' U'")
    assert looks_like_moves("")


def test_as_cube_accepts_every_form():
    cube = Cube.from_scramble("R U2 F'")
    assert as_cube(cube) is cube
    assert as_cube("R U2 F'") == cube
    assert as_cube(cube.facelets) == cube
    assert as_cube(["R", "U2", "F'"]) == cube
    assert as_cube([Move("R", 1), Move("U", 2), Move("F", 3)]) == cube


# ---------------------------------------------------------------------------------------------------
# Random states


def test_random_is_reproducible_and_valid():
    assert Cube.random(5) == Cube.random(5)
    assert Cube.random(1) != Cube.random(2)
    assert Cube.random(rng=random.Random(9)) == Cube.random(9)
    states = {Cube.random(s) for s in range(200)}
    assert len(states) == 200
    for cube in list(states)[:50]:
        assert sorted(cube.cp) == list(range(8)) and sorted(cube.ep) == list(range(12))
        assert sum(cube.co) % 3 == 0 and sum(cube.eo) % 2 == 0
        assert permutation_parity(cube.cp) == permutation_parity(cube.ep)
        Cube.from_cubies(*cube.cubies)  # raises if unreachable


def test_random_states_roughly_uniform():
    """Loose bounds (about 5 standard deviations) on statistics a biased generator would miss:
    the derived last corner twist and edge flip, permutation parity, and where pieces land
    (including the edges touched by the parity fix)."""
    n = 600
    cubes = [Cube.random(seed) for seed in range(10_000, 10_000 + n)]
    last_twist = Counter(c.co[7] for c in cubes)
    first_twist = Counter(c.co[0] for c in cubes)
    for counts in (last_twist, first_twist):
        assert set(counts) == {0, 1, 2}
        assert all(140 <= counts[k] <= 260 for k in range(3)), counts
    for stat in (Counter(c.eo[11] for c in cubes), Counter(permutation_parity(c.cp) for c in cubes)):
        assert all(240 <= stat[k] <= 360 for k in range(2)), stat
    for where in (Counter(c.cp.index(0) for c in cubes), Counter(c.cp[7] for c in cubes)):
        assert all(35 <= where[k] <= 115 for k in range(8)), where
    for where in (Counter(c.ep[11] for c in cubes), Counter(c.ep[10] for c in cubes),
                  Counter(c.ep.index(0) for c in cubes)):
        assert all(20 <= where[k] <= 80 for k in range(12)), where


# ---------------------------------------------------------------------------------------------------
# Invalid facelet strings: each class, its exception subclass, and a message naming the defect


def test_wrong_length():
    for text in (SOLVED[:53], SOLVED + "U", "UUUUUUUUUUUUUUUUUUUUUUUUU"):
        with pytest.raises(WrongLengthError, match=rf"54 symbols, got {len(text)}"):
            Cube.from_facelets(text)
    with pytest.raises(InvalidCubeError):
        Cube.parse(SOLVED[:53])


def test_not_six_symbols():
    seven = with_stickers({0: "X"})
    with pytest.raises(WrongSymbolsError, match=r"exactly 6 symbols, got 7") as info:
        Cube.from_facelets(seven)
    assert "X" in str(info.value)
    five = SOLVED.replace("B", "F")
    with pytest.raises(WrongSymbolsError, match=r"got 5"):
        Cube.from_facelets(five)


def test_not_nine_of_each():
    text = with_stickers({0: "R"})  # 8 U, 10 R
    with pytest.raises(WrongSymbolsError, match=r"9 times") as info:
        Cube.from_facelets(text)
    message = str(info.value)
    assert "'U' x8" in message and "'R' x10" in message


def test_two_centres_alike():
    # Swap the U centre with an R sticker: nine of each symbol, but two R centres.
    text = with_stickers({4: "R", 10: "U"})
    with pytest.raises(DuplicateCentreError) as info:
        Cube.from_facelets(text)
    message = str(info.value)
    assert "U, R" in message and "'R'" in message


def test_corner_stickers_of_no_real_corner():
    # URF shows U, D, F: no corner has both U and D.
    text = with_stickers({9: "D", 29: "R"})
    with pytest.raises(ImpossiblePieceError) as info:
        Cube.from_facelets(text)
    message = str(info.value)
    assert "corner URF" in message and "U9/R1/F3" in message and "UDF" in message


def test_corner_in_mirror_order():
    # URF shows U L F: the colours of corner UFL, but read the wrong way round.
    text = with_stickers({9: "L", 36: "R"})
    with pytest.raises(ImpossiblePieceError, match=r"corner URF.*mirror"):
        Cube.from_facelets(text)


def test_edge_stickers_of_no_real_edge():
    # UR shows U, D.
    text = with_stickers({10: "D", 28: "R"})
    with pytest.raises(ImpossiblePieceError) as info:
        Cube.from_facelets(text)
    message = str(info.value)
    assert "edge UR" in message and "U6/R2" in message and "UD" in message


def test_edge_with_one_colour_twice():
    text = with_stickers({10: "U", 1: "R"})  # UR shows U U; UB shows R B
    with pytest.raises(ImpossiblePieceError, match=r"edge UR"):
        Cube.from_facelets(text)


def test_piece_present_twice():
    # The UL place shows the UR edge; the DR place shows the DL edge (symbol counts stay 9 each).
    text = with_stickers({37: "R", 16: "L"})
    with pytest.raises(DuplicatePieceError) as info:
        Cube.from_facelets(text)
    message = str(info.value)
    assert "edge UR appears twice" in message
    assert "UR (U6/R2)" in message and "UL (U4/L2)" in message


def test_corner_present_twice():
    # The UFL place (U7/F1/L3) shows URF as U R F; the DFR place (D3/F9/R7) shows DLF as D L F.
    # The symbol counts stay nine each.
    text = with_stickers({18: "R", 38: "F", 26: "L", 15: "F"})
    counts = Counter(text)
    assert set(counts.values()) == {9}, counts
    with pytest.raises(DuplicatePieceError, match=r"corner (URF|DLF) appears twice"):
        Cube.from_facelets(text)


def test_corner_twist():
    # URF turned in place: U R F -> F U R on (U9, R1, F3).
    text = with_stickers({8: "F", 9: "U", 20: "R"})
    with pytest.raises(CornerTwistError, match=r"twist"):
        Cube.from_facelets(text)
    # Two corners twisted the same way also fail; opposite ways pass.
    both = with_stickers({8: "F", 9: "U", 20: "R", 6: "L", 18: "U", 38: "F"})
    with pytest.raises(CornerTwistError):
        Cube.from_facelets(both)
    fine = with_stickers({8: "F", 9: "U", 20: "R", 6: "F", 18: "L", 38: "U"})
    assert Cube.from_facelets(fine).co[:2] in ((1, 2), (2, 1))


def test_edge_flip():
    text = with_stickers({5: "R", 10: "U"})
    with pytest.raises(EdgeFlipError, match=r"flip"):
        Cube.from_facelets(text)
    two = with_stickers({5: "R", 10: "U", 7: "F", 19: "U"})
    assert Cube.from_facelets(two).eo[:2] == (1, 1)


def test_parity():
    # Swap the UR and UF edges (their side stickers).
    text = with_stickers({10: "F", 19: "R"})
    with pytest.raises(ParityError, match=r"parity"):
        Cube.from_facelets(text)
    # Swapping two corners instead: same class.
    corners = with_stickers({9: "F", 20: "L", 18: "R", 38: "F"})  # URF <-> UFL (U stickers stay)
    with pytest.raises(ParityError):
        Cube.from_facelets(corners)


@pytest.mark.parametrize("error", [
    WrongLengthError, WrongSymbolsError, DuplicateCentreError, ImpossiblePieceError,
    DuplicatePieceError, CornerTwistError, EdgeFlipError, ParityError,
])
def test_error_hierarchy(error):
    assert issubclass(error, InvalidCubeError)
    assert issubclass(error, ValueError)
    assert error.code != InvalidCubeError.code


def test_from_cubies_checks():
    with pytest.raises(CornerTwistError):
        Cube.from_cubies(range(8), (1,) + (0,) * 7, range(12), (0,) * 12)
    with pytest.raises(EdgeFlipError):
        Cube.from_cubies(range(8), (0,) * 8, range(12), (1,) + (0,) * 11)
    with pytest.raises(ParityError):
        Cube.from_cubies((1, 0, 2, 3, 4, 5, 6, 7), (0,) * 8, range(12), (0,) * 12)
    with pytest.raises(DuplicatePieceError):
        Cube.from_cubies((0, 0, 2, 3, 4, 5, 6, 7), (0,) * 8, range(12), (0,) * 12)
    assert Cube.from_cubies((1, 0, 2, 3, 4, 5, 6, 7), (0,) * 8,
                            (1, 0) + tuple(range(2, 12)), (0,) * 12).facelets != SOLVED


def test_piece_names_are_consistent_with_facelets():
    # Each corner/edge name lists its faces in the order of its facelets on the solved cube.
    from rubikbot.cube import CORNER_FACELETS, EDGE_FACELETS

    for name, positions in zip(CORNERS, CORNER_FACELETS):
        assert "".join(SOLVED[p] for p in positions) == name
    for name, positions in zip(EDGES, EDGE_FACELETS):
        assert "".join(SOLVED[p] for p in positions) == name


# ---------------------------------------------------------------------------------------------------
# Invalid inputs made from random real cubes by one sticker-level defect


def _swap_positions(facelets: str, a, b) -> str:
    chars = list(facelets)
    for p, q in zip(a, b):
        chars[p], chars[q] = facelets[q], facelets[p]
    return "".join(chars)


@given(seeds, st.integers(0, 7), st.sampled_from([(0, 1), (0, 2), (1, 2)]))
def test_two_stickers_of_a_corner_swapped_is_a_mirror_corner(seed, i, pair):
    from rubikbot.cube import CORNER_FACELETS

    positions = CORNER_FACELETS[i]
    text = _swap_positions(Cube.random(seed).facelets, [positions[pair[0]]], [positions[pair[1]]])
    with pytest.raises(ImpossiblePieceError, match=rf"corner {CORNERS[i]} .*mirror"):
        Cube.from_facelets(text)


@given(seeds, st.integers(0, 7), st.integers(1, 2))
def test_one_corner_turned_in_place(seed, i, turn):
    from rubikbot.cube import CORNER_FACELETS

    positions = CORNER_FACELETS[i]
    f = Cube.random(seed).facelets
    chars = list(f)
    for n in range(3):
        chars[positions[(n + turn) % 3]] = f[positions[n]]
    with pytest.raises(CornerTwistError):
        Cube.from_facelets("".join(chars))


@given(seeds, st.integers(0, 11))
def test_one_edge_flipped(seed, i):
    from rubikbot.cube import EDGE_FACELETS

    a, b = EDGE_FACELETS[i]
    with pytest.raises(EdgeFlipError):
        Cube.from_facelets(_swap_positions(Cube.random(seed).facelets, [a], [b]))


@given(seeds, st.sampled_from([(a, b) for a in range(12) for b in range(a + 1, 12)]))
def test_two_edges_swapped(seed, pair):
    from rubikbot.cube import EDGE_FACELETS

    text = _swap_positions(Cube.random(seed).facelets, EDGE_FACELETS[pair[0]], EDGE_FACELETS[pair[1]])
    with pytest.raises(ParityError):
        Cube.from_facelets(text)


@given(seeds, st.sampled_from([(a, b) for a in range(8) for b in range(a + 1, 8)]))
def test_two_corners_swapped(seed, pair):
    from rubikbot.cube import CORNER_FACELETS

    text = _swap_positions(Cube.random(seed).facelets, CORNER_FACELETS[pair[0]],
                           CORNER_FACELETS[pair[1]])
    with pytest.raises(ParityError):
        Cube.from_facelets(text)


@given(st.integers(min_value=0, max_value=2**32),
       st.lists(st.integers(min_value=0, max_value=17), max_size=30))
def test_replay_on_stickers_agrees_with_the_cubie_replay(seed, indices):
    """`is_solved_by` (48-sticker permutations) says what `apply_indices(...).is_solved()` says,
    for random sequences and for the inverse of a sequence (which must solve)."""
    cube = Cube.random(seed)
    assert cube.is_solved_by(indices) == cube.apply_indices(indices).is_solved()
    scrambled = Cube.solved().apply_indices(indices)
    undo = [(m // 3) * 3 + 2 - m % 3 for m in reversed(indices)]
    assert scrambled.is_solved_by(undo)
    assert stickers(cube.multiply(scrambled).cubies) == tuple(
        stickers(cube.cubies)[x] for x in stickers(scrambled.cubies))
