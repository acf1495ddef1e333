"""Collision checking for one moving arm against everything else, many obstacle poses at once.

`CollisionScene(robot, arm)` mirrors every link with a collision shape as its own static pybullet body
(a *proxy*), so that one `performCollisionDetection` call answers a whole question in C++:

- the moving arm's links (placed by forward kinematics of the loaded robot),
- the rest of the robot (torso, base, head, ... : the links neither arm moves),
- the cube (a box at its working pose; it follows a reorientation's roll),
- the other arm, once per *other pose* given to the scene (e.g. closed on each grasp, and at home):
  every copy stands at its own pose at the same time, and the contacts say which copies the moving
  arm hits. Copies never collide with each other, the cube or the body (they are validated on
  their own), only with the moving arm.

Pairs never checked: links of one arm that are adjacent in the kinematic tree, and the SRDF's
`disable_collisions` pairs; without an SRDF, pairs of the arm's own links that already touch at a
neutral pose (the middle of every joint range: overlapping meshes of neighbouring parts). While the gripper is closed on the cube, its contact links may touch the cube.

`check(q, gripper, contact, cube_orientation)` returns a `Contacts` value: whether the arm collides
with the static world (its own body, the other arm's fixed links, the cube), and which other-pose
copies it collides with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from rubikbot.kinematics.robot import LoadedRobot, pybullet_module, set_configuration, set_gripper

STATIC, MOVING, CUBE, COPY = 1, 2, 4, 8
"""Collision filter groups: what each proxy is (a body link, the moving arm, the cube, another arm pose)."""


@dataclass(frozen=True)
class Contacts:
    """What one configuration of the moving arm touches."""

    body: bool
    """The robot's own body (including the moving arm itself)."""
    cube: bool
    copies: frozenset[int]
    """Indices of the other-arm poses (in the order given to the scene) that the arm touches."""

    @property
    def static(self) -> bool:
        return self.body or self.cube


class CollisionScene:
    """Proxies of the robot in their own pybullet client, for one moving arm (see module docstring)."""

    def __init__(self, robot: LoadedRobot, arm: str, other_poses: Sequence[tuple[Sequence[float], float]] = (),
                 clearance: float | None = None) -> None:
        pb = self.pb = pybullet_module()
        self.robot = robot
        self.c = robot.client
        self.arm = robot.arm(arm)
        self.other = robot.arms[1 - robot.arms.index(self.arm)]
        self.clearance = robot.kinematics.clearance_m if clearance is None else clearance
        pb.setPhysicsEngineParameter(contactBreakingThreshold=max(0.01, 2 * self.clearance), physicsClientId=self.c)
        for body in robot.bodies:  # the loaded robot only computes kinematics here; proxies collide
            for link in range(-1, pb.getNumJoints(body, physicsClientId=self.c)):
                pb.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=self.c)
        pb.setCollisionFilterGroupMask(robot.cube, -1, CUBE, MOVING, physicsClientId=self.c)
        self.cube = robot.cube
        self._shape_cache: dict[tuple, int] = {}
        moving_links = set(self.arm.links)
        other_links = set(self.other.links) if self.other.body == self.arm.body else set()
        # the robot's static links: every link of every body neither arm moves
        self.static_proxies: list[int] = []
        self._static_at: dict[tuple[int, int], int] = {}
        self._names: dict[str, list[int]] = {}   # link name -> proxies of the static body and copies
        for body in robot.bodies:
            skip = set()
            if body == self.arm.body:
                skip |= moving_links
            if body == self.other.body:
                skip |= set(self.other.links)
            for link in range(-1, pb.getNumJoints(body, physicsClientId=self.c)):
                if link in skip or (body == self.arm.body and link in other_links):
                    continue
                proxy = self._proxy(body, link, STATIC, MOVING)
                if proxy is not None:
                    self.static_proxies.append(proxy)
                    self._static_at[(body, link)] = proxy
                    self._names.setdefault(self.link_name(body, link), []).append(proxy)
        # the moving arm
        self.moving: list[tuple[int, int]] = []   # (link, proxy)
        for link in self.arm.links:
            proxy = self._proxy(self.arm.body, link, MOVING, STATIC | MOVING | CUBE | COPY)
            if proxy is not None:
                self.moving.append((link, proxy))
        self._proxy_link = {proxy: link for link, proxy in self.moving}
        self.contact_proxies = [proxy for link, proxy in self.moving if link in self.arm.contact_links]
        # the other arm, once per given pose
        self.copy_of: dict[int, int] = {}
        self._copy_links: dict[int, list[int]] = {}
        for index, (q, grip) in enumerate(other_poses):
            set_configuration(pb, self.other, q, self.c)
            set_gripper(pb, self.other, grip, self.c)
            for link in self.other.links:
                proxy = self._proxy(self.other.body, link, 0, 0)
                if proxy is not None:
                    self.copy_of[proxy] = index
                    self._copy_links.setdefault(index, []).append(proxy)
                    self._names.setdefault(self.link_name(self.other.body, link), []).append(proxy)
        set_configuration(pb, self.other, self.other.home, self.c)
        self.n_copies = len(other_poses)
        width = max((len(v) for v in self._copy_links.values()), default=0)
        self._copy_proxy = np.full((self.n_copies, width), -1, dtype=np.int64)
        self._copy_box = np.zeros((self.n_copies, width, 6))
        self._copy_box[:, :, :3], self._copy_box[:, :, 3:] = np.inf, -np.inf   # empty boxes never overlap
        for index, proxies in self._copy_links.items():
            for j, proxy in enumerate(proxies):
                lo, hi = pb.getAABB(proxy, physicsClientId=self.c)
                self._copy_proxy[index, j] = proxy
                self._copy_box[index, j] = (*lo, *hi)
        self._ignored: set[tuple[int, int]] = set()
        self._ignore_self_pairs()
        if robot.kinematics.srdf is not None:
            self._ignore_srdf_pairs(robot.kinematics.srdf)
        self._contact_enabled = True
        self.set_contact_allowed(False)

    # -- building -----------------------------------------------------------------------------------

    def _proxy(self, body: int, link: int, group: int, mask: int) -> int | None:
        """A static body with the collision shapes of (body, link) at the link's current pose."""
        pb, c = self.pb, self.c
        shapes = pb.getCollisionShapeData(body, link, physicsClientId=c)
        if not shapes:
            return None
        key = (body, link)
        shape = self._shape_cache.get(key)
        if shape is None:
            types, dims, files, scales, positions, orientations, radii, lengths = [], [], [], [], [], [], [], []
            for s in shapes:
                geom, dim, file, pos, orn = s[2], s[3], s[4].decode(), s[5], s[6]
                types.append(geom)
                files.append(file)
                positions.append(pos)
                orientations.append(orn)
                if geom == pb.GEOM_MESH:
                    scales.append(dim)
                    dims.append([0, 0, 0])
                    radii.append(0)
                    lengths.append(0)
                else:
                    scales.append([1, 1, 1])
                    dims.append([d / 2 for d in dim] if geom == pb.GEOM_BOX else dim)
                    radii.append(dim[1] if geom in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE) else dim[0] / 2
                                 if geom == pb.GEOM_SPHERE else 0)
                    lengths.append(dim[0] if geom in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE) else 0)
            shape = pb.createCollisionShapeArray(shapeTypes=types, radii=radii, halfExtents=dims, lengths=lengths,
                                                 fileNames=files, meshScales=scales,
                                                 collisionFramePositions=positions,
                                                 collisionFrameOrientations=orientations, physicsClientId=c)
            if shape < 0:
                return None
            self._shape_cache[key] = shape
        pos, orn = self._frame(body, link)
        proxy = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, basePosition=pos,
                                   baseOrientation=orn, physicsClientId=c)
        pb.setCollisionFilterGroupMask(proxy, -1, group, mask, physicsClientId=c)
        return proxy

    def _frame(self, body: int, link: int):
        """The link's inertial frame in the world (collision shapes are placed relative to it)."""
        pb, c = self.pb, self.c
        if link == -1:
            return pb.getBasePositionAndOrientation(body, physicsClientId=c)
        state = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=c)
        return state[0], state[1]

    def _ignore_self_pairs(self) -> None:
        """Never check links adjacent in the tree, nor pairs already touching at home (overlapping
        meshes of neighbouring parts)."""
        pb, c = self.pb, self.c
        parent = {j: pb.getJointInfo(self.arm.body, j, physicsClientId=c)[16] for j, _ in self.moving}
        proxies = {link: proxy for link, proxy in self.moving}
        for link, proxy in self.moving:
            up = parent[link]
            # skip through links without shapes: their nearest shaped ancestor is the neighbour
            while up not in proxies and up != -1 and up in parent:
                up = parent[up]
            while up not in proxies and (self.arm.body, up) not in self._static_at and up != -1:
                up = pb.getJointInfo(self.arm.body, up, physicsClientId=c)[16]
            neighbour = proxies.get(up, self._static_at.get((self.arm.body, up)))
            if neighbour is not None:
                pb.setCollisionFilterPair(proxy, neighbour, -1, -1, 0, physicsClientId=c)
        if self.robot.kinematics.srdf is not None:
            return  # the SRDF lists the pairs to skip
        # without an SRDF: pairs touching at a neutral pose (the middle of every joint range; not the
        # profile's home, whose collisions must be found) are overlapping meshes of neighbouring parts
        neutral = [(lo + hi) / 2 for lo, hi in zip(self.arm.lower, self.arm.upper)]
        self.place(neutral, self.arm.gripper_open)
        pb.performCollisionDetection(physicsClientId=c)
        for point in pb.getContactPoints(physicsClientId=c):
            a, b, dist = point[1], point[2], point[8]
            if dist >= self.clearance or self.cube in (a, b):
                continue
            if a in self._proxy_link and b in self._proxy_link:
                pb.setCollisionFilterPair(a, b, -1, -1, 0, physicsClientId=c)

    def link_name(self, body: int, link: int) -> str:
        if link == -1:
            return self.pb.getBodyInfo(body, physicsClientId=self.c)[0].decode()
        return self.pb.getJointInfo(body, link, physicsClientId=self.c)[12].decode()

    def _ignore_srdf_pairs(self, srdf) -> None:
        """Skip the SRDF's `disable_collisions` pairs (adjacent, always or never in contact)."""
        import xml.etree.ElementTree as ET

        from rubikbot.kinematics.robot import KinematicsError

        try:
            root = ET.parse(srdf).getroot()
        except (OSError, ET.ParseError) as exc:
            raise KinematicsError(f"{srdf}: cannot read the SRDF ({exc})") from None
        moving = {self.link_name(self.arm.body, link): proxy for link, proxy in self.moving}
        for pair in root.iter("disable_collisions"):
            a, b = pair.get("link1"), pair.get("link2")
            for x, y in ((a, b), (b, a)):
                if x in moving:
                    for other in ([moving[y]] if y in moving else self._names.get(y, [])):
                        self.pb.setCollisionFilterPair(moving[x], other, -1, -1, 0, physicsClientId=self.c)
                        self._ignored.add((moving[x], other))

    # -- queries ------------------------------------------------------------------------------------

    def set_contact_allowed(self, allowed: bool) -> None:
        """Whether the gripper's contact links may touch the cube (closed on it)."""
        if allowed == self._contact_enabled:
            return
        for proxy in self.contact_proxies:
            self.pb.setCollisionFilterPair(proxy, self.cube, -1, -1, 0 if allowed else 1, physicsClientId=self.c)
        self._contact_enabled = allowed

    def place(self, q: Sequence[float], gripper: float, cube_orientation=(0.0, 0.0, 0.0, 1.0)) -> None:
        pb, c = self.pb, self.c
        set_configuration(pb, self.arm, q, c)
        set_gripper(pb, self.arm, gripper, c)
        links = [link for link, _ in self.moving]
        states = pb.getLinkStates(self.arm.body, links, computeForwardKinematics=True, physicsClientId=c)
        for (link, proxy), state in zip(self.moving, states):
            pb.resetBasePositionAndOrientation(proxy, state[0], state[1], physicsClientId=c)
        pb.resetBasePositionAndOrientation(self.cube, self.robot.kinematics.cube.position, cube_orientation,
                                           physicsClientId=c)

    def check(self, q: Sequence[float], gripper: float, contact: bool = False,
              cube_orientation=(0.0, 0.0, 0.0, 1.0), copies: set[int] | frozenset[int] | None = frozenset()
              ) -> Contacts:
        """What the arm at `q` (jaws at `gripper`) touches; `contact`: closed on the cube. Only the
        other-arm poses in `copies` are tested (None: all of them).

        The body and the cube: one `performCollisionDetection`. The other arm's poses: a numpy
        overlap test of axis-aligned boxes first, then pybullet's exact closest points for the
        overlapping link pairs only, stopping at a pose's first hit."""
        pb, c = self.pb, self.c
        self.set_contact_allowed(contact)
        self.place(q, gripper, cube_orientation)
        pb.performCollisionDetection(physicsClientId=c)
        body = cube = False
        for point in pb.getContactPoints(physicsClientId=c):
            if point[8] >= self.clearance:
                continue
            if point[1] == self.cube or point[2] == self.cube:
                cube = True
            else:
                body = True
        hit: set[int] = set()
        wanted = range(self.n_copies) if copies is None else sorted(copies)
        if wanted and self.n_copies:
            hit = self._copy_hits(np.fromiter(wanted, dtype=np.int64))
        return Contacts(body, cube, frozenset(hit))

    def _copy_hits(self, wanted: np.ndarray) -> set[int]:
        pb, c = self.pb, self.c
        moving = [proxy for _, proxy in self.moving]
        boxes = np.array([sum(pb.getAABB(proxy, physicsClientId=c), ()) for proxy in moving])
        m = self.clearance
        cb = self._copy_box[wanted]                                    # (k, l, 6)
        overlap = ((boxes[:, None, None, :3] - m <= cb[None, :, :, 3:]) &
                   (cb[None, :, :, :3] <= boxes[:, None, None, 3:] + m)).all(axis=-1)   # (moving, k, l)
        hit: set[int] = set()
        for mi, ki, li in np.argwhere(overlap):
            index = int(wanted[ki])
            if index in hit:
                continue
            a, b = moving[mi], int(self._copy_proxy[index, li])
            if (a, b) in self._ignored:
                continue
            if pb.getClosestPoints(a, b, m, physicsClientId=c):
                hit.add(index)
        return hit

    def tool_pose(self, q: Sequence[float]):
        """(position, quaternion) of the tool link at `q` (forward kinematics)."""
        pb, c = self.pb, self.c
        set_configuration(pb, self.arm, q, c)
        state = pb.getLinkState(self.arm.body, self.arm.tool_link, computeForwardKinematics=True,
                                physicsClientId=c)
        return state[4], state[5]

