"""The error model applied to one execution: the true poses, the robot's belief, and failures.

`ErrorWorld` is what a physics-free backend (dry-run) drives action by action. It keeps, in the world
frame and as offsets from the nominal poses (mm for positions, radians for small rotations):

- the cube's true pose `cube` and the robot's belief of it `belief` (the belief's covariance `cov`);
- each gripper's true position and the rotation its jaws are aligned to;
- each face layer's misalignment relative to the cube's body (radians, by face letter).

Arm motions land with actuation errors, disturbances let the cube slip in the holder, pre-touch (the
shared `rubikbot.sensing.pretouch` functions) corrects the grasp and updates the belief, and closes and
turns are checked against the tolerances. A failure is returned as one of the named causes in
`rubikbot.sensing.errors`. Every draw comes from the generator passed in, in a fixed order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rubikbot.sensing import pretouch as pt
from rubikbot.sensing.errors import DROPPED_CUBE, JAMMED_TURN, ErrorModel

OPPOSITE = {"U": "D", "D": "U", "R": "L", "L": "R", "F": "B", "B": "F"}
_SPAN_LATERAL = {"L": -1.0, "C": 0.0, "R": 1.0, "LC": -0.5, "CR": 0.5}


def grasp_frame(grasp: Any) -> np.ndarray:
    """3x3 matrix with columns h, p, t (world) of a grasp (anything with h, p, t vectors)."""
    return np.array([grasp.h, grasp.p, grasp.t], dtype=float).T


def grasp_geometry(grasp: Any) -> pt.GraspGeometry:
    return pt.GraspGeometry(depth=int(grasp.depth), lateral=_SPAN_LATERAL[str(grasp.span)])


def _rot_about(axis: np.ndarray, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], dtype=float)
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * (k @ k)


def _rolled(grasp: Any, angle: int) -> Any:
    """The grasp in the world after the wrist rolls by `angle` (if the grasp type knows how)."""
    rolled = getattr(grasp, "rolled", None)
    if rolled is None:
        return grasp
    try:
        return rolled(angle)
    except (KeyError, ValueError):
        return grasp


@dataclass
class _Gripper:
    position: np.ndarray        # true position offset of the pad centre (mm)
    rotation: np.ndarray        # rotation the jaws are aligned to (rad)
    grasp: Any = None           # the grasp it is at (pre-grasp or closed), None at home
    closed: bool = False
    twist: float = 0.0          # for a closed turner: layer-vs-body misalignment its jaws imposed (rad)
    turned: bool = False        # turned a layer since it closed (so its opening is no handoff)


class ErrorWorld:
    """Truth and belief of one trial. Methods return a failure cause (str) or None."""

    def __init__(self, model: ErrorModel, sensing: pt.PretouchConfig | None, rng: np.random.Generator,
                 start: dict[str, Any]) -> None:
        self.model = model
        self.sensing = sensing
        self.rng = rng
        trans, rot = model.sample_initial(rng)
        self.cube = np.concatenate([trans, rot])          # true pose offset
        self.belief = np.zeros(6)                           # believed pose offset
        var_t = model.initial_position_mm ** 2
        var_r = math.radians(model.initial_rotation_deg) ** 2
        self.cov = np.diag([var_t] * 3 + [var_r] * 3)
        self.layers = {f: 0.0 for f in OPPOSITE}
        self.grippers: dict[str, _Gripper] = {}
        for name, grasp in start.items():
            # the starting holder defines where the cube is: its pads sit exactly on their grasp
            g = _Gripper(np.zeros(3), np.zeros(3), grasp, grasp is not None)
            if grasp is not None:
                g.position = self.cube[:3].copy()
                g.rotation = self.cube[3:].copy()
            self.grippers[name] = g
        gq = np.zeros((6, 6))
        gq[:3, :3] = np.eye(3) * (model.transit_mm ** 2 + model.approach_mm ** 2)
        gq[3:, 3:] = np.eye(3) * 1e-8
        self._gripper_cov = gq
        self.sensing_log: list[pt.Estimate] = []
        self._last_transfer: tuple[str, str] | None = None   # (giver, keeper) since the last turn

    # -- helpers -------------------------------------------------------------------------------------

    def _offset(self, g: _Gripper) -> np.ndarray:
        """The cube's pose relative to where gripper g expects it, in g's frame (h, p, t)."""
        frame = grasp_frame(g.grasp)
        trans = frame.T @ (self.cube[:3] - g.position)
        rot = frame.T @ (self.cube[3:] - g.rotation)
        return np.concatenate([trans, rot])

    def _depth_errors(self, g: _Gripper) -> np.ndarray:
        """How much deeper than intended each pad of g sits on the cube (mm), both pads."""
        x = self._offset(g)
        half = 1.5 * self.model.cubie_mm
        centre = pt.nominal_centre(grasp_geometry(g.grasp), self.model.cubie_mm)
        errors = []
        for side in (1.0, -1.0):
            r = -centre + np.array([0.0, side * half, 0.0])   # pad contact relative to the cube centre
            w = x[3:]
            # h-component of the displacement of that cube point: translation + (w x r)
            errors.append(-(x[0] + w[1] * r[2] - w[2] * r[1]))
        return np.array(errors)

    def _worst(self, errors: np.ndarray) -> float:
        return float(errors[np.argmax(np.abs(errors))])

    def holders(self) -> list[str]:
        return [n for n, g in self.grippers.items() if g.closed]

    def slip(self, event: str, holder: str) -> None:
        """A disturbance of the holder: its arm gives (holder and cube move together) and the cube
        slips in its pads (the cube moves relative to the holder). Both are unknown to the robot."""
        g = self.grippers[holder]
        frame = grasp_frame(g.grasp)
        s_trans, s_rot = self.model.sample_slip(event, self.rng, "slip")
        d_trans, d_rot = self.model.sample_slip(event, self.rng, "drift")
        self.cube[:3] += frame @ (s_trans + d_trans)
        self.cube[3:] += frame @ (s_rot + d_rot)
        g.position = g.position + frame @ d_trans
        g.rotation = g.rotation + frame @ d_rot
        var_t = np.zeros(3)
        var_r = np.zeros(3)
        for table in (self.model.slip, self.model.drift):
            var_t += np.square(table[event].position_mm)
            var_r += np.square(np.radians(table[event].rotation_deg))
        cov = np.zeros((6, 6))
        cov[:3, :3] = frame @ np.diag(var_t) @ frame.T
        cov[3:, 3:] = frame @ np.diag(var_r) @ frame.T
        self.cov = self.cov + cov

    def _check_hold(self, holder: str) -> str | None:
        g = self.grippers[holder]
        if g.grasp.depth == 1:
            return None  # not a holding grasp (a profile may allow it; its own tolerance applies at close)
        err = self._depth_errors(g).min()
        if err < -self.model.tolerance.hold_mm:
            return DROPPED_CUBE
        return None

    # -- actions -------------------------------------------------------------------------------------

    def transit(self, name: str, grasp: Any) -> None:
        """Gripper `name` arrives at the pre-grasp of `grasp` (from home or another pre-grasp)."""
        g = self.grippers[name]
        g.grasp = grasp
        g.closed = False
        g.position = self.belief[:3] + self.model.sample_transit(self.rng)
        g.rotation = self.belief[3:].copy()

    def home(self, name: str) -> None:
        g = self.grippers[name]
        g.grasp, g.closed, g.twist = None, False, 0.0

    def pretouch(self, name: str) -> pt.Estimate | None:
        """Scan with gripper `name` at its pre-grasp: correct its grasp and update the belief."""
        if self.sensing is None:
            return None
        g = self.grippers[name]
        geom = grasp_geometry(g.grasp)
        frame = grasp_frame(g.grasp)
        truth = self._offset(g)
        distances = pt.expected_distances(truth, geom, self.sensing, self.model.cubie_mm)
        readings = self.model.sample_readings(distances, self.rng)
        prior = pt.prior_in_gripper(self.cov, self._gripper_cov, frame)
        est = pt.estimate(readings, geom, self.sensing, self.model.cubie_mm, self.model.sensor.noise_mm,
                          prior)
        corr = pt.correct_grasp(est)
        g.position = g.position + frame @ corr.translation_mm
        g.rotation = g.rotation + frame @ corr.rotation_rad
        shift, self.cov = pt.update_belief(self.cov, self._gripper_cov, est, frame)
        self.belief = self.belief + shift
        self.sensing_log.append(est)
        return est

    def approach(self, name: str) -> None:
        g = self.grippers[name]
        g.position = g.position + self.model.sample_approach(self.rng)

    def close(self, name: str) -> str | None:
        """Gripper `name` closes on its grasp: does each pad land where the grasp needs it?"""
        g = self.grippers[name]
        failure = self.model.grasp_failure(int(g.grasp.depth), self._worst(self._depth_errors(g)))
        g.closed, g.turned = True, False
        if g.grasp.depth == 1:
            # the jaws square the free layer to themselves: the layer now sits twisted on the body by
            # the body's rotation about h relative to the jaws
            g.twist = -float(grasp_frame(g.grasp)[:, 0] @ (self.cube[3:] - g.rotation))
        return failure

    def open(self, name: str, event: str | None = None) -> str | None:
        """Gripper `name` lets go; then the cube must stay in the remaining holder.

        A gripper that held the cube (not one that just turned a layer) hands the grip over: a slip
        event for the gripper keeping it. Without `event` it is a "regrasp" when the cube goes back to
        the gripper that gave it away since the last turn (the holder moved its grip), else a "handoff".
        """
        g = self.grippers[name]
        handed_over = not g.turned
        g.closed, g.twist, g.turned = False, 0.0, False
        others = self.holders()
        if len(others) != 1:
            return None
        if handed_over:
            keeper = others[0]
            if event is None:
                event = "regrasp" if self._last_transfer == (keeper, name) else "handoff"
            self._last_transfer = (name, keeper)
            self.slip(event, keeper)
        return self._check_hold(others[0])

    def turn(self, name: str, face: str, angle: int) -> str | None:
        """The closed gripper `name` turns `face` by `angle`; the other grippers hold the cube."""
        blocked = max(abs(self.layers[f]) for f in self.layers if f not in (face, OPPOSITE[face]))
        if self.model.turn_blocked(blocked):
            return JAMMED_TURN
        g = self.grippers[name]
        self.layers[face] = g.twist + self.model.sample_roll(self.rng)
        g.twist, g.turned = 0.0, True
        self._last_transfer = None
        g.grasp = _rolled(g.grasp, angle)
        holders = [h for h in self.holders() if h != name]
        if holders:
            self.slip("turn", holders[0])
        return None

    def reorient(self, name: str, angle: int) -> str | None:
        """The sole holder `name` rolls the whole cube by `angle` degrees about its heading."""
        g = self.grippers[name]
        axis = grasp_frame(g.grasp)[:, 0]
        rot = _rot_about(axis, angle)
        # cube and belief turn about the wrist axis, which runs through the gripper's pad centre
        self.cube[:3] = g.position + rot @ (self.cube[:3] - g.position)
        self.belief[:3] = g.position + rot @ (self.belief[:3] - g.position)
        self.cube[3:] = rot @ self.cube[3:] + axis * self.model.sample_roll(self.rng)
        self.belief[3:] = rot @ self.belief[3:]
        blk = pt.frame_block(rot)
        self.cov = blk @ self.cov @ blk.T
        g.rotation = rot @ g.rotation
        g.grasp = _rolled(g.grasp, angle)
        self.slip("reorient", name)
        return self._check_hold(name)

    # -- introspection for reports ------------------------------------------------------------------

    def belief_error(self) -> tuple[float, float]:
        """|true - believed| position (mm) and rotation (deg) of the cube right now."""
        diff = self.cube - self.belief
        return float(np.linalg.norm(diff[:3])), float(math.degrees(np.linalg.norm(diff[3:])))
