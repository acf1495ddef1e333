"""What carries a gripper: a constraint through free space, or an arm of the simulated robot.

Both mounts offer one interface to the backend's phases: `place` (set-up, at once), `transit` (a
free-space move to a pose or home, taking `seconds`), `follow` (a contact move along a Cartesian path
of the tool, e.g. an approach or a wrist roll, stepped in physics), `pose` (where the gripper is) and
`target` (where it is commanded to be).

- `FloatingMount` is the floating-gripper scene of profiles without kinematics: transits are
  kinematic (the gripper is put at the target, the duration is counted), contact moves drive a
  world constraint every step.
- `ArmMount` is the jaw model rigidly mounted at an arm's tool frame: every motion is the arm's joints
  under position/velocity control, stepped in physics. A transit follows a minimum-jerk joint path to
  the IK solution of its target (or blends the plan's own joint trajectory into that solution), a
  contact move follows IK waypoints of the Cartesian path. The tool can only be where the joints put it;
  a pose outside the arm's reach is an `Unreachable` error.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from rubikbot.backends.pybullet.gripper import Gripper
from rubikbot.backends.pybullet.robot import Arm, joint_path

Pose = tuple[np.ndarray, np.ndarray]
CartesianPath = Callable[[float], Pose]
"""The tool pose at progress a in [0, 1]."""


class Unreachable(RuntimeError):
    """No joint configuration of the arm puts the tool at the pose (within tolerance and limits)."""


class FloatingMount:
    """The gripper held by a world constraint (no arm)."""

    def __init__(self, world, gripper: Gripper, home: Pose) -> None:
        self.world = world
        self.gripper = gripper
        self.home = home

    @property
    def target(self) -> Pose:
        return self.gripper.target

    def pose(self) -> Pose:
        return self.gripper.pose()

    def path_start(self) -> Pose:
        """Where a contact move starts: the gripper's actual pose."""
        return self.gripper.pose()

    def place(self, pose: Pose | None) -> None:
        self.gripper.teleport(*(pose or self.home))

    def transit(self, pose: Pose | None, seconds: float, trajectory=None) -> None:
        self.place(pose)
        dt = self.world.settings.time_step
        self.world.step(2)
        self.world.advance_clock(max(0.0, seconds - 2 * dt))

    def dwell(self, seconds: float, then: Callable[[], None]) -> None:
        """Stay put for `seconds` (counted, not stepped), doing `then` at the start."""
        then()
        self.world.advance_clock(seconds)

    def follow(self, path: CartesianPath, seconds: float) -> None:
        n = max(1, int(round(seconds / self.world.settings.time_step)))
        grip = self.gripper
        count = [0]

        def hook():
            count[0] += 1
            grip.drive_to(*path(min(1.0, count[0] / n)))

        self.world.step(n, hook)


class ArmMount:
    """The gripper rigidly fixed to an arm's tool link; the arm's joints move it."""

    waypoint_s = 0.05          # IK waypoints of a Cartesian path this far apart in time
    sample_every = 12          # tracking error sampled every this many physics steps

    def __init__(self, world, gripper: Gripper, arm: Arm) -> None:
        self.world = world
        self.gripper = gripper
        self.arm = arm
        self._target: Pose = arm.tool_pose()

    @property
    def target(self) -> Pose:
        return self._target

    def pose(self) -> Pose:
        return self.gripper.pose()

    def path_start(self) -> Pose:
        """Where a contact move starts: the commanded tool pose (the joint targets continue smoothly
        from the current command)."""
        return self._target

    def solve(self, pose: Pose) -> np.ndarray:
        sol = self.arm.ik(*pose)
        if not sol.ok:
            raise Unreachable(f"the {self.arm.name} arm cannot reach the pose at {np.round(pose[0], 3).tolist()} "
                              f"(IK error {sol.position_error_m * 1000:.1f} mm within the joint limits)")
        return sol.q

    def place(self, pose: Pose | None) -> None:
        q = self.arm.home if pose is None else self.solve(pose)
        self.arm.reset(q)
        self._target = self.arm.commanded_pose()
        p = self.world.p
        pos, rot = self.arm.tool_pose()
        from rubikbot.backends.pybullet import geometry as g

        p.resetBasePositionAndOrientation(self.gripper.body, pos.tolist(), g.quat_from_matrix(rot))
        p.resetBaseVelocity(self.gripper.body, [0, 0, 0], [0, 0, 0])

    def transit(self, pose: Pose | None, seconds: float, trajectory=None) -> None:
        """A free-space move: the plan's joint trajectory when it has one (its final configuration
        blended into the IK solution of the actual target), else a minimum-jerk joint path."""
        goal = self.arm.home if pose is None else self.solve(pose)
        start = self.arm.command.copy()
        if trajectory is not None:
            path = _blended(trajectory, self.arm.desc.joints, start, goal)
        else:
            path = joint_path(start, goal)
        self._run(path, seconds)
        self._target = self.arm.commanded_pose() if pose is None else pose

    def dwell(self, seconds: float, then: Callable[[], None]) -> None:
        """Hold the commanded configuration for `seconds` in physics (the arm settles), then `then`."""
        q = self.arm.command.copy()
        self._run(lambda a: (q, np.zeros_like(q)), seconds)
        then()

    def follow(self, path: CartesianPath, seconds: float) -> None:
        """A contact move: IK at waypoints along the Cartesian path, joint targets interpolated
        between them, every physics step under position/velocity control."""
        k = max(1, int(round(seconds / self.waypoint_s)))
        qs = [self.arm.command.copy()]
        for i in range(1, k + 1):
            sol = self.arm.ik(*path(i / k), near=qs[-1], random_seeds=0)
            if not sol.ok:
                raise Unreachable(f"the {self.arm.name} arm cannot follow its contact path "
                                  f"(IK error {sol.position_error_m * 1000:.1f} mm at {i}/{k})")
            qs.append(sol.q)
        table = np.array(qs)

        def at(a: float):
            x = min(1.0, max(0.0, a)) * k
            i = min(k - 1, int(x))
            f = x - i
            return table[i] + (table[i + 1] - table[i]) * f, (table[i + 1] - table[i]) * k

        self._run(at, seconds)
        self._target = path(1.0)

    def _run(self, path, seconds: float) -> None:
        dt = self.world.settings.time_step
        n = max(1, int(round(seconds / dt)))
        arm = self.arm
        count = [0]

        def hook():
            count[0] += 1
            q, dq = path(min(1.0, count[0] / n))
            arm.drive(q, dq / seconds)
            if count[0] % self.sample_every == 0:
                arm.tracking.add(arm.tracking_error())

        self.world.step(n, hook)
        arm.tracking.add(arm.tracking_error())


def _blended(trajectory, joints, start: np.ndarray, goal: np.ndarray):
    """q(a) of a plan trajectory (times, positions; its joints put in the arm's order) rescaled to
    [0, 1], started from where the arm is and ended at `goal`: the differences at both ends are
    blended in with minimum-jerk weights."""
    from rubikbot.backends.pybullet.robot import smooth

    times = np.asarray(trajectory.times, dtype=float)
    order = [list(trajectory.joints).index(j) for j in joints]
    qs = np.asarray(trajectory.positions, dtype=float)[:, order]
    span = times[-1] - times[0] if times[-1] > times[0] else 1.0
    u = (times - times[0]) / span
    d_start = start - qs[0]
    d_end = goal - qs[-1]

    def at(a: float):
        a = min(1.0, max(0.0, a))
        i = int(np.searchsorted(u, a, side="right") - 1)
        i = min(max(i, 0), len(u) - 2) if len(u) > 1 else 0
        if len(u) > 1:
            f = (a - u[i]) / max(u[i + 1] - u[i], 1e-12)
            q = qs[i] + (qs[i + 1] - qs[i]) * f
            dq = (qs[i + 1] - qs[i]) / max(u[i + 1] - u[i], 1e-12)
        else:
            q, dq = qs[0], np.zeros_like(qs[0])
        s, ds = smooth(a)
        return q + d_start * (1 - s) + d_end * s, dq + (d_end - d_start) * ds

    return at
