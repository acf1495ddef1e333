"""The robot's arms in the replay: a URDF's kinematic tree and meshes, packed for the page, and each
arm's joint trajectories from the plan.

The page rebuilds the tree (one group per link, one per joint) and sets the joints at every frame, so
the plan's trajectories go into the page as they are (joint names, times, positions) and forward
kinematics runs in the browser. `forward_kinematics` does the same arithmetic in Python; the tests
compare it with pybullet's.

Meshes are STL (binary or ASCII) or Wavefront OBJ; each is packed as an index list and its distinct vertices quantised
to 16 bits over the mesh's bounding box (a vertex is off by at most 1/131070 of the box, under 10 µm
for the PR2's largest link), base64 in the page.
"""

from __future__ import annotations

import base64
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from rubikbot.backends.pybullet.geometry import matrix_from_quat, quat_from_matrix
from rubikbot.files import mesh_path

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w


class UrdfError(ValueError):
    """A URDF the viewer cannot draw; the message names the file and the problem."""


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str          # revolute, continuous, prismatic, fixed (others are drawn fixed)
    parent: str
    child: str
    position: Vec3     # the joint frame in the parent link's frame
    rotation: Quat
    axis: Vec3


@dataclass(frozen=True)
class Visual:
    link: str
    position: Vec3     # in the link's frame
    rotation: Quat
    shape: str         # "mesh", "box", "cylinder", "sphere"
    size: Vec3         # mesh scale, box size, (radius, radius, length) or (radius, radius, radius)
    colour: tuple[float, float, float]
    mesh: Path | None = None


@dataclass(frozen=True)
class Urdf:
    root: str
    joints: tuple[Joint, ...]
    visuals: tuple[Visual, ...]

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise UrdfError(f"no joint {name!r}")


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * n
    values = tuple(float(v) for v in text.split())
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return values


def _rpy_quat(rpy: tuple[float, ...]) -> Quat:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a quaternion (x, y, z, w)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r / 2), math.sin(r / 2), math.cos(p / 2), math.sin(p / 2),
                              math.cos(y / 2), math.sin(y / 2))
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def _origin(element: ET.Element | None) -> tuple[Vec3, Quat]:
    if element is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    return _floats(element.get("xyz"), 3), _rpy_quat(_floats(element.get("rpy"), 3))  # type: ignore[return-value]


def read_urdf(path: str | Path) -> Urdf:
    """The kinematic tree and visuals of a URDF (mesh paths resolved next to the file)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise UrdfError(f"{path}: cannot read the URDF ({exc})") from None
    try:
        colours = {m.get("name"): _floats(m.find("color").get("rgba"), 4)[:3]  # type: ignore[union-attr]
                   for m in root.iter("material") if m.find("color") is not None}
        joints = []
        for j in root.findall("joint"):
            position, rotation = _origin(j.find("origin"))
            axis = j.find("axis")
            joints.append(Joint(j.get("name"), j.get("type"), j.find("parent").get("link"),  # type: ignore[arg-type,union-attr]
                                j.find("child").get("link"), position, rotation,  # type: ignore[union-attr]
                                _floats(axis.get("xyz") if axis is not None else None, 3, 0.0)
                                if axis is not None else (1.0, 0.0, 0.0)))  # type: ignore[arg-type]
        visuals = []
        for link in root.findall("link"):
            for v in link.findall("visual"):
                position, rotation = _origin(v.find("origin"))
                geometry = v.find("geometry")
                material = v.find("material")
                colour = (0.7, 0.7, 0.7)
                if material is not None:
                    own = material.find("color")
                    colour = _floats(own.get("rgba"), 4)[:3] if own is not None else \
                        colours.get(material.get("name"), colour)  # type: ignore[assignment]
                shape = geometry[0] if geometry is not None and len(geometry) else None
                if shape is None:
                    continue
                if shape.tag == "mesh":
                    visuals.append(Visual(link.get("name"), position, rotation, "mesh",  # type: ignore[arg-type]
                                          _floats(shape.get("scale"), 3, 1.0), colour,  # type: ignore[arg-type]
                                          mesh_path(path.parent, shape.get("filename", ""))))
                elif shape.tag == "box":
                    visuals.append(Visual(link.get("name"), position, rotation, "box",  # type: ignore[arg-type]
                                          _floats(shape.get("size"), 3), colour))  # type: ignore[arg-type]
                elif shape.tag in ("cylinder", "sphere"):
                    r = float(shape.get("radius"))  # type: ignore[arg-type]
                    length = float(shape.get("length", 2 * r))
                    visuals.append(Visual(link.get("name"), position, rotation, shape.tag, (r, r, length), colour))  # type: ignore[arg-type]
    except (AttributeError, TypeError, ValueError) as exc:
        raise UrdfError(f"{path}: malformed URDF ({exc})") from None
    children = {j.child for j in joints}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise UrdfError(f"{path}: expected one root link, found {len(roots)}")
    return Urdf(roots[0], tuple(joints), tuple(visuals))  # type: ignore[arg-type]


def _rotation(axis: Vec3, angle: float) -> np.ndarray:
    from rubikbot.backends.pybullet.geometry import axis_angle

    return axis_angle(np.asarray(axis, dtype=float), angle) if any(axis) else np.eye(3)


def forward_kinematics(urdf: Urdf, values: Mapping[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every link's (position, rotation matrix) in the root frame for joint `values` (0 if absent)."""
    poses = {urdf.root: (np.zeros(3), np.eye(3))}
    pending = list(urdf.joints)
    while pending:
        left = []
        for j in pending:
            if j.parent not in poses:
                left.append(j)
                continue
            p, r = poses[j.parent]
            jp, jr = p + r @ np.array(j.position), r @ matrix_from_quat(j.rotation)
            q = float(values.get(j.name, 0.0))
            if j.kind in ("revolute", "continuous"):
                jr = jr @ _rotation(j.axis, q)
            elif j.kind == "prismatic":
                jp = jp + jr @ (np.array(j.axis) * q)
            poses[j.child] = (jp, jr)
        if len(left) == len(pending):
            raise UrdfError(f"joints not connected to the root: {', '.join(j.name for j in left[:3])}")
        pending = left
    return poses


def read_mesh(path: Path) -> np.ndarray:
    """The triangles of an STL (binary or ASCII) or Wavefront OBJ file as an (n, 3, 3) float array."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UrdfError(f"{path}: cannot read the mesh ({exc.strerror or exc})") from None
    if path.suffix.lower() == ".obj":
        return _obj_triangles(path, data.decode("utf-8", errors="replace"))
    if len(data) >= 84:
        count = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) == 84 + 50 * count:
            rows = np.frombuffer(data, np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]),
                                 count, 84)
            return rows["v"].astype(float)
    text = data.decode("ascii", errors="replace").split()
    vertices = [tuple(map(float, text[i + 1:i + 4])) for i, word in enumerate(text) if word == "vertex"]
    if not vertices or len(vertices) % 3:
        raise UrdfError(f"{path}: not an STL mesh")
    return np.array(vertices, dtype=float).reshape(-1, 3, 3)


def _obj_triangles(path: Path, text: str) -> np.ndarray:
    vertices: list[tuple[float, ...]] = []
    faces: list[tuple[int, int, int]] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v" and len(parts) >= 4:
            vertices.append(tuple(float(v) for v in parts[1:4]))
        elif parts[0] == "f" and len(parts) >= 4:
            ids = [int(p.split("/")[0]) for p in parts[1:]]
            ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
            faces.extend((ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1))  # a fan
    if not faces:
        raise UrdfError(f"{path}: not an OBJ mesh with faces")
    return np.array(vertices, dtype=float)[np.array(faces)]


def pack_mesh(triangles: np.ndarray) -> dict[str, Any]:
    """An indexed, 16-bit quantised mesh for the page."""
    flat = triangles.reshape(-1, 3)
    low, high = flat.min(axis=0), flat.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    quantised = np.rint((flat - low) / span * 65535).astype("<u2")
    unique, index = np.unique(quantised, axis=0, return_inverse=True)
    index = index.reshape(-1).astype("<u2" if len(unique) < 65536 else "<u4")
    return {"min": [round(float(v), 6) for v in low], "span": [round(float(v), 6) for v in span],
            "vertices": base64.b64encode(unique.tobytes()).decode(), "indices": base64.b64encode(index.tobytes()).decode(),
            "wide": index.dtype.itemsize == 4}


@dataclass(frozen=True)
class Body:
    """One URDF body of the robot in the scene: its tree, the joints held fixed, and the transform from
    its URDF frame into the scene (rotation, translation, scale: scene = s R p + t)."""

    urdf: Urdf
    fixed: Mapping[str, float]
    rotation: np.ndarray
    translation: np.ndarray
    scale: float


def robot_data(bodies: list[Body], arms: Mapping[str, Mapping[str, Any]], tracks: Mapping[str, Mapping[str, Any]],
               min_size_m: float = 0.011) -> dict[str, Any]:
    """The page's `robot` document: per body its tree, visuals and placement (meshes packed once for
    all bodies; boxes smaller than `min_size_m`, a URDF's markers for sensor frames, left out), each
    arm's body, gripper joints and their open / closed values, and the arm trajectories (`tracks`)."""
    meshes: dict[Path, int] = {}
    packed: list[dict[str, Any]] = []
    out = []
    for body in bodies:
        visuals = []
        for v in body.urdf.visuals:
            if v.shape == "box" and max(v.size) < min_size_m:
                continue
            muted = [round(0.4 * c + 0.6 * 0.72, 3) for c in v.colour]  # the URDF's colours, toned down
            entry: dict[str, Any] = {"link": v.link, "position": list(v.position), "rotation": list(v.rotation),
                                     "shape": v.shape, "size": list(v.size), "colour": muted}
            if v.shape == "mesh":
                assert v.mesh is not None
                if v.mesh not in meshes:
                    packed.append(pack_mesh(read_mesh(v.mesh)))
                    meshes[v.mesh] = len(packed) - 1
                entry["mesh"] = meshes[v.mesh]
            visuals.append(entry)
        u = body.urdf
        out.append({
            "root": u.root,
            "joints": [{"name": j.name, "kind": j.kind, "parent": j.parent, "child": j.child,
                        "position": list(j.position), "rotation": list(j.rotation), "axis": list(j.axis)}
                       for j in u.joints],
            "visuals": visuals, "fixed": dict(body.fixed),
            "to_scene": {"rotation": list(quat_from_matrix(body.rotation)),
                         "position": [float(v) for v in body.translation], "scale": float(body.scale)},
        })
    return {"bodies": out, "meshes": packed, "arms": {k: dict(v) for k, v in arms.items()},
            "tracks": {k: dict(v) for k, v in tracks.items()}}


def arm_tracks(plan, step_starts: list[float], homes: Mapping[str, tuple[float, ...]],
               arm_joints: Mapping[str, tuple[str, ...]]) -> dict[str, dict[str, Any]]:
    """Per arm: its joint names, its configuration before its first trajectory, and one segment per
    action that carries a trajectory (`t0`: the action's start on the plan's clock)."""
    tracks: dict[str, dict[str, Any]] = {}
    for name, joints in arm_joints.items():
        segments = []
        for action, t0 in zip(plan.actions, step_starts):
            trajectory = action.trajectory
            if trajectory is None or action.gripper != name:
                continue
            if tuple(trajectory.joints) != tuple(joints):
                raise UrdfError(f"a {action.kind} of the {name} arm moves joints {', '.join(trajectory.joints)}, "
                                f"not the arm's {', '.join(joints)}")
            segments.append({"t0": round(t0, 6), "times": [round(v, 5) for v in trajectory.times],
                             "positions": [[round(v, 5) for v in row] for row in trajectory.positions]})
        start = segments[0]["positions"][0] if segments else [round(v, 5) for v in homes[name]]
        tracks[name] = {"joints": list(joints), "start": start, "segments": segments}
    return tracks


def plan_robot(plan, profile, step_starts: list[float]) -> dict[str, Any] | None:
    """The page's `robot` document for a plan whose actions carry joint trajectories and whose profile
    has a kinematic model (one URDF for the robot, or one per arm); None otherwise (the page then
    draws the grippers alone)."""
    kinematics = getattr(profile, "kinematics", None)
    if kinematics is None or not any(getattr(a, "trajectory", None) for a in plan.actions):
        return None
    pitch = kinematics.cube_edge_m / 3
    cube = np.array(kinematics.cube.position, dtype=float)
    main_rotation = matrix_from_quat(kinematics.base.quaternion)
    if plan.cube_pose is not None:  # given in the main URDF's base frame
        cube = np.array(kinematics.base.position) + main_rotation @ np.array(plan.cube_pose.position)

    def body(path, pose) -> Body:
        rotation = matrix_from_quat(pose.quaternion) if pose is not None else np.eye(3)
        position = np.array(pose.position if pose is not None else (0.0, 0.0, 0.0), dtype=float)
        return Body(read_urdf(path), kinematics.fixed_joints, rotation, (position - cube) / pitch, 1.0 / pitch)

    bodies = [body(kinematics.urdf, kinematics.base)] if kinematics.urdf is not None else []
    arms = {}
    for arm in kinematics.arms:
        if arm.urdf is not None:
            bodies.append(body(arm.urdf, arm.base))
        arms[arm.name] = {"body": len(bodies) - 1 if arm.urdf is not None else 0,
                          "fingers": list(arm.gripper.joints), "open": arm.gripper.open, "closed": arm.gripper.closed}
    tracks = arm_tracks(plan, step_starts, {arm.name: arm.home for arm in kinematics.arms},
                        {arm.name: tuple(arm.joints) for arm in kinematics.arms})
    return robot_data(bodies, arms, tracks)
