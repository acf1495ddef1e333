"""The paper's finite-state-machine motion planner (planner "fsm"; docs/motion.md "Planners", the paper's §II).

Constraints 1-4 of the paper, exactly:
1. after each face turn the turning gripper returns to its home pose;
2. one gripper holds two layers (one of the profile's `fsm` holder grasps, Fig. 2) while the other
   turns one face gripping it at its centre (depth 1, span C) and rolling its wrist;
3. the cube keeps its orientation with respect to the holder (no reorientation);
4. the faces listed under `fsm.left.faces` (F, B, R for the PR2) are turned while the left gripper
   holds, the others (U, D, L) while the right holds.
A handoff (the free gripper takes the cube on a holder grasp, the other lets go and goes home) is
inserted when the next face belongs to the other arm; a regrasp (the free gripper holds the cube for a
moment while the holder moves to another of its grasp points) when the holder's current grasp does not
allow the next turn. Each primitive is looked up in the compiled table, so the plan is valid by
construction; `validate` checks it again.
"""

from __future__ import annotations

from typing import Iterable

from rubikbot.cube import Cube, Move, MoveLike, parse_moves
from rubikbot.motion import rules
from rubikbot.motion.compiler import AWAY, CLOSED, TransitionTable, status_grasp, status_mode
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import normal_of
from rubikbot.motion.plan import GRIPPERS, Action, Plan
from rubikbot.motion.planners import PlannerError


OPTIONS = frozenset({"max_length", "timeout"})
"""The keyword options `plan` takes beyond the common ones."""

TURN_ANGLES = {1: (90,), 3: (-90,), 2: (180, -180)}


class _Builder:
    def __init__(self, table: TransitionTable, pretouch: bool) -> None:
        self.table = table
        self.state = table.start_state
        self.pretouch = pretouch
        self.actions: list[Action] = []

    def status(self, arm: int) -> int:
        return self.table.split(self.state)[1 + arm]

    def grasp(self, arm: int) -> Grasp | None:
        g = status_grasp(self.status(arm))
        return GRASPS[g] if g >= 0 else None

    def can(self, arm: int, kind: str, grasp: Grasp | None = None, angle: int | None = None,
            face: str | None = None, state: int | None = None) -> int | None:
        probe = Action(GRIPPERS[arm], kind, grasp.id if grasp else None, face, angle)
        return self.table.find(self.state if state is None else state, probe)

    def do(self, arm: int, kind: str, grasp: Grasp | None = None, angle: int | None = None,
           face: str | None = None) -> None:
        if kind == "approach" and self.pretouch:
            self.do(arm, "pretouch", grasp)
        e = self.can(arm, kind, grasp, angle, face)
        if e is None:
            raise PlannerError(f"the robot profile does not allow {GRIPPERS[arm]} {kind} "
                               f"{grasp.id if grasp else ''} from [{self.table.describe(self.state)}]")
        self.actions.append(self.table.action(self.state, e))
        self.state, _ = self.table.next_state(self.state, e)

    # -- macros --------------------------------------------------------------------------------------

    def go_to(self, arm: int, grasp: Grasp) -> None:
        """Bring an open gripper from home (or a pre-grasp) to `grasp` and close it."""
        if self.status(arm) == AWAY:
            self.do(arm, "transit", grasp)
        elif status_grasp(self.status(arm)) != grasp.index:
            self.do(arm, "reposition", grasp)
        self.do(arm, "approach", grasp)
        self.do(arm, "close", grasp)

    def release(self, arm: int, home: bool = True) -> None:
        g = self.grasp(arm)
        self.do(arm, "open", g)
        self.do(arm, "retreat", g)
        if home:
            self.do(arm, "transit", None)


def _compatible(a: Grasp, b: Grasp | None) -> bool:
    return b is None or not rules.collides(a, b)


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
    orientation = profile.start.orientation
    b = _Builder(table, pretouch)
    start_holders = [a for a in (0, 1) if status_mode(b.status(a)) == CLOSED]
    if len(start_holders) != 1:
        raise PlannerError("the fsm planner starts from one gripper holding the cube and the other at home")

    def angle_for(move: Move) -> int:
        for angle in TURN_ANGLES[move.turns]:
            if angle in rl.turn_angles:
                return angle
        raise PlannerError(f"the profile allows no wrist roll for {move}")

    def turner_for(holder: Grasp, turner_arm: int, n: int, angle: int) -> Grasp | None:
        for g in GRASPS:
            if (rules.can_turn(g, n, rl) and rules.turn_pair_ok(holder, g, n, rl)
                    and not rules.collides(holder, g.rolled(angle))
                    and profile.arms[turner_arm].reaches(g)):
                return g
        return None

    def serves(g: Grasp, move: Move, arm: int) -> bool:
        n = normal_of(orientation, move.face)
        return rules.can_hold_for_turn(g, n) and turner_for(g, 1 - arm, n, angle_for(move)) is not None

    for i, move in enumerate(moves):
        holder_arm = arm_of[move.face]
        other = 1 - holder_arm
        n = normal_of(orientation, move.face)
        current_holder = next(a for a in (0, 1) if status_mode(b.status(a)) == CLOSED)
        candidates = [g for g in holders[holder_arm] if serves(g, move, holder_arm)]
        if not candidates:
            raise PlannerError(f"no fsm holder grasp of the {GRIPPERS[holder_arm]} arm allows turning "
                               f"{move.face}")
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

        held = b.grasp(current_holder)
        assert held is not None
        if current_holder == holder_arm:
            if held not in candidates:
                _regrasp(b, profile, holders, holder_arm, max(candidates, key=lookahead))
        else:
            fitting = [g for g in candidates if _compatible(g, held)]
            if fitting:
                b.go_to(holder_arm, max(fitting, key=lookahead))   # handoff
                b.release(current_holder)
            else:
                # every holder grasp collides with the current one: hand over on an intermediate
                # grasp of the new holder, then regrasp it
                via = _helper_grasp(profile, holders, holder_arm, held, None)
                if via is None:
                    raise PlannerError(f"no grasp for the {GRIPPERS[holder_arm]} arm to take the cube "
                                       f"from {held.id}")
                b.go_to(holder_arm, via)
                b.release(current_holder)
                _regrasp(b, profile, holders, holder_arm, max(candidates, key=lookahead))
        holder = b.grasp(holder_arm)
        assert holder is not None
        angle = angle_for(move)
        turner = turner_for(holder, other, n, angle)
        assert turner is not None
        b.go_to(other, turner)
        b.do(other, "turn", turner, angle=angle, face=move.face)
        b.release(other)                         # constraint 1: back home after the turn

    facelets = cube.facelets if cube is not None else None
    return Plan(planner="fsm", robot=profile.name, turns=tuple(str(m) for m in moves),
                actions=tuple(b.actions), scramble=scramble, facelets=facelets)


def _regrasp(b: _Builder, profile, holders, arm: int, target: Grasp) -> None:
    """The holder `arm` moves to `target` while the other hand holds the cube for a moment."""
    other = 1 - arm
    held = b.grasp(arm)
    assert held is not None
    helper = _helper_grasp(profile, holders, other, held, target)
    if helper is None:
        raise PlannerError(f"no grasp for the {GRIPPERS[other]} arm to hold the cube while the "
                           f"{GRIPPERS[arm]} regrasps from {held.id} to {target.id}")
    b.go_to(other, helper)         # the free hand holds for a moment,
    b.release(arm, home=False)     # the holder lets go, moves and closes again,
    b.go_to(arm, target)
    b.release(other)               # and the helper returns home


def _helper_grasp(profile, holders, arm: int, held: Grasp, target: Grasp | None) -> Grasp | None:
    """A grasp for `arm` that holds the cube alone and collides with neither `held` nor `target`."""
    rl = profile.rules
    preferred = holders.get(arm, [])
    pool = preferred + [g for g in GRASPS if g not in preferred]
    for g in pool:
        if not profile.arms[arm].reaches(g) or not rules.holds_alone(g, rl):
            continue
        if rules.collides(g, held) or (target is not None and rules.collides(g, target)):
            continue
        return g
    return None
