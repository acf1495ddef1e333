"""`rubikbot grasps` (grasp arithmetic of a robot profile) and `rubikbot plan` (face turns + motions)."""

from __future__ import annotations

import click

from rubikbot.commands.robot import TABLE_HELP
from rubikbot.console import die
from rubikbot.params import planner_choice, seconds_type

ROBOT_HELP = "Robot profile YAML (default: the bundled PR2 profile)."


def checked_profile(robot: str | None):
    """The robot profile, every section checked: its error model and pre-touch sections too, so that
    `grasps` or `plan` on a new profile finds a bad key there now rather than a later `simulate`."""
    from rubikbot.motion.profile import ProfileError, load_profile
    from rubikbot.sensing import SensingConfigError, error_model_of, pretouch_of

    try:
        profile = load_profile(robot)
        error_model_of(profile)
        pretouch_of(profile)
    except (ProfileError, SensingConfigError) as exc:
        die(str(exc))
    return profile


def _model(robot: str | None, table: str | None = "rules"):
    """The robot model with its transition table compiled: a profile the compiler refuses (a start
    that cannot hold the cube) is bad input too. `table`: rules, validated, or None for the
    profile's default (validated when it has a kinematics section)."""
    from rubikbot.commands.robot import table_kind, validated_model
    from rubikbot.motion.model import RobotModel
    from rubikbot.motion.profile import ProfileError

    profile = checked_profile(robot)
    if table_kind(profile, table) == "validated":
        return validated_model(profile)
    model = RobotModel(profile)
    try:
        model.table
    except ProfileError as exc:
        die(str(exc))
    return model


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

    profile = checked_profile(robot)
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


@click.command()
@click.argument("cube")
@click.option("--planner", "planner_name", default=None, type=planner_choice(),
              help="Motion planner: fsm (the paper's system; default), sequential-optimal or joint.")
@click.option("--robot", metavar="FILE", default=None, help=ROBOT_HELP)
@click.option("--turns", "turns_text", metavar="MOVES", default=None,
              help="Use these face turns as the task plan instead of calling the solver.")
@click.option("--pretouch/--no-pretouch", default=True, show_default=True,
              help="Insert a pre-touch scan before every approach.")
@click.option("--max-length", default=20, show_default=True, type=click.IntRange(0, 30),
              help="Longest task plan the solver may return.")
@click.option("--timeout", default=10.0, show_default=True, type=seconds_type(),
              help="Seconds the solver may search (honoured to about 0.1 s).")
@click.option("--joint", "joint", is_flag=True, help="Same as --planner joint.")
@click.option("--time-budget", default=2.0, show_default=True, type=seconds_type(),
              metavar="S", help="Seconds the joint planner may spend; it always completes one plan, "
                                "so it takes at least about 1.5 s whatever the budget.")
@click.option("--processes", default=None, type=click.IntRange(1, 2), metavar="N",
              help="Processes that search the joint planner's candidates: 1 or 2 (default: 2 where "
                   "this process may use a second core, else 1).")
@click.option("--compare", is_flag=True,
              help="Plan with fsm, sequential-optimal and joint and print them side by side.")
@click.option("--json", "as_json", is_flag=True, help="Print the plan document as JSON.")
@click.option("--table", "table", type=click.Choice(["rules", "validated"]), default=None, help=TABLE_HELP)
@click.option("--output", "-o", metavar="FILE", default=None,
              help="Also save the plan document (YAML for .yaml/.yml, JSON otherwise).")
@click.option("--html", "html_file", metavar="FILE", default=None,
              help="Also write a web page that replays the plan in 3D (see `rubikbot view`).")
def plan(cube: str, planner_name: str | None, robot: str | None, turns_text: str | None, pretouch: bool,
         max_length: int, timeout: float, joint: bool, time_budget: float, processes: int | None,
         compare: bool, as_json: bool, table: str | None, output: str | None, html_file: str | None) -> None:
    """Plan the face turns and the gripper motions that solve CUBE.

    CUBE is a scramble ("R U R' U'") or 54 facelets in URFDLB order. The task plan comes from the
    two-phase solver (or --turns); the motion planner turns it into gripper actions, which are
    checked against the robot's compiled transition table before they are shown.
    """
    from rubikbot.console import EXIT_FAILED, print_json, progress, stdout_console
    from rubikbot.cube import Cube, InvalidCubeError, InvalidMoveError, looks_like_moves
    from rubikbot.files import output_problem
    from rubikbot.motion import planners
    from rubikbot.motion.validate import ValidationError, validate

    # options first: a conflict or an unwritable --output must not cost the planning time
    if compare and (planner_name is not None or joint):
        die("--compare plans with fsm, sequential-optimal and joint; drop "
            + ("--joint" if joint else f"--planner {planner_name}"))
    if output is not None:
        if compare:
            die("--output saves one plan and --compare makes three: save one with --planner NAME "
                "--output FILE, or keep the comparison with --compare --json")
        problem = output_problem(output)
        if problem:
            die(f"--output: {problem}")
    if html_file is not None:
        if compare:
            die("--html replays one plan and --compare makes three: use --planner NAME --html FILE")
        problem = output_problem(html_file)
        if problem:
            die(f"--html: {problem}")
    if not cube.strip():
        die("an empty CUBE: give a scramble or 54 facelets")
    try:
        start = Cube.parse(cube)
    except (InvalidCubeError, InvalidMoveError) as exc:
        die(f"bad cube {cube!r}: {exc}")
    scramble = cube.strip() if looks_like_moves(cube) else None
    if joint:
        if planner_name not in (None, "joint"):
            die(f"--joint contradicts --planner {planner_name}")
        planner_name = "joint"
    planner_name = planner_name or "fsm"
    if compare:
        _compare(start, scramble, robot, turns_text, pretouch, max_length, timeout,
                 {"time_budget": time_budget, "processes": processes}, as_json, table)
        return
    try:
        planner_fn = planners.get(planner_name)
    except planners.UnknownPlannerError as exc:
        die(str(exc))
    extra = _planner_options(planner_name, {"time_budget": time_budget, "processes": processes})
    model = _model(robot, table)
    turns = _task_turns(start, turns_text, max_length, timeout)
    try:
        with progress(f"planning {planner_name}", None):
            result = planner_fn(model, start, turns, pretouch=pretouch, scramble=scramble, **extra)
        validate(result, model, start)
        result = _with_trajectories(result, model)
    except (planners.PlannerError, ValidationError) as exc:
        die(f"planner {planner_name}: {exc}", EXIT_FAILED)
    if output is not None:
        try:
            result.save(output)
        except OSError as exc:
            die(f"cannot write {output}: {exc.strerror or exc}")
    if html_file is not None:
        from rubikbot.view import write_plan_page

        try:
            write_plan_page(result, model.profile, html_file, start)
        except OSError as exc:
            die(f"cannot write {html_file}: {exc.strerror or exc}")
    if as_json:
        doc = result.to_dict()
        if result.stats:
            doc["planner_stats"] = dict(result.stats)
        print_json(doc)
        return
    _print_plan(stdout_console(), result)


def _with_trajectories(result, model):
    """A plan on the validated table carries every arm action's trajectory and the cube pose."""
    if model.table_kind != "validated":
        return result
    from rubikbot.kinematics.table import attach_trajectories

    return attach_trajectories(result, model.table)


def _planner_options(name: str, given: dict) -> dict:
    """The planner options from `given` that planner `name` declares (`planners.options`); one given
    explicitly on the command line that it does not take is an error."""
    from rubikbot.motion import planners

    ctx = click.get_current_context()
    takes = planners.options(name)
    for key in given:
        if key not in takes and ctx.get_parameter_source(key) == click.core.ParameterSource.COMMANDLINE:
            die(f"--{key.replace('_', '-')} does not apply to planner {name}")
    return {k: v for k, v in given.items() if k in takes}


def _task_turns(start, turns_text: str | None, max_length: int, timeout: float):
    """The task plan: `--turns` if given (checked to solve the cube), else the solver's."""
    from rubikbot.console import EXIT_FAILED
    from rubikbot.cube import InvalidMoveError, parse_moves

    if turns_text is not None:
        try:
            turns = parse_moves(turns_text)
        except InvalidMoveError as exc:
            die(f"bad --turns: {exc}")
        if not start.apply(turns).is_solved():
            die("the --turns do not solve the cube")
        return turns
    from rubikbot.console import progress
    from rubikbot.solver import IMPROVE_NODES, NoSolutionError, solve

    try:
        with progress("solving", None):
            return solve(start, max_length=max_length, timeout=timeout, improve_nodes=IMPROVE_NODES).moves
    except NoSolutionError as exc:
        die(str(exc), EXIT_FAILED)


def _compare(start, scramble, robot, turns_text, pretouch, max_length, timeout, options: dict, as_json,
             table=None) -> None:
    """fsm, sequential-optimal and joint on the same cube, side by side (all validated); each planner
    gets the `options` it declares."""
    import time

    from rubikbot.console import EXIT_FAILED, print_json, progress, stdout_console
    from rubikbot.motion import planners
    from rubikbot.motion.validate import ValidationError, validate

    model = _model(robot, table)
    turns = _task_turns(start, turns_text, max_length, timeout)
    rows = []
    for name in ("fsm", "sequential-optimal", "joint"):
        fn = planners.get(name)
        opts = {k: v for k, v in options.items() if k in planners.options(name)}
        t0 = time.perf_counter()
        try:
            with progress(f"planning {name}", None):
                result = fn(model, start, turns, pretouch=pretouch, scramble=scramble, **opts)
            seconds = time.perf_counter() - t0
            validate(result, model, start)
        except (planners.PlannerError, ValidationError) as exc:
            die(f"planner {name}: {exc}", EXIT_FAILED)
        s = result.summary
        rows.append({"planner": name, "turns": s.turns, "motions": s.motions,
                     "primitive_moves": s.primitive_moves, "estimated_time_s": round(s.estimated_time_s, 3),
                     "planning_time_s": round(seconds, 3), "face_turns": list(result.turns)})
    if as_json:
        print_json({"robot": model.profile.name, "scramble": scramble, "facelets": start.facelets,
                    "planners": rows})
        return
    from rich.table import Table

    table = Table(title=f"Planners compared (robot {model.profile.name})")
    for col in ("planner", "turns", "motions", "primitive moves", "estimated time", "planning time"):
        table.add_column(col, justify="left" if col == "planner" else "right", no_wrap=col == "planner")
    for r in rows:
        table.add_row(r["planner"], str(r["turns"]), str(r["motions"]), str(r["primitive_moves"]),
                      f"{r['estimated_time_s']:.1f} s", f"{r['planning_time_s']:.2f} s")
    stdout_console().print(table)


def _print_plan(console, result) -> None:
    from rich.table import Table

    s = result.summary
    n = len(result.turns)
    console.print(f"[bold]Task plan[/bold] ({n} face turn{'' if n == 1 else 's'}): "
                  f"{' '.join(result.turns) or '(none)'}")
    table = Table(title=f"Motion plan: planner {result.planner}, robot {result.robot}")
    table.add_column("step", justify="right")
    table.add_column("gripper")
    table.add_column("action")
    table.add_column("grasp")
    table.add_column("seconds", justify="right")
    for i, a in enumerate(result.actions, start=1):
        what = a.kind
        if a.kind == "turn":
            what = f"turn {a.move} ({a.angle:+d}°)"
        elif a.kind == "reorient":
            what = f"reorient {a.angle:+d}° → {a.orientation}"
        elif a.kind == "transit" and a.grasp is None:
            what = "transit home"
        table.add_row(str(i), a.gripper, what, a.grasp or "", f"{a.duration_s:.2f}")
    console.print(table)
    totals = Table(title="Totals", show_header=False)
    totals.add_column("quantity")
    totals.add_column("value", justify="right")
    totals.add_row("face turns", str(s.turns))
    totals.add_row("motions (turns, handoffs, regrasps, reorientations)", str(s.motions))
    totals.add_row("primitive arm moves", str(s.primitive_moves))
    totals.add_row("estimated time", f"{s.estimated_time_s:.1f} s ({s.estimated_time_s / 60:.1f} min)")
    for kind, seconds in sorted(s.by_kind.items(), key=lambda kv: -kv[1]):
        totals.add_row(f"  {kind}", f"{seconds:.1f} s")
    console.print(totals)
