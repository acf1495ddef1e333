"""`rubikbot simulate`: execute a plan many times on a backend and report timing statistics."""

from __future__ import annotations

import click

from rubikbot.console import die
from rubikbot.params import backend_choice, planner_choice, seconds_type


@click.command()
@click.argument("cube", required=False)
@click.option("--backend", "backend_name", default="dryrun", show_default=True, type=backend_choice(),
              help="Backend that executes the plan.")
@click.option("--planner", "planner_name", default=None, type=planner_choice(),
              help="Motion planner (default fsm).")
@click.option("--robot", metavar="FILE", default=None, help="Robot profile YAML (default: the PR2).")
@click.option("--trials", type=int, default=None, help="Executions of the plan, at most 100,000  [default: 100 on the dry run, 1 on a "
                   "physical backend].")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of every random draw (trial i uses a seed spawned from (seed, i)).")
@click.option("--no-pretouch", is_flag=True, help="Plan without pre-touch scans (fails after ~8 turns).")
@click.option("--no-errors", is_flag=True, help="Execute without the error model (nominal timing only).")
@click.option("--workers", type=int, default=1, show_default=True,
              help="Processes to spread trials over, at most one per CPU (same results as 1).")
@click.option("--cluster", metavar="ADDRESS|local", default=None,
              help="Run the trials on the dask scheduler at ADDRESS (tcp://host:8786), or on a local "
                   "cluster (`local`: --workers processes, default one per CPU); same results as "
                   "--workers 1. Needs pip install 'rubikbot[cluster]'.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
@click.option("--plot", metavar="FILE.png", default=None,
              help="Save a Gantt chart of trial 0 and a histogram of turns before failure (of execution "
                   "times when no trial fails): PNG, or the format of the suffix (.svg, .pdf, ...); "
                   "needs matplotlib.")
@click.option("--plan", "plan_file", metavar="FILE", default=None,
              help="Execute a saved plan (JSON or YAML from `rubikbot plan --output`) instead of planning.")
@click.option("--protocol", metavar="M-N", default=None,
              help="Rubiks-M-N benchmark (Yang et al.): M trials (at most 100,000) of one fixed sequence of "
                   "N random turns (at most 10,000).")
@click.option("--table", "table", type=click.Choice(["rules", "validated"]), default=None,
              help="Transition table: 'rules' (the default) or 'validated' (needs a kinematics section; "
                   "docs/kinematics.md).")
@click.option("--time-budget", default=None, type=seconds_type(), metavar="S",
              help="Seconds the planner may search (planners that take a budget: joint; default 2). Off a "
                   "terminal, planning a long sequence reports its progress on stderr every 10 %.")
@click.option("--gui", is_flag=True, help="pybullet: show the simulation in a window (needs a display).")
@click.option("--record", "record_dir", metavar="DIR", default=None,
              help="pybullet: save a PNG frame per action and a contact sheet in DIR "
                   "(DIR/trial_NNNN/ for several trials); DIR must not hold frames of an earlier run.")
@click.option("--video", "video_file", metavar="FILE", default=None,
              help="pybullet: write the run as a video, FILE.mp4 or FILE.gif (one frame per second of "
                   "robot time, 10 frames per second; every trial in turn); needs rubikbot[video].")
def simulate(cube: str | None, backend_name: str, planner_name: str | None, robot: str | None,
             trials: int | None, seed: int, no_pretouch: bool, no_errors: bool, workers: int,
             cluster: str | None, as_json: bool, plot: str | None, plan_file: str | None,
             protocol: str | None, table: str | None, time_budget: float | None, gui: bool,
             record_dir: str | None, video_file: str | None) -> None:
    """Execute CUBE's plan (scramble or facelets) many times and report success and timing.

    Each trial samples the robot profile's error model (arm actuation error, slip of the cube in the
    holder, sensor noise) from its own seed; a trial stops at its first catastrophic failure (missed
    layer, jammed turn, dropped cube). Pre-touch scans before each approach are on by default.

    With --backend pybullet and a CUBE, the robot does not know the cube: the scramble is applied to
    the simulated cube only, the robot reads it with its head camera (the tour's time is costed), and
    solves and plans (--planner) from the facelets it read.

    \b
    Examples:
      rubikbot simulate "R U R' U'" --trials 200
      rubikbot simulate --protocol 500-200 --no-pretouch --workers 2 --json
      rubikbot simulate --plan plan.json --plot run.png
      rubikbot simulate "R U F" --backend pybullet --trials 1 --record frames/
      rubikbot simulate "R U F" --backend pybullet --video run.mp4
    """
    import numpy as np

    from rubikbot import backends, montecarlo, stats
    from rubikbot.console import print_json, progress
    from rubikbot.cube import (Cube, InvalidCubeError, InvalidMoveError, format_moves, invert_moves,
                               looks_like_moves)
    from rubikbot.motion import planners
    from rubikbot.commands.robot import table_of_plan
    from rubikbot.motion.plan import Plan, PlanFormatError
    from rubikbot.motion.validate import ValidationError, validate

    # -- options -------------------------------------------------------------------------------------
    if workers < 1:
        die(f"--workers must be at least 1, got {workers}")
    import os

    cpus = os.cpu_count() or 1
    if cluster is not None:
        from rubikbot.cluster import cluster_option
        from rubikbot.extras import MissingExtra

        try:
            cluster = cluster_option(cluster, workers)
        except (ValueError, MissingExtra) as exc:
            die(str(exc))
    elif workers > cpus:  # each worker is a Python process with its own tables: more only cost memory
        from rubikbot.console import warn

        warn(f"--workers {workers} is more than the {cpus} CPUs; using {cpus}")
        workers = cpus
    if seed < 0:
        die(f"--seed must be a non-negative integer, got {seed}")
    if trials is not None and trials < 1:
        die(f"--trials must be at least 1, got {trials}")
    if trials is not None and trials > stats.MAX_TRIALS:
        die(f"--trials must be at most {stats.MAX_TRIALS:,}, got {trials:,}")
    try:
        backend_cls = backends.get(backend_name)
    except backends.UnknownBackendError as exc:
        die(str(exc))
    physical = bool(getattr(backend_cls, "physical", False))
    for flag, given in (("--gui", gui), ("--record", record_dir), ("--video", video_file)):
        if given and not physical:
            die(f"{flag} needs a simulator backend (--backend pybullet); the {backend_name} backend has "
                "nothing to show")
    if gui:
        from rubikbot.backends.pybullet.world import display_problem

        problem = display_problem()
        if problem:
            die(problem)
        if workers > 1 or cluster:
            die(f"--gui shows one window: use --workers 1 without --cluster (got --workers {workers}"
                + (f", --cluster {cluster})" if cluster else ")"))
    if video_file is not None:
        from rubikbot.backends.pybullet.video import VideoPathError, check_video_path
        from rubikbot.extras import MissingExtra

        _check_output("--video", check_video_path, video_file, MissingExtra, VideoPathError)
        if workers > 1 or cluster:
            die(f"--video writes one file from one process: use --workers 1 without --cluster (got "
                f"--workers {workers}" + (f", --cluster {cluster})" if cluster else ")"))
    if record_dir is not None:
        from pathlib import Path

        if not record_dir.strip():
            die("--record: empty directory name")
        if Path(record_dir).exists() and not Path(record_dir).is_dir():
            die(f"--record: {record_dir} is not a directory")
        old = _earlier_frames(Path(record_dir))
        if old:  # new frames beside old ones would make a run nobody can tell apart
            die(f"--record: {record_dir} already holds frames of an earlier run ({old}); give an empty or "
                "new directory, or remove them")
    sources = [name for name, given in (("CUBE", cube), ("--plan", plan_file), ("--protocol", protocol))
               if given]
    if len(sources) != 1:
        die("give exactly one of CUBE, --plan FILE or --protocol M-N"
            + (f" (got {', '.join(sources)})" if sources else ""))
    if plan_file and planner_name:
        die("--planner does not apply to --plan FILE (the plan is already made)")
    if plan_file and time_budget is not None:
        die("--time-budget does not apply to --plan FILE (the plan is already made)")
    planner_name = planner_name or "fsm"
    planner = None
    planner_opts: dict = {}
    if not plan_file:
        try:
            planner = planners.get(planner_name)
        except planners.UnknownPlannerError as exc:
            die(str(exc))
        takes = planners.options(planner_name)
        if time_budget is not None:
            if "time_budget" not in takes:
                die(f"--time-budget does not apply to planner {planner_name}")
            planner_opts["time_budget"] = time_budget
        if "progress" in takes:
            planner_opts["progress"] = _PercentLines(f"planning {planner_name}")
    protocol_mn = None
    if protocol:
        try:
            protocol_mn = stats.parse_protocol(protocol)
        except ValueError as exc:
            die(str(exc))
        if trials is not None and trials != protocol_mn[0]:
            die(f"--trials {trials} contradicts --protocol {protocol} (M = {protocol_mn[0]} trials)")
        trials = protocol_mn[0]
    if trials is None:
        # A physical trial takes tens of seconds of wall time; a dry-run trial milliseconds.
        trials = 1 if physical else 100
    if plot is not None:  # before the trials: a bad file name must not cost the results
        from rubikbot.extras import MissingExtra
        from rubikbot.plots import PlotPathError, image_format

        _check_output("--plot", image_format, plot, MissingExtra, PlotPathError)

    plan = None
    if plan_file:
        try:
            plan = Plan.load(plan_file)
        except PlanFormatError as exc:
            die(str(exc))
        if table is None:
            table = table_of_plan(plan)
    model = _model(robot, table)
    _check_sensing(model, no_errors)

    # -- the plan ------------------------------------------------------------------------------------
    options = {"errors": not no_errors}
    if physical:
        options.update(pretouch=not no_pretouch, gui=gui)
        if video_file is not None:
            options["video"] = video_file
    inspect = None
    if plan is not None:
        if plan.robot != model.profile.name:
            die(f"{plan_file}: the plan is for robot {plan.robot!r}, the profile is {model.profile.name!r}"
                " (use --robot)")
        if no_pretouch:
            plan = Plan(planner=plan.planner, robot=plan.robot, turns=plan.turns,
                        actions=tuple(a for a in plan.actions if a.kind != "pretouch"),
                        scramble=plan.scramble, facelets=plan.facelets)
        try:  # an edited plan must still be a plan of this robot: every step in its table, cube solved
            validate(plan, model)
        except ValidationError as exc:
            die(f"{plan_file}: {exc}")
        start = _cube_of_plan(plan)
    else:
        if protocol_mn:
            turns = montecarlo.random_turns(protocol_mn[1], seed)
            # start where the N turns lead to the solved state, so every backend can check the end
            scramble = format_moves(invert_moves(turns))
            start = Cube.from_scramble(scramble)
        else:
            try:
                start = Cube.parse(cube)
            except (InvalidCubeError, InvalidMoveError) as exc:
                die(f"bad CUBE {cube!r}: {exc}")
            turns, scramble = None, (cube.strip() if looks_like_moves(cube) else None)
            if hasattr(backend_cls, "inspect"):
                # the robot reads the cube itself; it plans in each trial from what it saw
                inspect = {"planner": planner_name, "pretouch": not no_pretouch}
                if time_budget is not None:   # the backend plans inside each trial, with its defaults
                    die(f"--time-budget does not apply with --backend {backend_name} and a CUBE (the robot "
                        "plans from what it reads, with the planner's default budget)")
        if inspect is None:
            # the protocol's N turns are the task: no cube, so that a planner that chooses its own
            # face turns (joint) executes exactly those and not a shorter solution of the scramble
            known = None if protocol_mn else start
            what = f"planning {planner_name}" + (f" ({len(turns)} turns)" if turns else "")
            try:
                with progress(what, None):  # a long protocol sequence takes tens of seconds
                    plan = planner(model, known, turns, pretouch=not no_pretouch, scramble=scramble,
                                   **planner_opts)
            except ValueError as exc:  # PlannerError and friends
                die(f"planner {planner_name}: {exc}", exit_code=1)
            except AssertionError as exc:  # a planner's own consistency check: its bug, said in one line
                die(f"planner {planner_name} failed (internal check): {exc}", exit_code=1)
            if physical and model.table_kind == "validated":
                # the arms follow the table's own joint paths, as in a trial that plans what it read
                from rubikbot.kinematics.table import attach_trajectories

                plan = attach_trajectories(plan, model.table)

    if record_dir is not None:  # made only once the input is known to be good
        try:
            Path(record_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            die(f"--record: cannot create directory {record_dir}: {exc.strerror or exc}")
    spec = montecarlo.TrialSpec.make(backend_name, None if inspect else plan, start.facelets, robot,
                                     options, inspect=inspect, record=record_dir, trials=trials,
                                     table=model.table_kind)
    unavailable: tuple = ()
    cluster_errors: tuple = ()
    if cluster is not None:
        from rubikbot.cluster import ClusterError

        cluster_errors = (ClusterError,)
    if physical:
        from rubikbot.backends.pybullet.world import BackendUnavailable

        unavailable = (BackendUnavailable,)
    try:
        with progress(f"{backend_name}: {trials} trials", trials) as adv:
            reports = montecarlo.run_trials(spec, trials, seed, workers, adv, cluster=cluster)
    except cluster_errors as exc:
        die(str(exc))
    except unavailable as exc:
        die(f"backend {backend_name}: {exc}")
    except ValueError as exc:
        die(f"backend {backend_name}: {exc}", exit_code=1)

    summary = stats.summarize(reports)
    if inspect:
        first = reports[0].extras.get("plan")
        plan_doc = dict(first) if first else {"turns": 0, "motions": 0, "primitive_moves": 0,
                                               "estimated_time_s": None}
        plan_doc.pop("moves", None)
        head = {"planner": planner_name, "robot": model.profile.name, "pretouch": not no_pretouch}
    else:
        plan_doc = {"scramble": plan.scramble, "turns": len(plan.turns), "motions": plan.summary.motions,
                    "primitive_moves": plan.summary.primitive_moves,
                    "estimated_time_s": plan.summary.estimated_time_s}
        head = {"planner": plan.planner, "robot": plan.robot,
                "pretouch": any(a.kind == "pretouch" for a in plan.actions)}
    doc = {"backend": backend_name, **head, "errors": not no_errors, "seed": seed, **summary,
           "plan": plan_doc}
    if physical:
        doc.update(_physical_figures(reports, None if inspect else plan))
    if protocol_mn:
        doc["protocol"] = stats.protocol(reports, *protocol_mn)

    # the results first: a plot that cannot be written after all (disk full) must not cost them
    if as_json:
        print_json(doc)
    else:
        _render(doc, np)

    if plot is not None:
        from rubikbot.plots import save_figure

        failed = [r.turns_completed for r in reports if not r.success]
        if inspect:  # the plan of trial 0 (made from what its camera read)
            plan = planners.get(planner_name)(model, Cube.from_facelets(
                reports[0].extras.get("inspected_facelets") or start.facelets), None,
                pretouch=not no_pretouch)
        try:
            save_figure(plot, plan.actions, reports[0], failed, title=f"{plan.planner} on {backend_name}",
                        trial_times=[r.total_time_s for r in reports])
        except OSError as exc:
            die(f"cannot write {plot}: {exc.strerror or exc}")


class _PercentLines:
    """A planner's `progress(done, total)` off a terminal: one line on stderr per 10 % of a long
    sequence (on a terminal the pulsing bar of `console.progress` shows the time instead)."""

    MIN_TOTAL = 200      # shorter sequences plan in well under a minute: no lines

    def __init__(self, what: str) -> None:
        self.what = what
        self.shown = 0

    def __call__(self, done: int, total: int) -> None:
        from rubikbot.console import is_interactive

        if total < self.MIN_TOTAL or is_interactive():
            return
        tenth = 10 * (done + 1) // total
        if tenth > self.shown:
            self.shown = tenth
            click.echo(f"{self.what}: {10 * tenth} % ({done + 1}/{total} steps)", err=True)


def _physical_figures(reports, plan) -> dict:
    """The simulator's own figures: what the camera read, the final state read from the cubie poses,
    simulated and wall time, and the dry-run estimate of the executed plan (means over trials; the
    facelet strings are one string when every trial agrees, else one per trial)."""
    def one_or_all(key):
        values = [r.extras.get(key) for r in reports]
        return values[0] if all(v == values[0] for v in values) else values

    def mean(values):
        values = [v for v in values if v is not None]
        return round(sum(values) / len(values), 3) if values else None

    estimates = [r.extras.get("estimated_time_s", plan.summary.estimated_time_s if plan else None)
                 for r in reports]
    sims = [r.extras.get("simulated_time_s") for r in reports]
    doc = {"inspected_facelets": one_or_all("inspected_facelets"),
           "final_facelets": one_or_all("final_facelets"),
           "simulated_time_s": mean(sims),
           "wall_time_s": mean([r.extras.get("wall_time_s") for r in reports]),
           "estimated_time_s": mean(estimates),
           "inspection_time_s": mean([r.extras.get("inspection_time_s") for r in reports])}
    agree = [abs(s - e) / e for s, e, r in zip(sims, estimates, reports)
             if s is not None and e and r.success]
    doc["simulated_vs_estimate_max"] = round(max(agree), 4) if agree else None
    sheets = [r.extras["contact_sheet"] for r in reports if r.extras.get("contact_sheet")]
    if sheets:
        doc["contact_sheets"] = sheets
    doc["robot_model"] = one_or_all("robot_model")
    tracking = [r.extras["arm_tracking_error_mm"] for r in reports if r.extras.get("arm_tracking_error_mm")]
    if tracking:
        doc["arm_tracking_error_mm"] = {"max": max(t["max"] for t in tracking),
                                        "mean": mean([t["mean"] for t in tracking])}
    for key in ("holding_compliance_mm", "slip_in_pads", "contact_error_mm"):
        if reports and reports[-1].extras.get(key) is not None:
            doc[key] = reports[-1].extras[key]  # the last trial's: each report carries its own
    videos = [r.extras["video"] for r in reports if r.extras.get("video")]
    if videos:
        doc["video"] = {"path": videos[-1]["path"], "frames": videos[-1]["frames"]}
    return doc


def _check_output(flag: str, check, value: str, unavailable: type, bad_path: type) -> None:
    """An output file option checked before any work: the library missing (its message names the
    extra) or a path that cannot be written is a one-line error."""
    try:
        check(value)
    except unavailable as exc:
        die(str(exc))
    except bad_path as exc:
        die(f"{flag}: {exc}")


def _earlier_frames(folder) -> str | None:
    """What of an earlier `--record` run is in `folder` (None when nothing is)."""
    if not folder.is_dir():
        return None
    found = sorted(p.name for p in folder.iterdir()
                   if (p.name.startswith("frame_") and p.suffix == ".png") or p.name == "contact_sheet.png"
                   or (p.name.startswith("trial_") and p.is_dir()))
    if not found:
        return None
    return ", ".join(found[:3]) + (f" and {len(found) - 3} more" if len(found) > 3 else "")


def _cube_of_plan(plan):
    from rubikbot.backends.base import cube_of_plan

    return cube_of_plan(plan)


def _model(robot: str | None, table: str | None = None):
    from rubikbot.commands.robot import table_kind, validated_model
    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import ProfileError, load_profile

    try:
        if table_kind(load_profile(robot), table) == "validated":
            return validated_model(load_profile(robot))
        model = load_model(robot)
        model.table  # compiled now: a profile the compiler refuses is bad input, not a planner failure
    except ProfileError as exc:
        die(str(exc))
    return model


def _check_sensing(model, no_errors: bool) -> None:
    """Validate the profile's error_model and pretouch sections up front (one clear line if bad)."""
    if no_errors:
        return
    from rubikbot.sensing import SensingConfigError, error_model_of, pretouch_of

    try:
        error_model_of(model.profile)
        pretouch_of(model.profile)
    except SensingConfigError as exc:
        die(str(exc))


def _fmt(v, unit: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:,.2f}{unit}"
    return f"{v}{unit}"


def _facelets(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    return f"{len(set(value))} different readings over the trials"


def _render(doc: dict, np) -> None:
    from rich.table import Table

    from rubikbot.console import stdout_console

    console = stdout_console()
    n, turns = doc["trials"], doc["plan"]["turns"]
    head = (f"{n} trial{'' if n == 1 else 's'} of {turns} turn{'' if turns == 1 else 's'} on {doc['backend']} "
            f"(planner {doc['planner']}, robot {doc['robot']}, pre-touch {'on' if doc['pretouch'] else 'off'}, "
            f"seed {doc['seed']})")
    t = Table(title=head, show_header=True)
    t.add_column("statistic")
    t.add_column("value", justify="right")
    tbf = doc["turns_before_failure"]
    rows = [
        ("success rate", f"{doc['success_rate'] * 100:.1f} % ({doc['successes']}/{doc['trials']})"),
        ("turns completed: mean / median / min", " / ".join(_fmt(doc["turns_completed"][k])
                                                          for k in ("mean", "median", "min"))),
        ("turns before failure: mean / median / min / max",
         " / ".join(_fmt(tbf[k]) for k in ("mean", "median", "min", "max"))
         + f"  ({tbf['failures']} failed, {tbf['censored']} completed)"),
        ("total time: mean / median / p90", " / ".join(_fmt(doc["time_s"][k], " s")
                                                     for k in ("mean", "median", "p90"))),
        ("per turn: time", _fmt(doc["per_turn"]["time_s"], " s")),
        ("per turn: motions / primitive moves",
         f"{_fmt(doc['per_turn']['motions'])} / {_fmt(doc['per_turn']['primitive_moves'])}"),
        ("sensing per trial (share)", f"{_fmt(doc['sensing_s']['mean'], ' s')} "
                                      f"({doc['sensing_s']['share'] * 100:.1f} %)"),
        ("plan: motions / primitive moves / estimate",
         f"{doc['plan']['motions']} / {doc['plan']['primitive_moves']} / {_fmt(doc['plan']['estimated_time_s'], ' s')}"),
    ]
    if "simulated_time_s" in doc:
        if doc.get("inspected_facelets"):
            rows.append(("inspected facelets", _facelets(doc["inspected_facelets"])))
        rows.append(("final facelets", _facelets(doc["final_facelets"])))
        rows.append(("inspection (robot time)", _fmt(doc["inspection_time_s"], " s")))
        rows.append(("plan: simulated / dry-run estimate", f"{_fmt(doc['simulated_time_s'], ' s')} / "
                                                         f"{_fmt(doc['estimated_time_s'], ' s')}"))
        rows.append(("wall time per trial", _fmt(doc["wall_time_s"], " s")))
        rows.append(("robot model", _facelets(doc.get("robot_model"))))
        if doc.get("arm_tracking_error_mm"):
            tracking = doc["arm_tracking_error_mm"]
            rows.append(("arm tracking error: max / mean",
                         f"{_fmt(tracking['max'], ' mm')} / {_fmt(tracking['mean'], ' mm')}"))
        if doc.get("video"):
            rows.append(("video", f"{doc['video']['path']} ({doc['video']['frames']} frames)"))
        for sheet in doc.get("contact_sheets", [])[:3]:
            rows.append(("contact sheet", sheet))
    if "protocol" in doc:
        p = doc["protocol"]
        rows.append((f"{p['name']}: accuracy / all {p['n']} turns",
                     f"{p['accuracy'] * 100:.1f} % / {p['completed_all'] * 100:.1f} %"))
        rows.append((f"{p['name']}: speed", f"{_fmt(p['seconds_per_turn'], ' s/turn')} "
                                            f"({_fmt(p['turns_per_minute'])} turns/min)"))
    for name, value in rows:
        t.add_row(name, value)
    console.print(t)

    kinds = Table(title="Mean time per trial by action kind", show_header=True)
    kinds.add_column("kind")
    kinds.add_column("seconds", justify="right")
    kinds.add_column("share", justify="right")
    total = sum(doc["by_kind"].values()) or 1.0
    for kind, secs in sorted(doc["by_kind"].items(), key=lambda kv: -kv[1]):
        kinds.add_row(kind, f"{secs:,.1f}", f"{secs / total * 100:.1f} %")
    console.print(kinds)
    if doc["failure_causes"]:
        causes = Table(title="Failure causes", show_header=True)
        causes.add_column("cause")
        causes.add_column("trials", justify="right")
        for cause, count in doc["failure_causes"].items():
            causes.add_row(cause, str(count))
        console.print(causes)
        hist = Table(title="Turns completed before failure", show_header=True)
        hist.add_column("turns")
        hist.add_column("trials", justify="right")
        for b in tbf["histogram"]:
            label = str(b["from"]) if b["from"] == b["to"] else f"{b['from']}-{b['to']}"
            bar = "#" * max(1, round(40 * b["count"] / max(1, tbf["failures"]))) if b["count"] else ""
            hist.add_row(label, f"{b['count']}  {bar}")
        console.print(hist)
