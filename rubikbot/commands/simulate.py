"""`rubikbot simulate`: execute a plan many times on a backend and report timing statistics."""

from __future__ import annotations

import click

from rubikbot.console import die


@click.command()
@click.argument("cube", required=False)
@click.option("--backend", "backend_name", default="dryrun", show_default=True,
              help="Backend that executes the plan (dryrun, pybullet, ...).")
@click.option("--planner", "planner_name", default=None,
              help="Motion planner (fsm, joint, ...; default fsm).")
@click.option("--robot", metavar="FILE", default=None, help="Robot profile YAML (default: the PR2).")
@click.option("--trials", type=int, default=None, help="Executions of the plan  [default: 100].")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of every random draw (trial i uses a seed spawned from (seed, i)).")
@click.option("--no-pretouch", is_flag=True, help="Plan without pre-touch scans (fails after ~8 turns).")
@click.option("--no-errors", is_flag=True, help="Execute without the error model (nominal timing only).")
@click.option("--workers", type=int, default=1, show_default=True,
              help="Processes to spread trials over (same results as 1).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
@click.option("--plot", metavar="FILE.png", default=None,
              help="Save a Gantt chart of trial 0 and a histogram of turns before failure (needs matplotlib).")
@click.option("--plan", "plan_file", metavar="FILE", default=None,
              help="Execute a saved plan (JSON or YAML from `rubikbot plan --output`) instead of planning.")
@click.option("--protocol", metavar="M-N", default=None,
              help="Rubiks-M-N benchmark (Yang et al.): M trials of one fixed sequence of N random turns.")
def simulate(cube: str | None, backend_name: str, planner_name: str | None, robot: str | None,
             trials: int | None, seed: int, no_pretouch: bool, no_errors: bool, workers: int,
             as_json: bool, plot: str | None, plan_file: str | None, protocol: str | None) -> None:
    """Execute CUBE's plan (scramble or facelets) many times and report success and timing.

    Each trial samples the robot profile's error model (arm actuation error, slip of the cube in the
    holder, sensor noise) from its own seed; a trial stops at its first catastrophic failure (missed
    layer, jammed turn, dropped cube). Pre-touch scans before each approach are on by default.

    \b
    Examples:
      rubikbot simulate "R U R' U'" --trials 200
      rubikbot simulate --protocol 500-200 --no-pretouch --workers 2 --json
      rubikbot simulate --plan plan.json --plot run.png
    """
    import numpy as np

    from rubikbot import backends, montecarlo, stats
    from rubikbot.console import print_json, progress
    from rubikbot.cube import Cube, InvalidCubeError, InvalidMoveError, format_moves, invert_moves
    from rubikbot.motion import planners
    from rubikbot.motion.plan import Plan, PlanFormatError

    # -- options -------------------------------------------------------------------------------------
    if workers < 1:
        die(f"--workers must be at least 1, got {workers}")
    if seed < 0:
        die(f"--seed must be a non-negative integer, got {seed}")
    if trials is not None and trials < 1:
        die(f"--trials must be at least 1, got {trials}")
    try:
        backend_cls = backends.get(backend_name)
    except backends.UnknownBackendError as exc:
        die(str(exc))
    sources = [name for name, given in (("CUBE", cube), ("--plan", plan_file), ("--protocol", protocol))
               if given]
    if len(sources) != 1:
        die("give exactly one of CUBE, --plan FILE or --protocol M-N"
            + (f" (got {', '.join(sources)})" if sources else ""))
    if plan_file and planner_name:
        die("--planner does not apply to --plan FILE (the plan is already made)")
    planner_name = planner_name or "fsm"
    planner = None
    if not plan_file:
        try:
            planner = planners.get(planner_name)
        except planners.UnknownPlannerError as exc:
            die(str(exc))
    protocol_mn = None
    if protocol:
        try:
            protocol_mn = stats.parse_protocol(protocol)
        except ValueError as exc:
            die(str(exc))
        if trials is not None and trials != protocol_mn[0]:
            die(f"--trials {trials} contradicts --protocol {protocol} (M = {protocol_mn[0]} trials)")
        trials = protocol_mn[0]
    trials = trials or 100

    model = _model(robot)
    _check_sensing(model, no_errors)

    # -- the plan ------------------------------------------------------------------------------------
    if plan_file:
        try:
            plan = Plan.load(plan_file)
        except PlanFormatError as exc:
            die(str(exc))
        if plan.robot != model.profile.name:
            die(f"{plan_file}: the plan is for robot {plan.robot!r}, the profile is {model.profile.name!r}"
                " (use --robot)")
        if no_pretouch:
            plan = Plan(planner=plan.planner, robot=plan.robot, turns=plan.turns,
                        actions=tuple(a for a in plan.actions if a.kind != "pretouch"),
                        scramble=plan.scramble, facelets=plan.facelets)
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
            turns, scramble = None, (cube if len(cube.replace(" ", "")) != 54 else None)
        try:
            plan = planner(model, start, turns, pretouch=not no_pretouch, scramble=scramble)
        except ValueError as exc:  # PlannerError and friends
            die(f"planner {planner_name}: {exc}", exit_code=1)

    spec = montecarlo.TrialSpec.make(backend_name, plan, start.facelets, robot, {"errors": not no_errors})
    try:
        with progress(f"{backend_name}: {trials} trials", trials) as adv:
            reports = montecarlo.run_trials(spec, trials, seed, workers, adv)
    except ValueError as exc:
        die(f"backend {backend_name}: {exc}", exit_code=1)

    summary = stats.summarize(reports)
    doc = {"backend": backend_name, "planner": plan.planner, "robot": plan.robot,
           "pretouch": any(a.kind == "pretouch" for a in plan.actions), "errors": not no_errors,
           "seed": seed, **summary,
           "plan": {"turns": len(plan.turns), "motions": plan.summary.motions,
                    "primitive_moves": plan.summary.primitive_moves,
                    "estimated_time_s": plan.summary.estimated_time_s}}
    if protocol_mn:
        doc["protocol"] = stats.protocol(reports, *protocol_mn)

    if plot:
        from rubikbot.plots import PlotUnavailable, save_figure

        failed = [r.turns_completed for r in reports if not r.success]
        try:
            save_figure(plot, plan.actions, reports[0], failed,
                        title=f"{plan.planner} on {backend_name}")
        except PlotUnavailable as exc:
            die(str(exc))
        except OSError as exc:
            die(f"cannot write {plot}: {exc.strerror or exc}")

    if as_json:
        print_json(doc)
    else:
        _render(doc, np)


def _cube_of_plan(plan):
    from rubikbot.backends.base import cube_of_plan

    return cube_of_plan(plan)


def _model(robot: str | None):
    from rubikbot.motion.model import load_model
    from rubikbot.motion.profile import ProfileError

    try:
        return load_model(robot)
    except ProfileError as exc:
        die(str(exc))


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


def _render(doc: dict, np) -> None:
    from rich.table import Table

    from rubikbot.console import stdout_console

    console = stdout_console()
    head = (f"{doc['trials']} trials of {doc['plan']['turns']} turns on {doc['backend']} "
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
         f"{doc['plan']['motions']} / {doc['plan']['primitive_moves']} / {doc['plan']['estimated_time_s']:.1f} s"),
    ]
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
            hist.add_row(label, f"{b['count']}  " + "#" * max(1, round(40 * b["count"] / max(1, tbf["failures"]))))
        console.print(hist)
