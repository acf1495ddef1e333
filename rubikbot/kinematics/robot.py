"""Load a profile's robot model into a pybullet client (DIRECT mode: no window, no GPU).

`load_robot(kinematics)` connects a new DIRECT client (or uses the one given), loads the main URDF
and any per-arm URDF at their base poses, holds the profile's fixed joints (e.g. the PR2's torso),
puts both arms at home with open grippers, adds the cube as a box at its working pose, and returns a
`LoadedRobot`: body ids and, per arm, an `ArmHandle` with joint indices, limits and link sets.
Everything the profile names is checked against the URDF: a missing joint or link, a URDF that does
not load, or a home configuration outside the limits raises `KinematicsError` (one line).

The backends use the same loader with their own client (`load_robot(kin, client=cid)`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rubikbot.motion.profile import ARMS, Kinematics, KinematicArm, Pose


class KinematicsError(ValueError):
    """A kinematic model that cannot be used (bad URDF, unknown joint or link, home outside limits)."""


@dataclass(frozen=True)
class ArmHandle:
    """One arm inside a pybullet client: what IK, collision checks and the planner need."""

    name: str
    body: int
    joints: tuple[int, ...]
    """Joint indices of the arm's joints, in the profile's order."""
    joint_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    """Joint limits; a continuous joint gets home -/+ 2 pi (so planning stays bounded)."""
    continuous: tuple[bool, ...]
    velocity: tuple[float, ...]
    """The URDF's velocity limits (rad/s or m/s)."""
    home: tuple[float, ...]
    tool_link: int
    gripper_joints: tuple[int, ...]
    gripper_open: float
    gripper_closed: float
    links: tuple[int, ...]
    """Every link the arm's joints move (the arm from its first joint on, with the gripper)."""
    contact_links: tuple[int, ...]
    """Links allowed to touch the cube while closed on it."""
    spec: KinematicArm


@dataclass(frozen=True)
class LoadedRobot:
    """The robot and the cube inside one pybullet client."""

    client: int
    bodies: tuple[int, ...]
    arms: tuple[ArmHandle, ArmHandle]
    cube: int
    kinematics: Kinematics

    def arm(self, name: str) -> ArmHandle:
        return self.arms[ARMS.index(name)]


def quiet_native_output():
    """Silence what pybullet's C++ code prints on stdout and stderr (URDF importer warnings), so that
    the CLI's stdout stays one clean document."""
    from rubikbot.backends.pybullet.world import quiet_stdout

    return quiet_stdout((1, 2))


def pybullet_module():
    """The pybullet module, imported quietly (its import prints a build line on C stdout)."""
    with quiet_native_output():
        import pybullet

    return pybullet


def connect() -> int:
    """A new pybullet DIRECT client."""
    pb = pybullet_module()

    with quiet_native_output():
        return pb.connect(pb.DIRECT)


def _load_urdf(pb, path: Path, pose: Pose, client: int) -> int:
    if not path.is_file():
        raise KinematicsError(f"{path}: no such URDF file")
    try:
        with quiet_native_output():
            body = pb.loadURDF(str(path), basePosition=pose.position, baseOrientation=pose.quaternion,
                               useFixedBase=True, physicsClientId=client)
    except pb.error as exc:
        raise KinematicsError(f"{path}: pybullet cannot load this URDF ({exc})") from None
    if body < 0:
        raise KinematicsError(f"{path}: pybullet cannot load this URDF")
    return body


def _joint_table(pb, body: int, client: int) -> dict[str, tuple]:
    """name -> pybullet getJointInfo tuple, for joints and (via the child link name) links."""
    return {pb.getJointInfo(body, j, physicsClientId=client)[1].decode(): pb.getJointInfo(
        body, j, physicsClientId=client) for j in range(pb.getNumJoints(body, physicsClientId=client))}


def _link_index(pb, body: int, name: str, client: int) -> int | None:
    base = pb.getBodyInfo(body, physicsClientId=client)[0].decode()
    if name == base:
        return -1
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        if pb.getJointInfo(body, j, physicsClientId=client)[12].decode() == name:
            return j
    return None


def _descendants(pb, body: int, first: int, client: int) -> tuple[int, ...]:
    """Links moved by joint `first`: its child link and every link below it."""
    parents = {j: pb.getJointInfo(body, j, physicsClientId=client)[16]
               for j in range(pb.getNumJoints(body, physicsClientId=client))}
    out = {first}
    changed = True
    while changed:
        changed = False
        for j, parent in parents.items():
            if parent in out and j not in out:
                out.add(j)
                changed = True
    return tuple(sorted(out))


def _arm_handle(pb, spec: KinematicArm, body: int, urdf: Path, client: int) -> ArmHandle:
    table = _joint_table(pb, body, client)
    indices, lower, upper, velocity, continuous = [], [], [], [], []
    for name, home in zip(spec.joints, spec.home):
        info = table.get(name)
        if info is None:
            raise KinematicsError(f"{urdf}: the {spec.name} arm's joint {name!r} is not in the URDF")
        if info[2] not in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
            raise KinematicsError(f"{urdf}: joint {name!r} of the {spec.name} arm is not a moving joint")
        lo, hi, vel = float(info[8]), float(info[9]), float(info[11])
        cont = info[2] == pb.JOINT_REVOLUTE and lo > hi  # pybullet reports continuous joints as (0, -1)
        if cont:
            lo, hi = home - 2 * math.pi, home + 2 * math.pi
        elif not lo - 1e-9 <= home <= hi + 1e-9:
            raise KinematicsError(f"the {spec.name} arm's home position {home:g} of joint {name!r} is outside "
                                  f"its limits [{lo:g}, {hi:g}]")
        if not vel > 0:
            raise KinematicsError(f"{urdf}: joint {name!r} has no positive velocity limit")
        indices.append(int(info[0]))
        lower.append(lo)
        upper.append(hi)
        velocity.append(vel)
        continuous.append(cont)
    tool = _link_index(pb, body, spec.tool_link, client)
    if tool is None or tool < 0:
        raise KinematicsError(f"{urdf}: the {spec.name} arm's tool link {spec.tool_link!r} is not in the URDF")
    gripper = []
    for name in spec.gripper.joints:
        info = table.get(name)
        if info is None:
            raise KinematicsError(f"{urdf}: the {spec.name} gripper's joint {name!r} is not in the URDF")
        gripper.append(int(info[0]))
    contacts = []
    for name in spec.contact_links:
        link = _link_index(pb, body, name, client)
        if link is None:
            raise KinematicsError(f"{urdf}: the {spec.name} arm's contact link {name!r} is not in the URDF")
        contacts.append(link)
    links = _descendants(pb, body, indices[0], client)
    if tool not in links:
        raise KinematicsError(f"{urdf}: the tool link {spec.tool_link!r} is not moved by the {spec.name} arm's joints")
    return ArmHandle(name=spec.name, body=body, joints=tuple(indices), joint_names=spec.joints,
                     lower=tuple(lower), upper=tuple(upper), continuous=tuple(continuous),
                     velocity=tuple(velocity), home=spec.home, tool_link=tool, gripper_joints=tuple(gripper),
                     gripper_open=spec.gripper.open, gripper_closed=spec.gripper.closed, links=links,
                     contact_links=tuple(contacts), spec=spec)


def set_configuration(pb, arm: ArmHandle, q, client: int) -> None:
    for j, v in zip(arm.joints, q):
        pb.resetJointState(arm.body, j, float(v), physicsClientId=client)


def set_gripper(pb, arm: ArmHandle, value: float, client: int) -> None:
    for j in arm.gripper_joints:
        pb.resetJointState(arm.body, j, value, physicsClientId=client)


def load_robot(kinematics: Kinematics, client: int | None = None) -> LoadedRobot:
    """Load the profile's robot and the cube into `client` (a new DIRECT client if None)."""
    pb = pybullet_module()

    if client is None:
        client = connect()
    bodies: list[int] = []
    main = None
    if kinematics.urdf is not None:
        main = _load_urdf(pb, kinematics.urdf, kinematics.base, client)
        bodies.append(main)
    handles = []
    for spec in kinematics.arms:
        if spec.urdf is not None:
            body = _load_urdf(pb, spec.urdf, spec.base or kinematics.base, client)
            bodies.append(body)
            urdf = spec.urdf
        else:
            body, urdf = main, kinematics.urdf
        handles.append(_arm_handle(pb, spec, body, urdf, client))  # type: ignore[arg-type]
    for name, value in kinematics.fixed_joints.items():
        found = False
        for body in bodies:
            info = _joint_table(pb, body, client).get(name)
            if info is not None:
                lo, hi = float(info[8]), float(info[9])
                if lo <= hi and not lo - 1e-9 <= value <= hi + 1e-9:
                    raise KinematicsError(f"fixed joint {name!r} at {value:g} is outside its limits [{lo:g}, {hi:g}]")
                pb.resetJointState(body, int(info[0]), value, physicsClientId=client)
                found = True
        if not found:
            raise KinematicsError(f"fixed joint {name!r} is not in the robot's URDF")
    for arm in handles:
        set_configuration(pb, arm, arm.home, client)
        set_gripper(pb, arm, arm.gripper_open, client)
    half = kinematics.cube_edge_m / 2
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=client)
    cube = pb.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, basePosition=kinematics.cube.position,
                              physicsClientId=client)
    return LoadedRobot(client=client, bodies=tuple(bodies), arms=tuple(handles), cube=cube,  # type: ignore[arg-type]
                       kinematics=kinematics)
