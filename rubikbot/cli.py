"""The `rubikbot` command line: a thin click group whose commands load on demand."""

from __future__ import annotations

import importlib

import click

from rubikbot import __version__
from rubikbot.console import EXIT_FAILED, CLIError

# Command name -> "module:attribute". Each command lives in rubikbot/commands/ and
# imports its heavy dependencies only when it runs, so `rubikbot --help` is instant.
COMMANDS: dict[str, str] = {
    "solve": "rubikbot.commands.solve:solve",
    "scramble": "rubikbot.commands.solve:scramble",
    "tables": "rubikbot.commands.tables:tables",
    "grasps": "rubikbot.commands.plan:grasps",
    "plan": "rubikbot.commands.plan:plan",
    "simulate": "rubikbot.commands.simulate:simulate",
    "inspect": "rubikbot.commands.inspect:inspect",
    "view": "rubikbot.commands.view:view",
    "robot": "rubikbot.commands.robot:robot",
}

SHORT_HELP: dict[str, str] = {
    "solve": "Solve cubes with the two-phase algorithm.",
    "scramble": "Print random-state scrambles.",
    "tables": "Build, inspect or clear the cached tables.",
    "grasps": "Count single- and two-hand grasps under each constraint.",
    "plan": "Plan face turns and gripper motions for a cube.",
    "simulate": "Execute plans on a backend and report timing statistics.",
    "inspect": "Read a cube's facelets from six face images.",
    "view": "Write a web page that replays a plan in 3D.",
    "robot": "Show the robot's kinematic model (URDF, arms, cube pose).",
}


class LazyGroup(click.Group):
    """A click group that imports a command's module only when that command is used, and prints
    click's own usage errors (an unknown option, a bad value) as one line, like every other error."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attr = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            # A module the command needs is missing: a broken installation, not a typo of the user.
            # The command line was well formed, so exit 1 (an optional extra that is missing is
            # reported by the command itself, exit 2, naming the extra to install).
            missing = f"module {exc.name!r} is missing" if exc.name else str(exc)
            raise CLIError(f"the {cmd_name} command cannot start: {missing} (a broken installation; "
                           f"reinstall rubikbot, e.g. pip install -e .)", EXIT_FAILED) from None
        return getattr(module, attr)

    def make_context(self, info_name, args, parent=None, **extra) -> click.Context:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            raise _one_line(exc) from None

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            raise _one_line(exc) from None

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # The listing in `rubikbot --help` uses the summaries above and imports nothing.
        rows = [(name, SHORT_HELP.get(name, "")) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def _one_line(exc: click.UsageError) -> click.ClickException:
    """click's three-line usage error (usage, hint, message) as `Error: message (see 'CMD --help')`;
    `rubikbot` or `rubikbot tables` alone still print their help."""
    no_args_help = getattr(click.exceptions, "NoArgsIsHelpError", None)
    if no_args_help is not None and isinstance(exc, no_args_help):
        return exc
    where = exc.ctx.command_path if exc.ctx is not None else "rubikbot"
    message = " ".join(exc.format_message().split())
    return CLIError(f"{message.rstrip('.')} (see '{where} --help')", exc.exit_code)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rubikbot")
def main() -> None:
    """Plan, simulate and benchmark a two-handed robot that solves the Rubik's cube.

    Typical use: `rubikbot solve "R U R' U'"`, `rubikbot plan --joint SCRAMBLE`,
    `rubikbot simulate SCRAMBLE --trials 100`.
    """
    _one_line_warnings()


def _one_line_warnings() -> None:
    """Library warnings (e.g. an unwritable cache) print as `warning: message` on stderr."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        click.echo(f"warning: {message}", err=True)

    warnings.showwarning = show


if __name__ == "__main__":  # pragma: no cover
    main()
