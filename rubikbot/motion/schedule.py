"""Motion schedules of face-turn sequences: the compressed graph they live on, their steps, their replay.

The planners work on a compressed view of the compiled table that loses no optimal schedule
(docs/joint.md, "Exact schedules over the compiled table"):

* a *free* node ``(orientation, holder arm, holder grasp, where the other gripper is)``: one gripper
  closed and holding alone, the other either just opened at its contact pose (``OPENED``) or at home
  (``AWAY_CLS``). Every contact pose the free gripper may have just left costs the same to leave, so
  which one is forgotten;
* a *two-hand* node: a raw table state with both grippers closed (after a close, and after a turn).

Between two turns a schedule only takes *steps* (the named tuples below): the free gripper's trip to
a grasp (`Close`: retreat, reposition — or home and back if that is quicker — [pre-touch], approach,
close), a trip home (`GoHome`), a gripper letting go (`Open`), a reorientation by the sole holder
(`Reorient`) and a turn (`Turn`). `FreeGraph` prices these steps; `rubikbot.motion.macro` finds the
cheapest schedule; `Schedule.replay` expands the steps into table edges, so every schedule is made of
table edges and passes the validator.

The compression is exact only on a *uniform* table (`uniform`): every arm move of a kind costs the
profile's constant and every reposition, transit, approach and retreat the rules allow is there (the
rule compiler's tables). On other tables (the kinematically validated one: per-edge durations, many
repositions missing) `rubikbot.motion.tablemacro` schedules over the raw configurations instead, in
`Primitive` steps (one table edge each).

`Blocks` carries one freedom of the task plan: adjacent turns of opposite faces commute
(``R L == L R``), so a block of two may be done in either order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterable, NamedTuple, Sequence, Union

from rubikbot.cube import MOVE_INDEX, Move, MoveLike
from rubikbot.motion.compiler import (AT, AWAY, CLOSED, K_APPROACH, K_CLOSE, K_OPEN, K_PRETOUCH, K_REPOSITION,
                                      K_RETREAT, K_TRANSIT, K_TURN, N_STATUS, PRE, Edge, TransitionTable,
                                      status, status_grasp, status_mode)
from rubikbot.motion.grasps import N_GRASPS
from rubikbot.motion.orientation import N_ORIENTATIONS
from rubikbot.motion.plan import ANGLE_TURNS

OPENED, AWAY_CLS = 0, 1
"""Where the free gripper of a free node is: just opened at a contact pose, or at home."""
N_FREE = N_ORIENTATIONS * 2 * N_GRASPS * 2
INF = float("inf")


class ScheduleError(ValueError):
    """No schedule exists (the profile cannot perform some turn), or the start state is unsupported."""


def move_indices(moves: Iterable[int | MoveLike] | str) -> tuple[int, ...]:
    """Move indices (`Move.index`, 0..17) of a sequence of indices, `Move`s or move strings (a
    canonical name such as "R2" is a dict lookup: the joint planner turns thousands of solver
    solutions into indices)."""
    if isinstance(moves, str):
        moves = moves.replace(",", " ").split()
    return tuple(map(_move_index, moves))


def _move_index(move: int | MoveLike) -> int:
    if isinstance(move, int):
        return move
    if isinstance(move, Move):
        return move.index
    index = MOVE_INDEX.get(move) if isinstance(move, str) else None
    return Move.parse(str(move)).index if index is None else index


def free_id(o: int, yarm: int, gy: int, cls: int) -> int:
    """The number of free node (orientation, holder arm, holder grasp, OPENED or AWAY_CLS)."""
    return ((o * 2 + yarm) * N_GRASPS + gy) * 2 + cls


def free_split(f: int) -> tuple[int, int, int, int]:
    """(orientation, holder arm, holder grasp, class) of a free node number."""
    f, cls = divmod(f, 2)
    f, gy = divmod(f, N_GRASPS)
    o, yarm = divmod(f, 2)
    return o, yarm, gy, cls


# -- steps -------------------------------------------------------------------------------------------

class Close(NamedTuple):
    """The free gripper `arm` goes to grasp `grasp` and closes on it (from home or from the contact
    pose it just opened at)."""

    arm: int
    grasp: int


class GoHome(NamedTuple):
    """The just-opened gripper `arm` retreats and goes home."""

    arm: int


class Open(NamedTuple):
    """Gripper `arm` lets go (the other holds alone)."""

    arm: int


class Turn(NamedTuple):
    """A face turn: configuration edge `edge` of the table."""

    edge: int


class Reorient(NamedTuple):
    """The sole holder rolls the whole cube: configuration edge `edge` of the table."""

    edge: int


class Primitive(NamedTuple):
    """One arm move or gripper action of the table: configuration edge `edge` (the steps of
    `rubikbot.motion.tablemacro`, which prices every edge on its own)."""

    edge: int


Step = Union[Close, GoHome, Open, Turn, Reorient, Primitive]


@dataclass(frozen=True)
class Blocks:
    """A face-turn sequence cut into blocks: one move, or two commuting moves (opposite faces)."""

    moves: tuple[int, ...]
    blocks: tuple[tuple[int, ...], ...]   # move indices into `moves`

    @classmethod
    def of(cls, moves: Sequence[int], commute: bool = True) -> "Blocks":
        out: list[tuple[int, ...]] = []
        i = 0
        while i < len(moves):
            if (commute and i + 1 < len(moves) and moves[i] // 3 != moves[i + 1] // 3
                    and moves[i] // 3 % 3 == moves[i + 1] // 3 % 3):
                out.append((i, i + 1))
                i += 2
            else:
                out.append((i,))
                i += 1
        return cls(tuple(moves), tuple(out))


class Progress(NamedTuple):
    """The progress graph of a `Blocks`: node p is (block, mask of its moves done); `nxt[p]` lists
    (move, next progress node); `rest[p]` is an admissible bound on the time still needed; node
    ``len(nxt)`` is the goal.

    `lower[k]` bounds any turn of k quarter turns; `after[k]`, if given, bounds one that follows
    another turn with the gripper opening after it (`opening` seconds at least, not counted after
    the last turn), which holds unless two turns of one face can follow each other without an
    opening (a run): so it is used only when no path of the graph has two turns of one face in a
    row, and then for every turn but the first. When one has, each turn is bounded by `rolls[k]`
    (the cheapest wrist roll: the second turn of a run costs no more)."""

    nxt: list[list[tuple[int, int]]]
    rest: list[float]

    @classmethod
    def of(cls, blocks: Blocks, lower: dict[int, float], after: dict[int, float] | None = None,
           opening: float = 0.0, rolls: dict[int, float] | None = None) -> "Progress":
        pid: dict[tuple[int, int], int] = {}
        prog: list[tuple[int, int]] = []
        for b, blk in enumerate(blocks.blocks):
            for mask in range((1 << len(blk)) - 1):
                pid[(b, mask)] = len(prog)
                prog.append((b, mask))
        goal = len(prog)
        nxt: list[list[tuple[int, int]]] = []
        rest: list[float] = []
        mv = blocks.moves
        try:
            for b, mask in prog:
                blk = blocks.blocks[b]
                full = (1 << len(blk)) - 1
                opts = []
                for j, i in enumerate(blk):
                    if mask & (1 << j):
                        continue
                    m2 = mask | (1 << j)
                    opts.append((mv[i], pid.get((b + 1, 0), goal) if m2 == full else pid[(b, m2)]))
                nxt.append(opts)
            runs = any(m // 3 == m2 // 3 for opts in nxt for m, q in opts if q < goal for m2, _ in nxt[q])
            per_turn = (rolls or lower) if runs else lower if after is None else after
            for b, mask in prog:
                blk = blocks.blocks[b]
                left = [mv[i] for j, i in enumerate(blk) if not mask & (1 << j)]
                left += [mv[i] for blk2 in blocks.blocks[b + 1:] for i in blk2]
                rest.append(sum(per_turn[m % 3 + 1] for m in left))
            if prog and per_turn is after:
                # the first turn follows none; the last one's opening is not part of the cost
                rest = [r - opening for r in rest]
                rest[0] -= max(after[k] - lower[k] for k in after)
        except KeyError as exc:
            raise ScheduleError(f"the profile allows no wrist roll for a turn of {exc.args[0]} quarter "
                                "turns") from None
        rest.append(0.0)
        return cls(nxt, rest)


# -- the compressed graph ----------------------------------------------------------------------------

def uniform(table: TransitionTable) -> bool:
    """Whether the compressed graph is exact on `table`: every open, close, approach, retreat,
    transit and reposition lasts the profile's constant for its kind, and wherever one gripper holds
    alone the other has every move the compressed steps assume — from home a transit to each pre-grasp
    pose it may take beside the holder, from a pre-grasp pose a transit home, an approach, and a
    reposition to each other such pose (unless two transits are quicker), from a contact pose a
    retreat and a close, and each grasp it can close on beside the holder has its pre-grasp and
    contact poses."""
    import numpy as np

    a = table.arrays
    d = table.profile.durations
    kind, dur = np.asarray(a["kind"]), np.asarray(a["duration"])
    for k, want in ((K_TRANSIT, d.transit_s), (K_REPOSITION, d.reposition_s), (K_APPROACH, d.approach_s),
                    (K_RETREAT, d.retreat_s), (K_CLOSE, d.close_s), (K_OPEN, d.open_s)):
        if np.any(np.abs(dur[kind == k] - want) > 1e-9):
            return False
    configs = np.asarray(a["configs"], dtype=np.int64)
    n = len(configs)
    src = np.repeat(np.arange(n), np.diff(np.asarray(a["offsets"])))
    grip = np.asarray(a["gripper"])
    modes = np.where(configs == AWAY, 0, (configs - 1) % 3 + 1)
    via_home = 2 * d.transit_s < d.reposition_s
    for x in (0, 1):
        y = 1 - x
        free = (modes[:, y] == CLOSED) & (modes[:, x] != CLOSED)
        holder = configs[:, y]
        pre = free & (modes[:, x] == PRE)
        n_pre = np.bincount(holder[pre], minlength=N_STATUS)

        def count(k: int) -> np.ndarray:
            sel = (kind == k) & (grip == x)
            return np.bincount(src[sel], minlength=n)

        at, away = free & (modes[:, x] == AT), free & (modes[:, x] == 0)
        need = [(away, K_TRANSIT, n_pre[holder]), (pre, K_TRANSIT, 1), (pre, K_APPROACH, 1),
                (at, K_RETREAT, 1), (at, K_CLOSE, 1)]
        if not via_home:
            need.append((pre, K_REPOSITION, n_pre[holder] - 1))
        for where, k, want in need:
            if np.any((count(k) != want)[where]):
                return False
        # every grasp x closes on beside a sole holder has its pre-grasp and contact poses there
        both = (modes[:, x] == CLOSED) & np.isin(configs[:, y], holder[free])
        closed = list(zip(configs[both, x].tolist(), configs[both, y].tolist()))
        for where, back in ((pre, 2), (at, 1)):
            keys = set(zip(configs[where, x].tolist(), holder[where].tolist()))
            if any((s - back, h) not in keys for s, h in closed):
                return False
    return True


class FreeGraph:
    """The costs of the macro steps on one table, and which grasps a free gripper may usefully close on
    (memoised). Build once per (table, pre-touch)."""

    def __init__(self, table: TransitionTable, pretouch: bool = True) -> None:
        self.table = table
        self.pretouch = pretouch
        d = table.profile.durations
        pt = table.pretouch_s if pretouch else 0.0
        self.via_home = 2 * d.transit_s < d.reposition_s
        """A free gripper moves between two pre-grasp poses through home (quicker than a reposition)."""
        hop = min(d.reposition_s, 2 * d.transit_s)
        self.tail = pt + d.approach_s + d.close_s
        """Pre-grasp pose -> closed."""
        self.pre = (d.retreat_s + hop, d.transit_s)
        """To a pre-grasp pose, by class (OPENED, AWAY_CLS)."""
        self.away_s = d.retreat_s + d.transit_s
        self.open_s = d.open_s
        self._close_targets: dict[tuple[int, int], list[tuple[int, int]]] = {}
        cols = table.columns
        rolls: dict[int, float] = {}
        opening = INF
        for kind, duration, angle in zip(cols.kind, cols.duration, cols.angle):
            if kind == K_TURN:
                k = ANGLE_TURNS[angle]
                rolls[k] = min(rolls.get(k, INF), duration)
            elif kind == K_OPEN:
                opening = min(opening, duration)
        lead = min(self.pre) + self.tail
        self.lower = {k: lead + r for k, r in rolls.items()}
        """An admissible bound per turn, by quarter turns: the cheapest trip to a grasp + the cheapest roll."""
        self.lower_after = {k: self.pre[OPENED] + self.tail + r + opening for k, r in rolls.items()}
        self.opening = opening
        """The cheapest opening of a gripper."""
        self.rolls = rolls
        """The cheapest wrist roll by quarter turns."""
        """The same for a turn that follows another with a regrasp between them: the free gripper
        starts where it just opened (going home first costs more), and a gripper opens after the
        turn (the programme counts each turn with the opening after it)."""

    def close_targets(self, yarm: int, gy: int) -> list[tuple[int, int]]:
        """(grasp g, config) for the free gripper closing on g while `yarm` holds gy — only grasps
        after which something can happen (a turn, or the holder can let go)."""
        key = (yarm, gy)
        out = self._close_targets.get(key)
        if out is not None:
            return out
        t = self.table
        cols = t.columns
        out = []
        ys = status(CLOSED, gy)
        for g in range(N_GRASPS):
            c = t.config_index.get((status(CLOSED, g), ys) if yarm == 1 else (ys, status(CLOSED, g)))
            if c is None:
                continue
            if any(cols.kind[e] == K_TURN or (cols.kind[e] == K_OPEN and cols.gripper[e] == yarm)
                   for e in t.edge_range(c)):
                out.append((g, c))
        self._close_targets[key] = out
        return out

    def free_of(self, state: int) -> int | None:
        """The free node of a raw state (one gripper closed, the other away), else None."""
        o, left, right = self.table.split(state)
        if status_mode(left) == CLOSED and right == AWAY:
            return free_id(o, 0, status_grasp(left), AWAY_CLS)
        if status_mode(right) == CLOSED and left == AWAY:
            return free_id(o, 1, status_grasp(right), AWAY_CLS)
        return None


# -- schedules ---------------------------------------------------------------------------------------

class Replay(NamedTuple):
    """A schedule expanded on the raw table."""

    edges: tuple[Edge, ...]
    end_state: int
    moves: tuple[int, ...]
    """The move indices in the order the schedule performs them."""


@dataclass(frozen=True)
class Schedule:
    """A motion schedule of a face-turn sequence: its steps from raw state `start` and what it costs
    (`cost`: seconds until right after the last turn, pre-touch scans included when the graph has
    them)."""

    graph: FreeGraph = field(repr=False, compare=False)
    start: int
    steps: tuple[Step, ...]
    cost: float
    moves: tuple[int, ...]
    """The task sequence scheduled (the schedule may perform commuting turns in another order)."""

    @property
    def turns(self) -> tuple[int, ...]:
        """The move indices in the order the schedule performs them."""
        return self.replay.moves

    def edges(self) -> tuple[list[Edge], int, list[int]]:
        """(edges, end state, performed move indices) of the replay on the raw table."""
        r = self.replay
        return list(r.edges), r.end_state, list(r.moves)

    @cached_property
    def replay(self) -> Replay:
        """The steps expanded into table edges (every step must be an edge sequence of the table)."""
        t = self.graph.table
        state = self.start
        edges: list[Edge] = []
        performed: list[int] = []

        def take(kind: int, arm: int, grasp: int | None = None, edge: int | None = None) -> None:
            nonlocal state
            for e in t.successors(state):
                if e.kind != kind or e.gripper != arm:
                    continue
                if edge is not None and e.edge != edge:
                    continue
                if grasp is not None and t.columns.grasp[e.edge] != grasp:
                    continue
                edges.append(e)
                if e.kind == K_TURN:
                    performed.append(e.move)
                state = e.target
                return
            raise AssertionError(f"schedule replay: no {kind} edge for arm {arm} from [{t.describe(state)}]")

        via_home = self.graph.via_home
        for step in self.steps:
            if isinstance(step, Close):
                arm, g2 = step
                if t.split(state)[1 + arm] != AWAY:
                    take(K_RETREAT, arm)
                    if status_grasp(t.split(state)[1 + arm]) == g2:
                        # back onto the pose it just let go: no move between pre-grasp poses. The
                        # programme never chooses this (a second turn without opening is cheaper);
                        # it is here so that any step list replays.
                        pass
                    elif via_home:
                        take(K_TRANSIT, arm, -1)
                        take(K_TRANSIT, arm, g2)
                    else:
                        take(K_REPOSITION, arm, g2)
                else:
                    take(K_TRANSIT, arm, g2)
                take(K_APPROACH, arm, g2)
                take(K_CLOSE, arm, g2)
            elif isinstance(step, GoHome):
                take(K_RETREAT, step.arm)
                take(K_TRANSIT, step.arm, -1)
            elif isinstance(step, Open):
                take(K_OPEN, step.arm)
            else:  # Turn / Reorient / Primitive: a configuration edge id
                cols = t.columns
                take(cols.kind[step.edge], cols.gripper[step.edge], edge=step.edge)
        return Replay(tuple(edges), state, tuple(performed))

    def replayed_cost(self) -> float:
        """What the replayed edges cost (equal to `cost` for the programme's schedules)."""
        return schedule_cost(self.graph.table, self.replay.edges, self.graph.pretouch)


def schedule_cost(table: TransitionTable, edges: Sequence[Edge], pretouch: bool = True) -> float:
    """What a raw edge path costs (with a pre-touch scan before every approach when asked)."""
    extra = table.pretouch_s if pretouch else 0.0
    return sum(e.duration + (extra if e.kind == K_APPROACH else 0.0) for e in edges if e.kind != K_PRETOUCH)
