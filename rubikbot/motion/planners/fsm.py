"""The paper's finite-state-machine motion planner (planner "fsm"; docs/motion.md "Planners", the paper's §II).

Constraints 1-4 of the paper, exactly:
1. after each face turn the turning gripper returns to its home pose;
2. one gripper holds two layers (one of the profile's `fsm` holder grasps, Fig. 2) while the other
   turns one face gripping it at its centre (depth 1, span C) and rolling its wrist;
3. the cube keeps its orientation with respect to the holder (no reorientation) — unless the table
   cannot turn a face where it lies: a robot whose arms cannot reach a face in the working pose (the
   real PR2 cannot grip the face pointing away from it, docs/kinematics.md) first takes the cheapest
   way, in the table, to an orientation where it can (a sole holder's reorientation, with any
   handoffs it needs);
4. the faces listed under `fsm.left.faces` (F, B, R for the PR2) are turned while the left gripper
   holds, the others (U, D, L) while the right holds.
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

from typing import Callable, Iterable, NamedTuple

from rubikbot.cube import Cube, Move, MoveLike, parse_moves
from rubikbot.motion import rules
from rubikbot.motion.compiler import (AWAY, CLOSED, GRASPS_BY_ID, KIND, TransitionTable, status, status_grasp,
                                      status_mode)
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import normal_of
from rubikbot.motion.plan import GRIPPERS, Action, Plan
from rubikbot.motion.planners import PlannerError
from rubikbot.motion.reach import cheapest_way


OPTIONS = frozenset({"max_length", "timeout"})
"""The keyword options `plan` takes beyond the common ones."""

TURN_ANGLES = {1: (90,), 3: (-90,), 2: (180, -180)}
REORIENT_SLACK_S = 6.0
"""Where the fsm must change the cube's orientation, it may spend this much more than the cheapest
way for an orientation that serves more of the following turns."""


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

    def cheapest_way(self, goal: Callable[[int], bool], rank: Callable[[int], int] | None = None,
                     slack_s: float = 0.0) -> list[Step] | None:
        """Steps without a face turn from the current state to a state `goal` accepts
        (`rubikbot.motion.reach.cheapest_way`); None if no such state is reachable."""
        way = cheapest_way(self.table, self.state, goal, pretouch_s=self.table.pretouch_s if self.pretouch else 0.0,
                           rank=rank, slack_s=slack_s)
        return None if way is None else [self._step(state, e.edge) for state, e in way.path]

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
         timeout: float = 10.0) -> Plan:
    """An FSM motion plan for `turns` (default: the solver's solution of `cube`)."""
    profile = model.profile
    table: TransitionTable = model.table
    if not profile.fsm:
        raise PlannerError(f"{profile.source}: the profile has no fsm section (holder arms and grasps)")
    if turns is None:
        if cube is None:
            raise PlannerError("the fsm planner needs a cube or a sequence of turns")
        from rubikbot.solver import solve

        turns = solve(cube, max_length=max_length, timeout=timeout).moves
    moves = parse_moves(turns)
    arm_of = {f: GRIPPERS.index(arm) for arm, spec in profile.fsm.items() for f in spec.faces}
    holders = {GRIPPERS.index(arm): [GRASPS[g] for g in spec.grasps] for arm, spec in profile.fsm.items()}
    rl = profile.rules
    b = _Builder(table, pretouch)
    start_holders = [a for a in (0, 1) if status_mode(b.status(a)) == CLOSED]
    if len(start_holders) != 1:
        raise PlannerError("the fsm planner starts from one gripper holding the cube and the other at home")

    def angle_for(move: Move) -> int:
        for angle in TURN_ANGLES[move.turns]:
            if angle in rl.turn_angles:
                return angle
        raise PlannerError(f"the profile allows no wrist roll for {move}")

    def turn_steps(state: int, turner_arm: int, g: Grasp, move: Move) -> list[Step]:
        """The turner's trip to `g`, the turn, and its way home (the table decides if they exist)."""
        angle = angle_for(move)
        return (b.go_to(turner_arm, g, state) + [Step(turner_arm, "turn", g, angle, move.face)]
                + b.release(turner_arm, g.rolled(angle)))

    turners: dict[tuple[int, int, int], Grasp | None] = {}
    served: dict[tuple[int, int, int, int], bool] = {}

    def turner_for(state: int, turner_arm: int, move: Move) -> Grasp | None:
        """The first turner grasp (constraint 2) whose trip, turn and way home the table has."""
        key = (state, turner_arm, move.index)
        if key not in turners:
            n = normal_of(b.orientation(state), move.face)
            turners[key] = next((g for g in GRASPS if rules.can_turn(g, n, rl)
                                 and b.end_state(turn_steps(state, turner_arm, g, move), state) is not None), None)
        return turners[key]

    def serves(g: Grasp, move: Move, arm: int, state: int | None = None) -> bool:
        key = (g.index, move.index, arm, b.orientation(state))
        if key not in served:
            held = None
            if rules.can_hold_for_turn(g, normal_of(key[3], move.face)):
                held = b.holding(arm, g, state)
            served[key] = held is not None and turner_for(held, 1 - arm, move) is not None
        return served[key]

    def ready(move: Move) -> Callable[[int], bool]:
        """Whether in a state the move's holder arm holds alone, on a grasp that serves the move in
        that state's orientation, and the other gripper is at home."""
        arm = arm_of[move.face]
        configs, n = table.configs, table.n_configs

        def goal(s: int) -> bool:
            pair = configs[s % n]
            held = pair[arm]
            if pair[1 - arm] != AWAY or status_mode(held) != CLOSED:
                return False
            return serves(GRASPS[status_grasp(held)], move, arm, s)
        return goal

    def served_ahead(i: int, s: int) -> int:
        """How many of the moves after the i-th can be turned in the orientation of state s, one
        after the other, before one needs a change of orientation."""
        count = 0
        for m in moves[i + 1:]:
            arm = arm_of[m.face]
            if not any(serves(g, m, arm, s) for g in holders[arm]):
                break
            count += 1
        return count

    for i, move in enumerate(moves):
        holder_arm = arm_of[move.face]
        candidates = [g for g in holders[holder_arm] if serves(g, move, holder_arm)]
        # prefer the grasp that also serves the most of the following turns of this holder
        upcoming = []
        for m in moves[i + 1:]:
            if arm_of[m.face] != holder_arm:
                break
            upcoming.append(m)

        def lookahead(g: Grasp) -> int:
            count = 0
            for m in upcoming:
                if not serves(g, m, holder_arm):
                    break
                count += 1
            return count

        steps = _paper_programme(b, profile, holders, holder_arm, sorted(candidates, key=lookahead, reverse=True))
        if steps is None:
            # the paper's handoff and regrasp cannot bring a serving grasp here (the face lies where
            # no turner reaches it, or the table lacks a step): the cheapest way the table has
            steps = b.cheapest_way(ready(move), rank=lambda s: served_ahead(i, s), slack_s=REORIENT_SLACK_S)
            if steps is None:
                raise PlannerError(f"the robot's table offers no way to turn {move.face} from "
                                   f"[{table.describe(b.state)}]")
        b.do(steps)
        turner = turner_for(b.state, 1 - holder_arm, move)
        assert turner is not None
        b.do(turn_steps(b.state, 1 - holder_arm, turner, move))   # constraint 1: back home after the turn

    facelets = cube.facelets if cube is not None else None
    return Plan(planner="fsm", robot=profile.name, turns=tuple(str(m) for m in moves),
                actions=tuple(b.actions), scramble=scramble, facelets=facelets)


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
