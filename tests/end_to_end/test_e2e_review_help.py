"""Every command's --help: runs without error, shows examples, states units and defaults."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from restitution.cli import COMMANDS, main

#: the commands of the analysis chain and the synthetic camera
ANALYSIS_COMMANDS = ["process", "stats", "compare", "report", "run", "render"]

#: every command line that has a --help of its own
EVERY_COMMAND = sorted(COMMANDS) + ["simulate sweep", "simulate sticking"]


@pytest.mark.parametrize("command", EVERY_COMMAND)
def test_help_has_examples_and_defaults(command: str) -> None:
    outcome = CliRunner().invoke(main, [*command.split(), "--help"], terminal_width=100)
    assert outcome.exit_code == 0, outcome.output
    text = outcome.output
    assert re.search(r"^\s+Examples?:", text, re.M), f"{command} --help shows no example"
    assert f"wetimpact {command} " in text
    # every option with a value either shows its default or says what happens without it
    listing = text.split("Options:", 1)[1]
    optional = ("--params", "--fit", "--fit-out", "--scheduler")  # without them: not used
    for option in re.findall(r"^\s{2}(?:-\w, )?(--[\w-]+) [A-Z]", listing, re.M):
        block = listing.split(option, 1)[1].split("\n  -", 1)[0]
        assert "default" in block or "[required]" in block or option in optional, \
            f"{command} {option}: no default stated"


def test_group_help_lists_every_analysis_command_in_full() -> None:
    text = CliRunner().invoke(main, ["--help"]).output
    for command in ANALYSIS_COMMANDS:
        assert command in COMMANDS
        line = next(line for line in text.splitlines() if line.strip().startswith(command + " "))
        assert not line.rstrip().endswith("..."), f"short help of {command} is cut: {line!r}"


@pytest.mark.parametrize(("command", "units"), [
    ("process", ["Hz", "mm per pixel", "in mm", "m/s"]),
    ("render", ["in um", "mPa s", "mN/m", "m/s", "in Hz", "in px", "in us"]),
    ("run", ["Hz", "mm per pixel", "in mm"]),
    ("simulate", ["in um", "mPa s", "in m/s", "mN/m", "kg/m^3", "in mm", "degrees", "m/s^2",
                  "MN/m^1.5", "GPa", "in ms"]),
])
def test_help_states_units(command: str, units: list[str]) -> None:
    text = CliRunner().invoke(main, [command, "--help"], terminal_width=200).output
    for unit in units:
        assert unit in text, f"{command} --help does not mention {unit!r}"
