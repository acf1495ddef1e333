"""Checks of a kinematic model that run in seconds, before any long validation (bad input is a
one-line `KinematicsError`): the URDF loads and names every joint and link (`load_robot`), each
arm's home configuration is within limits and collision-free, and some arm reaches the cube."""

from __future__ import annotations

import numpy as np

from rubikbot.kinematics.robot import KinematicsError, LoadedRobot, load_robot
from rubikbot.motion.grasps import Grasp
from rubikbot.motion.profile import ARMS, Profile


def preflight(profile: Profile) -> LoadedRobot:
    """The loaded robot, after the quick checks above (KinematicsError otherwise)."""
    from rubikbot.kinematics.ik import ArmIK
    from rubikbot.kinematics.poses import tool_pose
    from rubikbot.kinematics.scene import CollisionScene

    kin = profile.kinematics
    if kin is None:
        raise KinematicsError(f"{profile.source}: the profile has no kinematics section")
    robot = load_robot(kin)
    for arm in ARMS:
        other = robot.arms[1 - ARMS.index(arm)]
        scene = CollisionScene(load_robot(kin), arm, [(other.home, other.gripper_open)])
        handle = robot.arm(arm)
        hit = scene.check(handle.home, handle.gripper_open)
        if hit.static or hit.copies:
            what = "the cube" if hit.cube else "the other arm at home" if hit.copies else "the robot's body"
            raise KinematicsError(f"{profile.source}: kinematics.arms.{arm}.home: the home configuration "
                                  f"collides with {what}")
    reached = False
    for arm in ARMS:
        ik = ArmIK(robot, arm)
        handle = robot.arm(arm)
        rng = np.random.default_rng(7)
        seeds = [np.array(handle.home)] + [rng.uniform(handle.lower, handle.upper) for _ in range(3)]
        for heading in range(6):
            if ik.solve(tool_pose(kin, kin.arm(arm), Grasp.make(heading, 0, 2, "C")), seeds) is not None:
                reached = True
                break
        if reached:
            break
    if not reached:
        x, y, z = kin.cube.position
        raise KinematicsError(f"{profile.source}: kinematics.cube.position: no arm reaches the cube at "
                              f"({x:g}, {y:g}, {z:g}) from any heading")
    return robot
