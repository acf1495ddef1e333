"""Plans: immutable `Action` values, a `Plan`, its `Summary`, and the JSON/YAML plan document.

Document (docs/motion.md, "Plans")::

    {"planner": "fsm", "robot": "pr2", "scramble": "R U ...", "facelets": "UUU...",
     "turns": ["R", "U2", ...],
     "actions": [{"gripper": "right", "kind": "turn", "grasp": "+y/r0/d1/C", "face": "R", "angle": 90,
                  "duration_s": 2.0, "orientation": null}, ...],
     "summary": {"turns": 20, "motions": 34, "primitive_moves": 240, "estimated_time_s": 450.0,
                 "by_kind": {"transit": 92.0, ...}}}

`orientation` is set on `reorient` actions only: the cube's orientation after it (see
`orientation.py`, e.g. ``"UL"``). `angle` is the wrist roll in degrees about the gripper's heading
(right-hand rule): +90 turns the face clockwise as seen from outside (``X``), -90 gives ``X'``,
180 or -180 gives ``X2``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

from rubikbot import fields as field_checks
from rubikbot.fields import is_finite, shown
from rubikbot.cube import FACES, Move
from rubikbot.limits import MAX_PRIMITIVE_S

GRIPPERS: tuple[str, str] = ("left", "right")

KINDS: tuple[str, ...] = ("transit", "reposition", "approach", "close", "open", "retreat", "turn",
                          "reorient", "pretouch")
"""transit: home <-> pre-grasp pose (grasp = the target pre-grasp, None when going home);
reposition: pre-grasp -> another pre-grasp (grasp = the target); approach: pre-grasp -> contact pose,
open; close / open: the jaws at the contact pose; retreat: contact pose -> pre-grasp; turn: wrist roll
of the turner, turning one face; reorient: wrist roll of the sole holder, turning the whole cube;
pretouch: a fingertip pre-touch scan at the pre-grasp pose (no arm motion)."""

ARM_MOVES: frozenset[str] = frozenset(KINDS) - {"pretouch"}
"""Kinds that count as primitive arm moves."""

ARM_TRAJECTORY_KINDS: frozenset[str] = frozenset(
    {"transit", "reposition", "approach", "retreat", "turn", "reorient"})
"""Kinds whose action moves the arm's joints (and so may carry a `Trajectory`)."""

ANGLE_TURNS: dict[int, int] = {90: 1, -90: 3, 180: 2, -180: 2}


DOCUMENT_KEYS: tuple[str, ...] = ("planner", "robot", "scramble", "facelets", "turns", "cube_pose", "actions",
                                   "summary", "planner_stats")
"""The top-level keys of a plan document; any other key is refused, as in robot profiles (a
misspelt key would silently be ignored). `planner_stats` (from `rubikbot plan --json`) is read and
dropped."""

ACTION_KEYS: tuple[str, ...] = ("gripper", "kind", "grasp", "face", "angle", "duration_s", "orientation",
                                 "trajectory")

SUMMARY_KEYS: tuple[str, ...] = ("turns", "motions", "primitive_moves", "estimated_time_s", "by_kind")


class PlanFormatError(ValueError):
    """A plan document that cannot be read; the message says which field is wrong."""


def _refuse_unknown(data: Mapping[str, Any], known: tuple[str, ...], where: str) -> None:
    extra = [k for k in data if k not in known]
    if extra:
        raise PlanFormatError(f"unknown {where} {shown(extra[0])} (known: {', '.join(known)})")


def turns_of_angle(angle: int) -> int:
    return ANGLE_TURNS[angle]


def _finite_numbers(values: Any, what: str, length: int | None = None) -> tuple[float, ...]:
    """A tuple of finite floats from a list (PlanFormatError naming `what` otherwise)."""
    if not isinstance(values, (list, tuple)) or (length is not None and len(values) != length):
        size = f"{length} " if length is not None else ""
        raise PlanFormatError(f"{what} must be a list of {size}numbers, got {values!r}")
    out = []
    for v in values:
        if not is_finite(v):
            raise PlanFormatError(f"{what} must hold finite numbers, got {shown(v)}")
        out.append(float(v))
    return tuple(out)


@dataclass(frozen=True)
class Trajectory:
    """A time-parameterised joint trajectory of one arm (what a robot driver executes).

    `positions[i]` is the configuration (radians or metres, in the order of `joints`) at `times[i]`
    seconds after the action starts; `times` starts at 0 and increases strictly. Between two samples
    the motion is linear in joint space.
    """

    arm: str
    joints: tuple[str, ...]
    times: tuple[float, ...]
    positions: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        if self.arm not in GRIPPERS:
            raise PlanFormatError(f"trajectory arm must be left or right, got {self.arm!r}")
        if (not isinstance(self.joints, (tuple, list)) or not self.joints
                or any(not isinstance(j, str) or not j for j in self.joints)):
            raise PlanFormatError(f"trajectory joints must be a non-empty list of joint names, got {self.joints!r}")
        object.__setattr__(self, "joints", tuple(self.joints))
        times = _finite_numbers(self.times, "trajectory times")
        if len(times) < 2 or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise PlanFormatError("trajectory times must start at 0 and increase strictly (at least 2 samples)")
        if not isinstance(self.positions, (list, tuple)) or len(self.positions) != len(times):
            raise PlanFormatError(f"trajectory positions must have one row per time ({len(times)})")
        rows = tuple(_finite_numbers(row, "trajectory positions row", len(self.joints)) for row in self.positions)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", rows)

    @property
    def duration_s(self) -> float:
        return self.times[-1]

    def to_dict(self) -> dict[str, Any]:
        return {"arm": self.arm, "joints": list(self.joints), "times": list(self.times),
                "positions": [list(row) for row in self.positions]}

    @classmethod
    def from_dict(cls, data: Any) -> "Trajectory":
        if not isinstance(data, Mapping):
            raise PlanFormatError(f"a trajectory must be a mapping, got {type(data).__name__}")
        keys = ("arm", "joints", "times", "positions")
        extra = sorted(set(map(str, data)) - set(keys))
        if extra:
            raise PlanFormatError(f"unknown trajectory field {extra[0]!r}")
        missing = [k for k in keys if k not in data]
        if missing:
            raise PlanFormatError(f"a trajectory is missing {missing[0]!r}")
        return cls(arm=data["arm"], joints=data["joints"], times=data["times"], positions=data["positions"])


@dataclass(frozen=True)
class CubePose:
    """Where the cube's centre is in the robot's URDF base frame: position in metres and orientation
    as a unit quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        position = _finite_numbers(self.position, "cube_pose position", 3)
        quaternion = _finite_numbers(self.quaternion, "cube_pose quaternion", 4)
        norm = math.sqrt(sum(q * q for q in quaternion))
        if abs(norm - 1.0) > 1e-6:
            raise PlanFormatError(f"cube_pose quaternion must have unit length, got {list(quaternion)}")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quaternion", quaternion)

    def to_dict(self) -> dict[str, Any]:
        return {"position": list(self.position), "quaternion": list(self.quaternion)}

    @classmethod
    def from_dict(cls, data: Any) -> "CubePose":
        if not isinstance(data, Mapping) or set(map(str, data)) != {"position", "quaternion"}:
            raise PlanFormatError("cube_pose must be a mapping with exactly 'position' and 'quaternion'")
        return cls(position=data["position"], quaternion=data["quaternion"])


@dataclass(frozen=True)
class Action:
    """One primitive step of one gripper. Build it directly or with `Action.from_dict`."""

    gripper: str
    kind: str
    grasp: str | None = None
    face: str | None = None
    angle: int | None = None
    duration_s: float = 0.0
    orientation: str | None = None
    trajectory: Trajectory | None = None
    """The arm's joint trajectory (plans made with a validated table; None for gripper actions and
    the rules table). Its arm is the action's gripper and it lasts `duration_s`."""

    def __post_init__(self) -> None:
        if self.gripper not in GRIPPERS:
            raise PlanFormatError(f"action gripper must be left or right, got {shown(self.gripper)}")
        if self.kind not in KINDS:
            raise PlanFormatError(f"action kind must be one of {', '.join(KINDS)}, got {shown(self.kind)}")
        if self.kind == "turn":
            if self.face not in tuple(FACES) or self.angle not in ANGLE_TURNS:
                raise PlanFormatError(f"a turn needs a face from {FACES} and an angle of 90, -90, 180 "
                                      f"or -180, got face {shown(self.face)}, angle {shown(self.angle)}")
        elif self.face is not None:
            raise PlanFormatError(f"only turns name a face, got face {shown(self.face)} on a {self.kind}")
        if self.kind == "reorient" and self.angle not in ANGLE_TURNS:
            raise PlanFormatError(f"a reorient needs an angle of 90, -90, 180 or -180, got {shown(self.angle)}")
        if self.kind not in ("turn", "reorient") and self.angle is not None:
            raise PlanFormatError(f"only turns and reorients have an angle, got one on a {self.kind}")
        if self.orientation is not None:
            if self.kind != "reorient":
                raise PlanFormatError(f"only reorients name an orientation, got {shown(self.orientation)} on a "
                                      f"{self.kind}")
            if not isinstance(self.orientation, str):
                raise PlanFormatError(f"a reorient's orientation must be a name such as UL, got "
                                      f"{shown(self.orientation)}")
            from rubikbot.motion.orientation import parse_orientation

            try:
                parse_orientation(self.orientation)
            except ValueError as exc:
                raise PlanFormatError(str(exc)) from None
        if self.grasp is not None:
            from rubikbot.motion.grasps import Grasp

            if not isinstance(self.grasp, str):
                raise PlanFormatError(f"action grasp must be a grasp id such as -y/r0/d2/C or null, "
                                      f"got {shown(self.grasp)}")
            try:
                Grasp.parse(self.grasp)
            except ValueError as exc:
                raise PlanFormatError(str(exc)) from None
        try:
            field_checks.number(self.duration_s, minimum=0.0, maximum=MAX_PRIMITIVE_S,
                                what="a number of seconds")
        except field_checks.FieldError as exc:
            raise PlanFormatError(f"duration_s: {exc}") from None
        if self.trajectory is not None:
            if not isinstance(self.trajectory, Trajectory):
                raise PlanFormatError(f"action trajectory must be a Trajectory, got {type(self.trajectory).__name__}")
            if self.kind not in ARM_TRAJECTORY_KINDS:
                raise PlanFormatError(f"a {self.kind} does not move the arm and carries no trajectory")
            if self.trajectory.arm != self.gripper:
                raise PlanFormatError(f"the trajectory of a {self.gripper} action moves the {self.trajectory.arm} arm")
            if abs(self.trajectory.duration_s - self.duration_s) > 1e-6 * max(1.0, self.duration_s):
                raise PlanFormatError(f"the trajectory lasts {self.trajectory.duration_s:.6f} s but the action "
                                      f"{self.duration_s:.6f} s")

    @property
    def move(self) -> Move | None:
        """The face turn this action performs (turn actions only)."""
        if self.kind != "turn":
            return None
        return Move(self.face, ANGLE_TURNS[self.angle])  # type: ignore[arg-type,index]

    def to_dict(self) -> dict[str, Any]:
        out = {"gripper": self.gripper, "kind": self.kind, "grasp": self.grasp, "face": self.face,
               "angle": self.angle, "duration_s": self.duration_s, "orientation": self.orientation}
        if self.trajectory is not None:
            out["trajectory"] = self.trajectory.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Action":
        if not isinstance(data, Mapping):
            raise PlanFormatError(f"an action must be a mapping, got {type(data).__name__}")
        _refuse_unknown(data, ACTION_KEYS, "action field")
        for key in ("gripper", "kind", "duration_s"):
            if key not in data:
                raise PlanFormatError(f"an action is missing {key!r}")
        angle = data.get("angle")
        if angle is not None and (isinstance(angle, bool) or not isinstance(angle, int)):
            raise PlanFormatError(f"action angle must be an integer number of degrees, "
                                  f"got {shown(angle)}")
        trajectory = data.get("trajectory")
        if trajectory is not None:
            trajectory = Trajectory.from_dict(trajectory)
        return cls(gripper=data["gripper"], kind=data["kind"], grasp=data.get("grasp"),
                   face=data.get("face"), angle=angle, duration_s=data["duration_s"],
                   orientation=data.get("orientation"), trajectory=trajectory)

    def __str__(self) -> str:
        bits = [self.gripper, self.kind]
        if self.grasp:
            bits.append(self.grasp)
        if self.kind == "turn":
            bits.append(f"{self.move} ({self.angle:+d} deg)")
        if self.kind == "reorient":
            bits.append(f"{self.angle:+d} deg -> {self.orientation}")
        return " ".join(bits) + f" {self.duration_s:.2f}s"


def count_motions(actions: Iterable[Action]) -> int:
    """The paper's unit: one per turn, one per reorientation, and one per grasp change (a handoff or
    a regrasp: a run of closes that do not lead straight into a turn, ended by the next turn,
    reorientation or gripper returning home)."""
    acts = [a for a in actions if a.kind != "pretouch"]
    motions = 0
    in_change = False
    for i, a in enumerate(acts):
        if a.kind in ("turn", "reorient"):
            motions += 1
            in_change = False
        elif a.kind == "transit" and a.grasp is None:
            in_change = False
        elif a.kind == "close":
            nxt = acts[i + 1] if i + 1 < len(acts) else None
            leads_to_turn = nxt is not None and nxt.kind == "turn" and nxt.gripper == a.gripper
            if not leads_to_turn and not in_change:
                motions += 1
                in_change = True
    return motions


@dataclass(frozen=True)
class Summary:
    turns: int
    motions: int
    primitive_moves: int
    estimated_time_s: float
    by_kind: Mapping[str, float]
    sensing_time_s: float

    @classmethod
    def of(cls, actions: tuple[Action, ...]) -> "Summary":
        by_kind: dict[str, float] = {}
        for a in actions:
            by_kind[a.kind] = by_kind.get(a.kind, 0.0) + a.duration_s
        by_kind = {k: round(v, 6) for k, v in by_kind.items()}
        return cls(turns=sum(a.kind == "turn" for a in actions), motions=count_motions(actions),
                   primitive_moves=sum(a.kind in ARM_MOVES for a in actions),
                   estimated_time_s=round(sum(a.duration_s for a in actions), 6),
                   by_kind=MappingProxyType(by_kind), sensing_time_s=by_kind.get("pretouch", 0.0))

    def to_dict(self) -> dict[str, Any]:
        return {"turns": self.turns, "motions": self.motions, "primitive_moves": self.primitive_moves,
                "estimated_time_s": self.estimated_time_s, "by_kind": dict(self.by_kind)}


@dataclass(frozen=True)
class Plan:
    """A motion plan: the face turns in execution order and the gripper actions that perform them."""

    planner: str
    robot: str
    turns: tuple[str, ...]
    actions: tuple[Action, ...]
    scramble: str | None = None
    facelets: str | None = None
    cube_pose: CubePose | None = None
    """The cube's pose in the URDF base frame (plans of a profile with a `kinematics` section)."""
    _summary: Summary | None = field(default=None, repr=False, compare=False)
    stats: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    """What the planner reports about its search (the joint planner: docs/joint.md); not part of
    the plan document."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "stats", dict(self.stats))      # a copy (plans are pickled to workers)
        object.__setattr__(self, "turns", tuple(str(Move.parse(str(t))) for t in self.turns))
        object.__setattr__(self, "actions", tuple(self.actions))
        performed = tuple(str(a.move) for a in self.actions if a.kind == "turn")
        if performed != self.turns:
            raise PlanFormatError(f"the turn actions perform {' '.join(performed) or 'nothing'} but the "
                                  f"plan's turns are {' '.join(self.turns) or 'empty'}")
        object.__setattr__(self, "_summary", Summary.of(self.actions))

    @property
    def summary(self) -> Summary:
        return self._summary  # type: ignore[return-value]

    # -- documents ---------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        out = {"planner": self.planner, "robot": self.robot, "scramble": self.scramble,
               "facelets": self.facelets, "turns": list(self.turns)}
        if self.cube_pose is not None:
            out["cube_pose"] = self.cube_pose.to_dict()
        out["actions"] = [a.to_dict() for a in self.actions]
        out["summary"] = self.summary.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: Any) -> "Plan":
        """The plan of a document, as strict as a robot profile: no unknown key, a `planner` that is
        a registered planner, `scramble` and `facelets` (when present) describing one cube."""
        if not isinstance(data, Mapping):
            raise PlanFormatError("a plan document must be a mapping")
        _refuse_unknown(data, DOCUMENT_KEYS, "key")
        for key in ("planner", "robot", "turns", "actions"):
            if key not in data:
                raise PlanFormatError(f"the plan document has no {key!r}")
        if not isinstance(data["turns"], list) or not isinstance(data["actions"], list):
            raise PlanFormatError("'turns' and 'actions' must be lists")
        for key in ("planner", "robot"):
            if not isinstance(data[key], str) or not data[key].strip():
                raise PlanFormatError(f"{key!r} must be a non-empty string, got {shown(data[key])}")
        from rubikbot.motion import planners

        if data["planner"] not in planners.names():
            raise PlanFormatError(f"'planner' must name the planner that made the plan, one of "
                                  f"{', '.join(planners.names())}; got {shown(data['planner'])}")
        _check_cube_fields(data)
        actions = []
        for i, a in enumerate(data["actions"]):
            try:
                actions.append(Action.from_dict(a))
            except PlanFormatError as exc:
                raise PlanFormatError(f"action {i}: {exc}") from None
        cube_pose = data.get("cube_pose")
        if cube_pose is not None:
            cube_pose = CubePose.from_dict(cube_pose)
        try:
            plan = cls(planner=str(data["planner"]), robot=str(data["robot"]), turns=tuple(data["turns"]),
                       actions=tuple(actions), scramble=data.get("scramble"), facelets=data.get("facelets"),
                       cube_pose=cube_pose)
        except ValueError as exc:  # InvalidMoveError is a ValueError too
            raise PlanFormatError(str(exc)) from None
        stored = data.get("summary")
        if stored is not None:
            fresh = plan.summary.to_dict()
            if not isinstance(stored, Mapping):
                raise PlanFormatError("'summary' must be a mapping")
            _refuse_unknown(stored, SUMMARY_KEYS, "summary key")
            for key in ("turns", "motions", "primitive_moves", "estimated_time_s"):
                if key in stored and not _same(stored[key], fresh[key]):
                    raise PlanFormatError(f"summary {key} is {shown(stored[key])} but the "
                                          f"actions give {fresh[key]}")
        return plan

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> "Plan":
        from rubikbot.files import DocumentError, parse_json

        try:
            data = parse_json(text)
        except DocumentError as exc:
            raise PlanFormatError(str(exc)) from None
        return cls.from_dict(data)

    def save(self, path: str | Path) -> Path:
        """Write the document atomically; YAML for a .yaml/.yml suffix, JSON otherwise."""
        from rubikbot.files import write_atomic

        p = Path(path)
        if p.suffix.lower() in (".yaml", ".yml"):
            import yaml

            text = yaml.safe_dump(self.to_dict(), sort_keys=False)
        else:
            text = self.to_json() + "\n"
        return write_atomic(p, text)  # a failure or Ctrl-C leaves no half-written file

    @classmethod
    def load(cls, path: str | Path) -> "Plan":
        """Read a JSON or YAML document; PlanFormatError names the file and the problem."""
        from rubikbot.files import DocumentError, UnreadableFile, parse_yaml, read_text

        p = Path(path)
        try:
            text = read_text(p)
        except UnreadableFile as exc:
            raise PlanFormatError(f"{p}: cannot read ({exc})") from None
        try:
            if p.suffix.lower() in (".yaml", ".yml"):
                try:
                    data = parse_yaml(text)
                except DocumentError as exc:
                    raise PlanFormatError(str(exc)) from None
                return cls.from_dict(data)
            return cls.from_json(text)
        except PlanFormatError as exc:
            raise PlanFormatError(f"{p}: {exc}") from None


def _check_cube_fields(data: Mapping[str, Any]) -> None:
    """The document's `scramble` and `facelets`, when present, must describe a real cube."""
    from rubikbot.cube import Cube

    cubes = {}
    for key, build in (("facelets", Cube.from_facelets), ("scramble", Cube.from_scramble)):
        value = data.get(key)
        if value is None:
            continue
        if not isinstance(value, str):
            raise PlanFormatError(f"{key!r} must be a string, got {type(value).__name__}")
        try:
            cubes[key] = build(value)
        except ValueError as exc:  # InvalidCubeError, InvalidMoveError
            raise PlanFormatError(f"{key}: {exc}") from None
    if len(cubes) == 2 and cubes["facelets"] != cubes["scramble"]:
        raise PlanFormatError("the scramble and the facelets describe different cubes (the scramble "
                              f"gives {cubes['scramble'].facelets})")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return abs(a - b) <= 1e-6 * max(1.0, abs(b))
    return a == b
