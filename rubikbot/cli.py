"""The `rubikbot` command line: a thin click group whose commands load on demand."""

from __future__ import annotations

import importlib

import click

from rubikbot import __version__

# Command name -> "module:attribute". Each command lives in rubikbot/commands/ and
# imports its heavy dependencies only when it runs, so `rubikbot --help` is instant.
COMMANDS: dict[str, str] = {
    "solve": "rubikbot.commands.solve:solve",
    "scramble": "rubikbot.commands.solve:scramble",
    "tables": "rubikbot.commands.tables:tables",
    "grasps": "rubikbot.commands.plan:grasps",
    "plan": "rubikbot.commands.plan:plan",
    "simulate": "rubikbot.commands.simulate:simulate",
    "study": "rubikbot.commands.study:study",
    "inspect": "rubikbot.commands.inspect:inspect",
}

SHORT_HELP: dict[str, str] = {
    "solve": "Solve cubes with the two-phase algorithm.",
    "scramble": "Print random-state scrambles.",
    "tables": "Build, inspect or clear the cached tables.",
    "grasps": "Count single- and two-hand grasps under each constraint.",
    "plan": "Plan face turns and gripper motions for a cube.",
    "simulate": "Execute plans on a backend and report timing statistics.",
    "study": "Run a grid of simulations into a resumable results file.",
    "inspect": "Read a cube's facelets from six face images.",
}


class LazyGroup(click.Group):
    """A click group that imports a command's module only when that command is used."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attr = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("rubikbot"):
                return None  # command not built yet
            raise
        return getattr(module, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # The listing in `rubikbot --help` uses the summaries above and imports nothing.
        rows = [(name, SHORT_HELP.get(name, "")) for name in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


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
