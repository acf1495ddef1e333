"""One validator for every plan (docs/motion.md "Plans"): each transition is in the compiled table (with its
duration), the cube is held at every step, and the turns replayed on the cube model solve it."""

from __future__ import annotations

from rubikbot.cube import Cube
from rubikbot.motion.compiler import CLOSED, status_mode
from rubikbot.motion.plan import Plan


class ValidationError(ValueError):
    """A plan that breaks a rule; `step` is the index of the offending action (None: the whole plan)."""

    def __init__(self, message: str, step: int | None = None) -> None:
        super().__init__(message)
        self.step = step


def validate(plan: Plan, model, cube: Cube | None = None, *, require_solved: bool = True) -> int:
    """Check `plan` for `model` starting from `cube` (default: the plan's facelets or scramble).

    Returns the final robot state; raises ValidationError naming the first bad step.
    """
    if plan.robot != model.profile.name:
        raise ValidationError(f"the plan is for robot {plan.robot!r}, not {model.profile.name!r}")
    if cube is None:
        if plan.facelets:
            cube = Cube.from_facelets(plan.facelets)
        elif plan.scramble:
            cube = Cube.from_scramble(plan.scramble)
        else:
            raise ValidationError("the plan names no cube (no facelets or scramble) and none was given")
    elif plan.facelets and Cube.from_facelets(plan.facelets) != cube:
        raise ValidationError("the plan's facelets are not the given cube")
    table = model.table
    state = table.start_state
    for i, action in enumerate(plan.actions):
        e = table.find(state, action)
        if e is None:
            raise ValidationError(f"step {i}: {action} is not a valid transition from "
                                  f"[{table.describe(state)}]", i)
        expected = table.edge(e)[3]
        if abs(action.duration_s - expected) > 1e-6:
            raise ValidationError(f"step {i}: {action.kind} takes {expected:g}s for this robot, "
                                  f"the plan says {action.duration_s:g}s", i)
        state, _ = table.next_state(state, e)
        _, left, right = table.split(state)
        if status_mode(left) != CLOSED and status_mode(right) != CLOSED:  # the table never allows it
            raise ValidationError(f"step {i}: nothing holds the cube", i)
    end = cube.apply(plan.turns)
    if require_solved and not end.is_solved():
        raise ValidationError(f"the plan's turns ({len(plan.turns)}) do not solve the cube")
    return state
