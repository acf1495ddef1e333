"""The dry-run backend: no physics. It executes a Plan against the compiled transition table (every
step must be a valid transition; durations are the table's), replays the face turns on the cube model,
and, when asked (`errors=True`), drives the shared error model of `rubikbot.sensing.world`: actuation
errors, slip, pre-touch corrections and the catastrophic failures they cause. Fast enough for
thousands of Monte-Carlo trials.

Options: ``errors`` (default False: perfect execution), ``sensing`` (default True: pretouch actions
really correct the grasp; False: they take their time but measure nothing, the paper's "without
pre-touch" condition), ``error_scale`` (default 1.0: the profile's error model; 2.0 doubles every
standard deviation of the motion, see `ErrorModel.scaled`), ``seed`` (default seed of `reset`).
"""

from __future__ import annotations

from typing import Any, Mapping

from rubikbot.backends.base import Backend, StepResult
from rubikbot.cube import Cube
from rubikbot.motion.grasps import GRASPS
from rubikbot.motion.plan import Action


class DryRunBackend(Backend):
    name = "dryrun"

    def __init__(self, model: Any, *, errors: bool = False, sensing: bool = True, seed: int | None = None,
                 error_scale: float = 1.0, **options: Any) -> None:
        super().__init__(model, errors=errors, sensing=sensing, seed=seed, error_scale=error_scale, **options)
        if options:
            raise TypeError(f"unknown dryrun option(s): {', '.join(sorted(options))}")
        self.errors = errors
        self.sensing = sensing
        self.seed = seed
        self.error_scale = error_scale
        self._open = False
        self._world = None
        self._error_model = None
        self._pretouch = None
        self.state: int | None = None
        self.cube: Cube | None = None
        self._scans = 0

    def open(self) -> None:
        self.table = self.model.table
        if self.errors:
            from rubikbot.sensing.errors import error_model_of
            from rubikbot.sensing.pretouch import pretouch_of

            self._error_model = error_model_of(self.model.profile, self.error_scale)
            self._pretouch = pretouch_of(self.model.profile) if self.sensing else None
        self._open = True

    def reset(self, cube: Cube, seed: int | None = None) -> None:
        if not self._open:
            raise RuntimeError("open the backend (or use it as a context manager) before reset")
        self.state = self.table.start_state
        self.cube = cube
        self._scans = 0
        self._world = None
        if self.errors:
            import numpy as np

            from rubikbot.sensing.world import ErrorWorld

            rng = np.random.default_rng(seed if seed is not None else self.seed)
            start = {arm: (GRASPS[g] if g is not None else None)
                     for arm, g in zip(("left", "right"), self.model.profile.start.grasps)}
            self._world = ErrorWorld(self._error_model, self._pretouch, rng, start)

    def execute(self, action: Action) -> StepResult:
        if self.state is None or self.cube is None:
            raise RuntimeError("reset the backend before executing actions")
        e = self.table.find(self.state, action)
        if e is None:
            return StepResult(ok=False, cause=f"not in the transition table: {action} from "
                                              f"[{self.table.describe(self.state)}]")
        duration = self.table.edge(e)[3]
        self.state, _ = self.table.next_state(self.state, e)
        if action.kind == "turn":
            self.cube = self.cube.apply([action.move])
        sensing = duration if action.kind == "pretouch" else 0.0
        cause = self._world_step(action) if self._world is not None else None
        return StepResult(ok=cause is None, duration_s=duration, sensing_s=sensing, cause=cause)

    def _world_step(self, action: Action) -> str | None:
        w = self._world
        name = action.gripper
        kind = action.kind
        grasp = GRASPS[_index(action.grasp)] if action.grasp else None
        if kind in ("transit", "reposition"):
            if grasp is None:
                w.home(name)
            else:
                w.transit(name, grasp)
        elif kind == "pretouch":
            if w.pretouch(name) is not None:
                self._scans += 1
        elif kind == "approach":
            w.approach(name)
        elif kind == "close":
            return w.close(name)
        elif kind == "open":
            return w.open(name)
        elif kind == "turn":
            return w.turn(name, action.face, action.angle)
        elif kind == "reorient":
            return w.reorient(name, action.angle)
        return None  # retreat: back to the pre-grasp pose, nothing to sample

    def cube_solved(self) -> bool | None:
        return None if self.cube is None else self.cube.is_solved()

    def report_extras(self) -> Mapping[str, Any]:
        if self._world is None:
            return {}
        pos, rot = self._world.belief_error()
        return {"pretouch_scans": self._scans, "belief_error_mm": round(pos, 4),
                "belief_error_deg": round(rot, 4)}

    def close(self) -> None:
        self._open = False
        self._world = None


def _index(grasp_id: str) -> int:
    from rubikbot.motion.compiler import GRASPS_BY_ID

    return GRASPS_BY_ID[grasp_id]
