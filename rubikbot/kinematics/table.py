"""The validated transition table: cached, loaded, and read back as trajectories for plans.

`validated_table(profile)` returns a `motion.compiler.TransitionTable` built from the validated
arrays (loaded from the cache or from the tables shipped for the bundled profiles in well under a
second, else validated and cached);
`ValidatedTable.trajectory(e)` gives the arm trajectory of configuration edge e; `attach_trajectories`
puts every arm action's trajectory into a plan, and the plan's cube pose.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from rubikbot.cache import checksum
from rubikbot.motion.compiler import TransitionTable
from rubikbot.motion.plan import CubePose, Plan, Trajectory
from rubikbot.motion.profile import ARMS, Profile

TABLE_CHOICES = ("rules", "validated")


class ValidatedTable(TransitionTable):
    """A transition table whose arm-move edges carry trajectories (from `tables validate`)."""

    def __init__(self, profile: Profile, arrays: dict[str, np.ndarray]) -> None:
        super().__init__(profile, arrays)
        self.trajectory_code: list[int] = arrays["trajectory"].tolist()
        self._t_off = arrays["traj_offsets"]
        self._t_times = arrays["traj_times"]
        self._t_pos = arrays["traj_positions"]
        self._t_arm = arrays["traj_arm"]
        self.report: dict[str, Any] = json.loads(bytes(arrays["report_json"]).decode())
        kin = profile.kinematics
        assert kin is not None
        self.joint_names = {a.name: a.joints for a in kin.arms}
        self._status_q = arrays["status_q"]
        self._t_progress = arrays["traj_progress"]
        self.joint_limits = arrays["joint_limits"]
        self.continuous_roll = [bool(v) for v in arrays["continuous_roll"]]
        self._content = checksum(arrays)[:12]

    @property
    def version(self) -> str:
        """The validation's key and a hash of what it kept: caches derived from the table (macro
        classes, inspection tours) follow its contents, so a table validated anew (or by an edited
        validator) under the same key never meets classes built from another."""
        from rubikbot.kinematics.validate import validated_version

        return f"validated-{validated_version(self.profile)}-{self._content}"

    def configuration(self, arm: str, gripper_status: int) -> np.ndarray | None:
        """The arm's joint configuration the table stores for a gripper status (None: not valid)."""
        q = self._status_q[ARMS.index(arm), gripper_status, :len(self.joint_names[arm])]
        return None if np.isnan(q).any() else np.array(q)

    def trajectory(self, e: int, roll_offset: float = 0.0, unwind: bool = False,
                   reverse_roll: bool = False) -> Trajectory | None:
        """The trajectory of configuration edge e (None for open, close, pre-touch); `roll_offset` is
        added to the arm's last joint, constantly, or fading to 0 along the move with `unwind`;
        `reverse_roll` rolls a half turn the other way round (see `attach_trajectories`)."""
        found = self._joint_path(e, roll_offset, unwind, reverse_roll)
        if found is None:
            return None
        arm, times, pos = found
        if not self._within_limits(arm, pos):
            raise ValueError(f"the {arm} arm's trajectory would leave its joint limits")
        return Trajectory(arm=arm, joints=self.joint_names[arm], times=tuple(times.tolist()),
                          positions=tuple(tuple(row) for row in pos.tolist()))

    def fits(self, e: int, roll_offset: float = 0.0, reverse_roll: bool = False) -> bool:
        """Whether edge e's trajectory, its last joint shifted by `roll_offset` (and rolled the other
        way round with `reverse_roll`), stays within the arm's joint limits."""
        found = self._joint_path(e, roll_offset, False, reverse_roll)
        return found is None or self._within_limits(found[0], found[2])

    def _joint_path(self, e: int, roll_offset: float, unwind: bool,
                    reverse_roll: bool) -> tuple[str, np.ndarray, np.ndarray] | None:
        code = self.trajectory_code[e]
        if code < 0:
            return None
        tid, backwards = divmod(code, 2)
        a, b = int(self._t_off[tid]), int(self._t_off[tid + 1])
        arm = ARMS[int(self._t_arm[tid])]
        names = self.joint_names[arm]
        times = np.asarray(self._t_times[a:b], dtype=float)
        pos = np.array(self._t_pos[a:b, :len(names)], dtype=float)
        progress = np.asarray(self._t_progress[a:b], dtype=float)
        if backwards:
            times = times[-1] - times[::-1]
            pos = pos[::-1]
            progress = 1.0 - progress[::-1]
        if reverse_roll:   # the last joint mirrored about where it starts: the same roll, the other way
            pos[:, -1] = 2.0 * pos[0, -1] - pos[:, -1]
        pos[:, -1] += roll_offset * ((1.0 - progress) if unwind else 1.0)
        return arm, times, pos

    def _within_limits(self, arm: str, pos: np.ndarray) -> bool:
        k = ARMS.index(arm)
        # a continuous wrist has no limits (the table's home -/+ 2 pi only bound the planner's sampling):
        # the roll a plan winds up over several turns is kept, not checked
        limited = pos.shape[1] - 1 if self.continuous_roll[k] else pos.shape[1]
        lower, upper = self.joint_limits[k, 0, :limited], self.joint_limits[k, 1, :limited]
        return not ((pos[:, :limited] < lower - 1e-6).any() or (pos[:, :limited] > upper + 1e-6).any())


SHIPPED = Path(__file__).parent / "shipped"
"""Validated tables of the bundled profiles, shipped in the package (`rubikbot tables validate`
writes one into the cache; docs/kinematics.md, "The shipped table")."""


def shipped_path(profile: Profile) -> Path:
    """Where the package would hold the profile's validated table (it exists only for a bundled
    profile left unchanged, validated by this version of the validator)."""
    from rubikbot.kinematics.validate import cache_name, validated_version

    return SHIPPED / f"{cache_name(profile)}-{validated_version(profile)}.tables"


def load_cached(profile: Profile) -> ValidatedTable | None:
    """The validated table if it is in the cache or shipped in the package (fast), else None."""
    from rubikbot import cache
    from rubikbot.kinematics.validate import cache_name, validated_version

    arrays = cache.load(cache_name(profile), validated_version(profile))
    if arrays is None:
        shipped = shipped_path(profile)
        if shipped.exists():
            try:
                arrays = cache.read_file(shipped)
            except cache.DamagedEntry as exc:
                warnings.warn(f"the shipped table {shipped} is damaged ({exc}); validating again",
                              cache.CacheWarning, stacklevel=2)
    return None if arrays is None else ValidatedTable(profile, arrays)


def validated_table(profile: Profile, workers: int = 1,
                    progress: Callable[[str, int | None], Any] | None = None, force: bool = False) -> ValidatedTable:
    """The profile's validated table: from the cache, else validated now (minutes) and cached."""
    from rubikbot import cache
    from rubikbot.cache import PROFILE_VERSIONS
    from rubikbot.kinematics.validate import FaceUnreachable, cache_name, run_validation, unturnable_faces, \
        validated_version

    table = None if force else load_cached(profile)
    if table is None:
        run = run_validation(profile, workers=workers, progress=progress)
        cache.save(cache_name(profile), validated_version(profile), run.arrays, versions=PROFILE_VERSIONS)
        table = ValidatedTable(profile, run.arrays)
    missing = unturnable_faces(table)
    if missing:
        raise FaceUnreachable(missing, profile.name)
    return table


def cube_pose(profile: Profile) -> CubePose | None:
    """The cube's pose in the URDF base frame (the main body's, else the left arm's)."""
    kin = profile.kinematics
    if kin is None:
        return None
    from rubikbot.kinematics.robot import pybullet_module

    pb = pybullet_module()
    base = kin.base if kin.urdf is not None else (kin.arms[0].base or kin.base)
    inv = pb.invertTransform(base.position, base.quaternion)
    pos, orn = pb.multiplyTransforms(inv[0], inv[1], kin.cube.position, kin.cube.quaternion)
    q = np.array(orn, dtype=float)
    q /= np.linalg.norm(q)
    return CubePose(tuple(float(v) for v in pos), tuple(float(v) for v in q))  # type: ignore[arg-type]


def attach_trajectories(plan: Plan, table: ValidatedTable) -> Plan:
    """The plan with every arm action's trajectory and the cube pose.

    The plan is replayed from the table's start state (every action must be an edge). The joint
    values are tracked per arm: after a face turn the wrist has rolled by the turn's angle, which can
    leave it half a turn (or a whole turn) away from the configuration the table stores for the new
    grasp. The parallel jaws are symmetric under a half turn, so the same grasp is held; the
    following trajectories of that arm are shifted by that roll so each starts exactly where the
    previous one ended. A continuous wrist keeps the offset; a limited one unwinds it during the next
    transit or reposition (the validation reserved the time for it and checked the limits), and rolls
    a half turn the other way round where the stored way would leave its limits (the action's angle
    stays the table's: the same half turn).
    """
    from dataclasses import replace

    from rubikbot.motion.plan import ARM_TRAJECTORY_KINDS

    state = table.start_state
    offset = {a: 0.0 for a in ARMS}
    last_end: dict[str, tuple[float, ...] | None] = {a: None for a in ARMS}
    actions = []
    for i, action in enumerate(plan.actions):
        e = table.find(state, action)
        if e is None:
            raise ValueError(f"step {i}: {action} is not in the validated table")
        if action.kind in ARM_TRAJECTORY_KINDS:
            # a wrist that is not continuous unwinds a half-turn offset during a free-space move
            unwind = (not table.continuous_roll[ARMS.index(action.gripper)]
                      and action.kind in ("transit", "reposition"))
            # a half turn is the same turn either way round: a limited wrist at the far end of its
            # range rolls it back the other way (the validator checked both ways fit)
            reverse = (action.kind in ("turn", "reorient") and abs(action.angle or 0) == 180
                       and not table.fits(e, offset[action.gripper]))
            traj = table.trajectory(e, offset[action.gripper], unwind, reverse)
            if unwind:
                offset[action.gripper] = 0.0
            if traj is None:  # pragma: no cover - every arm move of a validated table has one
                raise ValueError(f"step {i}: no trajectory for {action}")
            prev = last_end[action.gripper]
            if prev is not None:
                jump = max(abs(a - b) for a, b in zip(prev, traj.positions[0]))
                if jump > 1e-6:
                    raise ValueError(f"step {i}: the {action.gripper} arm's trajectory starts {jump:.3g} rad "
                                     "away from where it is")
            if action.kind == "turn" or action.kind == "reorient":
                # after the roll the wrist differs from the table's configuration of the new grasp
                end_roll = traj.positions[-1][-1]
                nxt = table.next_state(state, e)[0]
                offset[action.gripper] = _roll_offset_after(table, nxt, action.gripper, end_roll)
            last_end[action.gripper] = traj.positions[-1]
            action = replace(action, trajectory=traj)
        actions.append(action)
        state = table.next_state(state, e)[0]
    return replace(plan, actions=tuple(actions), cube_pose=cube_pose(table.profile))


def _roll_offset_after(table: ValidatedTable, state: int, arm: str, end_roll: float) -> float:
    """Last-joint offset of `arm` in `state` relative to the table's stored configuration: the
    trajectory that leaves the new grasp (open, retreat, ...) starts at the stored roll."""
    _, left, right = table.split(state)
    stored = table.configuration(arm, left if arm == "left" else right)
    return end_roll - float(stored[-1]) if stored is not None else 0.0
