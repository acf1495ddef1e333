"""Robot profiles: YAML files loaded into frozen dataclasses.

The default profile is `rubikbot/motion/profiles/pr2.yaml`; `load_profile(path)` reads any other
(see `examples/`). A bad file raises `ProfileError` with one line naming the file, the key and what
was expected. The `error_model` and `pretouch` sections are kept as plain read-only mappings; the
sensing package (`rubikbot.sensing`) validates them itself.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from rubikbot import fields as field_checks
from rubikbot.fields import shown
from rubikbot.cube import FACES
from rubikbot.limits import MAX_PRIMITIVE_S
from rubikbot.motion.grasps import GRASPS, SPAN_NAMES, Grasp
from rubikbot.motion.orientation import DIRECTION_NAMES, parse_direction, parse_orientation

ARMS: tuple[str, str] = ("left", "right")
PROFILES_DIR = Path(__file__).parent / "profiles"
DEFAULT_PROFILE = PROFILES_DIR / "pr2.yaml"
SECTIONS: tuple[str, ...] = ("name", "description", "arms", "rules", "start", "durations", "fsm",
                             "error_model", "pretouch")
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
    """Seconds per primitive (DESIGN §5)."""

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

    return Profile(name=name.strip(), description=description.strip(), source=source, arms=tuple(arms),
                   rules=rules, start=Start(orientation, start_grasps), durations=durations,
                   fsm=MappingProxyType(fsm), error_model=sections["error_model"],
                   pretouch=sections["pretouch"])
