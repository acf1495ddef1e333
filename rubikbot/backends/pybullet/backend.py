"""The pybullet backend: executes Plan actions on a physical cube with two grippers.

Two scenes. When the profile has a robot (`kinematics`) and the plans come from the validated table
(docs/kinematics.md), or the `robot` option names one, its URDF is loaded and each gripper is the
jaw model rigidly mounted at an arm's tool frame: every motion is the arm's joints under
position/velocity control within the URDF's effort limits (`mounts.ArmMount`), the head camera
inspects the cube, and the arm tracking error, the holding arm's compliance and the cube's slip in
the pads are measured (`Measurements`). Without kinematics the grippers float, driven by world
constraints (`mounts.FloatingMount`), as described next.

Transit motions (home <-> pre-grasp, re-positioning) are kinematic: the gripper is put at its target
pose and the profile's duration is added to the clock. Contact phases (approach, close, turn,
reorient, open, retreat) are stepped in physics for their profile durations. Errors of the profile's
error model are injected physically: transits land off target, the approach adds its own error, wrist
rolls over- or under-shoot, and after every disturbance the cube is displaced in the holder's pads.
Failures are read from the physics: pads on the wrong layer (contacts with cubies of another layer,
which then hold the layer back), pads on the rim, a layer that did not follow the wrist (a jammed turn)
and a cube that falls (dropped). Pre-touch readings are ray casts from the fingertip beams of the
profile, passed through the shared `rubikbot.sensing.pretouch`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from rubikbot.backends.base import Backend, StepResult
from rubikbot.backends.pybullet import geometry as g
from rubikbot.backends.pybullet.camera import Camera, Lighting
from rubikbot.backends.pybullet.cube import GROUP_CUBE, CubeJammed, CubeSpec, PhysicalCube
from rubikbot.backends.pybullet.gripper import Gripper, gripper_urdf
from rubikbot.backends.pybullet.mounts import ArmMount, FloatingMount, Unreachable
from rubikbot.backends.pybullet.world import BackendUnavailable, PhysicsSettings, World
from rubikbot.cube import Cube
from rubikbot.motion.grasps import GRASPS, Grasp
from rubikbot.motion.orientation import ROTATIONS, parse_orientation
from rubikbot.motion.plan import Action
from rubikbot.sensing import pretouch as pt
from rubikbot.sensing.errors import DROPPED_CUBE, JAMMED_TURN, MISSED_LAYER, error_model_of

if TYPE_CHECKING:
    from rubikbot.backends.pybullet.robot import TableTop

__all__ = ["PybulletBackend", "BackendUnavailable"]

FLOATING_WORKSPACE = np.array([0.0, 0.0, 1.0])   # the cube's nominal centre in the floating scene
TABLE_DROP = 0.25                       # the table top this far below the cube's working centre
STANDOFF = 0.050                        # pre-grasp pose: this far back along h from the grasp pose
JAW_OPEN = 0.040                        # pad inner face from the centre line, open
SQUEEZE = 0.002                         # the jaw target this far inside the cube's face when closing
GRIP_FORCE = 1000.0                     # N, grasp constraint of a good grip
WEAK_GRIP_FORCE = 0.02                  # N, a grip too near the edge to carry the cube
TURN_GRIP_FORCE = 40.0                  # N, a turner's pads on a layer: plenty to turn a free layer,
                                        # and they slip (not the cube) when the layer is blocked
TURN_MISS_DEG = 20.0                    # a layer this far short of the commanded roll did not turn
HALF_TURN_ABOUT_H = np.diag([1.0, -1.0, -1.0])   # a gripper frame (h, p, t) turned half a turn about h
UNREACHABLE = "unreachable pose"        # a failure cause: the arm's IK has no solution in its limits
_SPAN_LATERAL = {"L": -1.0, "C": 0.0, "R": 1.0, "LC": -0.5, "CR": 0.5}


def _frame(grasp: Grasp) -> np.ndarray:
    return np.array([grasp.h, grasp.p, grasp.t], dtype=float).T


class _Hand:
    """One gripper and what carries it, with the state of its grasp."""

    def __init__(self, gripper: Gripper, mount) -> None:
        self.gripper = gripper
        self.mount = mount
        self.grasp: Grasp | None = None
        self.closed = False
        self.turned = False
        self.error = np.zeros(3)        # injected position error of the current arm pose (m, world)
        self.correction = np.zeros(3)   # pre-touch correction of the grasp target (m, world)
        self.roll_correction = 0.0
        self.grip_force = 0.0
        self.wrong_layer = False        # the last close pressed a cubie of a neighbouring layer
        self.half_turned = False
        """The jaws are held half a turn about h from the grasp's frame (the same grasp for symmetric
        jaws): the plan's wrist keeps the roll of a face turn."""


@dataclass
class Measurements:
    """Errors the physics produces, measured during one run (metres and radians)."""

    contact_errors: list[float] = field(default_factory=list)
    """Per close: distance of the pad midpoint from the contact pose it was sent to."""
    holder_give: list[float] = field(default_factory=list)
    """Per turn: the largest displacement of the holding gripper while the other turns."""
    holder_residual: list[float] = field(default_factory=list)
    """Per turn: the holding gripper's displacement left after the turn (compliance not given back)."""
    slip_position: list[float] = field(default_factory=list)
    """Per disturbance: how far the cube moved in the holder's pads (before any injected slip)."""
    slip_rotation: list[float] = field(default_factory=list)
    wrong_layer_grips: int = 0


@dataclass
class _Run:
    """Everything one reset .. report cycle changes (a reset makes a new one)."""

    rng: np.random.Generator
    cube: PhysicalCube
    hands: dict[str, _Hand]
    belief: tuple[np.ndarray, np.ndarray]
    cov: np.ndarray
    """Covariance of the believed cube pose (mm², rad²)."""
    orientation: int
    expected: Cube
    wall_t0: float
    sim_t0: float = 0.0
    """Simulated time at which the plan's execution started (after an inspection)."""
    frames: list[np.ndarray] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    sensing_log: list[pt.Estimate] = field(default_factory=list)
    sensing_s: float = 0.0
    inspection: dict[str, Any] | None = None
    resume_with: str | None = None
    """The facelets of the cube just inspected: a reset with this cube continues from the inspection."""
    measured: Measurements = field(default_factory=Measurements)
    recorded_at: float = -1.0
    """Simulated time of the last video frame."""
    failure_detail: str | None = None
    """What exactly failed, when the cause alone does not say (which pose an arm could not reach)."""


class PybulletBackend(Backend):
    """Physical execution in pybullet. Options: gui, pretouch (True), errors (True), error_scale (1.0,
    see `ErrorModel.scaled`), record (dir), video (file, see `video.py`), lighting (camera.Lighting),
    settings (world.PhysicsSettings), robot (a `robot.RobotDescription`; default: the profile's
    kinematics when the model's table is the validated one, else None = floating grippers)."""

    name = "pybullet"
    physical = True  # a simulator: `rubikbot simulate` offers --gui, --record and --video for it

    def __init__(self, model: Any, **options: Any) -> None:
        super().__init__(model, **options)
        self.gui = bool(options.get("gui", False))
        self.use_pretouch = bool(options.get("pretouch", True))
        self.use_errors = bool(options.get("errors", True))
        self.record_dir = Path(options["record"]) if options.get("record") else None
        self.video_path = Path(options["video"]) if options.get("video") else None
        self.lighting = options.get("lighting") or Lighting()
        self.settings = options.get("settings") or PhysicsSettings()
        self.seed = options.get("seed")
        profile = model.profile
        self.profile = profile
        self.errors = error_model_of(profile, float(options.get("error_scale", 1.0)))
        self.sensing = pt.pretouch_of(profile) if self.use_pretouch else None
        self.durations = profile.durations
        self.pitch = self.errors.cubie_mm / 1000.0
        self.pad = self.errors.pad_mm / 1000.0
        if "robot" in options:
            self.robot_desc = options["robot"]
        elif getattr(model, "table_kind", "rules") == "validated":
            # the arms execute only what the motion planner validated: on the rules table their
            # joint paths are unchecked, so that scene keeps the floating grippers
            from rubikbot.backends.pybullet.robot import robot_description

            self.robot_desc = robot_description(profile)
        else:
            self.robot_desc = None
        self.workspace = (np.array(self.robot_desc.cube_position, dtype=float) if self.robot_desc
                          else FLOATING_WORKSPACE.copy())
        self.world: World | None = None
        self.robot = None
        self.run_state: _Run | None = None
        self.inspection_progress: dict[str, float] = {}
        self.face_images: dict[str, np.ndarray] = {}
        self._urdf = None
        self._scene_camera: Camera | None = None
        self._video = None

    # -- the run's state, by name ---------------------------------------------------------------------

    @property
    def cube(self) -> PhysicalCube:
        return self._state().cube

    @property
    def arms(self) -> dict[str, _Hand]:
        return self._state().hands

    @property
    def failures(self) -> list[str]:
        return self._state().failures if self.run_state else []

    @property
    def sensing_log(self) -> list[pt.Estimate]:
        return self._state().sensing_log

    @property
    def frames(self) -> list[np.ndarray]:
        return self.run_state.frames if self.run_state else []

    def _state(self) -> _Run:
        if self.run_state is None:
            raise RuntimeError("reset the backend before executing actions")
        return self.run_state

    # -- lifecycle -----------------------------------------------------------------------------------

    def open(self) -> None:
        if self.world is None:
            self.world = World(gui=self.gui, settings=self.settings)
            self._urdf = gripper_urdf(self.pad)
            if self.gui and self.robot_desc is not None:  # pragma: no cover - needs a display
                self.world.p.resetDebugVisualizerCamera(1.6, 130, -25, self.workspace.tolist())

    def close(self) -> None:
        self._finish_video()
        if self.robot is not None:
            self.robot.close()
            self.robot = None
        if self.world is not None:
            self.world.close()
            self.world = None

    def reset(self, cube: Cube, seed: int | None = None) -> None:
        """Build the scene: the cube in `cube`'s state held by the profile's start grasp(s).

        Right after `inspect()` a reset with the same cube keeps the scene as it is (the robot already
        holds the cube it has just looked at), so `run(plan, cube)` continues from the inspection.
        """
        run = self.run_state
        if run is not None and run.resume_with is not None:
            resume, run.resume_with = run.resume_with, None
            if resume == cube.facelets:
                return
        self.open()
        wall_t0 = time.perf_counter()
        w = self.world
        p = w.p
        p.resetSimulation()
        s = self.settings
        p.setGravity(0, 0, s.gravity)
        p.setPhysicsEngineParameter(fixedTimeStep=s.time_step, numSolverIterations=s.solver_iterations)
        w.steps, w.sim_time = 0, 0.0
        w.before_step = []
        self._scene_camera = None
        top = float(self.workspace[2] - TABLE_DROP)
        if self.robot_desc is None:
            w.add_table(top)
        elif self.robot_desc.table is not None:  # the table the arms stand on
            table = self.robot_desc.table
            w.add_table(table.top_z, centre=table.centre, half_size=table.half_size)
        else:  # in front of the robot, under the cube
            w.add_table(top, centre=self.workspace[:2], half_size=(0.22, 0.35))
        rng = np.random.default_rng(seed if seed is not None else self.seed)
        o = self.profile.start.orientation
        rot = np.array(ROTATIONS[o], dtype=float)
        # The true cube pose differs from the believed one by the initial error.
        if self.use_errors:
            trans, rvec = self.errors.sample_initial(rng)
        else:
            trans, rvec = np.zeros(3), np.zeros(3)
        var_t = self.errors.initial_position_mm ** 2
        var_r = math.radians(self.errors.initial_rotation_deg) ** 2
        spec = CubeSpec(pitch=self.pitch, turn_tolerance_deg=self.errors.tolerance.turn_deg,
                        snap_tolerance_deg=0.5)
        physical = PhysicalCube(w, self.workspace + trans / 1000.0, _rotvec(rvec) @ rot, spec)
        physical.set_facelet_poses(g.poses_from_facelets(cube.facelets))
        hands = self._build_hands()
        self.run_state = run = _Run(rng=rng, cube=physical, hands=hands,
                                    belief=(self.workspace.copy(), rot.copy()),
                                    cov=np.diag([var_t] * 3 + [var_r] * 3), orientation=o, expected=cube,
                                    wall_t0=wall_t0)
        self.inspection_progress = {}
        # the start holders close on their grasps (the cube is where they hold it)
        for name, gi in zip(("left", "right"), self.profile.start.grasps):
            if gi is None:
                continue
            hand = hands[name]
            grasp = GRASPS[gi]
            hand.grasp = grasp
            try:
                hand.mount.place(self._true_grasp_pose(grasp), near=self._planned_configuration(name, grasp))
            except Unreachable as exc:
                raise ValueError(f"the start grasp {grasp.id}: {exc}") from None
            hand.gripper.reset_jaws(1.5 * self.pitch + 0.0005)
            hand.gripper.set_jaws(1.5 * self.pitch - SQUEEZE)
            # the cube hangs from the holder from the start: hold the core while the jaws settle
            core_pos, core_rot = physical.core_pose()
            hold = p.createConstraint(physical.core, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                      core_pos.tolist(), childFrameOrientation=g.quat_from_matrix(core_rot))
            w.step(30)
            cause = self._grip(hand)
            p.removeConstraint(hold)
            if cause:
                raise RuntimeError(f"the start grasp {grasp.id} does not hold the cube ({cause})")
            hand.closed = True
        w.step(20)
        w.sim_time = 0.0
        run.sim_t0 = 0.0
        self._record(force=True)

    def _planned_configuration(self, arm: str, grasp: Grasp) -> np.ndarray | None:
        """The arm's configuration closed on `grasp` as the validated table stores it (None for a
        table without kinematics)."""
        from rubikbot.kinematics.table import ValidatedTable
        from rubikbot.kinematics.validate import CLOSED, status

        table = self.model.table
        if not isinstance(table, ValidatedTable):
            return None
        return table.configuration(arm, status(CLOSED, grasp.index))

    def _build_hands(self) -> dict[str, _Hand]:
        """The two grippers: on the robot's arms (loaded here) or floating beside the cube."""
        w = self.world
        p = w.p
        hands: dict[str, _Hand] = {}
        if self.robot_desc is not None:
            from rubikbot.backends.pybullet.robot import ArmRobot

            if self.robot is not None:
                self.robot.close()
            self.robot = ArmRobot(w, self.robot_desc)
            for name, arm in self.robot.arms.items():
                pos, rot = arm.tool_pose()
                grip = Gripper(w, name, self._urdf, pos, rot, jaw_force=15.0)
                grip.mount(self.robot.body, arm.anchor, *arm.anchor_grip)
                grip.reset_jaws(JAW_OPEN)
                hands[name] = _Hand(grip, ArmMount(w, grip, arm))
                arm.set_fingers(self.robot.finger_angle(JAW_OPEN))
            self.robot.counterbalance_bodies([(h.gripper.body, h.gripper.masses()) for h in hands.values()])
            w.before_step.append(lambda: self.robot.counterbalance(self.settings.gravity))
        else:
            for name, side in (("left", 1.0), ("right", -1.0)):
                home = (self.workspace + np.array([-0.05, side * 0.32, 0.0]), np.eye(3))
                grip = Gripper(w, name, self._urdf, home[0], home[1], jaw_force=15.0)
                grip.reset_jaws(JAW_OPEN)
                hands[name] = _Hand(grip, FloatingMount(w, grip, home))
        # The transition table keeps the grippers apart; their simplified boxes (palm, open fingers on a
        # transit) are not checked against each other.
        la, ra = hands["left"].gripper.body, hands["right"].gripper.body
        for i in range(-1, p.getNumJoints(la)):
            for j in range(-1, p.getNumJoints(ra)):
                p.setCollisionFilterPair(la, ra, i, j, 0)
        return hands

    # -- poses ---------------------------------------------------------------------------------------

    def _grasp_pose(self, grasp: Grasp, cube_pos, cube_rot_delta) -> tuple[np.ndarray, np.ndarray]:
        """Gripper base pose (pad midpoint, frame h p t) for `grasp` on a cube at cube_pos."""
        f = _frame(grasp)
        h, t = f[:, 0], f[:, 2]
        local = -h * (1.5 - 0.5 * grasp.depth) * self.pitch + t * _SPAN_LATERAL[grasp.span] * self.pitch
        return cube_pos + cube_rot_delta @ local, cube_rot_delta @ f

    def _belief_delta(self) -> np.ndarray:
        """The believed cube rotation relative to its lattice orientation."""
        run = self._state()
        return run.belief[1] @ np.array(ROTATIONS[run.orientation], dtype=float).T

    def target_pose(self, hand: _Hand) -> tuple[np.ndarray, np.ndarray]:
        pos, frame = self._grasp_pose(hand.grasp, self._state().belief[0], self._belief_delta())
        if hand.half_turned:
            frame = frame @ HALF_TURN_ABOUT_H
        if hand.roll_correction:
            frame = g.axis_angle(frame[:, 0], hand.roll_correction) @ frame
        return pos + hand.correction + hand.error, frame

    def _true_grasp_pose(self, grasp: Grasp):
        run = self._state()
        cpos, crot = run.cube.core_pose()
        delta = crot @ np.array(ROTATIONS[run.orientation], dtype=float).T
        return self._grasp_pose(grasp, cpos, delta)

    # -- execution -----------------------------------------------------------------------------------

    def execute(self, action: Action) -> StepResult:
        run = self._state()
        w = self.world
        t0 = w.sim_time
        hand = run.hands[action.gripper]
        kind = action.kind
        cause = None
        sensing = 0.0
        grasp = Grasp.parse(action.grasp) if action.grasp else None
        try:
            if kind in ("transit", "reposition"):
                self._transit(hand, grasp, action)
            elif kind == "pretouch":  # the scan happens while the arm holds still at the pre-grasp
                hand.mount.dwell(action.duration_s, then=lambda: self._pretouch(hand))
                sensing = action.duration_s
            elif kind == "approach":
                self._approach(hand, action.duration_s, action.trajectory)
            elif kind == "close":
                cause = self._close(hand, action.duration_s)
            elif kind == "turn":
                cause = self._turn(hand, action)
            elif kind == "reorient":
                cause = self._reorient(hand, action)
            elif kind == "open":
                cause = self._open(hand, action.duration_s)
            elif kind == "retreat":
                self._retreat(hand, action.duration_s, action.trajectory)
        except Unreachable as exc:
            cause = UNREACHABLE
            run.failure_detail = f"{action}: {exc}"
        if cause is None:
            cause = self._check_dropped()
        if cause:
            run.failures.append(cause)
        self._record()
        run.sensing_s += sensing
        return StepResult(ok=cause is None, duration_s=w.sim_time - t0, sensing_s=sensing, cause=cause)

    def _steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.settings.time_step)))

    def _transit(self, hand: _Hand, grasp: Grasp | None, action: Action) -> None:
        grip = hand.gripper
        if hand.closed:
            grip.release()
            hand.closed = False
        hand.correction = np.zeros(3)
        hand.roll_correction = 0.0
        if isinstance(hand.mount, FloatingMount):
            grip.reset_jaws(JAW_OPEN)  # the jaws open at once on a kinematic transit
        else:
            grip.set_jaws(JAW_OPEN)
        self._set_fingers(hand, JAW_OPEN)
        trajectory = action.trajectory
        if grasp is None:
            hand.grasp = None
            hand.mount.transit(None, action.duration_s, trajectory)
        else:
            hand.grasp = grasp
            hand.error = self.errors.sample_transit(self._state().rng) / 1000.0 if self.use_errors \
                else np.zeros(3)
            hand.half_turned = False
            if trajectory is not None:
                hand.half_turned = hand.mount.ends_half_turned(trajectory, self.target_pose(hand)[1])
            pos, frame = self.target_pose(hand)
            hand.mount.transit((pos - frame[:, 0] * STANDOFF, frame), action.duration_s, trajectory)

    def _set_fingers(self, hand: _Hand, opening: float) -> None:
        """The robot's own fingers (mimic joints tied by gears) follow the jaw opening."""
        if self.robot is not None:
            hand.mount.arm.set_fingers(self.robot.finger_angle(opening))

    def _pretouch(self, hand: _Hand) -> None:
        if self.sensing is None or hand.grasp is None:
            return
        run = self._state()
        grasp = hand.grasp
        # the scan is in the gripper's own frame: half turned, its t axis (and the span offset) flip
        side = -1.0 if hand.half_turned else 1.0
        geom = pt.GraspGeometry(depth=int(grasp.depth), lateral=side * _SPAN_LATERAL[grasp.span])
        origins, directions = pt.scan_rays(self.sensing)
        k, b, _ = origins.shape
        # the gripper's real grasp pose: where it would close if it went straight in from here
        gpos, grot = hand.gripper.pose()
        gpos = gpos + grot[:, 0] * STANDOFF
        o_world = gpos + (origins.reshape(-1, 3) / 1000.0) @ grot.T
        d_world = directions.reshape(-1, 3) @ grot.T
        far = self.errors.sensor.range_mm[1] / 1000.0 * 1.5
        hits = self.world.p.rayTestBatch(o_world.tolist(), (o_world + d_world * far).tolist(),
                                         collisionFilterMask=GROUP_CUBE)
        dist = np.array([h[2] * far * 1000.0 if h[0] >= 0 else np.nan for h in hits]).reshape(k, b)
        readings = self.errors.sample_readings(dist, run.rng) if self.use_errors else \
            np.where((dist >= self.errors.sensor.range_mm[0]) & (dist <= self.errors.sensor.range_mm[1]),
                     dist, np.nan)
        frame = _frame(grasp) @ HALF_TURN_ABOUT_H if hand.half_turned else _frame(grasp)
        prior = pt.prior_in_gripper(run.cov, self._gripper_cov(), frame)
        est = pt.estimate(readings, geom, self.sensing, self.errors.cubie_mm, self.errors.sensor.noise_mm,
                          prior)
        run.sensing_log.append(est)
        corr = pt.correct_grasp(est)
        hand.correction = hand.correction + frame @ corr.translation_mm / 1000.0
        hand.roll_correction += corr.roll_rad
        shift, run.cov = pt.update_belief(run.cov, self._gripper_cov(), est, frame)
        pos, rot = run.belief
        run.belief = (pos + shift[:3] / 1000.0, _rotvec(shift[3:]) @ rot)

    def _gripper_cov(self) -> np.ndarray:
        q = np.zeros((6, 6))
        q[:3, :3] = np.eye(3) * (self.errors.transit_mm ** 2 + self.errors.approach_mm ** 2)
        q[3:, 3:] = np.eye(3) * 1e-8
        return q

    def _move_linear(self, hand: _Hand, start, end, rot_start, rot_end, seconds: float, trajectory=None) -> None:
        axis, angle = _axis_angle_of(rot_end @ rot_start.T)

        def path(a: float):
            rot = g.axis_angle(axis, angle * a) @ rot_start if angle > 1e-9 else rot_end
            return start + (end - start) * a, rot

        hand.mount.follow(path, seconds, trajectory)

    def _approach(self, hand: _Hand, duration: float, trajectory=None) -> None:
        if self.use_errors:
            hand.error = hand.error + self.errors.sample_approach(self._state().rng) / 1000.0
        target, frame = self.target_pose(hand)
        pos, rot = hand.mount.path_start()
        self._move_linear(hand, pos, target, rot, frame, duration, trajectory)

    def _retreat(self, hand: _Hand, duration: float, trajectory=None) -> None:
        pos, rot = hand.mount.path_start()
        self._move_linear(hand, pos, pos - rot[:, 0] * STANDOFF, rot, rot, duration, trajectory)

    def _close(self, hand: _Hand, duration: float) -> str | None:
        grip = hand.gripper
        run = self._state()
        run.measured.contact_errors.append(float(np.linalg.norm(grip.pose()[0] - hand.mount.target[0])))
        grip.set_jaws(1.5 * self.pitch - SQUEEZE)
        self._set_fingers(hand, 1.5 * self.pitch - SQUEEZE)
        self.world.step(self._steps(duration))
        hand.closed = True
        hand.turned = False
        return self._grip(hand)

    def _pad_depths(self, hand: _Hand) -> list[float]:
        """Per pad: how much deeper than intended its centre sits along h (m), from the physics."""
        grip = hand.gripper
        out = []
        cpos, crot = self._state().cube.core_pose()
        h_cube = crot.T @ grip.pose()[1][:, 0]
        nominal = -1.5 * self.pitch + 0.5 * hand.grasp.depth * self.pitch
        for link in grip.pads:
            ls = self.world.p.getLinkState(grip.body, link)
            c = crot.T @ (np.array(ls[4]) - cpos)  # the link frame (the pad centre), not its COM
            out.append(float(np.dot(c, h_cube)) - nominal)
        return out

    def _grip(self, hand: _Hand) -> str | None:
        """Make the grasp constraints from the pads' contacts; name what went wrong physically."""
        run = self._state()
        grip = hand.gripper
        contacts = grip.pad_contacts(run.cube.bodies)
        if not all(contacts):
            return MISSED_LAYER if hand.grasp.depth == 1 else DROPPED_CUBE
        depths = self._pad_depths(hand)
        touched = sorted({c[0] for pad in contacts for c in pad})
        cells = {run.cube.cell_of(b) for b in touched}
        grasp = hand.grasp
        delta = np.array(ROTATIONS[run.orientation], dtype=int)
        # the cells the grasp should touch, in the cube frame
        intended = {tuple(int(v) for v in delta.T @ np.array(c)) for c in grasp.touches}
        rim = [d for d in depths if -d > (0.5 * self.pitch * grasp.depth - 0.5 * self.pad) + 1e-4]
        cause = None
        force = GRIP_FORCE if grasp.depth >= 2 else TURN_GRIP_FORCE
        hand.wrong_layer = False
        if grasp.depth == 1 and rim:
            cause = MISSED_LAYER  # the pad rides on the rounded rim of the layer and slips off
            force = WEAK_GRIP_FORCE
        elif grasp.depth == 1 and not cells <= intended:
            # a pad also presses a cubie of the next layer: it is gripped too (below), so the layer
            # cannot follow the wrist and the turn jams; counted in the report
            hand.wrong_layer = True
            run.measured.wrong_layer_grips += 1
        if grasp.depth >= 2 and min(depths) < -self.errors.tolerance.hold_mm / 1000.0:
            force = WEAK_GRIP_FORCE  # too near the edge to carry the cube: it slides out when alone
        # A holding grasp holds the cubies it touches, which are fixed to the core: one stiff constraint
        # to the core is equivalent and keeps the chain of soft constraints short. A turning grasp holds
        # the cubies it touches (they turn with the layer; a wrongly touched one holds the layer back).
        grip.grip(touched if grasp.depth == 1 else [run.cube.core], force)
        hand.grip_force = force
        # once gripped, the fingers hold their place instead of squeezing on (the squeeze would load
        # the cube's soft internal constraints and let it sag in the hand)
        for j, q in zip(grip.jaws, grip.jaw_positions()):
            self.world.p.setJointMotorControl2(grip.body, j, self.world.p.POSITION_CONTROL,
                                               targetPosition=q + 0.0005, force=grip.jaw_force)
        return cause

    def _holders(self, turner: _Hand) -> list[_Hand]:
        return [h for h in self._state().hands.values() if h is not turner and h.closed and h.gripper.holding]

    def _turn(self, hand: _Hand, action: Action) -> str | None:
        run = self._state()
        face = action.face
        cube = run.cube
        roll = math.radians(action.angle)
        if self.use_errors:
            roll += self.errors.sample_roll(run.rng)
        ok, _why = cube.can_turn(face)
        start_angle = 0.0
        if ok:
            try:
                cube.begin_turn(face)
                start_angle = cube.layer_angle(face)
            except CubeJammed:  # the cubies are too far off the lattice to make up the layer
                ok = False
        holders = self._holders(hand)
        before = [(h, h.gripper.pose()[0], self._cube_in_pads(h)) for h in holders]
        give = [0.0] * len(before)

        def watch():
            for k, (h, pos0, _rel) in enumerate(before):
                give[k] = max(give[k], float(np.linalg.norm(h.gripper.pose()[0] - pos0)))

        self._roll_wrist(hand, roll, action.duration_s, watch if before else None, action.trajectory)
        self.world.step(self._steps(0.1))
        hand.turned = True
        hand.grasp = hand.grasp.rolled(action.angle)
        for k, (h, pos0, rel0) in enumerate(before):
            run.measured.holder_give.append(give[k])
            run.measured.holder_residual.append(float(np.linalg.norm(h.gripper.pose()[0] - pos0)))
            self._measure_slip(h, rel0)
        try:
            turned = cube.layer_angle(face) - start_angle if ok else 0.0
        except CubeJammed as exc:  # the turn pushed the layer's centre cubie out of its cell
            run.failure_detail = f"{action}: {exc}"
            ok = False
        if not ok:
            hand.gripper.release()  # the pads slipped on the blocked layer
            self.world.step(self._steps(0.2))
            return JAMMED_TURN
        # layer angle is about the outward normal; a +90 wrist roll about h = -n is -90 about n
        err = (turned + action.angle + 180.0) % 360.0 - 180.0
        cube.end_turn()
        for h in run.hands.values():  # re-make the grips at the snapped cubie poses
            if h.closed and h.gripper.holding:
                bodies = list(h.gripper.gripped)
                h.gripper.release()
                h.gripper.grip(bodies, h.grip_force)
        if abs(err) > TURN_MISS_DEG:
            return JAMMED_TURN
        run.expected = run.expected.apply(str(action.move))
        try:
            now = cube.facelets()
        except ValueError as exc:       # two cubies in one cell
            now, why = None, str(exc)
        else:
            why = "the cubies show another state than the plan's after this turn"
        if now != run.expected.facelets:  # e.g. a pad dragged a neighbouring layer along
            run.failure_detail = f"{action}: {why}"
            return MISSED_LAYER
        return None

    def _roll_wrist(self, hand: _Hand, angle: float, duration: float, watch=None, trajectory=None) -> None:
        """Roll the gripper by `angle` (radians) about its heading; with the plan's trajectory, the
        way round it takes (a half turn of a limited wrist goes whichever way its limits leave)."""
        pos, rot = hand.mount.target
        axis = rot[:, 0]
        if trajectory is not None:
            other = angle - math.copysign(2 * math.pi, angle)
            angle = min((angle, other), key=lambda a: hand.mount.off_plan(
                trajectory, 0.25, g.axis_angle(axis, a / 4) @ rot))

        def path(a: float):
            if watch is not None:
                watch()
            return pos, g.axis_angle(axis, angle * a) @ rot

        hand.mount.follow(path, duration, trajectory)
        if watch is not None:
            watch()

    def _reorient(self, hand: _Hand, action: Action) -> str | None:
        run = self._state()
        roll = math.radians(action.angle)
        if self.use_errors:
            roll += self.errors.sample_roll(run.rng)
        pos, rot = hand.mount.target
        axis = rot[:, 0]
        rel0 = self._cube_in_pads(hand)
        self._roll_wrist(hand, roll, action.duration_s, trajectory=action.trajectory)
        r = g.axis_angle(axis, math.radians(action.angle))
        bpos, brot = run.belief
        run.belief = (pos + r @ (bpos - pos), r @ brot)
        hand.grasp = hand.grasp.rolled(action.angle)
        run.orientation = parse_orientation(action.orientation) if action.orientation else run.orientation
        self._measure_slip(hand, rel0)
        self._slip("reorient", hand)
        return None

    def _open(self, hand: _Hand, duration: float) -> str | None:
        grip = hand.gripper
        handed_over = hand.closed and not hand.turned
        others = [h for h in self._state().hands.values() if h is not hand and h.closed]
        rel0 = [self._cube_in_pads(h) for h in others]
        grip.release()
        hand.closed = False
        grip.set_jaws(JAW_OPEN)
        self._set_fingers(hand, JAW_OPEN)
        self.world.step(self._steps(duration))
        hand.turned = False
        if len(others) == 1:  # the grip passes to the remaining holder: the cube slips in its pads
            self._measure_slip(others[0], rel0[0])
            self._slip("handoff" if handed_over else "turn", others[0])
            self.world.step(self._steps(0.05))
        return None

    def _cube_in_pads(self, holder: _Hand) -> tuple[np.ndarray, np.ndarray]:
        """The cube core's pose in the holder's gripper frame (to measure slip)."""
        gpos, grot = holder.gripper.pose()
        cpos, crot = self._state().cube.core_pose()
        return grot.T @ (cpos - gpos), grot.T @ crot

    def _measure_slip(self, holder: _Hand, before: tuple[np.ndarray, np.ndarray]) -> None:
        pos, rot = self._cube_in_pads(holder)
        m = self._state().measured
        m.slip_position.append(float(np.linalg.norm(pos - before[0])))
        m.slip_rotation.append(g.rotation_angle(rot @ before[1].T))

    def _slip(self, event: str, holder: _Hand) -> None:
        """Displace the cube in the holder's pads by one slip step of the error model (physically:
        the physics' own slip of a constraint-held cube is far below the model's, see Measurements)."""
        if not self.use_errors or not holder.gripper.holding:
            return
        run = self._state()
        frame = holder.gripper.pose()[1]
        d_trans, d_rot = self.errors.sample_slip(event, run.rng)
        shift = frame @ d_trans / 1000.0
        rot = _rotvec(frame @ d_rot)
        bodies = list(holder.gripper.gripped)
        holder.gripper.release()
        centre = run.cube.core_pose()[0]
        p = self.world.p
        for b in run.cube.all_bodies():
            bp, bq = p.getBasePositionAndOrientation(b)
            newp = centre + rot @ (np.array(bp) - centre) + shift
            p.resetBasePositionAndOrientation(b, newp.tolist(), g.quat_from_matrix(rot @ g.matrix_from_quat(bq)))
        holder.gripper.grip(bodies, holder.grip_force)
        slip = self.errors.slip[event]
        cov = np.zeros((6, 6))
        cov[:3, :3] = frame @ np.diag(np.square(slip.position_mm)) @ frame.T
        cov[3:, 3:] = frame @ np.diag(np.square(np.radians(slip.rotation_deg))) @ frame.T
        run.cov = run.cov + cov

    def _check_dropped(self) -> str | None:
        run = self._state()
        held = any(h.closed and h.gripper.holding for h in run.hands.values())
        if not held:
            self.world.step(self._steps(0.3))
            return DROPPED_CUBE
        if run.cube.core_pose()[0][2] < self.workspace[2] - 3 * self.pitch:
            return DROPPED_CUBE
        return None

    # -- camera inspection ---------------------------------------------------------------------------

    def head_camera(self) -> Camera:
        """The camera that inspects the cube: the robot's head camera pointed at the cube (pan and tilt
        joints), or in the floating scene and for a robot without a head camera (the Panda pair) a
        camera 0.3 m in front of the cube on the robot's side."""
        if self.robot is None or self.robot.desc.camera_link is None:
            return Camera(self.world, self.workspace + np.array([-0.30, 0.0, 0.0]), self.workspace,
                          up=(0, 0, 1), fov_deg=20.0, width=160, height=160, lighting=self.lighting)
        eye, forward, up = self.robot.look_at(self.workspace)
        distance = float(np.linalg.norm(self.workspace - eye))
        # the same angular size of the cube as the floating scene's camera: 20 deg at 0.3 m
        fov = math.degrees(2 * math.atan(math.tan(math.radians(10.0)) * 0.30 / distance))
        return Camera(self.world, eye, eye + forward * distance, up=up, fov_deg=fov, width=160,
                      height=160, lighting=self.lighting)

    def inspect(self) -> tuple[str, list[Action], float]:
        """Show every face to the head camera and read the stickers (the robot does not know the cube).

        Returns (facelets read, the actions executed, robot seconds). Raises
        `rubikbot.sensing.vision.UnreadableFaceletError` (names the facelet) or InvalidCubeError when
        the images do not give a valid cube, RuntimeError when a motion of the tour fails.
        """
        from rubikbot.backends.pybullet.inspection import cached_inspection, with_trajectories
        from rubikbot.sensing import vision

        run = self._state()
        steps = with_trajectories(self.model.table, cached_inspection(self.model.table, pretouch=self.use_pretouch))
        images: dict[str, np.ndarray] = {}
        actions: list[Action] = []
        t0 = self.world.sim_time
        self.inspection_progress = {"seconds": 0.0, "actions": 0}
        camera = None
        for step in steps:
            if isinstance(step, str):
                face = step.split()[1]
                camera = camera or self.head_camera()
                images[face] = camera.face_view(camera.render(), run.cube, face)
                continue
            result = self.execute(step)
            actions.append(step)
            self.inspection_progress = {"seconds": self.world.sim_time - t0, "actions": len(actions)}
            if not result.ok:
                raise RuntimeError(f"inspection failed at {step}: {result.cause}")
        seconds = self.world.sim_time - t0
        self.face_images = images
        reading = vision.read_rectified_faces(images)
        run.inspection = {"inspected_facelets": reading.facelets, "inspection_time_s": round(seconds, 3),
                          "inspection_actions": len(actions)}
        run.resume_with = run.expected.facelets  # a reset with this same cube continues from here
        run.failures.clear()
        run.sim_t0 = self.world.sim_time
        return reading.facelets, actions, seconds

    # -- state and reporting -------------------------------------------------------------------------

    def final_facelets(self) -> str:
        return self._state().cube.facelets()

    def cube_solved(self) -> bool | None:
        """Whether the cubie poses show a solved cube; False when they show no cube at all (two
        cubies in one cell, a cubie off the lattice: `final_facelets` is None in the report)."""
        try:
            return Cube.from_facelets(self.final_facelets()).is_solved()
        except ValueError:  # InvalidCubeError, or the poses give no facelet string
            return False

    def report_extras(self) -> Mapping[str, Any]:
        run = self._state()
        try:
            final = self.final_facelets()
        except ValueError as exc:
            final = None
            problem = str(exc)
        else:
            problem = None
        extra: dict[str, Any] = dict(run.inspection or {})
        sheet = self.write_contact_sheet()
        if sheet is not None:
            extra["contact_sheet"] = str(sheet)
        if problem:
            extra["final_state_problem"] = problem
        if run.failure_detail:
            extra["failure_detail"] = run.failure_detail
        extra.update({"final_facelets": final,
                      "simulated_time_s": round(self.world.sim_time - run.sim_t0, 3),
                      "wall_time_s": round(time.perf_counter() - run.wall_t0, 3),
                      "physics_steps": self.world.steps,
                      "pretouch_scans": len(run.sensing_log),
                      "pretouch_seen": sum(e.seen for e in run.sensing_log),
                      "wrong_layer_grips": run.measured.wrong_layer_grips,
                      "robot_model": self.profile.name if self.robot_desc else None})
        extra.update(self._measured_figures())
        if self._video is not None:
            extra["video"] = {"path": str(self.video_path), "frames": self._video.frames}
        return extra

    def _measured_figures(self) -> dict[str, Any]:
        """The physics' own errors next to the error model's sigmas (mm, deg)."""
        m = self._state().measured

        def stats(values, scale=1000.0):
            if not values:
                return None
            v = np.asarray(values) * scale
            return {"max": round(float(v.max()), 4), "mean": round(float(v.mean()), 4)}

        out: dict[str, Any] = {"contact_error_mm": stats(m.contact_errors)}
        if self.robot is not None:
            samples = [a.tracking for a in self.robot.arms.values()]
            n = sum(t.samples for t in samples)
            out["arm_tracking_error_mm"] = {
                "max": round(1000 * max(t.max_m for t in samples), 4),
                "mean": round(1000 * sum(t.total_m for t in samples) / n, 4) if n else 0.0}
        out["holding_compliance_mm"] = {"give": stats(m.holder_give), "residual": stats(m.holder_residual),
                                        "model_drift_sigma": self.errors.drift["turn"].position_mm}
        out["slip_in_pads"] = {"position_mm": stats(m.slip_position),
                               "rotation_deg": stats(m.slip_rotation, 180.0 / math.pi),
                               "model_sigma_mm": list(self.errors.slip["turn"].position_mm)}
        return out

    # -- recording -----------------------------------------------------------------------------------

    def scene_camera(self, width: int = 200, height: int = 150) -> Camera:
        """A camera that frames the cube and both grippers (and with a robot, both arms)."""
        if self._scene_camera is None or (self._scene_camera.width, self._scene_camera.height) != (width, height):
            if self.robot is None:
                eye, target, fov = self.workspace + np.array([-0.45, 0.25, 0.28]), self.workspace, 45
            elif self.robot_desc.table is not None:   # arms standing on a table: frame all of it
                fov = 52
                eye, target = view_of_table(self.robot_desc.table, fov)
            else:
                eye = self.workspace + np.array([0.62, -0.62, 0.32])
                target = self.workspace + np.array([-0.22, 0.0, 0.05])
                fov = 52
            self._scene_camera = Camera(self.world, eye, target, width=width, height=height, fov_deg=fov,
                                        lighting=self.lighting)
        return self._scene_camera

    def _record(self, force: bool = False) -> None:
        run = self._state()
        if self.record_dir is not None:
            from rubikbot.sensing.vision import save_png

            frame = self.scene_camera().render()
            run.frames.append(frame)
            self.record_dir.mkdir(parents=True, exist_ok=True)
            save_png(self.record_dir / f"frame_{len(run.frames) - 1:04d}.png", frame)
        if self.video_path is not None:
            self._video_frame(force)

    def _video_frame(self, force: bool) -> None:
        from rubikbot.backends.pybullet.video import VideoWriter

        if self._video is None:
            self._video = VideoWriter(self.video_path)
        run = self._state()
        now = self.world.sim_time
        # one frame per `seconds_per_frame` of robot time (at least one per action)
        if force or now - run.recorded_at >= self._video.seconds_per_frame or run.recorded_at < 0:
            cam = self.scene_camera(*self._video.size)
            self._video.add(cam.render())
            run.recorded_at = now

    def _finish_video(self) -> None:
        if self._video is not None:
            self._video.close()

    def write_contact_sheet(self, columns: int = 10, scale: int = 2) -> Path | None:
        """A grid of every recorded frame (shrunk by `scale`) as DIR/contact_sheet.png."""
        frames = self.frames
        if self.record_dir is None or not frames:
            return None
        from rubikbot.sensing.vision import save_png

        small = [f[::scale, ::scale] for f in frames]
        h, w, _ = small[0].shape
        rows = (len(small) + columns - 1) // columns
        sheet = np.full((rows * (h + 2), columns * (w + 2), 3), 255, dtype=np.uint8)
        for i, f in enumerate(small):
            r, c = divmod(i, columns)
            sheet[r * (h + 2):r * (h + 2) + h, c * (w + 2):c * (w + 2) + w] = f
        path = self.record_dir / "contact_sheet.png"
        save_png(path, sheet)
        return path


def _rotvec(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    a = float(np.linalg.norm(v))
    if a < 1e-12:
        return np.eye(3)
    return g.axis_angle(v / a, a)


def _axis_angle_of(m: np.ndarray) -> tuple[np.ndarray, float]:
    angle = g.rotation_angle(m)
    if angle < 1e-9:
        return np.array([1.0, 0.0, 0.0]), 0.0
    axis = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    nrm = np.linalg.norm(axis)
    if nrm < 1e-9:  # 180 degrees
        w_, v_ = np.linalg.eigh((m + np.eye(3)) / 2)
        axis = v_[:, np.argmax(w_)]
        return axis, angle
    return axis / nrm, angle


ARM_REACH_ABOVE_TABLE_M = 0.9
"""How high above the table the scene camera keeps in view for arms that stand on it."""
SCENE_DIRECTION = np.array([0.62, -0.62, 0.32]) / np.linalg.norm([0.62, -0.62, 0.32])
"""From the middle of the scene towards the scene camera (the PR2 scene's diagonal)."""


def view_of_table(table: "TableTop", fov_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target) of a camera, along SCENE_DIRECTION, that keeps the whole table top and the
    space ARM_REACH_ABOVE_TABLE_M above it in view, the box's middle in the middle: at 0.7 of the
    distance at which the box's bounding sphere would fit the field of view (seen along the
    diagonal the box is flatter than its sphere; the Panda pair's frames were checked by eye)."""
    (cx, cy), (hx, hy) = table.centre, table.half_size
    corners = np.array([(cx + sx * hx, cy + sy * hy, table.top_z + z) for sx in (-1, 1) for sy in (-1, 1)
                        for z in (0.0, ARM_REACH_ABOVE_TABLE_M)])
    target = corners.mean(axis=0)
    radius = float(np.linalg.norm(corners - target, axis=1).max())
    return target + SCENE_DIRECTION * 0.7 * radius / math.sin(math.radians(fov_deg) / 2), target
