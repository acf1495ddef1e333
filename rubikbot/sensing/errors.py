"""The error model of the robot profile: how far each motion lands from where it was commanded, how the
cube slips in the holder and the holder's arm gives, and how much error a grasp or a turn tolerates before it fails.

Units are millimetres and degrees in the profile (radians inside the code for small rotations). All
sampling goes through a `numpy.random.Generator`, so a run is reproducible from its seed.

Physics in one paragraph (the parameters and their justification are in docs/sensing.md): a transit of
an arm (home -> pre-grasp, or re-positioning near the cube) lands with a Gaussian position error; the
short approach from pre-grasp to grasp adds a smaller one. Every disturbance of the holder (a turn, a
handoff, a regrasp, a reorientation) lets its compliant arm give a little and the cube slip a little in
its pads, so the cube's true pose drifts from the believed pose as a random walk. A pad lands on its layer only if its
depth error stays inside the layer's margin; a layer turns only if the layers crossing it are aligned
within the corner-cutting tolerance. Outside those margins the failure is catastrophic and named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from rubikbot import fields as field_checks

# The named catastrophic failures.
MISSED_LAYER = "missed layer"
JAMMED_TURN = "jammed turn"
DROPPED_CUBE = "dropped cube"
FAILURE_CAUSES = (MISSED_LAYER, JAMMED_TURN, DROPPED_CUBE)

MAX_MM = 1000.0
"""Bound of every length (mm) and sigma in the error model and the pre-touch geometry unless a
tighter one is stated: a cube-solving robot works within a metre."""

# Events that disturb the holder's grip, each with its own slip parameters.
SLIP_EVENTS = ("turn", "handoff", "regrasp", "reorient")


class SensingConfigError(ValueError):
    """A bad `error_model:` or `pretouch:` section; the message names the file and the key."""


# ---------------------------------------------------------------------------------------------------
# Validation helpers shared with pretouch.py


class _Section:
    """Reads typed values out of one mapping of the profile, with errors that name file and key."""

    def __init__(self, mapping: Any, path: str, source: str) -> None:
        if mapping is None:
            mapping = {}
        if not isinstance(mapping, Mapping):
            raise SensingConfigError(f"{source}: {path}: expected a mapping, got {type(mapping).__name__}")
        self.mapping = mapping
        self.path = path
        self.source = source
        self.used: set[str] = set()

    def where(self, key: str) -> str:
        return f"{self.source}: {self.path}.{key}"

    def fail(self, key: str, expected: str, value: Any) -> None:
        raise SensingConfigError(f"{self.where(key)}: expected {expected}, got {field_checks.shown(value)}")

    def get(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.mapping:
            if default is ...:
                raise SensingConfigError(f"{self.where(key)}: missing (required)")
            return default
        return self.mapping[key]

    def number(self, key: str, default: Any = ..., *, minimum: float = 0.0, strict: bool = False,
               maximum: float = MAX_MM) -> float:
        """A finite number in [minimum, maximum] (`strict`: above `minimum`)."""
        try:
            return field_checks.number(self.get(key, default), minimum=minimum, maximum=maximum,
                                       strict=strict)
        except field_checks.FieldError as exc:
            raise SensingConfigError(f"{self.where(key)}: {exc}") from None

    def integer(self, key: str, default: Any = ..., *, minimum: int = 0, maximum: int) -> int:
        """An integer in [minimum, maximum]: every count has an upper bound."""
        try:
            return field_checks.integer(self.get(key, default), minimum=minimum, maximum=maximum)
        except field_checks.FieldError as exc:
            raise SensingConfigError(f"{self.where(key)}: {exc}") from None

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, "true or false", value)
        return value

    def vector(self, key: str, default: Any = ..., *, size: int = 3, nonnegative: bool = False,
               bound: float = MAX_MM) -> tuple:
        """A list of `size` finite numbers within [-bound, bound] ([0, bound] if `nonnegative`); a
        single number is accepted and repeated."""
        value = self.get(key, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * size
        low = 0.0 if nonnegative else -bound
        ok = isinstance(value, (list, tuple)) and len(value) == size
        if ok:
            try:
                return tuple(field_checks.number(v, minimum=low, maximum=bound) for v in value)
            except field_checks.FieldError:
                pass
        sign = "non-negative " if nonnegative else ""
        self.fail(key, f"a {sign}number or a list of {size} {sign}numbers, each within [{low:g}, {bound:g}]",
                  value)

    def sub(self, key: str, default: Any = ...) -> "_Section":
        value = self.get(key, default)
        return _Section(value, f"{self.path}.{key}", self.source)

    def finish(self) -> None:
        """Unknown keys are errors (a typo must not silently fall back to a default)."""
        unknown = sorted(set(map(str, self.mapping)) - self.used)
        if unknown:
            known = ", ".join(sorted(self.used))
            raise SensingConfigError(f"{self.source}: {self.path}: unknown key "
                                     f"{field_checks.shown(unknown[0])} (known: {known})")


# ---------------------------------------------------------------------------------------------------
# Parameters


@dataclass(frozen=True)
class Slip:
    """Standard deviations of one disturbance, per axis of the holder's frame (h, p, t)."""

    position_mm: tuple[float, float, float]
    rotation_deg: tuple[float, float, float]


@dataclass(frozen=True)
class Tolerances:
    layer_mm: float
    """|depth error| of a depth-1 pad that still lands on its layer only: (cubie - pad) / 2."""
    hold_mm: float
    """How much shallower than intended a depth-2 holding grasp may land before the cube drops."""
    turn_deg: float
    """Misalignment of a crossing layer that a turn can still pass (corner cutting)."""


@dataclass(frozen=True)
class Sensor:
    range_mm: tuple[float, float]
    """Readings outside [near, far] give no return (NaN)."""
    noise_mm: float
    """Standard deviation of a reading."""


@dataclass(frozen=True)
class ErrorModel:
    cubie_mm: float
    pad_mm: float
    initial_position_mm: float
    initial_rotation_deg: float
    transit_mm: float
    approach_mm: float
    roll_deg: float
    slip: Mapping[str, Slip]
    """Slip of the cube in the holder's pads per event (moves the cube relative to the holder)."""
    drift: Mapping[str, Slip]
    """Compliant give of the holder's arm per event (moves holder and cube together in the world)."""
    tolerance: Tolerances
    sensor: Sensor
    source: str = field(default="<profile>", compare=False)

    @property
    def cube_mm(self) -> float:
        return 3.0 * self.cubie_mm

    def scaled(self, factor: float) -> "ErrorModel":
        """This model with every standard deviation of the robot's motion multiplied by `factor`:
        the initial pose, the actuation (transit, approach, roll), the pads' slip and the arm's drift.
        The geometry, the tolerances and the sensor are properties of the cube and the sensor, not
        of the actuation, and stay as they are. `scaled(1.0)` is this model; `scaled(0.0)` moves
        exactly as commanded."""
        if not field_checks.is_finite(factor) or factor < 0:
            raise ValueError(f"error scale must be a finite number >= 0, got {factor!r}")
        if factor == 1.0:
            return self
        f = float(factor)

        def scale(events: Mapping[str, Slip]) -> dict[str, Slip]:
            return {name: Slip(position_mm=tuple(v * f for v in s.position_mm),
                               rotation_deg=tuple(v * f for v in s.rotation_deg))
                    for name, s in events.items()}

        return replace(self, initial_position_mm=self.initial_position_mm * f,
                       initial_rotation_deg=self.initial_rotation_deg * f, transit_mm=self.transit_mm * f,
                       approach_mm=self.approach_mm * f, roll_deg=self.roll_deg * f,
                       slip=scale(self.slip), drift=scale(self.drift))

    # -- sampling ------------------------------------------------------------------------------------

    def sample_initial(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """True minus believed pose of the cube right after pick-up: (translation mm, rotation rad)."""
        trans = rng.normal(0.0, self.initial_position_mm, 3)
        rot = rng.normal(0.0, math.radians(self.initial_rotation_deg), 3)
        return trans, rot

    def sample_transit(self, rng: np.random.Generator) -> np.ndarray:
        """Position error of a gripper after a transit or re-position (world frame, mm)."""
        return rng.normal(0.0, self.transit_mm, 3)

    def sample_approach(self, rng: np.random.Generator) -> np.ndarray:
        """Extra position error of the short approach from pre-grasp to grasp (mm)."""
        return rng.normal(0.0, self.approach_mm, 3)

    def sample_roll(self, rng: np.random.Generator) -> float:
        """Wrist roll error of a turn or reorientation (rad)."""
        return float(rng.normal(0.0, math.radians(self.roll_deg)))

    def sample_slip(self, event: str, rng: np.random.Generator, which: str = "slip"
                    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of the pads' slip (which="slip") or the arm's drift (which="drift") in the
        holder's frame (h, p, t): (translation mm, rotation rad)."""
        table = self.slip if which == "slip" else self.drift
        try:
            slip = table[event]
        except KeyError:
            raise ValueError(f"unknown slip event {event!r} (known: {', '.join(SLIP_EVENTS)})") from None
        trans = rng.normal(0.0, 1.0, 3) * np.asarray(slip.position_mm)
        rot = rng.normal(0.0, 1.0, 3) * np.radians(slip.rotation_deg)
        return trans, rot

    def sample_readings(self, distances: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy sensor readings from true beam distances (NaN = no surface on the beam).

        Readings outside the sensor's range give NaN, as a real time-of-flight sensor gives no return.
        """
        return apply_sensor(self.sensor, distances, rng)

    # -- tolerances ----------------------------------------------------------------------------------

    def grasp_failure(self, depth: int, depth_error_mm: float) -> str | None:
        """The failure a close causes, given its depth error (positive = deeper than intended).

        A depth-1 (turning) grasp that lands too deep also grips the neighbouring layer, so its turn
        jams; too shallow, it pinches only the rim of the layer and misses it. A depth-2 (holding)
        grasp that lands too shallow cannot carry the cube: when the other hand lets go it drops.
        Landing deeper than intended is harmless for a holding grasp (the palm stops it).
        """
        if depth == 1:
            if depth_error_mm > self.tolerance.layer_mm:
                return JAMMED_TURN
            if depth_error_mm < -self.tolerance.layer_mm:
                return MISSED_LAYER
            return None
        if depth_error_mm < -self.tolerance.hold_mm:
            return DROPPED_CUBE
        return None

    def turn_blocked(self, crossing_misalignment_rad: float) -> bool:
        return abs(math.degrees(crossing_misalignment_rad)) > self.tolerance.turn_deg


def apply_sensor(sensor: Sensor, distances: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise on every return, then the range gate (NaN outside [near, far])."""
    d = np.asarray(distances, dtype=float)
    noisy = d + rng.normal(0.0, sensor.noise_mm, d.shape)
    near, far = sensor.range_mm
    with np.errstate(invalid="ignore"):
        return np.where((noisy >= near) & (noisy <= far), noisy, np.nan)


def parse_sensor(section: _Section) -> Sensor:
    rng_mm = section.vector("range_mm", size=2, nonnegative=True)
    if not rng_mm[0] < rng_mm[1]:
        section.fail("range_mm", "[near, far] with near < far", list(rng_mm))
    noise = section.number("noise_mm", minimum=0.0)
    section.finish()
    return Sensor(range_mm=rng_mm, noise_mm=noise)


def parse_error_model(mapping: Any, source: str = "<profile>") -> ErrorModel:
    """Build an ErrorModel from the profile's `error_model:` section (a plain mapping).

    Raises SensingConfigError with the file, the key and what was expected.
    """
    if mapping is None:
        raise SensingConfigError(f"{source}: error_model: missing (required to sample errors)")
    top = _Section(mapping, "error_model", source)
    cubie = top.number("cubie_mm", strict=True)
    pad = top.number("pad_mm", strict=True)
    if pad >= cubie:
        top.fail("pad_mm", f"a pad smaller than a cubie ({cubie:g} mm)", pad)

    initial = top.sub("initial")
    init_pos = initial.number("position_mm")
    init_rot = initial.number("rotation_deg", maximum=10.0)
    initial.finish()

    act = top.sub("actuation")
    transit = act.number("transit_mm")
    approach = act.number("approach_mm")
    roll = act.number("roll_deg", maximum=10.0)
    act.finish()

    def events(key: str) -> dict[str, Slip]:
        section = top.sub(key)
        out: dict[str, Slip] = {}
        for event in SLIP_EVENTS:
            ev = section.sub(event)
            out[event] = Slip(position_mm=ev.vector("position_mm", nonnegative=True),
                              rotation_deg=ev.vector("rotation_deg", nonnegative=True, bound=45.0))
            ev.finish()
        section.finish()
        return out

    slips = events("slip")
    drifts = events("drift")

    tol = top.sub("tolerance")
    layer = tol.number("layer_mm", strict=True, maximum=cubie / 2)
    hold = tol.number("hold_mm", strict=True, maximum=cubie)
    turn = tol.number("turn_deg", strict=True, maximum=45.0)
    tol.finish()

    sensor = parse_sensor(top.sub("sensor"))
    top.finish()
    return ErrorModel(cubie_mm=cubie, pad_mm=pad, initial_position_mm=init_pos,
                      initial_rotation_deg=init_rot, transit_mm=transit, approach_mm=approach,
                      roll_deg=roll, slip=slips, drift=drifts, tolerance=Tolerances(layer, hold, turn),
                      sensor=sensor, source=source)


def error_model_of(profile: Any, scale: float = 1.0) -> ErrorModel:
    """The ErrorModel of a loaded robot profile (its `error_model` mapping), its motion errors
    multiplied by `scale` (see `ErrorModel.scaled`)."""
    mapping = getattr(profile, "error_model", None)
    source = str(getattr(profile, "source", None) or getattr(profile, "path", None) or "<profile>")
    return parse_error_model(mapping, source).scaled(scale)
