"""`rubikbot grasps` (grasp arithmetic of a robot profile) and `rubikbot plan` (face turns + motions)."""

from __future__ import annotations

import click

from rubikbot.console import die

ROBOT_HELP = "Robot profile YAML (default: the bundled PR2 profile)."


def _profile(robot: str | None):
    from rubikbot.motion.profile import ProfileError, load_profile

    try:
        return load_profile(robot)
    except ProfileError as exc:
        die(str(exc))


@click.command()
@click.option("--robot", metavar="FILE", default=None, help=ROBOT_HELP)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
def grasps(robot: str | None, as_json: bool) -> None:
    """Count single- and two-hand grasps, and what survives each constraint of the robot profile.

    Follows the arithmetic of the paper's section II: 6 headings x 2 rolls x 10 grasp points = 120
    single-hand grasps; 100 for the second hand; at most 12,000 ordered two-hand grasps, then the
    reach, pad-overlap and palm constraints, and the hold-and-turn pairs per face.
    """
    from rubikbot.console import print_json, stdout_console
    from rubikbot.motion.rules import grasp_counts

    profile = _profile(robot)
    counts = grasp_counts(profile)
    if as_json:
        print_json(counts)
        return
    from rich.table import Table

    table = Table(title=f"Grasps of robot {profile.name}", show_header=True)
    table.add_column("quantity")
    table.add_column("count", justify="right")
    rows = [
        ("single-hand grasps (6 headings x 2 rolls x 10 points)", counts["single_hand"]),
        ("second-hand grasps per first (another heading)", counts["second_hand"]),
        ("ordered two-hand grasps before constraints", counts["two_hand"]),
        ("single-hand grasps the left arm reaches", counts["reach"]["left"]),
        ("single-hand grasps the right arm reaches", counts["reach"]["right"]),
        ("two-hand grasps after reach (left, right)", counts["reach"]["two_hand"]),
        ("... after pad footprints may not overlap", counts["after_pad_overlap"]),
        ("... after no palm against the other's pads (feasible)", counts["two_hand_feasible"]),
        ("grasps that may hold the cube alone", counts["sole_hold"]),
        ("holder grasps for one face turn", counts["holder_grasps_per_face"]),
    ]
    for name, value in rows:
        table.add_row(name, f"{value:,}")
    per_face = Table(title="Feasible hold-and-turn pairs per face (start orientation)")
    per_face.add_column("face")
    per_face.add_column("left holds", justify="right")
    per_face.add_column("right holds", justify="right")
    per_face.add_column("total", justify="right")
    for face, v in counts["hold_and_turn"].items():
        per_face.add_row(face, str(v["left_holds"]), str(v["right_holds"]), str(v["total"]))
    per_face.add_row("all", "", "", str(counts["hold_and_turn_total"]))
    console = stdout_console()
    console.print(table)
    console.print(per_face)
