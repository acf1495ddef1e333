"""6-DoF tool poses of every grasp in the world frame (the grasp geometry of `motion/grasps.py` made
metric).

For grasp g with heading h, pinch axis p and t = h x p (unit vectors of the world frame), a cube of
edge e centred at c, and cubies of size s = e / 3:

- contact: the point midway between the pads, at c + s (d h + m t), where d = -1 for depth 1 (the
  middle of the first layer) and -1/2 for depth 2 (between the first two layers), and m is the span's
  centre along t (L -1, C 0, R +1, LC -1/2, CR +1/2); the tool frame's approach axis along h, its
  pinch axis along p;
- pre-grasp: the contact pose moved back by `pregrasp_m` along -h;
- pre-touch samples: the contact pose moved by each of the profile's pre-touch scan offsets along h
  (`pretouch.scan_mm`, `pretouch.samples`);
- roll sweep: the contact pose rotated about h through the cube's centre line by a wrist roll angle.

The tool *link* pose is the pad-centre pose moved by the arm's `tool_offset` (in the tool frame).
Quaternions are (x, y, z, w).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from rubikbot.backends.pybullet.geometry import axis_angle, quat_from_matrix
from rubikbot.motion.grasps import Grasp
from rubikbot.motion.orientation import DIRECTIONS
from rubikbot.motion.profile import KinematicArm, Kinematics

SPAN_CENTRE: dict[str, float] = {"L": -1.0, "C": 0.0, "R": 1.0, "LC": -0.5, "CR": 0.5}
DEFAULT_SCAN_MM = (-48.0, -4.0)
DEFAULT_SAMPLES = 8


@dataclass(frozen=True)
class ToolPose:
    """A pose of the tool link: position (m) and quaternion (x, y, z, w) in the world frame."""

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]


def quaternion_of(matrix: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation matrix."""
    return quat_from_matrix(matrix)


def rotation_about(axis: Sequence[float], angle: float) -> np.ndarray:
    """Rotation matrix of `angle` radians about a unit `axis` (right-hand rule)."""
    return axis_angle(np.asarray(axis, dtype=float), angle)


def tool_rotation(arm: KinematicArm, heading: Sequence[float], pinch: Sequence[float]) -> np.ndarray:
    """World rotation of the tool link whose approach axis points along `heading` and whose pinch
    axis lies along `pinch`."""
    a = np.array(DIRECTIONS[arm.approach_axis], dtype=float)
    b = np.array(DIRECTIONS[arm.pinch_axis], dtype=float)
    tool = np.column_stack([a, b, np.cross(a, b)])
    h = np.asarray(heading, dtype=float)
    p = np.asarray(pinch, dtype=float)
    world = np.column_stack([h, p, np.cross(h, p)])
    return world @ tool.T


def pad_centre(kin: Kinematics, grasp: Grasp) -> np.ndarray:
    """World position of the point midway between the pads at the contact pose."""
    s = kin.cube_edge_m / 3
    d = -1.0 if grasp.depth == 1 else -0.5
    c = np.array(kin.cube.position)
    return c + s * (d * np.array(grasp.h, dtype=float) + SPAN_CENTRE[grasp.span] * np.array(grasp.t, dtype=float))


def tool_pose(kin: Kinematics, arm: KinematicArm, grasp: Grasp, along: float = 0.0, roll: float = 0.0,
              flip: bool = False) -> ToolPose:
    """The tool link's pose for `grasp`: at contact moved `along` metres along the heading (negative:
    back toward the pre-grasp), wrist rolled by `roll` radians about the heading through the cube's
    centre line; `flip` turns the tool half a turn about the heading (the jaws are symmetric, so it is
    the same grasp)."""
    h = np.array(grasp.h, dtype=float)
    p = np.array(grasp.p, dtype=float) * (-1.0 if flip else 1.0)
    rot = rotation_about(h, roll)
    r = rot @ tool_rotation(arm, h, p)
    centre = pad_centre(kin, grasp) + along * h
    axis_point = np.array(kin.cube.position)
    centre = axis_point + rot @ (centre - axis_point)
    origin = centre - r @ np.array(arm.tool_offset)
    return ToolPose(tuple(float(v) for v in origin), quaternion_of(r))  # type: ignore[arg-type]


def pretouch_offsets(pretouch: Mapping) -> tuple[float, ...]:
    """Distances (m, negative: before contact) of the pre-touch samples along the approach."""
    scan = pretouch.get("scan_mm", DEFAULT_SCAN_MM) if pretouch else DEFAULT_SCAN_MM
    samples = int(pretouch.get("samples", DEFAULT_SAMPLES)) if pretouch else DEFAULT_SAMPLES
    lo, hi = float(scan[0]), float(scan[1])
    if samples <= 1:
        return (lo / 1000.0,)
    return tuple((lo + (hi - lo) * i / (samples - 1)) / 1000.0 for i in range(samples))


def approach_offsets(kin: Kinematics, pretouch: Mapping) -> tuple[float, ...]:
    """The approach line from the pre-grasp to contact: every pre-touch sample between, in order."""
    inside = sorted(x for x in pretouch_offsets(pretouch) if -kin.pregrasp_m < x < 0.0)
    return (-kin.pregrasp_m, *inside, 0.0)
