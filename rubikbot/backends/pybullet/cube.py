"""The physical cube: 26 cubie bodies with sticker visuals, held to a hidden core by constraints.

At rest every cubie is held to the core by a fixed constraint at its lattice pose. To turn a face, the
layer's eight outer cubies are re-attached to the layer's centre cubie and the centre cubie is hinged to
the core on the face axis (two point-to-point constraints on the axis), so whatever twists the layer (the
turning gripper) rotates the nine cubies together. When the turn ends the layer is snapped back to the
lattice if it is within the snap tolerance of a quarter turn; otherwise it stays where it stopped and is
recorded as misaligned, and any later turn about another axis jams (`can_turn`).

Cubies do not collide with one another (a collision group of their own); they collide with the
grippers and the table. Their inertia is raised above the true value of a 19 mm plastic box, which keeps
the constraint solver stiff (tiny inertias make it sloppy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rubikbot.backends.pybullet import geometry as g

#: Sticker colours (RGBA) of the standard scheme, by the face they show at home.
STICKER_RGBA: dict[str, tuple[float, float, float, float]] = {
    "U": (0.93, 0.93, 0.93, 1.0),   # white
    "R": (0.78, 0.06, 0.10, 1.0),   # red
    "F": (0.00, 0.62, 0.27, 1.0),   # green
    "D": (1.00, 0.84, 0.00, 1.0),   # yellow
    "L": (1.00, 0.45, 0.00, 1.0),   # orange
    "B": (0.00, 0.27, 0.78, 1.0),   # blue
}
PLASTIC_RGBA = (0.04, 0.04, 0.04, 1.0)

GROUP_CUBE = 2     # collision group of the cubies
GROUP_WORLD = 1    # grippers and table
GROUP_ROBOT = 4    # a robot's arm links (they touch the cube only; pybullet ORs the group/mask tests)


class CubeJammed(RuntimeError):
    """A layer cannot turn: the cube is not aligned with the lattice across the turn's boundary."""


@dataclass(frozen=True)
class CubeSpec:
    """Physical parameters of the cube."""

    pitch: float = 0.019               # cubie edge (m); the cube is 3 pitches wide
    cubie_mass: float = 0.02           # kg (heavier than plastic: a closer mass ratio to the grippers
    core_mass: float = 0.1             # keeps the constraint solver stiff)
    inertia_scale: float = 6.0         # multiplies the true box inertia m s²/6
    sticker_fraction: float = 0.86     # sticker width / cubie width
    lateral_friction: float = 1.2
    constraint_force: float = 2000.0   # N, the cube's internal constraints
    snap_tolerance_deg: float = 12.0   # a layer within this of a quarter turn snaps back to the lattice
    turn_tolerance_deg: float = 10.0   # misalignment across a turn boundary beyond which a turn jams
    lattice_tolerance: float = 0.2     # position error (pitches) beyond which a cubie is off the lattice


class PhysicalCube:
    """The cube in a World. Positions are in metres; `cell`s are lattice coordinates in the cube frame."""

    def __init__(self, world, position, rotation=None, spec: CubeSpec | None = None) -> None:
        self.world = world
        self.p = p = world.p
        self.spec = s = spec or CubeSpec()
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        pos = np.asarray(position, dtype=float)
        half = s.pitch / 2.0
        # Hidden core: mass, no collision shape, no visual.
        self.core = p.createMultiBody(s.core_mass, -1, -1, pos.tolist(), g.quat_from_matrix(rot))
        # A body without a collision shape gets no inertia of its own: give the core that of a solid
        # cube, or it cannot be turned by its constraints (and nor can the cube it holds together).
        core_inertia = s.core_mass * (3 * s.pitch) ** 2 / 6.0
        p.changeDynamics(self.core, -1, linearDamping=0.0, angularDamping=0.0,
                         localInertiaDiagonal=[core_inertia] * 3)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[half * 0.995] * 3)
        self.body: dict[tuple[int, int, int], int] = {}
        self.home_of: dict[int, tuple[int, int, int]] = {}
        inertia = s.cubie_mass * s.pitch ** 2 / 6.0 * s.inertia_scale
        for cell in g.LATTICE:
            vis = self._visual(cell)
            c = np.array(cell, dtype=float)
            b = p.createMultiBody(s.cubie_mass, col, vis, (pos + rot @ c * s.pitch).tolist(),
                                  g.quat_from_matrix(rot))
            p.changeDynamics(b, -1, localInertiaDiagonal=[inertia] * 3, lateralFriction=s.lateral_friction,
                             linearDamping=0.0, angularDamping=0.0)
            p.setCollisionFilterGroupMask(b, -1, GROUP_CUBE, GROUP_WORLD)
            self.body[cell] = b
            self.home_of[b] = cell
        self.bodies = list(self.body.values())
        self.links: dict[int, int] = {}  # cubie body -> its constraint id (to core, or to a layer centre)
        for b in self.bodies:
            self.links[b] = self._fix(self.core, b)
        self.turning: str | None = None
        self._hinge: list[int] = []
        #: A layer left off the lattice after a turn: (face, residual degrees) or None.
        self.misaligned: tuple[str, float] | None = None

    # -- construction ------------------------------------------------------------------------------

    def _visual(self, cell) -> int:
        p, s = self.p, self.spec
        half = s.pitch / 2.0
        types = [p.GEOM_BOX]
        extents = [[half] * 3]
        frames = [[0.0, 0.0, 0.0]]
        colours = [list(PLASTIC_RGBA)]
        sh = half * s.sticker_fraction
        thick = 0.0004
        for face in g.home_stickers(cell):
            n = g.NORMALS[face]
            e = [sh, sh, sh]
            e[int(np.argmax(np.abs(n)))] = thick
            types.append(p.GEOM_BOX)
            extents.append(e)
            frames.append((n * (half + thick * 0.5)).tolist())
            colours.append(list(STICKER_RGBA[face]))
        return p.createVisualShapeArray(shapeTypes=types, halfExtents=extents, visualFramePositions=frames,
                                        rgbaColors=colours)

    def _fix(self, parent: int, child: int) -> int:
        """A fixed constraint that keeps child where it is now relative to parent."""
        p = self.p
        pp, pq = p.getBasePositionAndOrientation(parent)
        cp, cq = p.getBasePositionAndOrientation(child)
        ip, iq = p.invertTransform(pp, pq)
        rp, rq = p.multiplyTransforms(ip, iq, cp, cq)
        cid = p.createConstraint(parent, -1, child, -1, p.JOINT_FIXED, [0, 0, 0], rp, [0, 0, 0],
                                 parentFrameOrientation=rq, childFrameOrientation=[0, 0, 0, 1])
        p.changeConstraint(cid, maxForce=self.spec.constraint_force)
        return cid

    # -- poses -------------------------------------------------------------------------------------

    def core_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, q = self.p.getBasePositionAndOrientation(self.core)
        return np.array(pos), g.matrix_from_quat(q)

    def relative(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """A body's pose in the cube frame: (position in pitches, rotation matrix)."""
        cpos, crot = self.core_pose()
        pos, q = self.p.getBasePositionAndOrientation(body)
        return crot.T @ (np.array(pos) - cpos) / self.spec.pitch, crot.T @ g.matrix_from_quat(q)

    def cell_of(self, body: int) -> tuple[int, int, int]:
        rel, _ = self.relative(body)
        return tuple(int(v) for v in np.rint(rel))

    def world_point(self, cube_point) -> np.ndarray:
        """A point given in the cube frame (metres) in world coordinates."""
        cpos, crot = self.core_pose()
        return cpos + crot @ np.asarray(cube_point, dtype=float)

    def to_cube(self, world_point) -> np.ndarray:
        cpos, crot = self.core_pose()
        return crot.T @ (np.asarray(world_point, dtype=float) - cpos)

    def lattice_errors(self) -> dict[int, tuple[float, float, np.ndarray]]:
        """Per cubie: (position error in pitches, rotation error in degrees, error rotation matrix)."""
        out = {}
        for b in self.bodies:
            rel, rot = self.relative(b)
            near = g.nearest_lattice_rotation(rot)
            err = rot @ near.T
            back = err.T @ rel  # a layer turned off the lattice moves its cubies about the core
            out[b] = (float(np.linalg.norm(back - np.rint(back))), math.degrees(g.rotation_angle(err)), err)
        return out

    def layer_bodies(self, face: str) -> list[int]:
        n = g.NORMALS[face]
        return [b for b in self.bodies if int(np.rint(np.dot(self.relative(b)[0], n))) == 1]

    def centre_body(self, face: str) -> int:
        n = tuple(int(v) for v in g.NORMALS[face])
        for b in self.bodies:
            if self.cell_of(b) == n:
                return b
        raise CubeJammed(f"no centre cubie at the {face} face")  # pragma: no cover - cube broken

    # -- state -------------------------------------------------------------------------------------

    def poses(self) -> dict[tuple[int, int, int], tuple[tuple[int, int, int], np.ndarray]]:
        out = {}
        for b in self.bodies:
            rel, rot = self.relative(b)
            out[self.home_of[b]] = (tuple(int(v) for v in np.rint(rel)), g.nearest_lattice_rotation(rot))
        return out

    def facelets(self, symbols: str = g.FACES) -> str:
        """The cube's state read from the cubie poses (cube frame), as a facelet string."""
        return g.facelets_from_cubies(self.poses(), symbols)

    def set_facelet_poses(self, poses) -> None:
        """Teleport the cubies to lattice poses (home cell -> (cell, rotation)) and re-fix them."""
        cpos, crot = self.core_pose()
        p = self.p
        for home, (cell, rot) in poses.items():
            b = self.body[home]
            p.removeConstraint(self.links[b])
            wpos = cpos + crot @ np.array(cell, dtype=float) * self.spec.pitch
            p.resetBasePositionAndOrientation(b, wpos.tolist(), g.quat_from_matrix(crot @ rot))
            p.resetBaseVelocity(b, [0, 0, 0], [0, 0, 0])
        for b in self.bodies:
            self.links[b] = self._fix(self.core, b)
        self.misaligned = None

    def scramble(self, moves) -> None:
        """Apply face turns to the cubies instantly (the scramble a person gives the robot)."""
        poses = self.poses()
        for m in moves:
            poses = g.turned_poses(poses, m.face, m.turns)
        self.set_facelet_poses(poses)

    # -- turning -----------------------------------------------------------------------------------

    def can_turn(self, face: str) -> tuple[bool, str]:
        """Whether layer `face` is free to turn: every cubie across its boundary is on the lattice."""
        n = g.NORMALS[face]
        tol = self.spec.turn_tolerance_deg
        for b, (perr, aerr, err) in self.lattice_errors().items():
            if perr > self.spec.lattice_tolerance:
                return False, f"cubie {self.home_of[b]} is {perr:.2f} pitch off the lattice"
            if aerr <= tol:
                continue
            # A layer may be off the lattice about its own axis and still turn on that axis.
            if np.linalg.norm(err @ n - n) < 2 * math.sin(math.radians(tol) / 2):
                continue
            return False, (f"the {face} layer is blocked: cubie {self.home_of[b]} is {aerr:.1f}° "
                           f"off the lattice")
        return True, ""

    def begin_turn(self, face: str) -> None:
        """Release layer `face` from the core: fix it to its centre cubie, hinge that on the face axis."""
        ok, why = self.can_turn(face)
        if not ok:
            raise CubeJammed(why)
        p = self.p
        centre = self.centre_body(face)
        layer = self.layer_bodies(face)
        for b in layer:
            p.removeConstraint(self.links[b])
        for b in layer:
            if b != centre:
                self.links[b] = self._fix(centre, b)
        # Hinge: two point-to-point constraints on the face axis, at the centre cubie and one pitch out.
        n = g.NORMALS[face].astype(float)
        pitch = self.spec.pitch
        _, crot_rel = self.relative(centre)
        for k in (1.0, 2.0):
            parent_pivot = (n * k * pitch).tolist()
            child_pivot = (crot_rel.T @ (n * (k - 1.0) * pitch)).tolist()
            cid = p.createConstraint(self.core, -1, centre, -1, p.JOINT_POINT2POINT, [0, 0, 0],
                                     parent_pivot, child_pivot)
            p.changeConstraint(cid, maxForce=self.spec.constraint_force)
            self._hinge.append(cid)
        self.links[centre] = -1
        self.turning = face

    def layer_angle(self, face: str | None = None) -> float:
        """The turning layer's signed rotation (degrees) about its outward normal, from the lattice."""
        face = face or self.turning
        if face is None:
            return 0.0
        centre = self.centre_body(face)
        _, rot = self.relative(centre)
        # The centre's home orientation is the identity, so rot is its rotation about n.
        n = g.NORMALS[face].astype(float)
        u = np.array([n[1], n[2], n[0]])  # a vector perpendicular to n
        v = rot @ u
        ang = math.degrees(math.atan2(float(np.dot(np.cross(u, v), n)), float(np.dot(u, v))))
        return ang

    def end_turn(self) -> float:
        """Lock the turning layer; snap it to the lattice if near a quarter turn. Returns the residual."""
        face = self.turning
        if face is None:
            return 0.0
        p = self.p
        ang = self.layer_angle(face)
        quarter = round(ang / 90.0) * 90.0
        residual = ang - quarter
        layer = self.layer_bodies(face)
        for b in layer:
            if self.links.get(b, -1) >= 0:
                p.removeConstraint(self.links[b])
            self.links[b] = -1
        for cid in self._hinge:
            p.removeConstraint(cid)
        self._hinge = []
        self.turning = None
        if abs(residual) <= self.spec.snap_tolerance_deg:
            if self.misaligned and self.misaligned[0] == face:
                self.misaligned = None
        else:
            self.misaligned = (face, residual)
        for b in self.bodies:
            if self.links.get(b, -1) >= 0:
                p.removeConstraint(self.links[b])
            self.links[b] = -1
        self.resnap()
        for b in self.bodies:
            self.links[b] = self._fix(self.core, b)
        return residual

    def resnap(self) -> None:
        """Put every cubie back on the lattice, keeping a misaligned layer at its residual angle.

        The cube's constraints are soft, so cubies drift by a fraction of a millimetre under the
        grippers' forces; this removes that numerical drift (not the layer misalignment, which is real).
        """
        cpos, crot = self.core_pose()
        p = self.p
        mis = None
        if self.misaligned:
            face, residual = self.misaligned
            mis = (g.NORMALS[face], g.axis_angle(g.NORMALS[face], math.radians(residual)))
        for b in self.bodies:
            rel, rot = self.relative(b)
            extra = np.eye(3)
            if mis is not None:
                back = mis[1].T @ rel
                if int(np.rint(np.dot(back, mis[0]))) == 1:
                    extra = mis[1]
            cell = np.rint(extra.T @ rel)
            near = g.nearest_lattice_rotation(extra.T @ rot)
            p.resetBasePositionAndOrientation(b, (cpos + crot @ (extra @ cell) * self.spec.pitch).tolist(),
                                              g.quat_from_matrix(crot @ extra @ near))
            p.resetBaseVelocity(b, [0, 0, 0], [0, 0, 0])

    def _snap(self, bodies) -> None:
        cpos, crot = self.core_pose()
        p = self.p
        for b in bodies:
            rel, rot = self.relative(b)
            cell = np.rint(rel)
            near = g.nearest_lattice_rotation(rot)
            p.resetBasePositionAndOrientation(b, (cpos + crot @ cell * self.spec.pitch).tolist(),
                                              g.quat_from_matrix(crot @ near))

    def snap_all(self) -> None:
        """Snap every cubie to the lattice (after the cube settles) and re-fix it to the core."""
        for b in self.bodies:
            if self.links.get(b, -1) >= 0:
                self.p.removeConstraint(self.links[b])
        self._snap(self.bodies)
        for b in self.bodies:
            self.links[b] = self._fix(self.core, b)

    # -- whole-cube motion -------------------------------------------------------------------------

    def all_bodies(self) -> list[int]:
        return [self.core, *self.bodies]

    def centre_world(self) -> np.ndarray:
        return self.core_pose()[0]

    def velocity(self) -> float:
        v, _ = self.p.getBaseVelocity(self.core)
        return float(np.linalg.norm(v))
