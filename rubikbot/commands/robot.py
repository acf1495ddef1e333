"""`rubikbot robot`: the robot's kinematic model; and the shared CLI path to a validated table
(`plan`, `simulate` and `tables validate` use it)."""

from __future__ import annotations

from typing import Any

import click

from rubikbot.console import EXIT_FAILED, die

TABLE_HELP = ("Transition table: 'validated' (checked by IK, collisions and the arm motion planner; the "
              "default for a profile with a kinematics section, shipped for the bundled PR2 and Panda pair) "
              "or 'rules' (compiled from the profile's rules; the default otherwise).")


def table_of_plan(plan) -> str:
    """The table a saved plan was made on: only the validated table gives arm actions trajectories."""
    return "validated" if any(a.trajectory is not None for a in plan.actions) else "rules"


def table_kind(profile, choice: str | None) -> str:
    """The table to use: the user's choice, else the validated one for a profile with a kinematics
    section and the rules table for one without."""
    if choice is None:
        return "rules" if profile.kinematics is None else "validated"
    if choice == "validated" and profile.kinematics is None:
        die(f"{profile.source}: --table validated needs a kinematics section in the robot profile")
    return choice


def validated_model(profile, workers: int = 1, force: bool = False):
    """A RobotModel on the validated table: quick checks first, then the cache or a validation with
    progress bars. Bad input exits 2, a face no plan can turn exits 1."""
    from rubikbot.console import progress
    from rubikbot.extras import MissingExtra
    from rubikbot.kinematics.robot import KinematicsError
    from rubikbot.kinematics.table import load_cached, validated_table
    from rubikbot.kinematics.validate import FaceUnreachable, ValidationError
    from rubikbot.motion.model import RobotModel

    try:
        cached = None if force else load_cached(profile)
        if cached is None:
            from rubikbot.kinematics.checks import preflight
            from rubikbot.kinematics.planning import ompl_modules
            from rubikbot.sensing import SensingConfigError, pretouch_of

            from rubikbot.motion.compiler import compile_table
            from rubikbot.motion.profile import ProfileError

            try:
                pretouch_of(profile)       # the validator samples the pre-touch scan's poses
                compile_table(profile)     # its candidates: a start that cannot hold is bad input
            except (SensingConfigError, ProfileError) as exc:
                die(str(exc))
            ompl_modules()
            preflight(profile)
        table = validated_table(profile, workers=workers, progress=progress, force=force)
    except (KinematicsError, ValidationError, MissingExtra) as exc:
        die(str(exc))
    except FaceUnreachable as exc:
        die(str(exc), EXIT_FAILED)
    model = RobotModel.with_table(profile, "validated", table)
    return model


@click.command()
@click.option("--robot", metavar="FILE", default=None, help="Robot profile YAML (default: the PR2).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
def robot(robot: str | None, as_json: bool) -> None:
    """Show the robot's kinematic model: URDF, arms (joints with limits, tool link, home), the cube's
    pose, and the validated table's counts once `rubikbot tables validate` has built it."""
    from rubikbot.commands.plan import checked_profile
    from rubikbot.console import print_json, stdout_console
    from rubikbot.kinematics.robot import KinematicsError

    profile = checked_profile(robot)
    if profile.kinematics is None:
        die(f"{profile.source}: the profile has no kinematics section (see docs/kinematics.md)")
    try:
        doc = describe(profile)
    except KinematicsError as exc:
        die(str(exc))
    if as_json:
        print_json(doc)
        return
    console = stdout_console()
    from rich.table import Table

    console.print(f"robot [bold]{doc['name']}[/bold]  urdf {', '.join(doc['urdf'])}")
    pos = ", ".join(f"{v:.3f}" for v in doc["cube_pose"]["position"])
    console.print(f"cube at ({pos}) m in the base frame, edge {doc['cube_edge_m'] * 1000:.0f} mm; speed scale "
                  f"{doc['speed_scale']:g} of the URDF velocity limits")
    for arm in doc["arms"]:
        t = Table(title=f"{arm['name']} arm: tool link {arm['tool_link']}")
        for col in ("joint", "lower", "upper", "velocity", "home"):
            t.add_column(col, justify="left" if col == "joint" else "right")
        for j in arm["joints"]:
            lower = "continuous" if j["continuous"] else f"{j['lower']:.3f}"
            upper = "" if j["continuous"] else f"{j['upper']:.3f}"
            t.add_row(j["name"], lower, upper, f"{j['velocity']:.2f}", f"{j['home']:.3f}")
        console.print(t)
    table = doc["validated_table"]
    if table is None:
        console.print("validated table: not built yet (rubikbot tables validate)")
    else:
        console.print(f"validated table: {table['configs']:,} configurations, {table['edges']:,} transitions, "
                      f"{table['trajectories']:,} trajectories")


def describe(profile) -> dict[str, Any]:
    """The `robot --json` document."""
    from rubikbot.kinematics.robot import load_robot
    from rubikbot.kinematics.table import cube_pose, load_cached

    kin = profile.kinematics
    loaded = load_robot(kin)
    arms = []
    for handle in loaded.arms:
        joints = [{"name": n, "lower": lo, "upper": hi, "continuous": c, "velocity": v, "home": h}
                  for n, lo, hi, c, v, h in zip(handle.joint_names, handle.lower, handle.upper, handle.continuous,
                                                handle.velocity, handle.home)]
        for j in joints:
            if j["continuous"]:
                j["lower"] = j["upper"] = None
        arms.append({"name": handle.name, "tool_link": handle.spec.tool_link, "joints": joints,
                     "home": list(handle.home), "gripper": {"joints": list(handle.spec.gripper.joints),
                                                            "open": handle.gripper_open,
                                                            "closed": handle.gripper_closed}})
    table = load_cached(profile)
    counts = None
    if table is not None:
        counts = dict(table.report["kept"])
    urdfs = [str(p) for p in [kin.urdf, *(a.urdf for a in kin.arms)] if p is not None]
    return {"name": profile.name, "urdf": urdfs, "cube_pose": cube_pose(profile).to_dict(),  # type: ignore[union-attr]
            "cube_edge_m": kin.cube_edge_m, "speed_scale": kin.speed_scale, "arms": arms,
            "validated_table": counts}
