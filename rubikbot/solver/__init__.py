"""Task planner: Kociemba's two-phase algorithm in pure Python over cached numpy-built tables.

    >>> from rubikbot.solver import solve
    >>> str(solve("R U R' U'"))            # doctest: +SKIP
    "U R U' R'"

`solve` returns the first solution within `max_length` (or, with `target_length`, keeps searching
until it finds one that short or the time is up); `solutions` yields successively shorter ones;
`alternatives` yields many different solutions up to a length bound (for the joint planner).
Every solution is verified by replaying it before it is returned.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Iterator

from rubikbot.cube import ALL_MOVES, Cube, CubeLike, MoveLike, as_cube, format_moves, invert_moves
from rubikbot.limits import Budget, check_seconds

if TYPE_CHECKING:
    from rubikbot.solver.search import ViewShare

__all__ = ["Solution", "NoSolutionError", "UnverifiedSolutionError", "solve", "solutions",
           "alternatives", "random_scramble", "IMPROVE_NODES"]


class NoSolutionError(RuntimeError):
    """No solution within the length bound was found in the time allowed."""


class UnverifiedSolutionError(NoSolutionError):
    """The search returned moves that do not solve the cube (damaged tables, or a solver bug):
    there is no verified solution, so callers that handle NoSolutionError handle this too."""


@dataclass(frozen=True)
class Solution:
    """A verified solution: `moves` as move strings, plus the search time in seconds."""

    moves: tuple[str, ...]
    seconds: float = 0.0

    def __str__(self) -> str:
        return " ".join(self.moves)

    def __len__(self) -> int:
        return len(self.moves)


def _load_tables():
    from rubikbot.solver import tables

    return tables.load()


MOVE_NAMES = tuple(str(m) for m in ALL_MOVES)
"""The move names by `Move.index`."""


def _verified(cube: Cube, indices: Iterable[int], started: float) -> Solution:
    indices = tuple(indices)
    moves = tuple(MOVE_NAMES[i] for i in indices)
    if not cube.is_solved_by(indices):
        raise UnverifiedSolutionError(
            f"the search returned {' '.join(moves) or 'no moves'}, which is not a solution (damaged "
            "tables? `rubikbot tables build --force` rebuilds them)")
    return Solution(moves, time.perf_counter() - started)


def _check_limits(max_length: int, timeout: float) -> float:
    """ValueError for a max_length that is not a non-negative integer or a timeout that is not a
    finite number of seconds > 0; the timeout as a float otherwise."""
    if isinstance(max_length, bool) or not isinstance(max_length, int) or max_length < 0:
        raise ValueError(f"max_length must be a non-negative integer, got {max_length!r}")
    seconds = check_seconds(timeout, "timeout")
    if seconds <= 0:
        raise ValueError(f"timeout must be positive, got {timeout!r}")
    return seconds


def _run(c: Cube, max_length: int, timeout: float, budget: Budget | None,
         shorten: bool, share: ViewShare | None = None) -> Iterator[Solution]:
    from rubikbot.solver.search import ViewShare, multi_search

    if c.is_solved():
        yield Solution((), 0.0)
        return
    tables = _load_tables()
    started = time.perf_counter()      # a first build of the tables does not count against `timeout`
    if budget is None:
        budget = Budget(timeout)
    else:
        budget.restart(timeout)
    for found in multi_search(tables, c, max_length, budget, shorten=shorten, share=share or ViewShare()):
        yield _verified(c, found, started)


def solutions(cube: CubeLike | Iterable[MoveLike], max_length: int = 20,
              timeout: float = 10.0, budget: Budget | None = None) -> Iterator[Solution]:
    """Successively shorter solutions, each at most `max_length` moves, until `timeout` seconds.
    `budget`, if given, is restarted at `timeout` when the search starts; the caller may move it
    earlier while iterating. The arguments are checked when it is called (ValueError,
    InvalidCubeError, InvalidMoveError), not at the first `next()`."""
    seconds = _check_limits(max_length, timeout)
    return _run(as_cube(cube), max_length, seconds, budget, shorten=True)


def alternatives(cube: CubeLike | Iterable[MoveLike], max_length: int = 20,
                 timeout: float = 10.0, budget: Budget | None = None,
                 share: ViewShare | None = None) -> Iterator[Solution]:
    """Different solutions of at most `max_length` moves, in the order the search meets them
    (`budget` and the argument checks as for `solutions`); with a `share`
    (`rubikbot.solver.search.ViewShare`), those of that share of the search's views only."""
    seconds = _check_limits(max_length, timeout)
    return _run(as_cube(cube), max_length, seconds, budget, shorten=False, share=share)


IMPROVE_NODES = 12_000
"""Phase-1 nodes the planners' `solve` searches for shorter solutions after the first one (about
0.1 s of one core here): counted, not timed, so a cube gets the same task plan on any machine and
at any load."""


def solve(cube: CubeLike | Iterable[MoveLike], max_length: int = 20, timeout: float = 10.0,
          target_length: int | None = None, improve: float = 0.1,
          improve_nodes: int | None = None) -> Solution:
    """A solution of at most `max_length` moves.

    After the first solution it keeps looking `improve` seconds for shorter ones (0: return the
    first; a short scramble gets a short solution within the default 0.1 s), or, with
    `improve_nodes`, that many more phase-1 nodes (the same solution whatever the machine's speed:
    `IMPROVE_NODES` is what the planners use); with `target_length`, it keeps looking until one of
    at most that many moves turns up. All end at `timeout`; the shortest found is returned.
    Raises NoSolutionError if none is found within the limits.
    """
    from rubikbot.solver.search import TICK_NODES

    _check_limits(max_length, timeout)
    check_seconds(improve, "improve")
    if improve_nodes is not None and (isinstance(improve_nodes, bool) or not isinstance(improve_nodes, int)
                                      or improve_nodes < 0):
        raise ValueError(f"improve_nodes must be a non-negative integer, got {improve_nodes!r}")
    best: Solution | None = None
    budget = Budget(timeout)
    for sol in solutions(cube, max_length, timeout, budget):
        if best is None and target_length is None:
            if improve_nodes is not None:
                if improve_nodes == 0:
                    return sol
                budget.limit_ticks(-(-improve_nodes // TICK_NODES))
            elif improve <= 0:
                return sol
            else:
                budget.shorten(improve)
        best = sol                       # `solutions` yields strictly shorter ones
        if target_length is not None and len(sol) <= target_length:
            break
    if best is None:
        if not budget.expired():
            # The search ran to completion, and within one bound it misses no solution.
            raise NoSolutionError(f"no solution of at most {max_length} moves exists "
                                  "(the search within that bound ran to completion)")
        raise NoSolutionError(f"no solution of at most {max_length} moves found within {timeout:g} s")
    return best


def random_scramble(seed: int | None = None) -> tuple[str, Cube]:
    """A random-state scramble: (moves that produce a uniformly random state, that state)."""
    cube = Cube.random(seed)
    solution = solve(cube, max_length=22, timeout=30.0, improve=0.0)
    return format_moves(invert_moves(solution.moves)), cube
