"""The pybullet backend: executes Plan actions on a physical cube with two constraint-driven grippers.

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
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from rubikbot.backends.base import Backend, StepResult
from rubikbot.backends.pybullet import geometry as g
from rubikbot.backends.pybullet.camera import Camera, Lighting
from rubikbot.backends.pybullet.cube import GROUP_CUBE, CubeJammed, CubeSpec, PhysicalCube
from rubikbot.backends.pybullet.gripper import Gripper, gripper_urdf
from rubikbot.backends.pybullet.world import BackendUnavailable, PhysicsSettings, World
from rubikbot.cube import Cube
from rubikbot.motion.grasps import Grasp
from rubikbot.motion.orientation import ROTATIONS, parse_orientation
from rubikbot.motion.plan import Action
from rubikbot.sensing import pretouch as pt
from rubikbot.sensing.errors import DROPPED_CUBE, JAMMED_TURN, MISSED_LAYER, error_model_of

__all__ = ["PybulletBackend", "BackendUnavailable"]

WORKSPACE = np.array([0.0, 0.0, 1.0])   # the cube's nominal centre in the world
TABLE_Z = 0.75
STANDOFF = 0.050                        # pre-grasp pose: this far back along h from the grasp pose
JAW_OPEN = 0.040                        # pad inner face from the centre line, open
SQUEEZE = 0.002                         # the jaw target this far inside the cube's face when closing
GRIP_FORCE = 1000.0                     # N, grasp constraint of a good grip
WEAK_GRIP_FORCE = 0.02                  # N, a grip too near the edge to carry the cube
TURN_GRIP_FORCE = 40.0                  # N, a turner's pads on a layer: plenty to turn a free layer,
                                        # and they slip (not the cube) when the layer is blocked
TURN_MISS_DEG = 20.0                    # a layer this far short of the commanded roll did not turn
_SPAN_LATERAL = {"L": -1.0, "C": 0.0, "R": 1.0, "LC": -0.5, "CR": 0.5}


def _frame(grasp: Grasp) -> np.ndarray:
    return np.array([grasp.h, grasp.p, grasp.t], dtype=float).T


class _Arm:
    def __init__(self, gripper: Gripper, home: tuple[np.ndarray, np.ndarray]) -> None:
        self.gripper = gripper
        self.home = home
        self.grasp: Grasp | None = None
        self.closed = False
        self.turned = False
        self.error = np.zeros(3)        # position error of the current arm pose (m, world)
        self.correction = np.zeros(3)   # pre-touch correction of the grasp target (m, world)
        self.roll_correction = 0.0
        self.grip_force = 0.0


class PybulletBackend(Backend):
    """Physical execution in pybullet. Options: gui, pretouch (True), errors (True), error_scale (1.0,
    see `ErrorModel.scaled`), record (dir), lighting (camera.Lighting), settings (world.PhysicsSettings)."""

    name = "pybullet"
    physical = True  # a simulator: `rubikbot simulate` offers --gui and --record for it

    def __init__(self, model: Any, **options: Any) -> None:
        super().__init__(model, **options)
        self.gui = bool(options.get("gui", False))
        self.use_pretouch = bool(options.get("pretouch", True))
        self.use_errors = bool(options.get("errors", True))
        self.record_dir = Path(options["record"]) if options.get("record") else None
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
        self.world: World | None = None
        self.frames: list[np.ndarray] = []
        self.failures: list[str] = []
        self.wall_time_s = 0.0
        self.inspection: dict[str, Any] | None = None
        self.sensing_log: list[pt.Estimate] = []
        self._urdf = None

    # -- lifecycle -----------------------------------------------------------------------------------

    def open(self) -> None:
        if self.world is None:
            self.world = World(gui=self.gui, settings=self.settings)
            self._urdf = gripper_urdf(self.pad)

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None

    def reset(self, cube: Cube, seed: int | None = None) -> None:
        """Build the scene: the cube in `cube`'s state held by the profile's start grasp(s).

        Right after `inspect()` a reset with the same cube keeps the scene as it is (the robot already
        holds the cube it has just looked at), so `run(plan, cube)` continues from the inspection.
        """
        keep = getattr(self, "_keep_scene", None)
        self._keep_scene = None
        if keep is not None and keep == cube.facelets:
            return
        self.open()
        self.inspection = None
        self._t0 = time.perf_counter()
        w = self.world
        p = w.p
        p.resetSimulation()
        s = self.settings
        p.setGravity(0, 0, s.gravity)
        p.setPhysicsEngineParameter(fixedTimeStep=s.time_step, numSolverIterations=s.solver_iterations)
        w.steps, w.sim_time = 0, 0.0
        w.add_table(TABLE_Z)
        self.rng = np.random.default_rng(seed if seed is not None else self.seed)
        self.frames = []
        self.failures = []
        self.sensing_log = []
        self.sensing_s = 0.0
        if hasattr(self, "cov"):
            del self.cov  # the belief covariance starts again from the initial error
        o = self.profile.start.orientation
        self.orientation = o
        rot = np.array(ROTATIONS[o], dtype=float)
        # The true cube pose differs from the believed one by the initial error.
        if self.use_errors:
            trans, rvec = self.errors.sample_initial(self.rng)
        else:
            trans, rvec = np.zeros(3), np.zeros(3)
        self.belief = (WORKSPACE.copy(), rot.copy())
        true_rot = _rotvec(rvec) @ rot
        spec = CubeSpec(pitch=self.pitch, turn_tolerance_deg=self.errors.tolerance.turn_deg,
                        snap_tolerance_deg=0.5)
        self.cube = PhysicalCube(w, WORKSPACE + trans / 1000.0, true_rot, spec)
        self.cube.set_facelet_poses(g.poses_from_facelets(cube.facelets))
        self.expected = cube
        self.arms: dict[str, _Arm] = {}
        for name, side in (("left", 1.0), ("right", -1.0)):
            home = (WORKSPACE + np.array([-0.05, side * 0.32, 0.0]), np.eye(3))
            grip = Gripper(w, name, self._urdf, home[0], home[1], jaw_force=15.0)
            grip.reset_jaws(JAW_OPEN)
            self.arms[name] = _Arm(grip, home)
        # The transition table keeps the grippers apart; their simplified boxes (palm, open fingers on a
        # kinematic transit) are not checked against each other.
        la, ra = self.arms["left"].gripper.body, self.arms["right"].gripper.body
        for i in range(-1, p.getNumJoints(la)):
            for j in range(-1, p.getNumJoints(ra)):
                p.setCollisionFilterPair(la, ra, i, j, 0)
        # the start holders close on their grasps (the cube is where they hold it)
        for name, gi in zip(("left", "right"), self.profile.start.grasps):
            if gi is None:
                continue
            from rubikbot.motion.grasps import GRASPS

            arm = self.arms[name]
            grasp = GRASPS[gi]
            arm.grasp = grasp
            pos, frame = self._true_grasp_pose(grasp)
            arm.gripper.teleport(pos, frame)
            arm.gripper.reset_jaws(1.5 * self.pitch + 0.0005)
            arm.gripper.set_jaws(1.5 * self.pitch - SQUEEZE)
            # the cube hangs from the holder from the start: hold the core while the jaws settle
            hold = p.createConstraint(self.cube.core, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                      self.cube.core_pose()[0].tolist(),
                                      childFrameOrientation=g.quat_from_matrix(self.cube.core_pose()[1]))
            w.step(30)
            cause = self._grip(arm)
            p.removeConstraint(hold)
            if cause:
                raise RuntimeError(f"the start grasp {grasp.id} does not hold the cube ({cause})")
            arm.closed = True
        w.step(20)
        w.sim_time = 0.0
        self._run_t0 = 0.0
        self._record()

    # -- poses ---------------------------------------------------------------------------------------

    def _grasp_pose(self, grasp: Grasp, cube_pos, cube_rot_delta) -> tuple[np.ndarray, np.ndarray]:
        """Gripper base pose (pad midpoint, frame h p t) for `grasp` on a cube at cube_pos."""
        f = _frame(grasp)
        h, t = f[:, 0], f[:, 2]
        local = -h * (1.5 - 0.5 * grasp.depth) * self.pitch + t * _SPAN_LATERAL[grasp.span] * self.pitch
        return cube_pos + cube_rot_delta @ local, cube_rot_delta @ f

    def _belief_delta(self) -> np.ndarray:
        """The believed cube rotation relative to its lattice orientation."""
        return self.belief[1] @ np.array(ROTATIONS[self.orientation], dtype=float).T

    def _target_pose(self, arm: _Arm) -> tuple[np.ndarray, np.ndarray]:
        pos, frame = self._grasp_pose(arm.grasp, self.belief[0], self._belief_delta())
        if arm.roll_correction:
            frame = g.axis_angle(frame[:, 0], arm.roll_correction) @ frame
        return pos + arm.correction + arm.error, frame

    def _true_grasp_pose(self, grasp: Grasp):
        cpos, crot = self.cube.core_pose()
        delta = crot @ np.array(ROTATIONS[self.orientation], dtype=float).T
        return self._grasp_pose(grasp, cpos, delta)

    # -- execution -----------------------------------------------------------------------------------

    def execute(self, action: Action) -> StepResult:
        w = self.world
        t0 = w.sim_time
        arm = self.arms[action.gripper]
        kind = action.kind
        cause = None
        sensing = 0.0
        grasp = Grasp.parse(action.grasp) if action.grasp else None
        if kind in ("transit", "reposition"):
            self._transit(arm, grasp, action.duration_s)
        elif kind == "pretouch":
            self._pretouch(arm, grasp)
            w.advance_clock(action.duration_s)
            sensing = action.duration_s
        elif kind == "approach":
            self._approach(arm, action.duration_s)
        elif kind == "close":
            cause = self._close(arm, action.duration_s)
        elif kind == "turn":
            cause = self._turn(arm, action)
        elif kind == "reorient":
            cause = self._reorient(arm, action)
        elif kind == "open":
            cause = self._open(arm, action.duration_s)
        elif kind == "retreat":
            self._retreat(arm, action.duration_s)
        if cause is None:
            cause = self._check_dropped()
        if cause:
            self.failures.append(cause)
        self._record()
        self.sensing_s += sensing
        return StepResult(ok=cause is None, duration_s=w.sim_time - t0, sensing_s=sensing, cause=cause)

    def _steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.settings.time_step)))

    def _transit(self, arm: _Arm, grasp: Grasp | None, duration: float) -> None:
        grip = arm.gripper
        if arm.closed:
            grip.release()
            arm.closed = False
        arm.correction = np.zeros(3)
        arm.roll_correction = 0.0
        if grasp is None:
            arm.grasp = None
            grip.teleport(*arm.home)
            grip.reset_jaws(JAW_OPEN)
        else:
            arm.grasp = grasp
            arm.error = self.errors.sample_transit(self.rng) / 1000.0 if self.use_errors else np.zeros(3)
            pos, frame = self._target_pose(arm)
            grip.teleport(pos - frame[:, 0] * STANDOFF, frame)
            grip.reset_jaws(JAW_OPEN)
        self.world.step(2)
        self.world.advance_clock(max(0.0, duration - 2 * self.settings.time_step))

    def _pretouch(self, arm: _Arm, grasp: Grasp | None) -> None:
        if self.sensing is None or arm.grasp is None:
            return
        grasp = arm.grasp
        geom = pt.GraspGeometry(depth=int(grasp.depth), lateral=_SPAN_LATERAL[grasp.span])
        origins, directions = pt.scan_rays(self.sensing)
        k, b, _ = origins.shape
        # the gripper's real grasp pose: where it would close if it went straight in from here
        gpos, grot = arm.gripper.pose()
        gpos = gpos + grot[:, 0] * STANDOFF
        o_world = gpos + (origins.reshape(-1, 3) / 1000.0) @ grot.T
        d_world = directions.reshape(-1, 3) @ grot.T
        far = self.errors.sensor.range_mm[1] / 1000.0 * 1.5
        hits = self.world.p.rayTestBatch(o_world.tolist(), (o_world + d_world * far).tolist(),
                                         collisionFilterMask=GROUP_CUBE)
        dist = np.array([h[2] * far * 1000.0 if h[0] >= 0 else np.nan for h in hits]).reshape(k, b)
        readings = self.errors.sample_readings(dist, self.rng) if self.use_errors else \
            np.where((dist >= self.errors.sensor.range_mm[0]) & (dist <= self.errors.sensor.range_mm[1]),
                     dist, np.nan)
        frame = _frame(grasp)
        prior = pt.prior_in_gripper(self._belief_cov(), self._gripper_cov(), frame)
        est = pt.estimate(readings, geom, self.sensing, self.errors.cubie_mm, self.errors.sensor.noise_mm,
                          prior)
        self.sensing_log.append(est)
        self.last_readings = readings
        corr = pt.correct_grasp(est)
        arm.correction = arm.correction + frame @ corr.translation_mm / 1000.0
        arm.roll_correction += corr.roll_rad
        shift, self.cov = pt.update_belief(self._belief_cov(), self._gripper_cov(), est, frame)
        pos, rot = self.belief
        self.belief = (pos + shift[:3] / 1000.0, _rotvec(shift[3:]) @ rot)

    def _belief_cov(self) -> np.ndarray:
        if not hasattr(self, "cov"):
            var_t = self.errors.initial_position_mm ** 2
            var_r = math.radians(self.errors.initial_rotation_deg) ** 2
            self.cov = np.diag([var_t] * 3 + [var_r] * 3)
        return self.cov

    def _gripper_cov(self) -> np.ndarray:
        q = np.zeros((6, 6))
        q[:3, :3] = np.eye(3) * (self.errors.transit_mm ** 2 + self.errors.approach_mm ** 2)
        q[3:, 3:] = np.eye(3) * 1e-8
        return q

    def _move_linear(self, arm: _Arm, start, end, rot_start, rot_end, seconds: float) -> None:
        n = self._steps(seconds)
        grip = arm.gripper
        rel = rot_end @ rot_start.T
        axis, angle = _axis_angle_of(rel)
        state = {"i": 0}

        def hook():
            state["i"] += 1
            a = min(1.0, state["i"] / n)
            rot = g.axis_angle(axis, angle * a) @ rot_start if angle > 1e-9 else rot_end
            grip.drive_to(start + (end - start) * a, rot)

        self.world.step(n, hook)

    def _approach(self, arm: _Arm, duration: float) -> None:
        if self.use_errors:
            arm.error = arm.error + self.errors.sample_approach(self.rng) / 1000.0
        target, frame = self._target_pose(arm)
        pos, rot = arm.gripper.pose()
        self._move_linear(arm, pos, target, rot, frame, duration)

    def _retreat(self, arm: _Arm, duration: float) -> None:
        pos, rot = arm.gripper.pose()
        self._move_linear(arm, pos, pos - rot[:, 0] * STANDOFF, rot, rot, duration)

    def _close(self, arm: _Arm, duration: float) -> str | None:
        grip = arm.gripper
        grip.set_jaws(1.5 * self.pitch - SQUEEZE)
        self.world.step(self._steps(duration))
        arm.closed = True
        arm.turned = False
        return self._grip(arm)

    def _pad_depths(self, arm: _Arm) -> list[float]:
        """Per pad: how much deeper than intended its centre sits along h (m), from the physics."""
        grip = arm.gripper
        out = []
        cpos, crot = self.cube.core_pose()
        h_world = arm.gripper.pose()[1][:, 0]
        h_cube = crot.T @ h_world
        nominal = -1.5 * self.pitch + 0.5 * arm.grasp.depth * self.pitch
        for link in grip.pads:
            ls = self.world.p.getLinkState(grip.body, link)
            c = crot.T @ (np.array(ls[4]) - cpos)  # the link frame (the pad centre), not its COM
            out.append(float(np.dot(c, h_cube)) - nominal)
        return out

    def _grip(self, arm: _Arm) -> str | None:
        """Make the grasp constraints from the pads' contacts; name what went wrong physically."""
        grip = arm.gripper
        contacts = grip.pad_contacts(self.cube.bodies)
        if not all(contacts):
            return MISSED_LAYER if arm.grasp.depth == 1 else DROPPED_CUBE
        depths = self._pad_depths(arm)
        touched = sorted({c[0] for pad in contacts for c in pad})
        cells = {self.cube.cell_of(b) for b in touched}
        grasp = arm.grasp
        delta = np.array(ROTATIONS[self.orientation], dtype=int)
        # the cells the grasp should touch, in the cube frame
        intended = {tuple(int(v) for v in delta.T @ np.array(c)) for c in grasp.touches}
        rim = [d for d in depths if -d > (0.5 * self.pitch * grasp.depth - 0.5 * self.pad) + 1e-4]
        cause = None
        force = GRIP_FORCE if grasp.depth >= 2 else TURN_GRIP_FORCE
        if grasp.depth == 1 and rim:
            cause = MISSED_LAYER  # the pad rides on the rounded rim of the layer and slips off
            force = WEAK_GRIP_FORCE
        elif grasp.depth == 1 and not cells <= intended:
            # a pad also presses a cubie of the next layer: that layer is gripped too and the turn jams
            self.failures_pending = "pad on the wrong layer"
        if grasp.depth >= 2 and min(depths) < -self.errors.tolerance.hold_mm / 1000.0:
            force = WEAK_GRIP_FORCE  # too near the edge to carry the cube: it slides out when alone
        # A holding grasp holds the cubies it touches, which are fixed to the core: one stiff constraint
        # to the core is equivalent and keeps the chain of soft constraints short. A turning grasp holds
        # the cubies it touches (they turn with the layer; a wrongly touched one holds the layer back).
        grip.grip(touched if grasp.depth == 1 else [self.cube.core], force)
        arm.grip_force = force
        # once gripped, the fingers hold their place instead of squeezing on (the squeeze would load
        # the cube's soft internal constraints and let it sag in the hand)
        for j, q in zip(grip.jaws, grip.jaw_positions()):
            self.world.p.setJointMotorControl2(grip.body, j, self.world.p.POSITION_CONTROL,
                                               targetPosition=q + 0.0005, force=grip.jaw_force)
        return cause

    def _turn(self, arm: _Arm, action: Action) -> str | None:
        face = action.face
        cube = self.cube
        roll = math.radians(action.angle)
        if self.use_errors:
            roll += self.errors.sample_roll(self.rng)
        duration = action.duration_s
        ok, _why = cube.can_turn(face)
        start_angle = 0.0
        if ok:
            try:
                cube.begin_turn(face)
                start_angle = cube.layer_angle(face)
            except CubeJammed:  # the cubies are too far off the lattice to make up the layer
                ok = False
        self._roll_wrist(arm, roll, duration)
        self.world.step(self._steps(0.1))
        arm.turned = True
        arm.grasp = arm.grasp.rolled(action.angle)
        if not ok:
            arm.gripper.release()  # the pads slipped on the blocked layer
            self.world.step(self._steps(0.2))
            return JAMMED_TURN
        turned = cube.layer_angle(face) - start_angle
        commanded = -math.degrees(g.turn_angle({90: 1, -90: 3, 180: 2, -180: 2}[action.angle]))
        # layer angle is about the outward normal; a +90 wrist roll about h = -n is -90 about n
        want = -action.angle
        err = (turned - want + 180.0) % 360.0 - 180.0
        del commanded
        cube.end_turn()
        for a in self.arms.values():  # re-make the grips at the snapped cubie poses
            if a.closed and a.gripper.holding:
                bodies = list(a.gripper.gripped)
                force = a.grip_force
                a.gripper.release()
                a.gripper.grip(bodies, force)
        if abs(err) > TURN_MISS_DEG:
            return JAMMED_TURN
        self.expected = self.expected.apply(str(action.move))
        return None

    def _roll_wrist(self, arm: _Arm, angle: float, duration: float) -> None:
        grip = arm.gripper
        pos, rot = grip.target
        axis = rot[:, 0]
        n = self._steps(duration)
        state = {"i": 0}

        def hook():
            state["i"] += 1
            a = min(1.0, state["i"] / n)
            grip.drive_to(pos, g.axis_angle(axis, angle * a) @ rot)

        self.world.step(n, hook)

    def _reorient(self, arm: _Arm, action: Action) -> str | None:
        roll = math.radians(action.angle)
        if self.use_errors:
            roll += self.errors.sample_roll(self.rng)
        pos, rot = arm.gripper.target
        axis = rot[:, 0]
        self._roll_wrist(arm, roll, action.duration_s)
        r = g.axis_angle(axis, math.radians(action.angle))
        bpos, brot = self.belief
        self.belief = (pos + r @ (bpos - pos), r @ brot)
        arm.grasp = arm.grasp.rolled(action.angle)
        self.orientation = parse_orientation(action.orientation) if action.orientation else self.orientation
        self._slip("reorient", arm)
        return None

    def _open(self, arm: _Arm, duration: float) -> str | None:
        grip = arm.gripper
        handed_over = arm.closed and not arm.turned
        grip.release()
        arm.closed = False
        grip.set_jaws(JAW_OPEN)
        self.world.step(self._steps(duration))
        arm.turned = False
        others = [a for a in self.arms.values() if a is not arm and a.closed]
        if len(others) == 1:  # the grip passes to the remaining holder: the cube slips in its pads
            self._slip("handoff" if handed_over else "turn", others[0])
            self.world.step(self._steps(0.05))
        return None

    def _slip(self, event: str, holder: _Arm) -> None:
        """Displace the cube in the holder's pads by one slip step of the error model (physically)."""
        if not self.use_errors or not holder.gripper.holding:
            return
        frame = _frame(holder.grasp)
        frame = holder.gripper.pose()[1]
        d_trans, d_rot = self.errors.sample_slip(event, self.rng)
        shift = frame @ d_trans / 1000.0
        rot = _rotvec(frame @ d_rot)
        bodies = list(holder.gripper.gripped)
        holder.gripper.release()
        centre = self.cube.core_pose()[0]
        p = self.world.p
        for b in self.cube.all_bodies():
            bp, bq = p.getBasePositionAndOrientation(b)
            newp = centre + rot @ (np.array(bp) - centre) + shift
            p.resetBasePositionAndOrientation(b, newp.tolist(), g.quat_from_matrix(rot @ g.matrix_from_quat(bq)))
        holder.gripper.grip(bodies, holder.grip_force)
        slip = self.errors.slip[event]
        cov = np.zeros((6, 6))
        cov[:3, :3] = frame @ np.diag(np.square(slip.position_mm)) @ frame.T
        cov[3:, 3:] = frame @ np.diag(np.square(np.radians(slip.rotation_deg))) @ frame.T
        self.cov = self._belief_cov() + cov

    def _check_dropped(self) -> str | None:
        if any(a.closed and a.gripper.holding for a in self.arms.values()):
            held = True
        else:
            held = False
        if not held:
            self.world.step(self._steps(0.3))
        centre = self.cube.core_pose()[0]
        if centre[2] < WORKSPACE[2] - 3 * self.pitch or not held:
            return DROPPED_CUBE
        return None

    # -- camera inspection ---------------------------------------------------------------------------

    def inspect(self) -> tuple[str, list[Action], float]:
        """Show every face to the head camera and read the stickers (the robot does not know the cube).

        Returns (facelets read, the actions executed, robot seconds). Raises
        `rubikbot.sensing.vision.UnreadableFaceletError` (names the facelet) or InvalidCubeError when
        the images do not give a valid cube, RuntimeError when a motion of the tour fails.
        """
        from rubikbot.backends.pybullet.inspection import cached_inspection
        from rubikbot.sensing import vision

        steps = cached_inspection(self.model.table, pretouch=self.use_pretouch)
        camera = Camera(self.world, WORKSPACE + np.array([-0.30, 0.0, 0.0]), WORKSPACE, up=(0, 0, 1),
                        fov_deg=20.0, width=160, height=160, lighting=self.lighting)
        images: dict[str, np.ndarray] = {}
        actions: list[Action] = []
        t0 = self.world.sim_time
        self.inspection_progress = {"seconds": 0.0, "actions": 0}
        for step in steps:
            if isinstance(step, str):
                face = step.split()[1]
                images[face] = camera.face_view(camera.render(), self.cube, face)
                continue
            result = self.execute(step)
            actions.append(step)
            self.inspection_progress = {"seconds": self.world.sim_time - t0, "actions": len(actions)}
            if not result.ok:
                raise RuntimeError(f"inspection failed at {step}: {result.cause}")
        seconds = self.world.sim_time - t0
        self.face_images = images
        reading = vision.read_faces(images)
        self.inspection = {"inspected_facelets": reading.facelets, "inspection_time_s": round(seconds, 3),
                           "inspection_actions": len(actions)}
        self._keep_scene = self.expected.facelets  # a reset with this same cube continues from here
        self.failures = []
        self._run_t0 = self.world.sim_time
        return reading.facelets, actions, seconds

    # -- state and reporting -------------------------------------------------------------------------

    def final_facelets(self) -> str:
        return self.cube.facelets()

    def cube_solved(self) -> bool | None:
        try:
            return Cube.from_facelets(self.cube.facelets()).is_solved()
        except (ValueError, Exception):
            return False

    def report_extras(self) -> Mapping[str, Any]:
        try:
            final = self.final_facelets()
        except ValueError:
            final = None
        extra = dict(self.inspection or {})
        sheet = self.write_contact_sheet()
        if sheet is not None:
            extra["contact_sheet"] = str(sheet)
        return {**extra, "final_facelets": final,
                "simulated_time_s": round(self.world.sim_time - getattr(self, "_run_t0", 0.0), 3),
                "wall_time_s": round(time.perf_counter() - self._t0, 3), "physics_steps": self.world.steps,
                "pretouch_scans": len(self.sensing_log),
                "pretouch_seen": sum(e.seen for e in self.sensing_log)}

    def _record(self) -> None:
        if self.record_dir is None:
            return
        if not hasattr(self, "_scene_cam"):
            self._scene_cam = Camera(self.world, WORKSPACE + np.array([-0.45, 0.25, 0.28]), WORKSPACE,
                                     width=200, height=150, fov_deg=45, lighting=self.lighting)
        from rubikbot.sensing.vision import save_png

        frame = self._scene_cam.render()
        self.frames.append(frame)
        self.record_dir.mkdir(parents=True, exist_ok=True)
        save_png(self.record_dir / f"frame_{len(self.frames) - 1:04d}.png", frame)

    def write_contact_sheet(self, columns: int = 10, scale: int = 2) -> Path | None:
        """A grid of every recorded frame (shrunk by `scale`) as DIR/contact_sheet.png."""
        if self.record_dir is None or not self.frames:
            return None
        from rubikbot.sensing.vision import save_png

        small = [f[::scale, ::scale] for f in self.frames]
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
