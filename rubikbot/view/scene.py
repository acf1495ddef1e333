"""The scene of a plan replay: where every cubie and both grippers are at every step (pure geometry).

Units are cubie pitches; the cube's core sits at the world origin (frames and headings as in
`docs/motion.md`: +x away from the robot, +y to its left, +z up). A cubie's *local* frame is the cube
frame, so its stickers are fixed in it and its pose is (lattice cell, rotation) in the world.

A gripper's frame has its columns (h, p, t) (heading, pinch axis, t = h x p) and its origin midway
between the pads, as in the pybullet backend (`docs/pybullet.md`). Its poses:

- away: a fixed home pose per arm beside the robot (`HOME`), jaws open;
- pre-grasp of grasp g: the contact pose moved back by `STANDOFF` along -h, jaws open;
- contact pose of g: the pad midpoint on the touched rows and columns, jaws open;
- closed on g: the contact pose, jaws on the cube.

A closed gripper's pinch axis has two equal frames ((h, p, t) and (h, -p, -t)); the scene keeps the
one nearest to where the wrist was, so a replay never spins a gripper by 180 degrees for nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rubikbot.backends.pybullet.geometry import FACELET_CELLS, NORMALS, quat_from_matrix
from rubikbot.cube import Cube
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import ROTATIONS, rotation_about
from rubikbot.motion.plan import GRIPPERS, Action, Plan
from rubikbot.motion.profile import Profile

STANDOFF = 2.0          # pre-grasp: this far back along -h from the contact pose (pitches)
JAW_OPEN = 2.0          # pad inner face from the centre line, open (the cube's face is at 1.5)
JAW_CLOSED = 1.52       # ... closed on the cube
SPAN_LATERAL = {"L": -1.0, "C": 0.0, "R": 1.0, "LC": -0.5, "CR": 0.5}


def _aimed_at_cube(position: tuple[float, float, float]) -> tuple[tuple[float, float, float], np.ndarray]:
    """A pose at `position` pointing at the cube's core, jaws opening up and down."""
    h = -np.array(position, dtype=float) / np.linalg.norm(position)
    p = np.array([0.0, 0.0, 1.0]) - h[2] * h
    p /= np.linalg.norm(p)
    return position, np.column_stack([h, p, np.cross(h, p)])


HOME: dict[str, tuple[tuple[float, float, float], np.ndarray]] = {
    "left": _aimed_at_cube((-2.0, 6.5, -1.0)),
    "right": _aimed_at_cube((-2.0, -6.5, -1.0)),
}
"""Each arm's home pose (position, frame): beside the cube on its own side, nearer the robot."""


@dataclass(frozen=True)
class CubiePose:
    """A cubie in the world: its lattice cell and the rotation from the cube frame."""

    cell: tuple[int, int, int]
    rotation: np.ndarray


@dataclass(frozen=True)
class GripperPose:
    """A gripper in the world: pad midpoint, frame (columns h, p, t) and jaw opening (pitches)."""

    position: np.ndarray
    frame: np.ndarray
    jaw: float

    def to_list(self) -> list[float]:
        """[x, y, z, qx, qy, qz, qw, jaw] for the page."""
        return [*(_r(v) for v in self.position), *(_r(v) for v in quat_from_matrix(self.frame)), _r(self.jaw)]


@dataclass(frozen=True)
class Spin:
    """A rotation during one step about a world axis through the cube's core: a layer turned by the
    turner, or the whole cube rolled by its sole holder. `cubies` index `Scene.homes`."""

    axis: tuple[int, int, int]
    angle: int
    cubies: tuple[int, ...]


@dataclass(frozen=True)
class Step:
    """One plan action on the timeline, with the cube keyframe it starts from."""

    action: Action
    start_s: float
    end_s: float
    cube_key: int
    spin: Spin | None


@dataclass(frozen=True)
class Scene:
    """Everything the page needs to replay a plan, computed from the plan and the robot profile."""

    plan: Plan
    start: Cube
    homes: tuple[tuple[int, int, int], ...]
    """Each cubie's cell in the cube frame at the start (also its index in the page)."""
    stickers: tuple[tuple[tuple[str, str], ...], ...]
    """Per cubie, (face of the sticker's normal in the cube frame, colour letter) at the start."""
    cube_keys: tuple[tuple[CubiePose, ...], ...]
    """Cubie poses at the start and after every turn or reorientation."""
    steps: tuple[Step, ...]
    grippers: dict[str, tuple[GripperPose, ...]]
    """Per gripper, its pose at the start of every step and after the last (len(steps) + 1)."""

    @property
    def duration_s(self) -> float:
        return self.steps[-1].end_s if self.steps else 0.0

    def facelets_at(self, key: int, orientation: int) -> str:
        """The cube's facelets (cube frame) at keyframe `key` when it is in `orientation`: the colour
        each cell shows is the sticker of the cubie there whose start normal now faces that way."""
        to_cube = np.array(ROTATIONS[orientation], dtype=int).T
        shown: dict[tuple[tuple[int, int, int], tuple[int, ...]], str] = {}
        for stickers, pose in zip(self.stickers, self.cube_keys[key]):
            cell = tuple(int(v) for v in to_cube @ np.array(pose.cell))
            for face, colour in stickers:
                normal = tuple(int(v) for v in to_cube @ pose.rotation @ NORMALS[face])
                shown[(cell, normal)] = colour
        return "".join(shown[(cell, tuple(int(v) for v in NORMALS[face]))] for face, _i, cell in FACELET_CELLS)

    def to_data(self) -> dict[str, Any]:
        """The JSON document the page reads."""
        summary = self.plan.summary
        return {
            "planner": self.plan.planner, "robot": self.plan.robot, "scramble": self.plan.scramble,
            "facelets": self.start.facelets, "turns": list(self.plan.turns),
            "summary": {"turns": summary.turns, "motions": summary.motions,
                        "primitive_moves": summary.primitive_moves,
                        "estimated_time_s": summary.estimated_time_s, "by_kind": dict(summary.by_kind)},
            "duration_s": _r(self.duration_s),
            "cubies": [{"home": list(h), "stickers": [[[int(v) for v in NORMALS[f]], c] for f, c in s]}
                       for h, s in zip(self.homes, self.stickers)],
            "cube_keys": [[[*p.cell, *(_r(v) for v in quat_from_matrix(p.rotation))] for p in key]
                          for key in self.cube_keys],
            "steps": [{"gripper": s.action.gripper, "kind": s.action.kind, "grasp": s.action.grasp,
                       "text": describe(s.action), "t0": _r(s.start_s), "t1": _r(s.end_s), "key": s.cube_key,
                       "spin": None if s.spin is None else
                       {"axis": list(s.spin.axis), "angle": s.spin.angle, "cubies": list(s.spin.cubies)}}
                      for s in self.steps],
            "grippers": {g: [p.to_list() for p in poses] for g, poses in self.grippers.items()},
            "jaw": {"open": JAW_OPEN, "closed": JAW_CLOSED},
        }


def describe(action: Action) -> str:
    """One line for a person: what the gripper does."""
    if action.kind == "turn":
        return f"{action.gripper} turns {action.move} (wrist {action.angle:+d}°) on {action.grasp}"
    if action.kind == "reorient":
        return f"{action.gripper} rolls the cube {action.angle:+d}° on {action.grasp} → {action.orientation}"
    if action.kind == "transit":
        return f"{action.gripper} goes home" if action.grasp is None else \
            f"{action.gripper} moves from home to the pre-grasp of {action.grasp}"
    verbs = {"reposition": "moves to the pre-grasp of", "approach": "approaches", "close": "closes on",
             "open": "opens on", "retreat": "retreats from", "pretouch": "pre-touch scans at"}
    return f"{action.gripper} {verbs[action.kind]} {action.grasp}"


def build_scene(plan: Plan, profile: Profile, start: Cube) -> Scene:
    """Replay `plan` from the profile's start state holding `start` (the plan must be valid for it:
    run `rubikbot.motion.validate.validate` first)."""
    homes, stickers = _cubies(start)
    r0 = np.array(ROTATIONS[profile.start.orientation], dtype=int)
    poses = [CubiePose(tuple(int(v) for v in r0 @ np.array(h)), r0) for h in homes]
    keys: list[tuple[CubiePose, ...]] = [tuple(poses)]
    grasps = {g: (None if i is None else GRASPS[i]) for g, i in zip(GRIPPERS, profile.start.grasps)}
    state = {g: _start_pose(g, grasps[g]) for g in GRIPPERS}
    track: dict[str, list[GripperPose]] = {g: [state[g]] for g in GRIPPERS}
    steps: list[Step] = []
    clock = 0.0
    for action in plan.actions:
        spin = None
        key = len(keys) - 1
        g = action.gripper
        if action.kind in ("turn", "reorient"):
            grasp = Grasp.parse(action.grasp)  # type: ignore[arg-type]
            h = grasp.h
            moving = tuple(i for i, p in enumerate(poses)
                           if action.kind == "reorient" or int(np.dot(p.cell, h)) == -1)
            spin = Spin(h, int(action.angle), moving)  # type: ignore[arg-type]
            turn = np.array(rotation_about(h, int(action.angle)), dtype=int)
            for i in moving:
                poses[i] = CubiePose(tuple(int(v) for v in turn @ np.array(poses[i].cell)), turn @ poses[i].rotation)
            keys.append(tuple(poses))
            was = state[g]
            state[g] = GripperPose(turn @ was.position, turn @ was.frame, was.jaw)
        else:
            state[g] = _pose_after(action, state[g])
        steps.append(Step(action, clock, clock + action.duration_s, key, spin))
        clock += action.duration_s
        for name in GRIPPERS:
            track[name].append(state[name])
    return Scene(plan=plan, start=start, homes=homes, stickers=stickers, cube_keys=tuple(keys), steps=tuple(steps),
                 grippers={g: tuple(p) for g, p in track.items()})


def _cubies(start: Cube) -> tuple[tuple[tuple[int, int, int], ...], tuple[tuple[tuple[str, str], ...], ...]]:
    """The 26 cells (cube frame) and the stickers each cubie shows at the start."""
    at: dict[tuple[int, int, int], list[tuple[str, str]]] = {}
    for k, (face, _i, cell) in enumerate(FACELET_CELLS):
        at.setdefault(cell, []).append((face, start.facelets[k]))
    homes = tuple(sorted(at))  # every cell but the hidden core shows a sticker
    return homes, tuple(tuple(at[c]) for c in homes)


def _start_pose(gripper: str, grasp: Grasp | None) -> GripperPose:
    if grasp is None:
        position, frame = HOME[gripper]
        return GripperPose(np.array(position, dtype=float), frame, JAW_OPEN)
    position, frame = contact_pose(grasp, HOME[gripper][1])
    return GripperPose(position, frame, JAW_CLOSED)


def contact_pose(grasp: Grasp, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pad midpoint and frame of `grasp` at the contact pose; of the two frames of a parallel jaw
    the one nearest to `near`."""
    h, p, t = (np.array(v, dtype=float) for v in (grasp.h, grasp.p, grasp.t))
    position = -h * (1.5 - 0.5 * grasp.depth) + t * SPAN_LATERAL[grasp.span]
    frames = (np.column_stack([h, p, t]), np.column_stack([h, -p, -t]))
    frame = max(frames, key=lambda f: float(np.trace(near.T @ f)))
    return position, frame


def _pose_after(action: Action, was: GripperPose) -> GripperPose:
    """Where a gripper is after a primitive that is not a roll."""
    if action.kind == "transit" and action.grasp is None:
        position, frame = HOME[action.gripper]
        return GripperPose(np.array(position, dtype=float), frame, JAW_OPEN)
    if action.kind == "pretouch":
        return was
    position, frame = contact_pose(Grasp.parse(action.grasp), was.frame)  # type: ignore[arg-type]
    if action.kind in ("transit", "reposition", "retreat"):
        return GripperPose(position - frame[:, 0] * STANDOFF, frame, JAW_OPEN)
    if action.kind in ("approach", "open"):
        return GripperPose(position, frame, JAW_OPEN)
    if action.kind == "close":
        return GripperPose(position, frame, JAW_CLOSED)
    raise ValueError(f"no pose for a {action.kind}")  # pragma: no cover - KINDS are all handled above


def _r(v: float) -> float:
    return round(float(v), 4)


__all__ = ["Scene", "Step", "Spin", "CubiePose", "GripperPose", "build_scene", "contact_pose", "describe",
           "HOME", "STANDOFF"]
