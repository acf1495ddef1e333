"""Inverse kinematics of one arm: pybullet's `calculateInverseKinematics` restricted to the arm's
joints, then a damped-least-squares refinement on the arm's Jacobian within the joint limits.

Why this solver (docs/kinematics.md has the measurements): it is generic (any URDF, any arm: the
Panda profile uses it unchanged), pybullet is already a base dependency, and with the refinement
every kept pose meets FK(IK(pose)) within 0.1 mm and 0.05 degrees, far inside the 1 mm / 0.5 degree
target. An analytic IKFast exists only for the PR2 (`pr2-ikfast` builds from source with g++ in ~40 s
and knows nothing about our joint limits or other robots), and pinocchio (`pin`) is a heavy wheel
that would still need our collision model.

Restriction to the arm: pybullet solves for every movable joint on the chain from the base to the
tool link; the joints that are not the arm's (e.g. the PR2's torso lift) get a damping so large that
they do not move, and the refinement uses only the arm's Jacobian columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from rubikbot.backends.pybullet.geometry import matrix_from_quat
from rubikbot.kinematics.poses import ToolPose
from rubikbot.kinematics.robot import ArmHandle, LoadedRobot, pybullet_module, set_configuration

POSITION_TOLERANCE_M = 1e-4
ANGLE_TOLERANCE_RAD = math.radians(0.05)


@dataclass(frozen=True)
class PoseError:
    position_m: float
    angle_rad: float

    def within(self, position_m: float = POSITION_TOLERANCE_M, angle_rad: float = ANGLE_TOLERANCE_RAD) -> bool:
        return self.position_m <= position_m and self.angle_rad <= angle_rad


def relative_quaternion(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """conj(a) * b (x, y, z, w): the rotation b seen in the frame of a (exactly b when a is the
    identity)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx - ax * bw - ay * bz + az * by,
            aw * by + ax * bz - ay * bw - az * bx,
            aw * bz - ax * by + ay * bx - az * bw,
            aw * bw + ax * bx + ay * by + az * bz)


def quaternion_angle(a: Sequence[float], b: Sequence[float]) -> float:
    """The angle (radians) of the rotation between two unit quaternions."""
    x, y, z, w = relative_quaternion(a, b)
    # 2 atan2(|v|, |w|) of conj(a) * b is precise for small angles (acos of the dot is not)
    return 2.0 * math.atan2(float(np.linalg.norm([x, y, z])), abs(w))


def _rotation(q: Sequence[float]) -> np.ndarray:
    return matrix_from_quat(q)


def _rotation_vector(r: np.ndarray) -> np.ndarray:
    """The axis-angle vector of a rotation matrix (the orientation error for the refinement)."""
    angle = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:  # half a turn: axis from the diagonal
        axis = np.sqrt(np.maximum((np.diag(r) + 1) / 2, 0))
        i = int(np.argmax(axis))
        for j in range(3):
            if j != i and r[i, j] < 0:
                axis[j] = -axis[j]
        return axis / np.linalg.norm(axis) * angle
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return v / (2 * math.sin(angle)) * angle


def refine_within_limits(forward: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                         jacobian: Callable[[np.ndarray], np.ndarray], q: np.ndarray, goal_position: np.ndarray,
                         goal_rotation: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                         iterations: int = 60, free_blocked: bool = False) -> np.ndarray:
    """Damped least squares toward a tool pose, every step clamped to [lower, upper], so that a joint
    held at its limit leaves the rest of the arm to make up the difference. `forward(q)` gives the
    tool's (position, rotation matrix) with the arm put at q, `jacobian(q)` the 6 x n world-frame
    Jacobian at the configuration `forward` last set. `free_blocked`: a joint at a limit that the
    step would push past is left out of that step's least squares (an active set), so the other
    joints take the whole correction instead of a clamped share of it."""
    for _ in range(iterations):
        position, rotation = forward(q)
        dp = goal_position - position
        dr = _rotation_vector(goal_rotation @ rotation.T)
        if np.linalg.norm(dp) < POSITION_TOLERANCE_M / 10 and np.linalg.norm(dr) < ANGLE_TOLERANCE_RAD / 10:
            break
        jac = jacobian(q)
        error = np.concatenate([dp, dr])
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), error)
        if free_blocked:
            blocked = ((q <= lower + 1e-9) & (step < 0)) | ((q >= upper - 1e-9) & (step > 0))
            if blocked.any():
                jac = jac * ~blocked
                step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), error)
        q = np.clip(q + step, lower, upper)
    return q


class ArmIK:
    """IK and FK of one arm of a loaded robot (the robot's joints are used as scratch space)."""

    def __init__(self, robot: LoadedRobot, arm: str) -> None:
        self.pb = pybullet_module()
        self.c = robot.client
        self.arm: ArmHandle = robot.arm(arm)
        pb, body = self.pb, self.arm.body
        self.dofs = [j for j in range(pb.getNumJoints(body, physicsClientId=self.c))
                     if pb.getJointInfo(body, j, physicsClientId=self.c)[2] != pb.JOINT_FIXED]
        self.column = {j: i for i, j in enumerate(self.dofs)}
        self.arm_columns = [self.column[j] for j in self.arm.joints]
        self.lower = np.array(self.arm.lower)
        self.upper = np.array(self.arm.upper)
        state = pb.getLinkState(body, self.arm.tool_link, computeForwardKinematics=True, physicsClientId=self.c)
        # calculateJacobian wants the point in the link's centre-of-mass frame
        inverse = pb.invertTransform(state[0], state[1])
        self.local_tool = pb.multiplyTransforms(inverse[0], inverse[1], state[4], state[5])[0]
        # calculateJacobian answers in the body's base frame; the refinement works in the world frame
        base_position, self.base_quaternion = pb.getBasePositionAndOrientation(body, physicsClientId=self.c)
        self.base_position = np.array(base_position)
        self.base_rotation = _rotation(self.base_quaternion)

    def _all_positions(self) -> list[float]:
        pb = self.pb
        return [pb.getJointState(self.arm.body, j, physicsClientId=self.c)[0] for j in self.dofs]

    def forward(self, q: Sequence[float]) -> ToolPose:
        set_configuration(self.pb, self.arm, q, self.c)
        s = self.pb.getLinkState(self.arm.body, self.arm.tool_link, computeForwardKinematics=True,
                                 physicsClientId=self.c)
        return ToolPose(tuple(s[4]), tuple(s[5]))  # type: ignore[arg-type]

    def error(self, q: Sequence[float], target: ToolPose) -> PoseError:
        pose = self.forward(q)
        return PoseError(float(np.linalg.norm(np.subtract(pose.position, target.position))),
                         quaternion_angle(pose.quaternion, target.quaternion))

    def within_limits(self, q: Sequence[float]) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9))

    def _in_base_frame(self, target: ToolPose) -> tuple[list[float], tuple[float, float, float, float]]:
        """`target` in the frame of the body's base (its centre of mass), the frame
        `calculateInverseKinematics` takes its target in: given world coordinates it misses by the
        base's pose (measured on a Panda whose base is turned a quarter turn about z: 90 degrees and
        0.15 m, even when started at an exact solution). In float64 (pybullet's own transforms round
        to float32); for a base at the world origin, unrotated (the PR2), the target is unchanged."""
        position = self.base_rotation.T @ (np.array(target.position) - self.base_position)
        return position.tolist(), relative_quaternion(self.base_quaternion, target.quaternion)

    def _pybullet_ik(self, target: ToolPose, seed: np.ndarray) -> np.ndarray:
        """pybullet's damped IK from `seed`; joints other than the arm's are damped still. Its own
        null-space limit handling is not used (it fails to converge on the PR2 chain); limits are
        enforced by the refinement."""
        pb = self.pb
        set_configuration(pb, self.arm, seed, self.c)
        position, quaternion = self._in_base_frame(target)
        damping = [10.0] * len(self.dofs)
        for col in self.arm_columns:
            damping[col] = 1e-3
        solution = pb.calculateInverseKinematics(
            self.arm.body, self.arm.tool_link, position, quaternion, jointDamping=damping,
            currentPositions=self._all_positions(), maxNumIterations=200, residualThreshold=1e-8,
            physicsClientId=self.c)
        q = np.array([solution[col] for col in self.arm_columns])
        for k, continuous in enumerate(self.arm.continuous):
            if continuous:  # the same angle, nearest the seed
                q[k] = seed[k] + (q[k] - seed[k] + math.pi) % (2 * math.pi) - math.pi
        return np.clip(q, self.lower, self.upper)

    def _refine(self, q: np.ndarray, target: ToolPose, iterations: int = 60) -> np.ndarray:
        """Damped least squares on the arm's columns of the Jacobian, clamped to the limits."""
        pb = self.pb
        zeros = [0.0] * len(self.dofs)

        def forward(q):
            pose = self.forward(q)
            return np.array(pose.position), _rotation(pose.quaternion)

        def jacobian(q):
            jt, jr = pb.calculateJacobian(self.arm.body, self.arm.tool_link, self.local_tool, self._all_positions(),
                                          zeros, zeros, physicsClientId=self.c)
            return np.vstack([self.base_rotation @ np.array(jt)[:, self.arm_columns],
                              self.base_rotation @ np.array(jr)[:, self.arm_columns]])

        return refine_within_limits(forward, jacobian, q, np.array(target.position), _rotation(target.quaternion),
                                    self.lower, self.upper, iterations)

    def solve(self, target: ToolPose, seeds: Sequence[Sequence[float]],
              accept: Callable[[np.ndarray], bool] | None = None) -> np.ndarray | None:
        """A configuration within limits that puts the tool at `target`, trying the seeds in order:
        the first that converges and that `accept` takes (e.g. free of the robot's body) wins, else
        the first that converges; None if none does."""
        first = None
        for seed in seeds:
            s = np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
            q = self._refine(self._pybullet_ik(target, s), target)
            if self.within_limits(q) and self.error(q, target).within():
                if accept is None or accept(q):
                    return q
                if first is None:
                    first = q
        return first
