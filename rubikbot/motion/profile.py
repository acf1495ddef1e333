"""Robot profiles: YAML files loaded into frozen dataclasses.

The default profile is `rubikbot/motion/profiles/pr2.yaml`; `load_profile(path)` reads any other
(see `examples/`). A bad file raises `ProfileError` with one line naming the file, the key and what
was expected. The `error_model` and `pretouch` sections are kept as plain read-only mappings; the
sensing package (`rubikbot.sensing`) validates them itself.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from rubikbot import fields as field_checks
from rubikbot.fields import is_finite, shown
from rubikbot.cube import FACES
from rubikbot.limits import MAX_PRIMITIVE_S
from rubikbot.motion.grasps import GRASPS, SPAN_NAMES, Grasp
from rubikbot.motion.orientation import DIRECTION_NAMES, parse_direction, parse_orientation

ARMS: tuple[str, str] = ("left", "right")
PROFILES_DIR = Path(__file__).parent / "profiles"
DEFAULT_PROFILE = PROFILES_DIR / "pr2.yaml"
SECTIONS: tuple[str, ...] = ("name", "description", "arms", "rules", "start", "durations", "fsm",
                             "error_model", "pretouch", "kinematics")
"""The top-level keys of a profile; any other key is refused (it would be a misspelling)."""



class ProfileError(ValueError):
    """A robot profile that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Arm:
    name: str
    headings: tuple[int, ...]
    """World directions (indices into `orientation.DIRECTIONS`) this arm's gripper may point along."""

    def reaches(self, grasp: Grasp) -> bool:
        return grasp.heading in self.headings


@dataclass(frozen=True)
class Rules:
    sole_hold_depths: tuple[int, ...]
    turner_depth: int
    turner_span: str
    turn_angles: tuple[int, ...]
    reorient_angles: tuple[int, ...]
    reorient_spans: tuple[str, ...]


@dataclass(frozen=True)
class Durations:
    """Seconds per primitive (docs/motion.md, "Calibration against the paper")."""

    transit_s: float
    reposition_s: float
    approach_s: float
    retreat_s: float
    close_s: float
    open_s: float
    roll_90_s: float
    roll_180_s: float
    pretouch_s: float

    def roll(self, degrees: int) -> float:
        return self.roll_180_s if abs(degrees) == 180 else self.roll_90_s


@dataclass(frozen=True)
class Start:
    orientation: int
    grasps: tuple[int | None, int | None]
    """Grasp index closed by the left and the right gripper (None: at home)."""


@dataclass(frozen=True)
class FsmArm:
    faces: str
    grasps: tuple[int, ...]


@dataclass(frozen=True)
class Pose:
    """A rigid pose: position in metres and a unit quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Gripper:
    """The jaw joints of a gripper and their positions when open and when closed on the cube."""

    joints: tuple[str, ...]
    open: float
    closed: float


@dataclass(frozen=True)
class KinematicArm:
    """One arm of the kinematic model (see docs/kinematics.md)."""

    name: str
    joints: tuple[str, ...]
    """The arm's joints from shoulder to wrist, the ones IK and the planner move."""
    tool_link: str
    approach_axis: int
    """Direction index (`orientation.DIRECTIONS`) of the tool link's axis along which the gripper points."""
    pinch_axis: int
    """Direction index of the tool link's axis along which the jaws close."""
    tool_offset: tuple[float, float, float]
    """From the tool link's origin to the point midway between the pad centres, in the tool frame (m)."""
    home: tuple[float, ...]
    """The arm's configuration at home (same order as `joints`)."""
    gripper: Gripper
    contact_links: tuple[str, ...]
    """Links that may touch the cube while the gripper is closed on it (the pads)."""
    urdf: Path | None = None
    """A separate robot body for this arm (e.g. one of two Panda arms); None: the arm is in the main URDF."""
    base: Pose | None = None
    """Where that separate body stands in the world frame."""


@dataclass(frozen=True)
class HeadCamera:
    """The head camera the simulator inspects the cube with: its optical-frame link (z forward, y down)
    and the pan and tilt joints that point it at the cube."""

    link: str
    pan_joint: str
    tilt_joint: str


@dataclass(frozen=True)
class Kinematics:
    """The robot's kinematic model: the `kinematics` section of a profile (docs/kinematics.md)."""

    urdf: Path | None
    """The main robot body (None when every arm brings its own URDF)."""
    srdf: Path | None
    """An SRDF whose `disable_collisions` pairs are never checked (None: only adjacent links and
    pairs touching at home are skipped)."""
    base: Pose
    """The main body's pose in the world frame (+x forward, +y left, +z up)."""
    fixed_joints: Mapping[str, float]
    """Joints held at a fixed position (e.g. the PR2's torso height)."""
    cube: Pose
    """The cube's working pose (centre) in the world frame; its faces are aligned with the world axes."""
    cube_edge_m: float
    arms: tuple[KinematicArm, KinematicArm]
    speed_scale: float
    """Fraction (0, 1] of the URDF's joint velocity limits that trajectories use."""
    acceleration_rad_s2: float
    """Joint acceleration used for the trapezoidal velocity profile (URDFs carry none)."""
    pregrasp_m: float
    """Distance of the pre-grasp pose from the contact pose, back along the heading."""
    clearance_m: float
    """Minimum distance between bodies that counts as free (a safety margin)."""
    camera: HeadCamera | None = None
    """The head camera (pybullet backend's inspection); None: a fixed camera in front of the cube."""

    def arm(self, name: str) -> KinematicArm:
        return self.arms[ARMS.index(name)]

    def definition(self) -> str:
        """Canonical text of everything that shapes the validated table. Files are named by their
        file name only (the cache key adds a hash of their contents), so that the key does not
        depend on where the package is installed."""
        def plain(v: Any) -> Any:
            if isinstance(v, Path):
                return v.name
            if isinstance(v, Mapping):
                return {str(k): plain(x) for k, x in sorted(v.items())}
            if isinstance(v, tuple):
                return [plain(x) for x in v]
            if hasattr(v, "__dataclass_fields__"):
                return {f.name: plain(getattr(v, f.name)) for f in fields(v)}
            return v
        return json.dumps(plain(self), sort_keys=True)


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    source: str
    arms: tuple[Arm, Arm]
    rules: Rules
    start: Start
    durations: Durations
    fsm: Mapping[str, FsmArm]
    error_model: Mapping[str, Any]
    pretouch: Mapping[str, Any]
    kinematics: Kinematics | None = None
    """The robot's kinematic model, when the profile has one (then the table can be validated)."""

    def arm(self, name: str) -> Arm:
        return self.arms[ARMS.index(name)]

    def definition(self) -> str:
        """Canonical text of everything that shapes the transition table (for the cache key)."""
        parts = {
            "arms": [a.headings for a in self.arms],
            "rules": [getattr(self.rules, f.name) for f in fields(Rules)],
            "durations": [getattr(self.durations, f.name) for f in fields(Durations)],
        }
        return json.dumps(parts, sort_keys=True)


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return MappingProxyType({str(k): _plain(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return tuple(_plain(v) for v in obj)
    return obj


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, expected: str) -> ProfileError:
        return ProfileError(f"{self.source}: {key}: expected {expected}")

    def known(self, data: Mapping, path: str, keys) -> None:
        """Refuse a key the profile format does not have (a misspelt key would silently be ignored)."""
        unknown = [str(k) for k in data if str(k) not in keys]
        if unknown:
            raise ProfileError(f"{self.source}: {path}{field_checks.clip(unknown[0])}: unknown key "
                               f"(known: {', '.join(keys)})")

    def section(self, data: Mapping, key: str, path: str = "", required: bool = True) -> Mapping:
        full = f"{path}{key}"
        if key not in data:
            if required:
                raise self.fail(full, "a mapping (the key is missing)")
            return {}
        value = data[key]
        if value is None:
            value = {}
        if not isinstance(value, Mapping):
            raise self.fail(full, f"a mapping, got {type(value).__name__}")
        return value

    def number(self, data: Mapping, key: str, path: str, *, minimum: float = 0.0, maximum: float,
               strict: bool = True, what: str = "a number") -> float:
        """A finite number in its stated range (`strict`: above `minimum`); ProfileError naming the
        key otherwise (a missing key shows as None)."""
        try:
            return field_checks.number(data.get(key), minimum=minimum, maximum=maximum, strict=strict,
                                       what=what)
        except field_checks.FieldError as exc:
            raise ProfileError(f"{self.source}: {path}{key}: {exc}") from None

    def int_list(self, data: Mapping, key: str, path: str, allowed: tuple[int, ...]) -> tuple[int, ...]:
        value = data.get(key)
        if not isinstance(value, list) or not value or any(
                isinstance(v, bool) or not isinstance(v, int) or v not in allowed for v in value):
            raise self.fail(f"{path}{key}", f"a non-empty list of values from {list(allowed)}, "
                            f"got {shown(value)}")
        return tuple(dict.fromkeys(value))

    def grasp(self, value: Any, key: str, allow_away: bool = False) -> int | None:
        if allow_away and value in (None, "away", "home"):
            return None
        if not isinstance(value, str):
            raise self.fail(key, "a grasp id such as -y/r0/d2/C" + (" or away" if allow_away else "")
                            + f", got {shown(value)}")
        try:
            return Grasp.parse(value).index
        except ValueError as exc:
            raise ProfileError(f"{self.source}: {key}: {exc}") from None


def load_profile(path: str | Path | None = None) -> Profile:
    """Load a profile (default: the PR2). Raises ProfileError (a ValueError) for a bad file."""
    from rubikbot.files import DocumentError, UnreadableFile, parse_yaml, read_text

    file = Path(path) if path is not None else DEFAULT_PROFILE
    source = str(file)
    try:
        text = read_text(file)
    except UnreadableFile as exc:
        raise ProfileError(f"{source}: cannot read the robot profile ({exc})") from None
    try:
        data = parse_yaml(text)
    except DocumentError as exc:
        raise ProfileError(f"{source}: {exc}") from None
    return profile_from_dict(data, source)


def profile_from_dict(data: Any, source: str = "<profile>") -> Profile:
    """Build a Profile from an already parsed mapping (`source` names it in error messages)."""
    r = _Reader(source)
    if not isinstance(data, Mapping):
        raise r.fail("(top level)", "a mapping of profile sections")
    r.known(data, "", SECTIONS)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise r.fail("name", "a non-empty string")
    description = data.get("description") or ""
    if not isinstance(description, str):
        raise r.fail("description", "a string")

    arms_data = r.section(data, "arms")
    if sorted(map(str, arms_data)) != sorted(ARMS):
        raise r.fail("arms", f"exactly the arms left and right, got {sorted(map(str, arms_data))}")
    arms = []
    for arm_name in ARMS:
        arm_data = r.section(arms_data, arm_name, "arms.")
        r.known(arm_data, f"arms.{arm_name}.", ("headings",))
        headings = arm_data.get("headings")
        key = f"arms.{arm_name}.headings"
        if not isinstance(headings, list) or not headings:
            raise r.fail(key, f"a non-empty list of headings from {', '.join(DIRECTION_NAMES)}")
        try:
            idx = tuple(dict.fromkeys(parse_direction(str(h)) for h in headings))
        except ValueError as exc:
            raise ProfileError(f"{source}: {key}: {exc}") from None
        arms.append(Arm(arm_name, tuple(sorted(idx))))

    rd = r.section(data, "rules")
    r.known(rd, "rules.", ("sole_hold_depths", "turner", "turn_angles", "reorient_angles", "reorient_spans"))
    turner = r.section(rd, "turner", "rules.")
    r.known(turner, "rules.turner.", ("depth", "span"))
    if turner.get("depth") not in (1, 2) or isinstance(turner.get("depth"), bool):
        raise r.fail("rules.turner.depth", f"1 or 2, got {shown(turner.get('depth'))}")
    if turner.get("span") not in SPAN_NAMES:
        raise r.fail("rules.turner.span", f"one of {', '.join(SPAN_NAMES)}, "
                     f"got {shown(turner.get('span'))}")
    angles = (90, -90, 180, -180)
    spans = rd.get("reorient_spans", ["C"])
    if not isinstance(spans, list) or any(s not in SPAN_NAMES for s in spans):
        raise r.fail("rules.reorient_spans", f"a list of spans from {', '.join(SPAN_NAMES)}, "
                     f"got {shown(spans)}")
    reorient_angles: tuple[int, ...] = ()
    if rd.get("reorient_angles") not in (None, []):
        reorient_angles = r.int_list(rd, "reorient_angles", "rules.", angles)
    rules = Rules(sole_hold_depths=r.int_list(rd, "sole_hold_depths", "rules.", (1, 2)),
                  turner_depth=int(turner["depth"]), turner_span=str(turner["span"]),
                  turn_angles=r.int_list(rd, "turn_angles", "rules.", angles),
                  reorient_angles=reorient_angles, reorient_spans=tuple(spans))

    dd = r.section(data, "durations")
    unknown = sorted(set(map(str, dd)) - {f.name for f in fields(Durations)})
    if unknown:
        raise r.fail(f"durations.{field_checks.clip(unknown[0])}", f"one of the known primitives "
                     f"({', '.join(f.name for f in fields(Durations))})")
    durations = Durations(**{f.name: r.number(dd, f.name, "durations.", maximum=MAX_PRIMITIVE_S,
                                              what="a number of seconds")
                             for f in fields(Durations)})

    sd = r.section(data, "start")
    r.known(sd, "start.", ("orientation", *ARMS))
    try:
        orientation = parse_orientation(str(sd.get("orientation", "UF")))
    except ValueError as exc:
        raise ProfileError(f"{source}: start.orientation: {exc}") from None
    start_grasps = tuple(r.grasp(sd.get(a, "away"), f"start.{a}", allow_away=True) for a in ARMS)
    if all(g is None for g in start_grasps):
        raise r.fail("start", "at least one gripper holding the cube")
    for arm, g in zip(arms, start_grasps):
        if g is not None and not arm.reaches(GRASPS[g]):
            raise r.fail(f"start.{arm.name}", f"a grasp whose heading the {arm.name} arm reaches "
                         f"({', '.join(DIRECTION_NAMES[h] for h in arm.headings)})")

    fsm = {}
    fd = r.section(data, "fsm", required=False)
    if fd:
        r.known(fd, "fsm.", ARMS)
        seen = ""
        for arm in ARMS:
            ad = r.section(fd, arm, "fsm.")
            r.known(ad, f"fsm.{arm}.", ("faces", "grasps"))
            faces = ad.get("faces", "")
            if (not isinstance(faces, str) or not faces or any(f not in FACES for f in faces)
                    or len(set(faces)) != len(faces)):
                raise r.fail(f"fsm.{arm}.faces", f"distinct cube faces from {FACES}, "
                             f"got {shown(faces)}")
            gl = ad.get("grasps")
            if not isinstance(gl, list) or not gl or len(gl) > len(GRASPS):
                raise r.fail(f"fsm.{arm}.grasps", f"a list of 1 to {len(GRASPS)} grasp ids")
            ids = tuple(r.grasp(g, f"fsm.{arm}.grasps") for g in gl)
            fsm[arm] = FsmArm(faces, ids)  # type: ignore[arg-type]
            seen += faces
        if sorted(seen) != sorted(FACES):
            raise r.fail("fsm", f"the two arms' faces together covering {FACES} once each, got {seen!r}")

    sections = {}
    for key in ("error_model", "pretouch"):
        value = data.get(key) or {}
        if not isinstance(value, Mapping):
            raise r.fail(key, f"a mapping, got {type(value).__name__}")
        sections[key] = _plain(value)

    kinematics = None
    if data.get("kinematics") is not None:
        kinematics = _kinematics(r, r.section(data, "kinematics"))
    return Profile(name=name.strip(), description=description.strip(), source=source, arms=tuple(arms),
                   rules=rules, start=Start(orientation, start_grasps), durations=durations,
                   fsm=MappingProxyType(fsm), error_model=sections["error_model"],
                   pretouch=sections["pretouch"], kinematics=kinematics)


# -- the kinematics section ---------------------------------------------------------------------------

KINEMATICS_KEYS = ("urdf", "srdf", "base", "fixed_joints", "cube", "speed_scale", "acceleration_rad_s2",
                   "pregrasp_m", "clearance_m", "arms", "camera")
KINEMATIC_ARM_KEYS = ("urdf", "base", "joints", "tool_link", "tool_axes", "tool_offset_m", "home", "gripper",
                      "contact_links")
URDF_PREFIXES = ("rubikbot:", "pybullet_data:")
"""`rubikbot:PATH` is a file shipped inside the package, `pybullet_data:PATH` one of pybullet's data
files; any other path is relative to the profile's folder."""


def resolve_urdf(spec: str, profile_source: str) -> Path:
    """The file a profile's `urdf` value names (see `URDF_PREFIXES`)."""
    if spec.startswith("rubikbot:"):
        return Path(__file__).resolve().parent.parent / spec[len("rubikbot:"):]
    if spec.startswith("pybullet_data:"):
        import pybullet_data

        return Path(pybullet_data.getDataPath()) / spec[len("pybullet_data:"):]
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = Path(profile_source).resolve().parent / path
    return path


def _finite(r: _Reader, value: Any, key: str, what: str = "a finite number") -> float:
    if not is_finite(value):
        raise r.fail(key, f"{what}, got {shown(value)}")
    return float(value)


def _vector(r: _Reader, value: Any, key: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise r.fail(key, f"a list of {n} finite numbers, got {value!r}")
    return tuple(_finite(r, v, key, f"a list of {n} finite numbers") for v in value)


def _pose(r: _Reader, value: Any, key: str) -> Pose:
    if not isinstance(value, Mapping):
        raise r.fail(key, f"a mapping with position and quaternion, got {value!r}")
    r.known(value, f"{key}.", ("position", "quaternion"))
    position = _vector(r, value.get("position"), f"{key}.position", 3)
    quaternion = _vector(r, value.get("quaternion", [0, 0, 0, 1]), f"{key}.quaternion", 4)
    norm = math.sqrt(sum(q * q for q in quaternion))
    if norm < 1e-9:
        raise r.fail(f"{key}.quaternion", "a non-zero quaternion (x, y, z, w)")
    return Pose(position, tuple(q / norm for q in quaternion))  # type: ignore[arg-type]


def _name(r: _Reader, value: Any, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise r.fail(key, f"a joint or link name, got {value!r}")
    return value.strip()


def _names(r: _Reader, value: Any, key: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise r.fail(key, f"a non-empty list of names, got {value!r}")
    names = tuple(_name(r, v, key) for v in value)
    if len(set(names)) != len(names):
        raise r.fail(key, f"distinct names, got {list(names)}")
    return names


def _urdf(r: _Reader, value: Any, key: str, what: str = "URDF") -> Path:
    if not isinstance(value, str) or not value.strip():
        raise r.fail(key, f"a {what} file (a path, or {' / '.join(p + 'PATH' for p in URDF_PREFIXES)}), got {value!r}")
    path = resolve_urdf(value.strip(), r.source)
    if not path.is_file():
        raise r.fail(key, f"an existing {what} file, but {path} does not exist")
    return path


def _kinematics(r: _Reader, kd: Mapping) -> Kinematics:
    r.known(kd, "kinematics.", KINEMATICS_KEYS)
    k = "kinematics."
    urdf = _urdf(r, kd["urdf"], f"{k}urdf") if kd.get("urdf") is not None else None
    srdf = None
    if kd.get("srdf") is not None:
        srdf = _urdf(r, kd["srdf"], f"{k}srdf", "SRDF")
    base = _pose(r, kd.get("base", {"position": [0, 0, 0]}), f"{k}base")
    fixed = kd.get("fixed_joints") or {}
    if not isinstance(fixed, Mapping):
        raise r.fail(f"{k}fixed_joints", f"a mapping of joint name to position, got {fixed!r}")
    fixed_joints = {_name(r, j, f"{k}fixed_joints"): _finite(r, v, f"{k}fixed_joints.{j}") for j, v in fixed.items()}
    cd = kd.get("cube")
    if not isinstance(cd, Mapping):
        raise r.fail(f"{k}cube", f"a mapping with position and edge_m, got {cd!r}")
    r.known(cd, f"{k}cube.", ("position", "quaternion", "edge_m"))
    cube = _pose(r, {key: v for key, v in cd.items() if key != "edge_m"}, f"{k}cube")
    if max(abs(q) for q in cube.quaternion[:3]) > 1e-6:
        raise r.fail(f"{k}cube.quaternion", "the identity [0, 0, 0, 1]: the cube's faces are aligned with the "
                     "world axes (turn the robot's base instead)")
    edge = _finite(r, cd.get("edge_m"), f"{k}cube.edge_m", "a positive cube edge in metres")
    if not 0.01 <= edge <= 0.2:
        raise r.fail(f"{k}cube.edge_m", f"a cube edge between 0.01 and 0.2 m, got {edge!r}")

    def positive(key: str, upper: float | None = None) -> float:
        value = _finite(r, kd.get(key), f"{k}{key}", "a positive finite number")
        if value <= 0 or (upper is not None and value > upper):
            bound = f" at most {upper}" if upper is not None else ""
            raise r.fail(f"{k}{key}", f"a positive number{bound}, got {kd.get(key)!r}")
        return value

    speed_scale = positive("speed_scale", 1.0)
    acceleration = positive("acceleration_rad_s2")
    pregrasp = positive("pregrasp_m", 0.5)
    clearance = _finite(r, kd.get("clearance_m", 0.0), f"{k}clearance_m")
    if not 0.0 <= clearance <= 0.05:
        raise r.fail(f"{k}clearance_m", f"a distance between 0 and 0.05 m, got {clearance!r}")

    ad = r.section(kd, "arms", k)
    if sorted(map(str, ad)) != sorted(ARMS):
        raise r.fail(f"{k}arms", f"exactly the arms left and right, got {sorted(map(str, ad))}")
    arms = []
    for arm_name in ARMS:
        a = f"{k}arms.{arm_name}."
        am = r.section(ad, arm_name, f"{k}arms.")
        r.known(am, a, KINEMATIC_ARM_KEYS)
        arm_urdf = _urdf(r, am["urdf"], f"{a}urdf") if am.get("urdf") is not None else None
        if arm_urdf is None and urdf is None:
            raise r.fail(f"{a}urdf", "a URDF for this arm (the section has no kinematics.urdf)")
        arm_base = _pose(r, am["base"], f"{a}base") if am.get("base") is not None else None
        if arm_base is not None and arm_urdf is None:
            raise r.fail(f"{a}base", "no base: an arm of the main URDF stands on kinematics.base")
        joints = _names(r, am.get("joints"), f"{a}joints")
        home = _vector(r, am.get("home"), f"{a}home", len(joints))
        axes = am.get("tool_axes") or {}
        if not isinstance(axes, Mapping):
            raise r.fail(f"{a}tool_axes", f"a mapping with approach and pinch, got {axes!r}")
        r.known(axes, f"{a}tool_axes.", ("approach", "pinch"))
        try:
            approach = parse_direction(str(axes.get("approach", "+x")))
            pinch = parse_direction(str(axes.get("pinch", "+y")))
        except ValueError as exc:
            raise ProfileError(f"{r.source}: {a}tool_axes: {exc}") from None
        if approach // 2 == pinch // 2:
            raise r.fail(f"{a}tool_axes", "approach and pinch axes that are perpendicular")
        gd = am.get("gripper")
        if not isinstance(gd, Mapping):
            raise r.fail(f"{a}gripper", f"a mapping with joints, open and closed, got {gd!r}")
        r.known(gd, f"{a}gripper.", ("joints", "open", "closed"))
        gripper = Gripper(_names(r, gd.get("joints"), f"{a}gripper.joints"),
                          _finite(r, gd.get("open"), f"{a}gripper.open"),
                          _finite(r, gd.get("closed"), f"{a}gripper.closed"))
        arms.append(KinematicArm(
            name=arm_name, joints=joints, tool_link=_name(r, am.get("tool_link"), f"{a}tool_link"),
            approach_axis=approach, pinch_axis=pinch,
            tool_offset=_vector(r, am.get("tool_offset_m", [0, 0, 0]), f"{a}tool_offset_m", 3),  # type: ignore[arg-type]
            home=home, gripper=gripper, contact_links=_names(r, am.get("contact_links"), f"{a}contact_links"),
            urdf=arm_urdf, base=arm_base))
    camera = None
    if kd.get("camera") is not None:
        cam = r.section(kd, "camera", k)
        r.known(cam, f"{k}camera.", ("link", "pan_joint", "tilt_joint"))
        camera = HeadCamera(*(_name(r, cam.get(key), f"{k}camera.{key}") for key in ("link", "pan_joint", "tilt_joint")))
    return Kinematics(urdf=urdf, srdf=srdf, base=base, fixed_joints=MappingProxyType(fixed_joints), cube=cube,
                      cube_edge_m=edge, arms=tuple(arms), speed_scale=speed_scale,  # type: ignore[arg-type]
                      acceleration_rad_s2=acceleration, pregrasp_m=pregrasp, clearance_m=clearance,
                      camera=camera)
