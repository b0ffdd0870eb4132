"""The ``wetimpact`` command-line interface: a click group whose sub-commands load lazily.

Each sub-command lives in its own module under :mod:`restitution.commands`, so
``wetimpact --help`` stays fast and a command's heavy imports (OpenCV, SciPy,
matplotlib) are paid only when that command runs.
"""

from __future__ import annotations

import importlib
import logging
from typing import Any

import click

#: sub-command name -> "module:attribute" of its click command
COMMANDS: dict[str, str] = {
    "simulate": "restitution.commands.simulate:simulate",
    "render": "restitution.commands.render:render",
    "process": "restitution.commands.process:process",
    "stats": "restitution.commands.stats:stats",
    "compare": "restitution.commands.compare:compare",
    "report": "restitution.commands.report:report",
    "run": "restitution.commands.run:run",
    "inspect": "restitution.commands.inspect:inspect",
    "track": "restitution.commands.track:track",
}


#: where the -v count is kept in the click context (read when an unexpected error arrives)
VERBOSITY_KEY = "wetimpact.verbosity"


class LazyGroup(click.Group):
    """A click group that imports a sub-command's module only when it is used."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Names of the sub-commands, sorted (without importing any of them)."""
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The sub-command ``cmd_name``, its module imported now; None for an unknown name."""
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attribute = target.split(":")
        return getattr(importlib.import_module(module_name), attribute)

    def invoke(self, ctx: click.Context) -> Any:
        """Run the sub-command; an error nobody anticipated becomes one line, not a traceback.

        Expected problems are ClickExceptions raised by the commands. A reader that closed
        the pipe (``wetimpact simulate | head -1``) is no problem either: click ends quietly
        (exit status 1). Anything else is a bug: it is reported in one line that says so, and
        ``-vv`` shows the traceback.
        """
        try:
            return super().invoke(ctx)
        except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort,
                BrokenPipeError):
            raise
        except Exception as exc:
            if ctx.meta.get(VERBOSITY_KEY, 0) >= 2:
                raise
            text = " ".join((str(exc) or "no message").split())
            raise click.ClickException(
                f"unexpected {type(exc).__name__}: {text} (a wetimpact bug: please report it; "
                "run with -vv to see the traceback)"
            ) from exc


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="wetimpact")
@click.option("-v", "--verbose", count=True,
              help="More log output (-v info, -vv debug and tracebacks of unexpected errors).")
@click.pass_context
def main(ctx: click.Context, verbose: int) -> None:
    """Granules hitting a wet wall: track high-speed recordings, fit e_n, simulate the paper's model.

    \b
    Typical session:
      wetimpact process recordings/ --out results/
      wetimpact stats results/
      wetimpact compare results/
      wetimpact report results/
    or all four at once:
      wetimpact run recordings/ --out results/
    """
    ctx.meta[VERBOSITY_KEY] = verbose
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
