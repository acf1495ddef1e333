"""Pre-touch sensing: fingertip distance readings -> the cube's pose offset relative to the gripper ->
a corrected grasp and an updated belief. Pure functions; every backend uses the same ones.

Frames. The *gripper frame* G has axes (h, p, t): h the approach direction, p the pinch axis (from the
finger at -p to the finger at +p), t = h x p. Its origin is the point midway between the pads when the
gripper is closed on its intended grasp. In G the cube is a box of half-size 1.5 cubies whose centre
is, nominally, `nominal_centre(...)`; its true pose differs by the *offset* x = (dh, dp, dt, wh, wp, wt):
a translation in mm and a small rotation in radians about the cube's centre, both in G.

The scan. While approaching, the gripper pauses at `samples` positions along h (from `scan_mm[0]` to
`scan_mm[1]` relative to the grasp pose) and fires every beam. Beams are listed in the profile for the
finger at +p; the finger at -p carries their mirror image (p -> -p). A reading is the distance along
the beam to the first surface, or NaN for no return (nothing in range).

Producing readings is the backend's job (dry-run: `expected_distances` of the true offset plus sensor
noise; pybullet: `scan_rays` transformed to the world and cast with rayTestBatch). `estimate` fits the
offset to the readings by maximum a posteriori Gauss-Newton with a Gaussian prior (the belief), so
directions the beams cannot see (e.g. sliding along t) stay at the prior instead of going wild.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from rubikbot.sensing.errors import SensingConfigError, _Section

N_DOF = 6  # dh, dp, dt (mm), wh, wp, wt (rad)


@dataclass(frozen=True)
class Beam:
    origin: tuple[float, float, float]
    """Start of the beam in G (mm) for the finger at +p when the gripper is at its grasp pose."""
    direction: tuple[float, float, float]
    """Unit direction in G."""


@dataclass(frozen=True)
class PretouchConfig:
    beams: tuple[Beam, ...]
    """Beams of the finger at +p (mirrored for the finger at -p)."""
    scan_mm: tuple[float, float]
    """Gripper displacement along h, relative to the grasp pose, of the first and last scan sample."""
    samples: int
    """Scan positions along h."""
    capture_mm: float
    """An estimated offset larger than this is not trusted (the scan did not see what it expects)."""
    min_returns: int
    """Fewer valid readings than this: no estimate, the grasp goes ahead uncorrected."""
    edge_margin_mm: float = 2.0
    """Readings whose spot lies closer than this to an edge of the face are not used."""
    iterations: int = 6
    source: str = "<profile>"

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Origins and directions of all beams of both fingers at the grasp pose, shape (B, 3)."""
        o = np.array([b.origin for b in self.beams], dtype=float)
        d = np.array([b.direction for b in self.beams], dtype=float)
        mirror = np.array([1.0, -1.0, 1.0])
        return np.concatenate([o, o * mirror]), np.concatenate([d, d * mirror])

    def positions(self) -> np.ndarray:
        """The gripper's displacements along h at the scan samples (mm), shape (K,)."""
        return np.linspace(self.scan_mm[0], self.scan_mm[1], self.samples)


@dataclass(frozen=True)
class GraspGeometry:
    """Where the pads sit on the cube, enough to place the cube in G."""

    depth: int
    """Rows covered from the approach edge (1 or 2)."""
    lateral: float = 0.0
    """Pad centre along t relative to the cube's centre, in cubies ({left}=-1, {left,centre}=-0.5, ...)."""


@dataclass(frozen=True)
class Estimate:
    offset: np.ndarray
    """(dh, dp, dt) mm and (wh, wp, wt) rad: the cube's pose relative to where the gripper expected it."""
    cov: np.ndarray
    """6x6 posterior covariance of the offset."""
    returns: int
    """Valid readings used."""
    seen: bool
    """False when the scan saw too little (or an implausible offset): then offset is zero, cov the prior."""

    @property
    def translation_mm(self) -> np.ndarray:
        return self.offset[:3]

    @property
    def rotation_rad(self) -> np.ndarray:
        return self.offset[3:]


@dataclass(frozen=True)
class GraspCorrection:
    """Shift of the gripper's grasp target and re-alignment of its jaws (in G) before closing."""

    translation_mm: np.ndarray
    roll_rad: float
    """Extra wrist roll about h (squares the jaws to the layer)."""
    rotation_rad: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """The full jaw re-alignment (about h, p, t); its h component is roll_rad. A wrist that can tilt
    as well as roll applies all three, so both pads land at the same depth."""


MAX_BEAMS = 64
"""Most beams per finger in `pretouch.beams`."""

MAX_SAMPLES = 1000
"""Most scan positions (`pretouch.samples`); each costs a ray cast per beam in every pre-touch."""


def parse_pretouch(mapping: Any, source: str = "<profile>") -> PretouchConfig:
    """The profile's `pretouch:` section -> PretouchConfig, with errors naming file and key."""
    if mapping is None:
        raise SensingConfigError(f"{source}: pretouch: missing (required for pre-touch sensing)")
    top = _Section(mapping, "pretouch", source)
    raw_beams = top.get("beams")
    if not isinstance(raw_beams, (list, tuple)) or not raw_beams or len(raw_beams) > MAX_BEAMS:
        top.fail("beams", f"a list of 1 to {MAX_BEAMS} beams {{origin: [h, p, t], direction: [h, p, t]}}",
                 raw_beams)
    beams = []
    for i, raw in enumerate(raw_beams):
        sec = _Section(raw, f"pretouch.beams[{i}]", source)
        origin = sec.vector("origin")
        direction = sec.vector("direction")
        norm = math.sqrt(sum(v * v for v in direction))
        if norm < 1e-9:
            sec.fail("direction", "a non-zero vector", list(direction))
        sec.finish()
        beams.append(Beam(origin, tuple(v / norm for v in direction)))
    scan = top.vector("scan_mm", size=2)
    if not scan[0] < scan[1] <= 0:
        top.fail("scan_mm", "[start, end] along h with start < end <= 0 (before the grasp pose)", list(scan))
    samples = top.integer("samples", minimum=1, maximum=MAX_SAMPLES)
    capture = top.number("capture_mm", strict=True)
    min_returns = top.integer("min_returns", 4, minimum=1, maximum=MAX_SAMPLES * MAX_BEAMS)
    edge_margin = top.number("edge_margin_mm", 2.0)
    top.finish()
    return PretouchConfig(beams=tuple(beams), scan_mm=scan, samples=samples, capture_mm=capture,
                          min_returns=min_returns, edge_margin_mm=edge_margin, source=source)


def pretouch_of(profile: Any) -> PretouchConfig:
    mapping = getattr(profile, "pretouch", None)
    source = str(getattr(profile, "source", None) or getattr(profile, "path", None) or "<profile>")
    return parse_pretouch(mapping, source)


# ---------------------------------------------------------------------------------------------------
# Geometry


def nominal_centre(grasp: GraspGeometry, cubie_mm: float) -> np.ndarray:
    """The cube's centre in G when the gripper is on its intended grasp."""
    half = 1.5 * cubie_mm
    pad_depth = 0.5 * grasp.depth * cubie_mm  # pad centre below the approach face
    return np.array([half - pad_depth, 0.0, -grasp.lateral * cubie_mm])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def scan_rays(config: PretouchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Every ray of the scan in G: origins (K, B, 3) and directions (K, B, 3), K samples x B beams.

    A backend that casts real rays transforms these by the gripper's commanded grasp pose. The arrays
    are shared and read-only.
    """
    return _scan_rays(config)


@lru_cache(maxsize=16)
def _scan_rays(config: PretouchConfig) -> tuple[np.ndarray, np.ndarray]:
    o, d = config.rays()
    u = config.positions()
    origins = o[None, :, :] + u[:, None, None] * np.array([1.0, 0.0, 0.0])
    directions = np.broadcast_to(d, origins.shape).copy()
    origins.flags.writeable = False
    directions.flags.writeable = False
    return origins, directions


def _rotation(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector w (3,), Rodrigues' formula."""
    theta = math.sqrt(float(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]))
    if theta < 1e-12:
        return np.eye(3)
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]) / theta
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)


def _cast(offset: np.ndarray, origins: np.ndarray, directions: np.ndarray, centre: np.ndarray,
          half: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cast rays (N, 3) at the box of the cube at `offset` (6,), all in G.

    Returns (distance, margin, normal, point): distance along each ray (NaN where it misses or starts
    inside), how far the hit spot lies from the nearest edge of its face (mm), the outward normal of
    the face hit (N, 3) and the hit point (N, 3).
    """
    rot = _rotation(offset[3:])                                    # box -> G
    c = centre + offset[:3]
    o_box = (origins - c) @ rot                                    # R^T (o - c), row-wise
    d_box = directions @ rot
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d_box
        t1 = (-half - o_box) * inv
        t2 = (half - o_box) * inv
        t_lo = np.minimum(t1, t2)
        t_near = np.nanmax(t_lo, axis=-1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (t_near <= t_far) & (t_near > 0.0)
    dist = np.where(hit, t_near, np.nan)
    s = np.where(hit, t_near, 0.0)
    point_box = o_box + s[:, None] * d_box
    axis = np.argmax(np.where(np.isnan(t_lo), -np.inf, t_lo), axis=-1)
    rows = np.arange(len(axis))
    others = np.abs(point_box)
    others[rows, axis] = 0.0
    margin = np.where(hit, half - others.max(axis=-1), np.nan)
    normal_box = np.zeros_like(point_box)
    normal_box[rows, axis] = np.sign(point_box[rows, axis])
    normal = normal_box @ rot.T
    point = origins + s[:, None] * directions
    return dist, margin, normal, point


def expected_distances(offset: np.ndarray, grasp: GraspGeometry, config: PretouchConfig,
                       cubie_mm: float) -> np.ndarray:
    """Noise-free readings (K, B) of the scan for a cube at `offset` (the dry-run's forward model)."""
    origins, directions = scan_rays(config)
    shape = origins.shape[:2]
    dist = _cast(np.asarray(offset, float), origins.reshape(-1, 3), directions.reshape(-1, 3),
                 nominal_centre(grasp, cubie_mm), 1.5 * cubie_mm)[0]
    return dist.reshape(shape)


# ---------------------------------------------------------------------------------------------------
# Estimation


def estimate(readings: np.ndarray, grasp: GraspGeometry, config: PretouchConfig, cubie_mm: float,
             noise_mm: float, prior_cov: np.ndarray) -> Estimate:
    """MAP estimate of the cube's offset in G from scan readings (K, B), NaN = no return.

    prior_cov is the 6x6 covariance of the offset before sensing (the belief plus the gripper's own
    position error, in G). Readings whose beam the current estimate predicts to miss are left out.
    """
    readings = np.asarray(readings, dtype=float)
    origins, directions = scan_rays(config)
    if readings.shape != origins.shape[:2]:
        raise ValueError(f"readings have shape {readings.shape}, the scan has {origins.shape[:2]}")
    origins = origins.reshape(-1, 3)
    directions = directions.reshape(-1, 3)
    z = readings.reshape(-1)
    valid = np.isfinite(z)
    prior_cov = np.asarray(prior_cov, dtype=float)
    if valid.sum() < config.min_returns:
        return Estimate(np.zeros(N_DOF), prior_cov, int(valid.sum()), False)
    origins, directions, z = origins[valid], directions[valid], z[valid]
    centre = nominal_centre(grasp, cubie_mm)
    half = 1.5 * cubie_mm
    sigma2 = max(noise_mm, 1e-3) ** 2
    prior_info = np.linalg.inv(prior_cov)
    x = np.zeros(N_DOF)
    info = prior_info
    used = 0
    for _ in range(config.iterations):
        pred, margin, normal, point = _cast(x, origins, directions, centre, half)
        # A beam whose predicted spot is near an edge of a face may really hit the next face: the
        # model is not smooth there, so such readings are left out of this step.
        ok = np.isfinite(pred) & (margin > config.edge_margin_mm)
        used = int(ok.sum())
        if used < config.min_returns:
            return Estimate(np.zeros(N_DOF), prior_cov, used, False)
        # d(distance)/d(translation) = n / (n.d); d/d(rotation about the centre) = ((q - c) x n) / (n.d)
        n, q, d = normal[ok], point[ok], directions[ok]
        nd = np.einsum("ij,ij->i", n, d)[:, None]
        jac = np.hstack([n / nd, _cross(q - (centre + x[:3]), n) / nd])
        resid = z[ok] - pred[ok]
        info = jac.T @ jac / sigma2 + prior_info
        grad = jac.T @ resid / sigma2 - prior_info @ x
        step = np.linalg.solve(info, grad)
        x = x + step
        if np.max(np.abs(step[:3])) < 1e-3 and np.max(np.abs(step[3:])) < 1e-5:
            break
    cov = np.linalg.inv(info)
    if not np.all(np.isfinite(x)) or np.max(np.abs(x[:3])) > config.capture_mm:
        return Estimate(np.zeros(N_DOF), prior_cov, used, False)
    return Estimate(x, cov, used, True)


def correct_grasp(est: Estimate) -> GraspCorrection:
    """Move the grasp target onto the cube where it was seen, and roll the jaws square to its faces."""
    if not est.seen:
        return GraspCorrection(np.zeros(3), 0.0, np.zeros(3))
    rot = np.array(est.rotation_rad, dtype=float)
    return GraspCorrection(np.array(est.translation_mm, dtype=float), float(rot[0]), rot)


def frame_block(frame: np.ndarray) -> np.ndarray:
    """6x6 block-diagonal rotation for (translation, rotation) vectors, G -> world."""
    block = np.zeros((6, 6))
    block[:3, :3] = frame
    block[3:, 3:] = frame
    return block


def prior_in_gripper(belief_cov: np.ndarray, gripper_cov: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """The prior of the offset in G: belief (world, 6x6) plus the gripper's own error (world, 6x6)."""
    blk = frame_block(frame)
    return blk.T @ (np.asarray(belief_cov) + np.asarray(gripper_cov)) @ blk


def update_belief(belief_cov: np.ndarray, gripper_cov: np.ndarray, est: Estimate,
                  frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fold a pre-touch estimate into the belief of the cube's pose.

    The scan sees the cube relative to the gripper, whose own pose is uncertain (gripper_cov), so only
    part of the offset is blamed on the cube: E[cube | data] = P (P + Q)^-1 E[offset | data]. The offset
    was estimated with prior P + Q (see `prior_in_gripper`). Arguments and results are in the world
    frame; `frame` is the 3x3 matrix whose columns are h, p, t in the world.

    Returns (shift, posterior): the believed pose moves by `shift` (translation mm, rotation rad) and
    its covariance becomes `posterior`.
    """
    p = np.asarray(belief_cov, dtype=float)
    if not est.seen:
        return np.zeros(N_DOF), p
    blk = frame_block(frame)
    total = p + np.asarray(gripper_cov, dtype=float)
    gain = p @ np.linalg.inv(total)
    offset_world = blk @ est.offset
    cov_world = blk @ est.cov @ blk.T
    shift = gain @ offset_world
    posterior = p - gain @ p + gain @ cov_world @ gain.T
    posterior = 0.5 * (posterior + posterior.T)
    return shift, posterior
