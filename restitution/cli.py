"""The ``wetimpact`` command-line interface: a click group whose sub-commands load lazily.

Each sub-command lives in its own module under :mod:`restitution.commands`, so
``wetimpact --help`` stays fast and a command's heavy imports (OpenCV, SciPy,
matplotlib) are paid only when that command runs.
"""

from __future__ import annotations

import importlib
import logging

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
}


class LazyGroup(click.Group):
    """A click group that imports a sub-command's module only when it is used."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module_name, attribute = target.split(":")
        return getattr(importlib.import_module(module_name), attribute)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="wetimpact")
@click.option("-v", "--verbose", count=True, help="More log output (-v info, -vv debug).")
def main(verbose: int) -> None:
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
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
