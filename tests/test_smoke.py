"""The generic import names `simulate`, `tracking`, `restitution` must resolve to this project.

PyPI has a distribution called `simulate`, and a test folder named like a package would shadow
it as a namespace package; either would make every other test meaningless.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
from click.testing import CliRunner

from conftest import PROJECT_ROOT


def _is_ours(module_dir: Path, name: str) -> bool:
    if module_dir == PROJECT_ROOT / name:  # editable install or source tree
        return True
    # a regular install: our distribution's metadata sits beside the package
    return any(module_dir.parent.glob("wetimpact-*.dist-info"))


@pytest.mark.parametrize("name", ["simulate", "tracking", "restitution"])
def test_import_resolves_to_this_project(name: str) -> None:
    module = importlib.import_module(name)
    assert module.__file__ is not None, f"{name!r} is a namespace package: {list(module.__path__)}"
    assert _is_ours(Path(module.__file__).resolve().parent, name), module.__file__


def test_every_cli_command_loads() -> None:
    from restitution.cli import COMMANDS, main

    result = CliRunner().invoke(main, ["--help"])
    assert result.exit_code == 0, result.output
    for name in COMMANDS:
        assert name in result.output
        sub = CliRunner().invoke(main, [name, "--help"])
        assert sub.exit_code == 0, sub.output
