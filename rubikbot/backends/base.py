"""The backend lifecycle shared by every backend (dryrun, pybullet) and the `Report` value.

A backend executes a `Plan` one `Action` at a time::

    from rubikbot import backends
    from rubikbot.motion.model import load_model

    model = load_model()                       # robot profile + compiled transition table
    with backends.get("dryrun")(model, seed=1) as backend:   # open() ... close()
        report = backend.run(plan, cube)       # reset(cube), execute(action) for each, Report

Subclasses implement `open`, `reset`, `execute` and `close`; `run` is shared. `execute` returns a
`StepResult`: whether the step succeeded, how long it took (seconds of robot time), how much of that
was pre-touch sensing, and if it failed, a short cause (`"dropped cube"`, `"jammed turn"`,
`"not in the transition table: ..."`). Execution stops at the first failed step.

Backends never import planners; they use `rubikbot.motion.plan` and the robot model only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, Mapping

from rubikbot.cube import Cube
from rubikbot.motion.plan import ARM_MOVES, Action, Plan, count_motions


@dataclass(frozen=True)
class StepResult:
    """The outcome of executing one action."""

    ok: bool = True
    duration_s: float = 0.0
    """Robot time the step took (the planned duration in the dry run; measured in simulation)."""
    sensing_s: float = 0.0
    """Part of the time spent sensing (pre-touch)."""
    cause: str | None = None
    """Why the step failed (None when ok)."""


@dataclass(frozen=True)
class Report:
    """The immutable result of executing one plan on one backend."""

    backend: str
    planner: str
    robot: str
    success: bool
    """Every action executed and (when the backend tracks the cube) the cube ended solved."""
    failure_cause: str | None
    failure_step: int | None
    """Index into plan.actions of the failed action (None on success)."""
    turns_planned: int
    turns_completed: int
    total_time_s: float
    time_by_kind: Mapping[str, float]
    motions: int
    """Motions executed (turns, handoffs, regrasps, reorientations; see plan.count_motions)."""
    primitive_moves: int
    """Primitive arm moves executed (every action kind but pretouch)."""
    sensing_time_s: float
    steps_executed: int
    solved: bool | None = None
    """Whether the cube ended solved (None when the backend does not track the cube)."""
    extras: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    """Backend-specific figures (e.g. pose errors), plain JSON-able values."""

    def to_dict(self) -> dict[str, Any]:
        return {"backend": self.backend, "planner": self.planner, "robot": self.robot,
                "success": self.success, "failure_cause": self.failure_cause,
                "failure_step": self.failure_step, "turns_planned": self.turns_planned,
                "turns_completed": self.turns_completed, "total_time_s": self.total_time_s,
                "time_by_kind": dict(self.time_by_kind), "motions": self.motions,
                "primitive_moves": self.primitive_moves, "sensing_time_s": self.sensing_time_s,
                "steps_executed": self.steps_executed, "solved": self.solved,
                "extras": dict(self.extras)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Report":
        values = dict(data)
        values["time_by_kind"] = MappingProxyType(dict(values.get("time_by_kind", {})))
        values["extras"] = MappingProxyType(dict(values.get("extras", {})))
        return cls(**values)


class Backend(ABC):
    """One lifecycle for every backend: open -> (reset -> execute*)* -> close."""

    name: ClassVar[str] = "backend"

    def __init__(self, model: Any, **options: Any) -> None:
        """`model` is a `rubikbot.motion.model.RobotModel`; options are backend-specific."""
        self.model = model
        self.options = options

    @abstractmethod
    def open(self) -> None:
        """Acquire resources (a physics client, a window). Called once before the first reset."""

    @abstractmethod
    def reset(self, cube: Cube, seed: int | None = None) -> None:
        """Put the robot in the profile's start state holding `cube`; reseed any randomness."""

    @abstractmethod
    def execute(self, action: Action) -> StepResult:
        """Carry out one action from the current state."""

    @abstractmethod
    def close(self) -> None:
        """Release resources. Safe to call twice."""

    def cube_solved(self) -> bool | None:
        """Whether the backend's cube is solved now (None if it does not track the cube)."""
        return None

    def report_extras(self) -> Mapping[str, Any]:
        """Backend-specific figures for the report of the run that just ended."""
        return {}

    def __enter__(self) -> "Backend":
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, plan: Plan, cube: Cube | None = None, seed: int | None = None) -> Report:
        """Reset with `cube` (default: the plan's facelets or scramble), execute every action until
        one fails, and report. The backend must be open."""
        if cube is None:
            cube = cube_of_plan(plan)
        self.reset(cube, seed)
        by_kind: dict[str, float] = {}
        total = sensing = 0.0
        turns = 0
        executed: list[Action] = []
        failure_cause: str | None = None
        failure_step: int | None = None
        for i, action in enumerate(plan.actions):
            result = self.execute(action)
            by_kind[action.kind] = by_kind.get(action.kind, 0.0) + result.duration_s
            total += result.duration_s
            sensing += result.sensing_s
            executed.append(action)
            if not result.ok:
                failure_cause = result.cause or "failed"
                failure_step = i
                break
            if action.kind == "turn":
                turns += 1
        solved = self.cube_solved()
        success = failure_cause is None and solved is not False
        if failure_cause is None and solved is False:
            failure_cause = "the cube is not solved at the end"
        return Report(backend=self.name, planner=plan.planner, robot=plan.robot, success=success,
                      failure_cause=failure_cause, failure_step=failure_step,
                      turns_planned=len(plan.turns), turns_completed=turns, total_time_s=round(total, 6),
                      time_by_kind=MappingProxyType({k: round(v, 6) for k, v in by_kind.items()}),
                      motions=count_motions(executed),
                      primitive_moves=sum(a.kind in ARM_MOVES for a in executed),
                      sensing_time_s=round(sensing, 6), steps_executed=len(executed), solved=solved,
                      extras=MappingProxyType(dict(self.report_extras())))


def cube_of_plan(plan: Plan) -> Cube:
    """The cube a plan starts from: its facelets, else its scramble, else solved."""
    if plan.facelets:
        return Cube.from_facelets(plan.facelets)
    if plan.scramble:
        return Cube.from_scramble(plan.scramble)
    return Cube.solved()
