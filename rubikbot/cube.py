"""The shared vocabulary: faces, moves, facelet strings, the cubie-level cube, and input errors.

Facelet strings list 54 stickers in Kociemba's order U1..U9 R1..R9 F1..F9 D1..D9 L1..L9 B1..B9. The
symbol on each centre names that face's colour, so any six distinct symbols work. Moves use Singmaster
notation in the half-turn metric (`R`, `R2`, `R'`).

At cubie level a cube is (cp, co, ep, eo): which corner/edge sits at each position and its orientation,
in the "is replaced by" convention of Kociemba's solver, so applying move m to cube c is `c * m`.
"""

from __future__ import annotations

import random as _random
from dataclasses import dataclass
from functools import cached_property, total_ordering
from operator import itemgetter
from typing import Iterable, Sequence, Union

FACES = "URFDLB"
N_MOVES = 18

# Corner and edge positions, in Kociemba's order.
CORNERS = ("URF", "UFL", "ULB", "UBR", "DFR", "DLF", "DBL", "DRB")
EDGES = ("UR", "UF", "UL", "UB", "DR", "DF", "DL", "DB", "FR", "FL", "BL", "BR")

# Facelet indices (0-based) of each corner/edge position, the U/D (or F/B for E-slice edges) sticker first.
CORNER_FACELETS = ((8, 9, 20), (6, 18, 38), (0, 36, 47), (2, 45, 11),
                   (29, 26, 15), (27, 44, 24), (33, 53, 42), (35, 17, 51))
EDGE_FACELETS = ((5, 10), (7, 19), (3, 37), (1, 46), (32, 16), (28, 25),
                 (30, 43), (34, 52), (23, 12), (21, 41), (50, 39), (48, 14))
CENTRE_FACELETS = (4, 13, 22, 31, 40, 49)


# ---------------------------------------------------------------------------------------------------
# Errors


class InvalidCubeError(ValueError):
    """A facelet string or cube description that is no real cube; the message names the defect."""

    code = "invalid"


class WrongLengthError(InvalidCubeError):
    code = "length"


class WrongSymbolsError(InvalidCubeError):
    code = "symbols"


class DuplicateCentreError(InvalidCubeError):
    code = "centres"


class ImpossiblePieceError(InvalidCubeError):
    code = "piece"


class DuplicatePieceError(InvalidCubeError):
    code = "duplicate-piece"


class CornerTwistError(InvalidCubeError):
    code = "twist"


class EdgeFlipError(InvalidCubeError):
    code = "flip"


class ParityError(InvalidCubeError):
    code = "parity"


class InvalidMoveError(ValueError):
    """An unknown move token; the message names the token and its 1-based position."""

    def __init__(self, token: str, position: int) -> None:
        super().__init__(f"unknown move {token!r} at position {position} "
                         "(expected a face U R F D L B, optionally followed by ' 2 or 3)")
        self.token = token
        self.position = position


# ---------------------------------------------------------------------------------------------------
# Moves


@total_ordering
@dataclass(frozen=True)
class Move:
    """A face turn: `face` in URFDLB, `turns` clockwise quarter turns 1, 2 or 3 (3 is `X'`).
    Moves sort by `index`: U U2 U' R ... B'."""

    face: str
    turns: int

    def __post_init__(self) -> None:
        if self.face not in FACES or len(self.face) != 1:
            raise InvalidMoveError(f"{self.face}{self.turns}", 1)
        if self.turns not in (1, 2, 3):
            raise InvalidMoveError(f"{self.face}{self.turns}", 1)

    @classmethod
    def parse(cls, token: str) -> "Move":
        """`R`, `R'`, `R2`; also `R2'`, `R1`, `R3` and the typographic prime `R’`."""
        move = _parse_token(token)
        if move is None:
            raise InvalidMoveError(token, 1)
        return move

    @classmethod
    def from_index(cls, index: int) -> "Move":
        return ALL_MOVES[index]

    @property
    def index(self) -> int:
        """0..17 in the order U U2 U' R R2 R' F ... B'."""
        return FACES.index(self.face) * 3 + self.turns - 1

    @property
    def axis(self) -> int:
        """0 for U/D, 1 for R/L, 2 for F/B."""
        return FACES.index(self.face) % 3

    def inverse(self) -> "Move":
        return Move(self.face, 4 - self.turns)

    def __lt__(self, other: object) -> bool:
        if not isinstance(other, Move):
            return NotImplemented
        return self.index < other.index

    def __str__(self) -> str:
        return self.face + {1: "", 2: "2", 3: "'"}[self.turns]

    def __repr__(self) -> str:
        return f"Move.parse({str(self)!r})"


def _parse_token(token: str) -> Move | None:
    t = token.replace("’", "'").replace("`", "'")
    if not t or t[0] not in FACES:
        return None
    suffix = t[1:]
    turns = {"": 1, "1": 1, "'": 3, "2": 2, "2'": 2, "'2": 2, "3": 3, "1'": 3, "3'": 1}.get(suffix)
    if turns is None:
        return None
    return Move(t[0], turns)


ALL_MOVES: tuple[Move, ...] = tuple(Move(f, t) for f in FACES for t in (1, 2, 3))
MOVE_INDEX: dict[str, int] = {str(m): m.index for m in ALL_MOVES}
"""The index (`Move.index`) of each move's canonical name ("R", "R2", "R'")."""

MoveLike = Union[Move, str]
MovesLike = Union[str, Iterable[MoveLike]]


def parse_moves(text: MovesLike) -> tuple[Move, ...]:
    """Moves from a string (`"R U2 F'"`, commas and extra spaces allowed) or an iterable of moves."""
    if isinstance(text, str):
        tokens = text.replace(",", " ").split()
    else:
        tokens = list(text)
    moves = []
    for position, token in enumerate(tokens, start=1):
        if isinstance(token, Move):
            moves.append(token)
            continue
        move = _parse_token(str(token))
        if move is None:
            raise InvalidMoveError(str(token), position)
        moves.append(move)
    return tuple(moves)


def format_moves(moves: Iterable[MoveLike]) -> str:
    """Space-separated Singmaster notation."""
    return " ".join(str(m) for m in parse_moves(moves))


def invert_moves(moves: MovesLike) -> tuple[Move, ...]:
    """The sequence that undoes `moves`."""
    return tuple(m.inverse() for m in reversed(parse_moves(moves)))


def looks_like_moves(text: str) -> bool:
    """True when `text` reads as a move sequence rather than a facelet string.

    Moves when every token is a move (`"R U R' U'"`, `"R2"`, an empty string). Otherwise facelets
    when the text holds 54 symbols besides spaces (one token, six rows of nine, rows of three...) or
    is one token of 20 or more symbols (a facelet string of the wrong length); anything else is
    taken as moves, so that a typo is reported as an unknown move.
    """
    tokens = text.replace(",", " ").split()
    if len(tokens) == 1 and len(tokens[0]) >= 20:
        return False
    if all(_parse_token(t) is not None for t in tokens):
        return True
    return sum(map(len, tokens)) != 54


# ---------------------------------------------------------------------------------------------------
# Cubie level

Perm = tuple[int, ...]


def _multiply(a: "CubieState", b: "CubieState") -> "CubieState":
    acp, aco, aep, aeo = a
    bcp, bco, bep, beo = b
    cp = tuple(acp[j] for j in bcp)
    co = tuple((aco[j] + o) % 3 for j, o in zip(bcp, bco))
    ep = tuple(aep[j] for j in bep)
    eo = tuple((aeo[j] + o) & 1 for j, o in zip(bep, beo))
    return cp, co, ep, eo


CubieState = tuple[Perm, Perm, Perm, Perm]

IDENTITY: CubieState = (tuple(range(8)), (0,) * 8, tuple(range(12)), (0,) * 12)

# The six clockwise quarter turns at cubie level.
_BASIC: dict[str, CubieState] = {
    "U": ((3, 0, 1, 2, 4, 5, 6, 7), (0,) * 8, (3, 0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11), (0,) * 12),
    "R": ((4, 1, 2, 0, 7, 5, 6, 3), (2, 0, 0, 1, 1, 0, 0, 2),
          (8, 1, 2, 3, 11, 5, 6, 7, 4, 9, 10, 0), (0,) * 12),
    "F": ((1, 5, 2, 3, 0, 4, 6, 7), (1, 2, 0, 0, 2, 1, 0, 0),
          (0, 9, 2, 3, 4, 8, 6, 7, 1, 5, 10, 11), (0, 1, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0)),
    "D": ((0, 1, 2, 3, 5, 6, 7, 4), (0,) * 8, (0, 1, 2, 3, 5, 6, 7, 4, 8, 9, 10, 11), (0,) * 12),
    "L": ((0, 2, 6, 3, 4, 1, 5, 7), (0, 1, 2, 0, 0, 2, 1, 0),
          (0, 1, 10, 3, 4, 5, 9, 7, 8, 2, 6, 11), (0,) * 12),
    "B": ((0, 1, 3, 7, 4, 5, 2, 6), (0, 0, 1, 2, 0, 0, 2, 1),
          (0, 1, 2, 11, 4, 5, 6, 10, 8, 9, 3, 7), (0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 1)),
}


def _move_cubies() -> tuple[CubieState, ...]:
    table = []
    for face in FACES:
        state = IDENTITY
        for _ in range(3):
            state = _multiply(state, _BASIC[face])
            table.append(state)
    return tuple(table)


MOVE_CUBIES: tuple[CubieState, ...] = _move_cubies()
"""Cubie-level effect of each of the 18 moves, indexed by `Move.index`."""


def stickers(state: CubieState) -> tuple[int, ...]:
    """The state as one permutation of 48 cubie stickers: entry 3i + k is the corner sticker
    (3 cp[i] + (co[i] + k) mod 3) at twist k of place i; entry 24 + 2i + k the edge sticker likewise.
    Composing states is composing these permutations (`stickers(a * b)[x] = stickers(a)[stickers(b)[x]]`),
    which `itemgetter` does at C speed."""
    cp, co, ep, eo = state
    return (tuple(3 * cp[i] + (co[i] + k) % 3 for i in range(8) for k in range(3))
            + tuple(24 + 2 * ep[i] + (eo[i] + k) % 2 for i in range(12) for k in range(2)))


_MOVE_STICKERS = tuple(itemgetter(*stickers(state)) for state in MOVE_CUBIES)
_SOLVED_STICKERS = tuple(range(48))


def permutation_parity(perm: Sequence[int]) -> int:
    """0 for an even permutation, 1 for an odd one."""
    seen = [False] * len(perm)
    parity = 0
    for start in range(len(perm)):
        if seen[start]:
            continue
        length = 0
        j = start
        while not seen[j]:
            seen[j] = True
            j = perm[j]
            length += 1
        parity ^= (length - 1) & 1
    return parity


_SOLVED_FACELETS = "".join(f * 9 for f in FACES)


@dataclass(frozen=True)
class Cube:
    """An immutable, valid cube state at cubie level. Build it with the class methods."""

    cp: Perm
    co: Perm
    ep: Perm
    eo: Perm

    def __post_init__(self) -> None:
        """Refuse an impossible state: `Cube(...)` holds a valid cube however it is built."""
        for name, size in (("cp", 8), ("co", 8), ("ep", 12), ("eo", 12)):
            value = getattr(self, name)
            try:
                items = tuple(value)
            except TypeError:
                raise InvalidCubeError(f"{name} must be a sequence of {size} integers, "
                                       f"got {type(value).__name__}") from None
            if len(items) != size or any(isinstance(v, bool) or not isinstance(v, int) for v in items):
                raise InvalidCubeError(f"{name} must be {size} integers, got {items[:size + 1]!r}"[:120])
            object.__setattr__(self, name, items)
        self._check()

    @classmethod
    def _trusted(cls, state: CubieState) -> "Cube":
        """A Cube from a state known to be valid (a product of valid states), without the check."""
        cube = object.__new__(cls)
        for name, value in zip(("cp", "co", "ep", "eo"), state):
            object.__setattr__(cube, name, value)
        return cube

    # -- construction ------------------------------------------------------------------------------

    @classmethod
    def solved(cls) -> "Cube":
        return cls._trusted(IDENTITY)

    @classmethod
    def from_cubies(cls, cp: Sequence[int], co: Sequence[int], ep: Sequence[int],
                    eo: Sequence[int]) -> "Cube":
        """A cube from cubie arrays; raises InvalidCubeError for an unreachable state."""
        return cls(tuple(cp), tuple(co), tuple(ep), tuple(eo))

    @classmethod
    def from_scramble(cls, moves: MovesLike) -> "Cube":
        """The solved cube with `moves` applied."""
        return cls.solved().apply(moves)

    @classmethod
    def from_facelets(cls, facelets: str) -> "Cube":
        """A cube from 54 facelet symbols; any six distinct symbols, mapped to faces by the centres."""
        text = "".join(facelets.split())
        if len(text) != 54:
            raise WrongLengthError(f"a facelet string has 54 symbols, got {len(text)}")
        symbols = sorted(set(text))
        if len(symbols) != 6:
            raise WrongSymbolsError(f"a facelet string uses exactly 6 symbols, got {len(symbols)}: "
                                    f"{''.join(symbols)!r}")
        counts = {s: text.count(s) for s in symbols}
        wrong = [f"{s!r} x{n}" for s, n in counts.items() if n != 9]
        if wrong:
            raise WrongSymbolsError("each symbol must appear 9 times; " + ", ".join(wrong))
        centres = [text[i] for i in CENTRE_FACELETS]
        if len(set(centres)) != 6:
            twins = sorted({c for c in centres if centres.count(c) > 1})
            faces = [FACES[k] for k, c in enumerate(centres) if c in twins]
            raise DuplicateCentreError(f"centres of faces {', '.join(faces)} have the same symbol "
                                       f"{', '.join(map(repr, twins))}")
        to_face = {c: FACES[k] for k, c in enumerate(centres)}
        faces = "".join(to_face[c] for c in text)
        return cls._from_face_letters(faces)

    @classmethod
    def _from_face_letters(cls, f: str) -> "Cube":
        corner_names = {frozenset(name): (j, name) for j, name in enumerate(CORNERS)}
        cp: list[int] = []
        co: list[int] = []
        for i, positions in enumerate(CORNER_FACELETS):
            stickers = [f[p] for p in positions]
            where = _describe(positions)
            key = frozenset(stickers)
            if len(key) != 3 or key not in corner_names:
                raise ImpossiblePieceError(f"corner {CORNERS[i]} (facelets {where}) shows "
                                           f"{''.join(stickers)}, which is no corner of a cube")
            j, name = corner_names[key]
            ori = next(k for k in range(3) if stickers[k] in "UD")
            # The piece's colours read clockwise from its U/D sticker must match the real corner.
            if (stickers[(ori + 1) % 3], stickers[(ori + 2) % 3]) != (name[1], name[2]):
                raise ImpossiblePieceError(f"corner {CORNERS[i]} (facelets {where}) shows "
                                           f"{''.join(stickers)}: its colours are in mirror order, "
                                           "no real corner looks like that")
            cp.append(j)
            co.append(ori)
        edge_names = {frozenset(name): j for j, name in enumerate(EDGES)}
        ep: list[int] = []
        eo: list[int] = []
        for i, positions in enumerate(EDGE_FACELETS):
            stickers = [f[p] for p in positions]
            key = frozenset(stickers)
            if len(key) != 2 or key not in edge_names:
                raise ImpossiblePieceError(f"edge {EDGES[i]} (facelets {_describe(positions)}) shows "
                                           f"{''.join(stickers)}, which is no edge of a cube")
            j = edge_names[key]
            ep.append(j)
            eo.append(0 if stickers[0] == EDGES[j][0] else 1)
        for kind, perm, names, facelet_map in (("corner", cp, CORNERS, CORNER_FACELETS),
                                               ("edge", ep, EDGES, EDGE_FACELETS)):
            for j in range(len(names)):
                places = [i for i, x in enumerate(perm) if x == j]
                if len(places) > 1:
                    at = " and ".join(f"{names[i]} ({_describe(facelet_map[i])})" for i in places)
                    raise DuplicatePieceError(f"the {kind} {names[j]} appears twice, at {at}")
        return cls.from_cubies(cp, co, ep, eo)

    @classmethod
    def parse(cls, text: str) -> "Cube":
        """A scramble or a facelet string, detected automatically."""
        if not looks_like_moves(text):
            return cls.from_facelets(text)
        try:
            return cls.from_scramble(text)
        except InvalidMoveError as exc:
            tokens = text.split()
            symbols = sum(map(len, tokens))
            if (len(tokens) == 1 and len(exc.token) > 3) or (len(exc.token) >= 3 and 40 <= symbols <= 70):
                spaced = " (spaces do not count)" if len(tokens) > 1 else ""
                raise WrongLengthError("neither moves (separate moves by spaces) nor a facelet "
                                       f"string (54 symbols{spaced}, got {symbols})") from None
            raise

    @classmethod
    def random(cls, seed: int | None = None, rng: _random.Random | None = None) -> "Cube":
        """A uniformly random reachable state (each of the 4.3e19 equally likely)."""
        r = rng if rng is not None else _random.Random(seed)
        cp = list(range(8))
        ep = list(range(12))
        r.shuffle(cp)
        r.shuffle(ep)
        if permutation_parity(cp) != permutation_parity(ep):
            ep[10], ep[11] = ep[11], ep[10]
        co = [r.randrange(3) for _ in range(7)]
        co.append(-sum(co) % 3)
        eo = [r.randrange(2) for _ in range(11)]
        eo.append(sum(eo) & 1)
        return cls.from_cubies(cp, co, ep, eo)

    def _check(self) -> None:
        if sorted(self.cp) != list(range(8)) or sorted(self.ep) != list(range(12)):
            raise DuplicatePieceError("a piece appears twice")
        if len(self.co) != 8 or any(o not in (0, 1, 2) for o in self.co):
            raise CornerTwistError("corner orientations must be 0, 1 or 2")
        if len(self.eo) != 12 or any(o not in (0, 1) for o in self.eo):
            raise EdgeFlipError("edge orientations must be 0 or 1")
        twist = sum(self.co) % 3
        if twist:
            raise CornerTwistError(f"the corners are twisted: total twist {twist}/3 of a turn "
                                   "(one corner is turned in place)")
        if sum(self.eo) % 2:
            raise EdgeFlipError("one edge is flipped (total edge flip is odd)")
        if permutation_parity(self.cp) != permutation_parity(self.ep):
            raise ParityError("permutation parity is wrong: two pieces are swapped "
                              "(corner and edge permutations have different parity)")

    # -- operations --------------------------------------------------------------------------------

    @property
    def cubies(self) -> CubieState:
        return self.cp, self.co, self.ep, self.eo

    def apply(self, moves: MovesLike) -> "Cube":
        """The cube after `moves` (a string or an iterable of Move/str)."""
        state = self.cubies
        for m in parse_moves(moves):
            state = _multiply(state, MOVE_CUBIES[m.index])
        return Cube._trusted(state)

    def apply_indices(self, indices: Iterable[int]) -> "Cube":
        state = self.cubies
        for i in indices:
            state = _multiply(state, MOVE_CUBIES[i])
        return Cube._trusted(state)

    @cached_property
    def _stickers(self) -> tuple[int, ...]:
        return stickers(self.cubies)

    def is_solved_by(self, indices: Iterable[int]) -> bool:
        """True if the moves (indices, as `Move.index`) bring this cube to solved: a replay on the
        sticker permutations, about 30 times faster than `apply_indices` (the solver checks every
        solution it gives with it)."""
        state = self._stickers
        for i in indices:
            state = _MOVE_STICKERS[i](state)
        return state == _SOLVED_STICKERS

    def multiply(self, other: "Cube") -> "Cube":
        """The composition self * other (first self, then other)."""
        return Cube._trusted(_multiply(self.cubies, other.cubies))

    def inverse(self) -> "Cube":
        cp = [0] * 8
        co = [0] * 8
        for i, j in enumerate(self.cp):
            cp[j] = i
        for j in range(8):
            co[j] = -self.co[cp[j]] % 3
        ep = [0] * 12
        eo = [0] * 12
        for i, j in enumerate(self.ep):
            ep[j] = i
        for j in range(12):
            eo[j] = self.eo[ep[j]]
        return Cube._trusted((tuple(cp), tuple(co), tuple(ep), tuple(eo)))

    def is_solved(self) -> bool:
        return self.cubies == IDENTITY

    @property
    def facelets(self) -> str:
        """The 54-symbol facelet string in URFDLB letters."""
        f = list(_SOLVED_FACELETS)
        for i, (j, ori) in enumerate(zip(self.cp, self.co)):
            for n in range(3):
                f[CORNER_FACELETS[i][(n + ori) % 3]] = CORNERS[j][n]
        for i, (j, ori) in enumerate(zip(self.ep, self.eo)):
            for n in range(2):
                f[EDGE_FACELETS[i][(n + ori) % 2]] = EDGES[j][n]
        return "".join(f)

    def __str__(self) -> str:
        return self.facelets

    def __repr__(self) -> str:
        return f"Cube.from_facelets({self.facelets!r})"


def _describe(positions: Sequence[int]) -> str:
    return "/".join(f"{FACES[p // 9]}{p % 9 + 1}" for p in positions)


CubeLike = Union[Cube, str]


def as_cube(value: CubeLike | Iterable[MoveLike]) -> Cube:
    """A Cube from a Cube, a facelet string, a scramble string or a sequence of moves."""
    if isinstance(value, Cube):
        return value
    if isinstance(value, str):
        return Cube.parse(value)
    return Cube.from_scramble(value)
