"""`rubikbot view`: a plan file as a web page that replays it (see docs/view.md)."""

from __future__ import annotations

from pathlib import Path

import click

from rubikbot.console import die


@click.command()
@click.argument("plan_file", metavar="PLAN")
@click.option("--output", "-o", metavar="FILE", default=None,
              help="The HTML file to write (default: PLAN with the suffix .html).")
@click.option("--robot", metavar="FILE", default=None,
              help="Robot profile YAML the plan was made for (default: the bundled PR2 profile).")
@click.option("--table", "table", type=click.Choice(["rules", "validated"]), default=None,
              help="Transition table to check the plan against: 'rules' or 'validated' (default: "
                   "validated when the plan carries joint trajectories; docs/kinematics.md).")
@click.option("--serve", is_flag=True, help="Serve the page on 127.0.0.1 until Ctrl-C instead of writing a file.")
@click.option("--port", default=0, show_default=True, type=click.IntRange(0, 65535),
              help="Port for --serve (0: any free port).")
@click.option("--json", "as_json", is_flag=True, help="Print what was written as one JSON document.")
def view(plan_file: str, output: str | None, robot: str | None, table: str | None, serve: bool, port: int,
         as_json: bool) -> None:
    """Write one self-contained HTML page that replays PLAN (a plan document from `rubikbot plan -o`).

    The page shows the cube's 26 cubies and both grippers (or the robot's arms, when the plan carries
    joint trajectories) step by step, with play / pause / step / scrub, a speed control, a two-row
    timeline of what each arm does (coloured by kind), the current action and the plan's totals. It
    needs no network and no other file: open it in any browser.
    """
    import time

    from rubikbot.files import output_problem

    if serve and output is not None:
        die("--serve serves the page instead of writing it: drop --output")
    if port and not serve:
        die("--port is for --serve")
    target = Path(output) if output is not None else Path(plan_file).with_suffix(".html")
    if not serve:
        if target.resolve() == Path(plan_file).resolve():
            die(f"--output: {target} is the plan file itself")
        problem = output_problem(target)
        if problem:
            die(f"--output: {problem}")
    t0 = time.perf_counter()
    plan, model, start = load_checked_plan(plan_file, robot, table)
    from rubikbot.view import plan_page

    page = plan_page(plan, model.profile, start)
    seconds = time.perf_counter() - t0
    if serve:
        _serve(page, port)
        return
    from rubikbot.files import write_atomic

    try:
        write_atomic(target, page)
    except OSError as exc:
        die(f"cannot write {target}: {exc.strerror or exc}")
    size = len(page.encode("utf-8"))
    if as_json:
        from rubikbot.console import print_json

        print_json({"output": str(target), "bytes": size, "steps": len(plan.actions), "turns": len(plan.turns),
                    "seconds": round(seconds, 3)})
        return
    click.echo(f"wrote {target} ({size / 1e6:.2f} MB, {len(plan.actions)} steps): open it in a browser")


def load_checked_plan(plan_file: str, robot: str | None, table: str | None = None):
    """(plan, model, start cube) of a plan file that is a valid plan of the robot on `table` (see
    `rubikbot plan --table`); one-line error and exit 2 otherwise."""
    from rubikbot.commands.robot import table_kind, table_of_plan, validated_model
    from rubikbot.motion.model import load_model
    from rubikbot.motion.plan import Plan, PlanFormatError
    from rubikbot.motion.profile import ProfileError
    from rubikbot.motion.validate import ValidationError, validate
    from rubikbot.view import start_cube

    try:
        plan = Plan.load(plan_file)
    except PlanFormatError as exc:
        die(str(exc))
    try:
        model = load_model(robot)
        if table is None:
            table = table_of_plan(plan)
        if table_kind(model.profile, table) == "validated":
            model = validated_model(model.profile)
        model.table
    except ProfileError as exc:
        die(str(exc))
    if plan.robot != model.profile.name:
        die(f"{plan_file}: the plan is for robot {plan.robot!r}, the profile is {model.profile.name!r} (use --robot)")
    start = start_cube(plan)
    try:  # the replay assumes every step is possible: an edited plan must still be a plan of this robot
        validate(plan, model, start)
    except ValidationError as exc:
        die(f"{plan_file}: {exc}")
    return plan, model, start


def _serve(page: str, port: int) -> None:
    """Serve `page` at http://127.0.0.1:PORT/ until Ctrl-C."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    body = page.encode("utf-8")

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - the http.server API
            if self.path.split("?")[0].split("#")[0] not in ("/", "/index.html"):
                self.send_error(404)
                return
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args) -> None:  # one quiet server: no request log
            pass

    try:
        server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    except OSError as exc:
        die(f"--port {port}: {exc.strerror or exc}")
    click.echo(f"serving the replay at http://127.0.0.1:{server.server_address[1]}/ (Ctrl-C to stop)")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
