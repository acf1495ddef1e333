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

from typing import Callable, NamedTuple

import numpy as np

from rubikbot.backends.pybullet import geometry as g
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

    def place(self, pose: Pose | None, near: np.ndarray | None = None) -> None:
        self.gripper.teleport(*(pose or self.home))

    def transit(self, pose: Pose | None, seconds: float, trajectory=None) -> None:
        self.place(pose)
        dt = self.world.settings.time_step
        self.world.step(2)
        self.world.advance_clock(max(0.0, seconds - 2 * dt))

    def ends_half_turned(self, trajectory, frame: np.ndarray) -> bool:
        """Whether a planned move ends with the jaws half a turn about h from `frame` (no plan
        trajectories move a floating gripper)."""
        return False

    def dwell(self, seconds: float, then: Callable[[], None]) -> None:
        """Stay put for `seconds` (counted, not stepped), doing `then` at the start."""
        then()
        self.world.advance_clock(seconds)

    def follow(self, path: CartesianPath, seconds: float, trajectory=None) -> None:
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
    same_branch_rad = 0.2      # a contact move follows the plan's configurations when it starts this near them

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

    def solve(self, pose: Pose, near: np.ndarray | None = None) -> np.ndarray:
        """Joints for the pose, the solution nearest `near` (default: the current command) first."""
        sol = self.arm.ik(*pose, near=near)
        if not sol.ok:
            raise Unreachable(f"the {self.arm.name} arm cannot reach the pose at {np.round(pose[0], 3).tolist()} "
                              f"(IK error {sol.position_error_m * 1000:.1f} mm within the joint limits)")
        return sol.q

    def place(self, pose: Pose | None, near: np.ndarray | None = None) -> None:
        """Put the arm at the pose at once (scene set-up), the IK solution nearest `near` first."""
        q = self.arm.home if pose is None else self.solve(pose, near=near)
        self.arm.reset(q)
        self._target = self.arm.commanded_pose()
        p = self.world.p
        pos, rot = self.arm.tool_pose()
        p.resetBasePositionAndOrientation(self.gripper.body, pos.tolist(), g.quat_from_matrix(rot))
        p.resetBaseVelocity(self.gripper.body, [0, 0, 0], [0, 0, 0])

    def transit(self, pose: Pose | None, seconds: float, trajectory=None) -> None:
        """A free-space move: the plan's joint trajectory when it has one (its final configuration
        blended into the IK solution of the actual target nearest it, so that the arm stays on the
        branch the motion planner checked), else a minimum-jerk joint path."""
        start = self.arm.command.copy()
        if trajectory is None:
            goal = self.arm.home if pose is None else self.solve(pose)
            path = joint_path(start, goal)
        else:
            planned = self._planned(trajectory)
            # without a pose the move ends where the planner ends it (home, or home with the jaws
            # rolled half a turn: the same grasp for symmetric jaws)
            goal = planned.qs[-1] if pose is None else self.solve(pose, near=planned.qs[-1])
            path = _blended(planned, start, goal)
        self._run(path, seconds)
        self._target = self.arm.commanded_pose() if pose is None else pose

    def ends_half_turned(self, trajectory, frame: np.ndarray) -> bool:
        """Whether the plan's trajectory ends with the jaws half a turn about h from `frame`: after a
        face turn the planner keeps the wrist's roll (the symmetric jaws hold the same grasp either
        way), so the move's target is then `frame` turned half a turn, not a roll the plan never made."""
        planned_rotation = self.arm.grip_pose_at(self._planned(trajectory).qs[-1])[1]
        return float(planned_rotation[:, 1] @ frame[:, 1]) < 0.0

    def off_plan(self, trajectory, fraction: float, rotation: np.ndarray) -> float:
        """How far (radians) `rotation` is from the gripper frame's rotation at `fraction` of the
        plan's joint trajectory, the symmetric jaws' half turn about h counted as the same frame (so a
        quarter of the way along tells which way round the plan rolls the wrist)."""
        planned = self.arm.grip_pose_at(self._planned(trajectory).at(fraction)[0])[1]
        flipped = planned @ np.diag([1.0, -1.0, -1.0])
        return min(g.rotation_angle(r.T @ rotation) for r in (planned, flipped))

    def dwell(self, seconds: float, then: Callable[[], None]) -> None:
        """Hold the commanded configuration for `seconds` in physics (the arm settles), then `then`."""
        q = self.arm.command.copy()
        self._run(lambda a: (q, np.zeros_like(q)), seconds)
        then()

    def follow(self, path: CartesianPath, seconds: float, trajectory=None) -> None:
        """A contact move: IK at waypoints along the Cartesian path, joint targets interpolated
        between them, every physics step under position/velocity control. With the plan's joint
        trajectory of the move, each waypoint's IK starts from the planned configuration there, so
        that the redundant joints stay where the motion planner checked them."""
        k = max(1, int(round(seconds / self.waypoint_s)))
        qs = [self.arm.command.copy()]
        planned = None if trajectory is None else self._planned(trajectory)
        if planned is not None and np.abs(planned.qs[0] - qs[0]).max() > self.same_branch_rad:
            planned = None   # the arm is elsewhere in its null space: seeding from the plan would jump
        for i in range(1, k + 1):
            sol = None
            if planned is not None:
                sol = self.arm.ik(*path(i / k), near=planned.at(i / k)[0], random_seeds=0)
            if sol is None or not sol.ok:
                sol = self.arm.ik(*path(i / k), near=qs[-1], random_seeds=0)
            if not sol.ok:
                raise Unreachable(f"the {self.arm.name} arm cannot follow its contact path "
                                  f"(IK error {sol.position_error_m * 1000:.1f} mm at {i}/{k})")
            qs.append(self.arm.limits.wrap_near(sol.q, qs[-1]))
        table = np.array(qs)

        def at(a: float):
            x = min(1.0, max(0.0, a)) * k
            i = min(k - 1, int(x))
            f = x - i
            return table[i] + (table[i + 1] - table[i]) * f, (table[i + 1] - table[i]) * k

        self._run(at, seconds)
        self._target = path(1.0)

    def _planned(self, trajectory) -> "PlannedPath":
        """The plan's joint trajectory in this arm's joint order, its continuous joints counted from
        the turn the arm is on (so that following it adds no full turn), and a continuous wrist roll
        (the last joint) from the half turn it is on: the symmetric jaws are the same either way, as
        in the planner's own bookkeeping (`rubikbot.kinematics.table.attach_trajectories`)."""
        order = [list(trajectory.joints).index(j) for j in self.arm.desc.joints]
        qs = np.asarray(trajectory.positions, dtype=float)[:, order]
        continuous = ~self.arm.limits.bounded
        shift = _whole_turns(self.arm.command - qs[0], continuous)
        if continuous[-1]:
            shift[-1] = np.pi * np.round((self.arm.command[-1] - qs[0, -1]) / np.pi)
        return PlannedPath(np.asarray(trajectory.times, dtype=float), qs + shift)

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


def _whole_turns(difference: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """The whole turns (multiples of 2 pi) nearest `difference` on continuous joints, 0 elsewhere."""
    return np.where(continuous, 2 * np.pi * np.round(difference / (2 * np.pi)), 0.0)


class PlannedPath(NamedTuple):
    """A planned joint path: positions `qs` (one row per time, in the arm's joint order) at `times`."""

    times: np.ndarray
    qs: np.ndarray

    def at(self, a: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq/da) at the fraction a in [0, 1] of its duration, linear between samples."""
        times, qs = self.times, self.qs
        if len(times) < 2:
            return qs[0], np.zeros_like(qs[0])
        span = times[-1] - times[0] if times[-1] > times[0] else 1.0
        u = (times - times[0]) / span
        a = min(1.0, max(0.0, a))
        i = min(max(int(np.searchsorted(u, a, side="right") - 1), 0), len(u) - 2)
        du = max(u[i + 1] - u[i], 1e-12)
        f = (a - u[i]) / du
        return qs[i] + (qs[i + 1] - qs[i]) * f, (qs[i + 1] - qs[i]) / du


def _blended(planned: PlannedPath, start: np.ndarray, goal: np.ndarray):
    """q(a) of a planned joint path rescaled to [0, 1], started from where the arm is and ended at
    `goal`: the differences at both ends are blended in with minimum-jerk weights."""
    from rubikbot.backends.pybullet.robot import smooth

    d_start = start - planned.qs[0]
    d_end = goal - planned.qs[-1]

    def at(a: float):
        q, dq = planned.at(a)
        s, ds = smooth(a)
        return q + d_start * (1 - s) + d_end * s, dq + (d_end - d_start) * ds

    return at
