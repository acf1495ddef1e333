"""The paper's finite-state-machine motion planner (planner "fsm"; docs/motion.md "Planners", the paper's §II).

Constraints 1-4 of the paper, exactly:
1. after each face turn the turning gripper returns to its home pose;
2. one gripper holds two layers (one of the profile's `fsm` holder grasps, Fig. 2) while the other
   turns one face gripping it at its centre (depth 1, span C) and rolling its wrist;
3. the cube keeps its orientation with respect to the holder (no reorientation) — unless the table
   cannot turn a face where it lies: a robot whose arms cannot reach a face in the working pose (the
   real PR2 cannot grip the face pointing away from it, docs/kinematics.md) takes a way, in the
   table, to an orientation where it can (a sole holder's reorientation, with the handoffs or
   regrasps it needs). Of the ways, the FSM takes the one after which it turns the rest of the
   given sequence in the fewest motions, then the least time, each candidate played out to the
   end; the way may start one move early, where the move before the unturnable one can be turned
   after it (`_Fsm.detour`);
4. the faces listed under `fsm.left.faces` (F, B, R for the PR2) are turned while the left gripper
   holds, the others (U, D, L) while the right holds; after a reorientation, the face lying where
   one of them lay in the start orientation takes its place.
A handoff (the free gripper takes the cube on a holder grasp, the other lets go and goes home) is
inserted when the next face belongs to the other arm; a regrasp (the free gripper holds the cube for a
moment while the holder moves to another of its grasp points) when the holder's current grasp does not
allow the next turn. Which grasps the constraints leave is the paper's rule; whether the robot can
take each of them is the table's: every grasp is chosen only if the whole programme of primitives it
leads to (the turner's trip, turn and way home; a handoff; a regrasp) is in the table — the rules
table or the kinematically validated one — so the plan is valid by construction, and `validate`
checks it again.
"""

from __future__ import annotations

import math
import weakref
from typing import Callable, Iterable, NamedTuple

from rubikbot.cube import Cube, Move, MoveLike, parse_moves
from rubikbot.motion import rules
from rubikbot.motion.compiler import (AWAY, CLOSED, GRASPS_BY_ID, KIND, TransitionTable, status, status_grasp,
                                      status_mode)
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import FACE_AT, normal_of
from rubikbot.motion.plan import GRIPPERS, Action, Plan, count_motions
from rubikbot.motion.planners import PlannerError
from rubikbot.motion.reach import ways_within


OPTIONS = frozenset({"max_length", "timeout", "holder_grasps"})
"""The keyword options `plan` takes beyond the common ones."""

HOLDER_GRASPS = ("points", "listed", "any")
"""Where the ways found by search may leave the sole holder (`plan`'s `holder_grasps`): on a grasp
at the grasp point (depth and span) of one of the profile's fsm holder grasps, in any heading and
roll (default); on those grasps exactly; on any grasp that serves the turn."""

TURN_ANGLES = {1: (90,), 3: (-90,), 2: (180, -180)}
REORIENT_SLACK_S = 6.0
"""Where the fsm without lookahead (the rest of a sequence as `_Fsm.detour` plays it out) must change
the cube's orientation, it may spend this much more than the cheapest way for an orientation that
serves more of the following turns."""
DETOUR_SLACK_S = 12.0
"""Where the paper's programme does not fit the table, the ways at most this much dearer than the
cheapest are each played out to the end of the sequence (`_Fsm.detour`)."""
SEARCHES_KEPT = 20_000
"""How many searches for ways to a move's ready states the planner keeps per table (then it starts
afresh)."""


class _TableSearches:
    """What the FSM derives from one table and keeps for every plan on it: the sole holder of each
    configuration, and the ways found from a state to the states ready for a move."""

    def __init__(self, table: TransitionTable) -> None:
        self.sole: list[tuple[int, Grasp] | None] = [None] * table.n_configs
        """Per configuration: (arm, grasp) where one gripper holds closed and the other is at home."""
        for c, pair in enumerate(table.configs):
            for arm in (0, 1):
                if pair[1 - arm] == AWAY and status_mode(pair[arm]) == CLOSED:
                    self.sole[c] = (arm, GRASPS[status_grasp(pair[arm])])
        self.ways: dict[tuple, tuple[tuple[int, tuple[int, ...]], ...]] = {}


_SEARCHES: "weakref.WeakKeyDictionary[TransitionTable, _TableSearches]" = weakref.WeakKeyDictionary()


class Step(NamedTuple):
    """One primitive of the FSM's programme, before it is looked up in the table."""

    arm: int
    kind: str
    grasp: Grasp | None = None
    angle: int | None = None
    face: str | None = None


class _Builder:
    """The plan being built: the table state it has reached and its actions."""

    def __init__(self, table: TransitionTable, pretouch: bool) -> None:
        self.table = table
        self.state = table.start_state
        self.pretouch = pretouch
        self.actions: list[Action] = []

    def status(self, arm: int, state: int | None = None) -> int:
        return self.table.split(self.state if state is None else state)[1 + arm]

    def grasp(self, arm: int, state: int | None = None) -> Grasp | None:
        g = status_grasp(self.status(arm, state))
        return GRASPS[g] if g >= 0 else None

    def holding(self, arm: int, grasp: Grasp, state: int | None = None) -> int | None:
        """The state (in the orientation of `state`, default the current one) with `arm` alone
        holding on `grasp` and the other gripper at home; None if the table has no such state."""
        o = self.orientation(state)
        held = status(CLOSED, grasp.index)
        try:
            return self.table.state(o, *((held, AWAY) if arm == 0 else (AWAY, held)))
        except KeyError:
            return None

    def _edges(self, steps: list[Step], state: int) -> tuple[list[tuple[int, int]], Step | None]:
        """The (state, edge) pairs the steps take from `state`, and the first step the table lacks."""
        taken = []
        for step in steps:
            for s in ([step._replace(kind="pretouch")] if step.kind == "approach" and self.pretouch else []) + [step]:
                e = self.table.find_edge(state, s.arm, KIND[s.kind], s.grasp.index if s.grasp else -1,
                                         s.angle, s.face)
                if e is None:
                    return taken, s
                taken.append((state, e))
                state, _ = self.table.next_state(state, e)
        return taken, None

    def end_state(self, steps: list[Step], state: int | None = None) -> int | None:
        """Where the steps lead from `state` (default: the current one); None if the table lacks one."""
        state = self.state if state is None else state
        taken, missing = self._edges(steps, state)
        if missing is not None:
            return None
        return self.table.next_state(*taken[-1])[0] if taken else state

    def do(self, steps: list[Step]) -> None:
        taken, missing = self._edges(steps, self.state)
        if missing is not None:
            raise PlannerError(f"the robot profile does not allow {GRIPPERS[missing.arm]} {missing.kind} "
                               f"{missing.grasp.id if missing.grasp else ''} from [{self.table.describe(self.state)}]")
        for state, e in taken:
            self.actions.append(self.table.action(state, e))
            self.state, _ = self.table.next_state(state, e)

    def orientation(self, state: int | None = None) -> int:
        return self.table.split(self.state if state is None else state)[0]

    def fork(self, state: int | None = None) -> "_Builder":
        """A builder from `state` (default: the current one) with no actions yet, to try a
        continuation on."""
        trial = _Builder(self.table, self.pretouch)
        trial.state = self.state if state is None else state
        return trial

    def steps_of(self, edges: Iterable[int], state: int | None = None) -> list[Step]:
        """The steps of configuration edges taken one after the other from `state` (default: the
        current one)."""
        state = self.state if state is None else state
        steps = []
        for e in edges:
            steps.append(self._step(state, e))
            state, _ = self.table.next_state(state, e)
        return steps

    def _step(self, state: int, e: int) -> Step:
        a = self.table.action(state, e)
        grasp = GRASPS[GRASPS_BY_ID[a.grasp]] if a.grasp else None
        return Step(GRIPPERS.index(a.gripper), a.kind, grasp, a.angle, a.face)

    # -- programmes ----------------------------------------------------------------------------------

    def go_to(self, arm: int, grasp: Grasp, state: int | None = None) -> list[Step]:
        """An open gripper from home (or a pre-grasp) to `grasp`, closed on it."""
        now = self.status(arm, state)
        if now == AWAY:
            steps = [Step(arm, "transit", grasp)]
        elif status_grasp(now) != grasp.index:
            steps = [Step(arm, "reposition", grasp)]
        else:
            steps = []
        return steps + [Step(arm, "approach", grasp), Step(arm, "close", grasp)]

    def release(self, arm: int, grasp: Grasp, home: bool = True) -> list[Step]:
        """The closed gripper lets go of `grasp`, retreats and (with `home`) goes home."""
        return [Step(arm, "open", grasp), Step(arm, "retreat", grasp)] + ([Step(arm, "transit")] if home else [])


def plan(model, cube: Cube | None = None, turns: Iterable[MoveLike] | str | None = None, *,
         pretouch: bool = True, scramble: str | None = None, max_length: int = 20,
         timeout: float = 10.0, holder_grasps: str = "points") -> Plan:
    """An FSM motion plan for `turns` (default: the solver's solution of `cube`).

    Where the paper's programme does not fit the table, the ways found by search end with the
    holder on a grasp that `holder_grasps` allows (`HOLDER_GRASPS`) whenever one does: by default
    at one of the paper's Fig. 2 grasp points, in whatever heading the way leaves the holder;
    "listed" keeps to the profile's fsm holder grasps (more motions on the validated PR2 table),
    "any" allows one-column grasps too (on which more turns jam under the error model:
    docs/motion.md)."""
    if holder_grasps not in HOLDER_GRASPS:
        raise PlannerError(f"holder_grasps must be one of {', '.join(HOLDER_GRASPS)}, got {holder_grasps!r}")
    profile = model.profile
    if not profile.fsm:
        raise PlannerError(f"{profile.source}: the profile has no fsm section (holder arms and grasps)")
    if turns is None:
        if cube is None:
            raise PlannerError("the fsm planner needs a cube or a sequence of turns")
        from rubikbot.solver import IMPROVE_NODES, solve

        turns = solve(cube, max_length=max_length, timeout=timeout, improve_nodes=IMPROVE_NODES).moves
    moves = parse_moves(turns)
    b = _Builder(model.table, pretouch)
    if len([a for a in (0, 1) if status_mode(b.status(a)) == CLOSED]) != 1:
        raise PlannerError("the fsm planner starts from one gripper holding the cube and the other at home")
    fsm = _Fsm(profile, b, moves, holder_grasps)
    for i in range(len(moves)):
        fsm.advance(b, i, lookahead=True)
    facelets = cube.facelets if cube is not None else None
    return Plan(planner="fsm", robot=profile.name, turns=tuple(str(m) for m in moves),
                actions=tuple(b.actions), scramble=scramble, facelets=facelets)


class _Fsm:
    """The FSM's rules for one turn sequence over one table: which arm holds for a move, which
    grasps serve it, the programme that brings the cube to one of them, and the turn itself."""

    def __init__(self, profile, b: _Builder, moves: list[Move], holder_grasps: str = "points") -> None:
        self.profile = profile
        self.table = b.table
        self.b = b                      # for the table queries that take an explicit state
        self.moves = moves
        self.rl = profile.rules
        self.arm_of = {f: GRIPPERS.index(arm) for arm, spec in profile.fsm.items() for f in spec.faces}
        self.holders = {GRIPPERS.index(arm): [GRASPS[g] for g in spec.grasps] for arm, spec in profile.fsm.items()}
        self.start_orientation = b.orientation()
        self.holder_grasps = holder_grasps
        self.holder_points = {arm: {(g.depth, g.span) for g in grasps} for arm, grasps in self.holders.items()}
        self._turners: dict[tuple[int, int, int], Grasp | None] = {}
        self._served: dict[tuple[int, int, int, int], bool] = {}
        self._rest: dict[tuple[int, int], tuple[float, float]] = {}
        searches = _SEARCHES.get(self.table)
        if searches is None:
            searches = _SEARCHES[self.table] = _TableSearches(self.table)
        self.searches = searches
        self._arms: dict[tuple[int, str], int] = {}

    def arm_for(self, move: Move, state: int) -> int:
        """The holder arm of a move (constraint 4): the arm of the face that lay, in the start
        orientation, where the move's face lies in `state` (the same face while the cube has not
        been reoriented)."""
        key = (state // self.table.n_configs, move.face)
        arm = self._arms.get(key)
        if arm is None:
            arm = self._arms[key] = self.arm_of[FACE_AT[self.start_orientation][normal_of(key[0], move.face)]]
        return arm

    def angle_for(self, move: Move) -> int:
        for angle in TURN_ANGLES[move.turns]:
            if angle in self.rl.turn_angles:
                return angle
        raise PlannerError(f"the profile allows no wrist roll for {move}")

    def turn_steps(self, state: int, turner_arm: int, g: Grasp, move: Move) -> list[Step]:
        """The turner's trip to `g`, the turn, and its way home (the table decides if they exist)."""
        angle = self.angle_for(move)
        return (self.b.go_to(turner_arm, g, state) + [Step(turner_arm, "turn", g, angle, move.face)]
                + self.b.release(turner_arm, g.rolled(angle)))

    def turner_for(self, state: int, turner_arm: int, move: Move) -> Grasp | None:
        """The first turner grasp (constraint 2) whose trip, turn and way home the table has."""
        key = (state, turner_arm, move.index)
        if key not in self._turners:
            n = normal_of(self.b.orientation(state), move.face)
            self._turners[key] = next(
                (g for g in GRASPS if rules.can_turn(g, n, self.rl)
                 and self.b.end_state(self.turn_steps(state, turner_arm, g, move), state) is not None), None)
        return self._turners[key]

    def serves(self, g: Grasp, move: Move, arm: int, state: int) -> bool:
        """Whether `arm` holding alone on `g` (in the orientation of `state`) lets the other arm turn
        the move's face and go home."""
        key = (g.index, move.index, arm, self.b.orientation(state))
        if key not in self._served:
            held = None
            if rules.can_hold_for_turn(g, normal_of(key[3], move.face)):
                held = self.b.holding(arm, g, state)
            self._served[key] = held is not None and self.turner_for(held, 1 - arm, move) is not None
        return self._served[key]

    def ready(self, move: Move) -> Callable[[int], bool]:
        """Whether in a state the move's holder arm holds alone, on a grasp that serves the move in
        that state's orientation, and the other gripper is at home."""
        n = self.table.n_configs
        sole = self.searches.sole

        def goal(s: int) -> bool:
            held = sole[s % n]
            if held is None:
                return False
            arm, grasp = held
            return arm == self.arm_for(move, s) and self.serves(grasp, move, arm, s)
        return goal

    def served_ahead(self, i: int, s: int) -> int:
        """How many of the moves after the i-th can be turned in the orientation of state s, one
        after the other, before one needs a change of orientation."""
        count = 0
        for m in self.moves[i + 1:]:
            arm = self.arm_for(m, s)
            if not any(self.serves(g, m, arm, s) for g in self.holders[arm]):
                break
            count += 1
        return count

    def programme(self, b: _Builder, i: int) -> list[Step] | None:
        """The paper's programme (stay, regrasp, hand over) that brings the i-th move's holder arm
        onto one of its grasps serving the move, from where `b` is; None if the table has none."""
        move = self.moves[i]
        holder_arm = self.arm_for(move, b.state)
        candidates = [g for g in self.holders[holder_arm] if self.serves(g, move, holder_arm, b.state)]
        # prefer the grasp that also serves the most of the following turns of this holder
        upcoming = []
        for m in self.moves[i + 1:]:
            if self.arm_for(m, b.state) != holder_arm:
                break
            upcoming.append(m)

        def lookahead_count(g: Grasp) -> int:
            count = 0
            for m in upcoming:
                if not self.serves(g, m, holder_arm, b.state):
                    break
                count += 1
            return count

        return _paper_programme(b, self.profile, self.holders, holder_arm,
                                sorted(candidates, key=lookahead_count, reverse=True))

    def advance(self, b: _Builder, i: int, lookahead: bool) -> None:
        """Turn the i-th move from where `b` is, and send the turner home.

        The paper's programme where the table has it. Where it has none (the face lies where no
        turner reaches it, or the table lacks a step), a way found by search: with `lookahead` the
        best of `detour`, without it the cheapest way to an orientation that serves the most of
        the following moves. With `lookahead` the move before one the programme cannot serve is
        a detour too, so that the way to the next orientation may start a move early (a
        reorientation that takes the place of a handoff, a holder left on a grasp that reorients)."""
        move = self.moves[i]
        steps = self.programme(b, i)
        if lookahead and (steps is None or (steps and self.forced_next(b, i, steps))):
            steps = self.detour(b, i, steps)
        elif steps is None:
            # the first way of those that serve the most following moves (max keeps the cheapest)
            ways = self.ways(b.state, i, REORIENT_SLACK_S)
            ways = self.prefer_holder_grasps(ways)
            if ways:
                end, edges = max(ways, key=lambda way: self.served_ahead(i, way[0]))
                steps = b.steps_of(edges)
        if steps is None:
            raise PlannerError(f"the robot's table offers no way to turn {move.face} from "
                               f"[{self.table.describe(b.state)}]")
        b.do(steps)
        self.turn(b, i)

    def forced_next(self, b: _Builder, i: int, steps: list[Step]) -> bool:
        """Whether after these steps and the i-th move the paper's programme cannot serve the next."""
        if i + 1 >= len(self.moves):
            return False
        trial = b.fork()
        trial.do(steps)
        self.turn(trial, i)
        return self.programme(trial, i + 1) is None

    def turn(self, b: _Builder, i: int) -> None:
        """The i-th move's turn from a state ready for it, and the turner's way home (constraint 1)."""
        move = self.moves[i]
        holder_arm = self.arm_for(move, b.state)
        turner = self.turner_for(b.state, 1 - holder_arm, move)
        assert turner is not None
        b.do(self.turn_steps(b.state, 1 - holder_arm, turner, move))

    def detour(self, b: _Builder, i: int, programme: list[Step] | None = None) -> list[Step] | None:
        """Of the paper's `programme` (when there is one) and the ways within `DETOUR_SLACK_S` of the
        cheapest to a state ready for the i-th move, the one after which the FSM turns the rest of
        the sequence in the fewest motions, then the least time (each candidate played out to the
        end, later detours without this lookahead); None if there is none."""
        best: tuple[tuple[float, float], list[Step]] | None = None
        found = self.ways(b.state, i, DETOUR_SLACK_S)
        ways = [b.steps_of(edges) for _, edges in self.prefer_holder_grasps(found)]
        for way in ([programme] if programme is not None else []) + ways:
            trial = b.fork()
            trial.do(way)
            self.turn(trial, i)
            motions, seconds = self.rest(trial.state, i + 1)
            score = (count_motions(trial.actions) + motions,
                     round(sum(a.duration_s for a in trial.actions) + seconds, 6))
            if best is None or score < best[0]:
                best = (score, way)
        return None if best is None else best[1]

    def prefer_holder_grasps(self, ways):
        """Of (end state, edges) ways, those ending with the sole holder on a grasp `holder_grasps`
        allows if there are any, else all."""
        if self.holder_grasps == "any":
            return ways
        sole, n = self.searches.sole, self.table.n_configs
        if self.holder_grasps == "listed":
            def allowed(arm: int, g: Grasp) -> bool:
                return g in self.holders.get(arm, ())
        else:
            def allowed(arm: int, g: Grasp) -> bool:
                return (g.depth, g.span) in self.holder_points.get(arm, ())
        kept = [way for way in ways if (held := sole[way[0] % n]) is not None and allowed(*held)]
        return kept or ways

    def ways(self, state: int, i: int, slack_s: float) -> tuple[tuple[int, tuple[int, ...]], ...]:
        """(end state, configuration edges) of the cheapest way without a face turn from `state` to
        each state ready for the i-th move, at most `slack_s` dearer than the cheapest
        (`rubikbot.motion.reach.ways_within`), cheapest first. Memoised per table: which states are
        ready depends only on the table, the move and pre-touch, so plans share the searches."""
        move = self.moves[i]
        key = (state, move.index, slack_s, self.b.pretouch)
        found = self.searches.ways.get(key)
        if found is None:
            if len(self.searches.ways) >= SEARCHES_KEPT:
                self.searches.ways.clear()
            ways = ways_within(self.table, state, self.ready(move), slack_s=slack_s,
                               pretouch_s=self.table.pretouch_s if self.b.pretouch else 0.0)
            found = self.searches.ways[key] = tuple((w.end, tuple(e.edge for _, e in w.path)) for w in ways)
        return found

    def rest(self, state: int, i: int) -> tuple[float, float]:
        """(motions, seconds) the FSM without lookahead takes for the moves from the i-th on, from
        `state` (a sole holder, the other gripper at home); infinite where it finds no way. Memoised:
        a move's programme ends with the turner at home, so the counts of consecutive moves add up."""
        walked: list[tuple[tuple[int, int], tuple[int, float]]] = []
        tail = (0.0, 0.0)
        while i < len(self.moves):
            known = self._rest.get((state, i))
            if known is not None:
                tail = known
                break
            trial = self.b.fork(state)
            try:
                self.advance(trial, i, lookahead=False)
            except PlannerError:
                tail = self._rest[(state, i)] = (math.inf, math.inf)
                break
            walked.append(((state, i), (count_motions(trial.actions), sum(a.duration_s for a in trial.actions))))
            state, i = trial.state, i + 1
        for key, (motions, seconds) in reversed(walked):
            tail = self._rest[key] = (tail[0] + motions, tail[1] + seconds)
        return tail


def _sole_holds(profile, holders, arm: int) -> list[Grasp]:
    """The grasps `arm` may hold the cube alone on: its fsm holder grasps first, then the others."""
    preferred = holders.get(arm, [])
    return [g for g in preferred + [g for g in GRASPS if g not in preferred]
            if rules.holds_alone(g, profile.rules)]


def _regrasp_steps(b: _Builder, arm: int, helper: Grasp, target: Grasp, state: int | None = None) -> list[Step]:
    """The free hand holds on `helper` for a moment while the holder `arm` lets go, moves to `target`
    and closes again; then the helper returns home."""
    held = b.grasp(arm, state)
    assert held is not None
    other = 1 - arm
    return (b.go_to(other, helper, state) + b.release(arm, held, home=False)
            + [Step(arm, "reposition", target), Step(arm, "approach", target), Step(arm, "close", target)]
            + b.release(other, helper))


def _regrasp(b: _Builder, profile, holders, arm: int, target: Grasp, state: int | None = None) -> list[Step] | None:
    """The holder `arm` moves to `target` while the other hand holds the cube for a moment (the
    first helper grasp the table allows); None if none does."""
    for helper in _sole_holds(profile, holders, 1 - arm):
        steps = _regrasp_steps(b, arm, helper, target, state)
        if b.end_state(steps, state) is not None:
            return steps
    return None


def _paper_programme(b: _Builder, profile, holders, arm: int, candidates: list[Grasp]) -> list[Step] | None:
    """The paper's way to have `arm` hold on one of `candidates` (in order of preference): stay, regrasp,
    hand over, or hand over on an intermediate grasp and regrasp; None if the table allows none."""
    if not candidates:
        return None
    current = next(a for a in (0, 1) if status_mode(b.status(a)) == CLOSED)
    held = b.grasp(current)
    assert held is not None
    if current == arm:
        return [] if held in candidates else _regrasp(b, profile, holders, arm, candidates[0])
    for g in candidates:
        handoff = b.go_to(arm, g) + b.release(current, held)
        if b.end_state(handoff) is not None:
            return handoff
    # no holder grasp can take the cube from the current one: hand over on an intermediate grasp
    # of the new holder, then regrasp it
    for via in _sole_holds(profile, holders, arm):
        handoff = b.go_to(arm, via) + b.release(current, held)
        after = b.end_state(handoff)
        if after is None:
            continue
        for target in candidates:
            regrasp = _regrasp(b, profile, holders, arm, target, after)
            if regrasp is not None:
                return handoff + regrasp
    return None
