"""Compile a robot profile's rules into the explicit transition table (docs/motion.md, "Rules"; the paper's §III).

Starting from an empty table, the compiler adds only the transitions that the rules prove valid, so no
plan built from the table can contain an illegal move.

Robot state
-----------
A *gripper status* is a small integer: 0 = away (at its home pose), and for grasp g (0..119, see
`grasps.py`): ``1 + 3g`` = open at the pre-grasp pose of g, ``2 + 3g`` = open at the contact pose of
g, ``3 + 3g`` = closed on g. A *configuration* is a valid pair (left status, right status), numbered
0..n_configs-1 (`configs[c] == (left, right)`). Valid means: each grasp is one its arm reaches, two
grasps do not collide, and the cube is held (a closed gripper; a sole closed gripper at a sole-hold
depth). Grasps live in the world frame, so validity does not depend on the cube's orientation.

A *state* is ``orientation * n_configs + config`` (orientation 0..23, see `orientation.py`).
Only turns see the orientation (which cube face lies at the turned world face) and only reorients
change it, so the table is stored per configuration and expanded per state on demand.

Edges (per configuration, CSR arrays ``offsets``/``kind``/``gripper``/``target``/``duration``/``grasp``
/``direction``/``angle``): kind codes index `KINDS` of `plan.py`; ``grasp`` is the action's grasp field
(-1 for none); ``direction`` is the turned face's world normal for a turn, the rotation axis (the
holder's heading) for a reorient, -1 otherwise; ``angle`` the wrist roll in degrees.

For a search over cube states x robot states (the joint planner), use `TransitionTable.successors`
(plain tuples, memoised per state) and `cheapest_turns` (the cheapest primitive sequences that
perform one given face turn from a given state).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rubikbot.cache import PROFILE_VERSIONS, definition_hash, load_or_build
from rubikbot.cube import FACES, Move
from rubikbot.motion import rules
from rubikbot.motion.grasps import GRASPS, N_GRASPS
from rubikbot.motion.orientation import DIRECTION_INDEX, FACE_AT, N_ORIENTATIONS, neg, rotate
from rubikbot.motion.plan import ANGLE_TURNS, GRIPPERS, KINDS, Action
from rubikbot.motion.profile import Profile, ProfileError

COMPILER_VERSION = 2
AWAY = 0
N_STATUS = 1 + 3 * N_GRASPS
PRE, AT, CLOSED = 1, 2, 3
KIND = {k: i for i, k in enumerate(KINDS)}
K_TRANSIT, K_REPOSITION, K_APPROACH, K_CLOSE, K_OPEN, K_RETREAT, K_TURN, K_REORIENT, K_PRETOUCH = (
    KIND[k] for k in ("transit", "reposition", "approach", "close", "open", "retreat", "turn", "reorient",
                      "pretouch"))


def status(mode: int, grasp: int | None) -> int:
    """The status code of a gripper in `mode` (PRE, AT, CLOSED) on `grasp`, or AWAY for None."""
    return AWAY if grasp is None else 3 * grasp + mode


def status_grasp(s: int) -> int:
    """The grasp index of a status (-1 for away)."""
    return -1 if s == AWAY else (s - 1) // 3


def status_mode(s: int) -> int:
    """0 away, PRE, AT or CLOSED."""
    return 0 if s == AWAY else (s - 1) % 3 + 1


def status_name(s: int) -> str:
    if s == AWAY:
        return "away"
    return f"{('pre', 'at', 'closed')[status_mode(s) - 1]} {GRASPS[status_grasp(s)].id}"


class Edge(NamedTuple):
    """One transition from a state (what `successors` returns)."""

    kind: int          # index into plan.KINDS
    gripper: int       # 0 left, 1 right
    target: int        # next state
    duration: float    # seconds
    move: int          # cube-frame move index (Move.index) for a turn, else -1
    edge: int          # edge id in the configuration table (for actions and validation)


class TurnOption(NamedTuple):
    """A cheapest way to perform one face turn from a state (see `cheapest_turns`)."""

    cost: float
    end_state: int     # the state right after the turn (both grippers still closed)
    edges: tuple[Edge, ...]


def _build(profile: Profile) -> dict[str, np.ndarray]:
    left, right = profile.arms
    rl = profile.rules
    d = profile.durations
    reach = [[a.reaches(g) for g in GRASPS] for a in (left, right)]
    collide = [[rules.collides(a, b) for b in GRASPS] for a in GRASPS]
    sole = [rules.holds_alone(g, rl) for g in GRASPS]

    def valid(sl: int, sr: int) -> bool:
        gl, gr = status_grasp(sl), status_grasp(sr)
        if gl >= 0 and not reach[0][gl]:
            return False
        if gr >= 0 and not reach[1][gr]:
            return False
        if gl >= 0 and gr >= 0 and collide[gl][gr]:
            return False
        cl, cr = status_mode(sl) == CLOSED, status_mode(sr) == CLOSED
        if cl and cr:
            return True
        if cl:
            return sole[gl]
        if cr:
            return sole[gr]
        return False

    configs: list[tuple[int, int]] = []
    for sl in range(N_STATUS):
        for sr in range(N_STATUS):
            if valid(sl, sr):
                configs.append((sl, sr))
    index = {c: i for i, c in enumerate(configs)}

    turn_ok = {}
    for g in GRASPS:
        n = DIRECTION_INDEX[neg(g.h)]
        turn_ok[g.index] = n if rules.can_turn(g, n, rl) else -1
    hold_ok = [[rules.can_hold_for_turn(g, n) for n in range(6)] for g in GRASPS]
    reorient_ok = [sole[g.index] and g.span in rl.reorient_spans for g in GRASPS]

    offsets = [0]
    cols: dict[str, list] = {k: [] for k in ("kind", "gripper", "target", "duration", "grasp", "direction",
                                              "angle")}

    def add(kind: int, arm: int, target: tuple[int, int], duration: float, grasp: int,
            direction: int = -1, angle: int = 0) -> None:
        t = index.get(target)
        if t is None:
            return
        cols["kind"].append(kind)
        cols["gripper"].append(arm)
        cols["target"].append(t)
        cols["duration"].append(duration)
        cols["grasp"].append(grasp)
        cols["direction"].append(direction)
        cols["angle"].append(angle)

    for sl, sr in configs:
        for arm in (0, 1):
            s, other = (sl, sr) if arm == 0 else (sr, sl)

            def to(new: int) -> tuple[int, int]:
                return (new, other) if arm == 0 else (other, new)

            mode, g = status_mode(s), status_grasp(s)
            if mode == 0:
                for h in range(N_GRASPS):
                    if reach[arm][h]:
                        add(K_TRANSIT, arm, to(status(PRE, h)), d.transit_s, h)
            elif mode == PRE:
                add(K_TRANSIT, arm, to(AWAY), d.transit_s, -1)
                add(K_PRETOUCH, arm, to(s), d.pretouch_s, g)
                add(K_APPROACH, arm, to(status(AT, g)), d.approach_s, g)
                for h in range(N_GRASPS):
                    if h != g and reach[arm][h]:
                        add(K_REPOSITION, arm, to(status(PRE, h)), d.reposition_s, h)
            elif mode == AT:
                add(K_CLOSE, arm, to(status(CLOSED, g)), d.close_s, g)
                add(K_RETREAT, arm, to(status(PRE, g)), d.retreat_s, g)
            else:
                add(K_OPEN, arm, to(status(AT, g)), d.open_s, g)
                n = turn_ok[g]
                og = status_grasp(other)
                if n >= 0 and status_mode(other) == CLOSED and hold_ok[og][n]:
                    for angle in rl.turn_angles:
                        add(K_TURN, arm, to(status(CLOSED, GRASPS[g].rolled(angle).index)), d.roll(angle), g,
                            n, angle)
                if other == AWAY and reorient_ok[g]:
                    for angle in rl.reorient_angles:
                        add(K_REORIENT, arm, to(status(CLOSED, GRASPS[g].rolled(angle).index)),
                            d.roll(angle), g, GRASPS[g].heading, angle)
        offsets.append(len(cols["kind"]))

    start = index.get((status(CLOSED, profile.start.grasps[0]), status(CLOSED, profile.start.grasps[1])))
    if start is None:
        raise ProfileError(f"{profile.source}: start: the start grasps are not a valid holding state")
    return {
        "configs": np.array(configs, dtype=np.int16).reshape(-1, 2),
        "offsets": np.array(offsets, dtype=np.int32),
        "kind": np.array(cols["kind"], dtype=np.int8),
        "gripper": np.array(cols["gripper"], dtype=np.int8),
        "target": np.array(cols["target"], dtype=np.int32),
        "duration": np.array(cols["duration"], dtype=np.float64),
        "grasp": np.array(cols["grasp"], dtype=np.int16),
        "direction": np.array(cols["direction"], dtype=np.int8),
        "angle": np.array(cols["angle"], dtype=np.int16),
        "start": np.array([profile.start.orientation, start], dtype=np.int32),
    }


EDGE_DTYPES: dict[str, type] = {"kind": np.int8, "gripper": np.int8, "target": np.int32, "duration": np.float64,
                                "grasp": np.int16, "direction": np.int8, "angle": np.int16}
"""The edge columns of a table's arrays and their types (tables built elsewhere, e.g. the validated
one of `rubikbot.kinematics`, use the same layout)."""


def table_version(profile: Profile) -> str:
    return definition_hash(COMPILER_VERSION, profile.definition(), profile.start)


def compile_table(profile: Profile, use_cache: bool = True) -> "TransitionTable":
    """The profile's transition table: loaded from the cache, else built (a second or so) and cached."""
    if use_cache:
        safe = "".join(ch if ch.isalnum() else "_" for ch in profile.name)
        arrays = load_or_build(f"motion-{safe}", table_version(profile), lambda: _build(profile),
                               versions=PROFILE_VERSIONS)
    else:
        arrays = _build(profile)
    return TransitionTable(profile, arrays)


@dataclass
class _Cols:
    kind: list[int]
    gripper: list[int]
    target: list[int]
    duration: list[float]
    grasp: list[int]
    direction: list[int]
    angle: list[int]


class EdgeColumns(NamedTuple):
    """A read-only view of the configuration edges, one tuple per column, indexed by edge id
    (`TransitionTable.columns`; the meaning of each column is in the module docstring)."""

    kind: tuple[int, ...]
    gripper: tuple[int, ...]
    target: tuple[int, ...]
    """The target configuration."""
    duration: tuple[float, ...]
    grasp: tuple[int, ...]
    direction: tuple[int, ...]
    angle: tuple[int, ...]


class TransitionTable:
    """The compiled table of valid (state, action) -> (state, duration). See the module docstring."""

    def __init__(self, profile: Profile, arrays: dict[str, np.ndarray]) -> None:
        self.profile = profile
        self.arrays = arrays
        self.configs: list[tuple[int, int]] = [tuple(map(int, row)) for row in arrays["configs"]]  # type: ignore[misc]
        self.n_configs = len(self.configs)
        self.n_states = N_ORIENTATIONS * self.n_configs
        self.offsets: list[int] = arrays["offsets"].tolist()
        self._c = _Cols(*(arrays[k].tolist() for k in ("kind", "gripper", "target", "duration", "grasp",
                                                        "direction", "angle")))
        self.n_edges = len(self._c.kind)
        self.config_index = {c: i for i, c in enumerate(self.configs)}
        o, c = (int(x) for x in arrays["start"])
        self.start_state = o * self.n_configs + c
        self.pretouch_s = profile.durations.pretouch_s
        self._succ: dict[int, list[Edge]] = {}
        self._keys: dict[int, dict[tuple, int]] = {}

    @property
    def version(self) -> str:
        """Identity of the table's contents, for caches derived from it (macro classes, tours)."""
        return table_version(self.profile)

    # -- states --------------------------------------------------------------------------------------

    def state(self, orientation: int, left: int, right: int) -> int:
        """State number of an orientation and two gripper statuses; KeyError if not a valid config."""
        return orientation * self.n_configs + self.config_index[(left, right)]

    def split(self, state: int) -> tuple[int, int, int]:
        """(orientation, left status, right status) of a state."""
        o, c = divmod(state, self.n_configs)
        left, right = self.configs[c]
        return o, left, right

    def describe(self, state: int) -> str:
        from rubikbot.motion.orientation import ORIENTATION_NAMES

        o, left, right = self.split(state)
        return f"cube {ORIENTATION_NAMES[o]}, left {status_name(left)}, right {status_name(right)}"

    # -- edges ---------------------------------------------------------------------------------------

    @property
    def columns(self) -> EdgeColumns:
        """The edge columns as tuples (built once): for searches that read edges by id in a hot loop."""
        cols = self.__dict__.get("_columns")
        if cols is None:
            c = self._c
            cols = self.__dict__["_columns"] = EdgeColumns(
                tuple(c.kind), tuple(c.gripper), tuple(c.target), tuple(c.duration), tuple(c.grasp),
                tuple(c.direction), tuple(c.angle))
        return cols

    def edge_range(self, config: int) -> range:
        """The ids of the edges leaving configuration `config`."""
        return range(self.offsets[config], self.offsets[config + 1])

    def edge(self, e: int) -> tuple[int, int, int, float, int, int, int]:
        """(kind, gripper, target config, duration, grasp, direction, angle) of configuration edge e."""
        c = self._c
        return (c.kind[e], c.gripper[e], c.target[e], c.duration[e], c.grasp[e], c.direction[e], c.angle[e])

    def next_state(self, state: int, e: int) -> tuple[int, int]:
        """(next state, cube-frame move index or -1) after configuration edge e from `state`."""
        o = state // self.n_configs
        c = self._c
        kind = c.kind[e]
        move = -1
        if kind == K_TURN:
            face = FACE_AT[o][c.direction[e]]
            move = FACES.index(face) * 3 + ANGLE_TURNS[c.angle[e]] - 1
        elif kind == K_REORIENT:
            o = rotate(o, c.direction[e], c.angle[e])
        return o * self.n_configs + c.target[e], move

    def successors(self, state: int) -> list[Edge]:
        """Every valid transition from `state` as plain tuples (memoised; do not mutate)."""
        out = self._succ.get(state)
        if out is not None:
            return out
        cfg = state % self.n_configs
        c = self._c
        out = []
        for e in range(self.offsets[cfg], self.offsets[cfg + 1]):
            nxt, move = self.next_state(state, e)
            out.append(Edge(c.kind[e], c.gripper[e], nxt, c.duration[e], move, e))
        self._succ[state] = out
        return out

    def action(self, state: int, e: int) -> Action:
        """The plan Action of configuration edge e taken from `state`."""
        from rubikbot.motion.orientation import ORIENTATION_NAMES

        kind, arm, _, duration, grasp, direction, angle = self.edge(e)
        face = orientation = None
        ang = None
        if kind == K_TURN:
            _, move = self.next_state(state, e)
            face = str(Move.from_index(move).face)
            ang = angle
        elif kind == K_REORIENT:
            nxt, _ = self.next_state(state, e)
            orientation = ORIENTATION_NAMES[nxt // self.n_configs]
            ang = angle
        return Action(gripper=GRIPPERS[arm], kind=KINDS[kind], grasp=GRASPS[grasp].id if grasp >= 0 else None,
                      face=face, angle=ang, duration_s=duration, orientation=orientation)

    def find(self, state: int, action: Action) -> int | None:
        """The configuration edge from `state` that `action` names, or None if the table has none.

        Matches gripper, kind, grasp and angle; for turns the face must be the cube face at the turned
        world face in this state's orientation. Durations are not compared here.
        """
        try:
            arm = GRIPPERS.index(action.gripper)
            grasp = -1 if action.grasp is None else GRASPS_BY_ID[action.grasp]
        except (ValueError, KeyError):
            return None
        e = self.find_edge(state, arm, KIND[action.kind], grasp, action.angle, action.face)
        if e is None:
            return None
        if action.kind == "reorient" and action.orientation is not None:
            from rubikbot.motion.orientation import ORIENTATION_NAMES

            nxt, _ = self.next_state(state, e)
            if ORIENTATION_NAMES[nxt // self.n_configs] != action.orientation.upper():
                return None
        return e

    def find_edge(self, state: int, arm: int, kind: int, grasp: int, angle: int | None = None,
                  face: str | None = None) -> int | None:
        """`find` by numbers: gripper index, kind index (`KIND`), grasp index (-1: none), the angle
        of a turn or reorientation, and a turn's cube face."""
        cfg = state % self.n_configs
        keys = self._keys.get(cfg)
        if keys is None:
            keys = {}
            c = self._c
            for e in range(self.offsets[cfg], self.offsets[cfg + 1]):
                keys[(c.gripper[e], c.kind[e], c.grasp[e], c.angle[e] if c.kind[e] in (K_TURN, K_REORIENT)
                      else None)] = e
            self._keys[cfg] = keys
        e = keys.get((arm, kind, grasp, angle if kind in (K_TURN, K_REORIENT) else None))
        if e is not None and kind == K_TURN:
            _, move = self.next_state(state, e)
            if Move.from_index(move).face != face:
                return None
        return e

    def stats(self) -> dict[str, int]:
        by_kind = {k: 0 for k in KINDS}
        for k in self._c.kind:
            by_kind[KINDS[k]] += 1
        return {"configs": self.n_configs, "states": self.n_states, "edges": self.n_edges,
                **{f"edges_{k}": v for k, v in by_kind.items()}}


GRASPS_BY_ID: dict[str, int] = {g.id: g.index for g in GRASPS}


def cheapest_turns(table: TransitionTable, state: int, move: int | str | Move, *, pretouch: bool = True,
                   k: int = 4, max_cost: float | None = None) -> list[TurnOption]:
    """The `k` cheapest primitive sequences from `state` that end by performing face turn `move`
    (cube frame), each to a distinct end state, cheapest first.

    Dijkstra over the table without any other turn; with `pretouch`, every approach also pays the
    profile's pre-touch scan (the planner then inserts the `pretouch` action before it). The result is
    what a sequential-optimal or joint planner chains: end_state is right after the turn.
    """
    if not isinstance(move, int):
        move = (move if isinstance(move, Move) else Move.parse(move)).index
    extra = table.pretouch_s if pretouch else 0.0
    best: dict[int, float] = {state: 0.0}
    back: dict[int, tuple[int, Edge]] = {}
    heap: list[tuple[float, int, int]] = [(0.0, 0, state)]
    done: list[TurnOption] = []
    seen_end: set[int] = set()
    tie = 1
    while heap and len(done) < k:
        cost, _, s = heapq.heappop(heap)
        if max_cost is not None and cost > max_cost:
            break
        if s < 0:  # a terminal entry: the turn was performed, ending in -s - 1
            end = -s - 1
            if end in seen_end:
                continue
            seen_end.add(end)
            path = []
            cur = ("end", end)
            node = back[-end - 1]
            path.append(node[1])
            cur = node[0]
            while cur != state:
                prev, edge = back[cur]
                path.append(edge)
                cur = prev
            done.append(TurnOption(cost, end, tuple(reversed(path))))
            continue
        if cost > best.get(s, float("inf")):
            continue
        for edge in table.successors(s):
            if edge.kind == K_PRETOUCH:
                continue
            c = cost + edge.duration + (extra if edge.kind == K_APPROACH else 0.0)
            if edge.kind == K_TURN:
                if edge.move != move:
                    continue
                key = -edge.target - 1
                if c < best.get(key, float("inf")):
                    best[key] = c
                    back[key] = (s, edge)
                    heapq.heappush(heap, (c, tie, key))
                    tie += 1
                continue
            if c < best.get(edge.target, float("inf")):
                best[edge.target] = c
                back[edge.target] = (s, edge)
                heapq.heappush(heap, (c, tie, edge.target))
                tie += 1
    return done


def expand_actions(table: TransitionTable, state: int, edges: tuple[Edge, ...] | list[Edge],
                   pretouch: bool = True) -> tuple[list[Action], int]:
    """Actions for a path of edges from `state` (with a pretouch before each approach when asked),
    and the final state."""
    actions: list[Action] = []
    for edge in edges:
        if pretouch and edge.kind == K_APPROACH:
            actions.append(pretouch_action(table, state, edge))
        actions.append(table.action(state, edge.edge))
        state = edge.target
    return actions, state


def pretouch_action(table: TransitionTable, state: int, edge: Edge) -> Action:
    """The pre-touch scan before approach `edge` (taken from `state`)."""
    kind, arm, _, _, grasp, _, _ = table.edge(edge.edge)
    return Action(GRIPPERS[arm], "pretouch", GRASPS[grasp].id, duration_s=table.pretouch_s)
