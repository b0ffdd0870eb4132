"""The generic import names `simulate`, `tracking`, `restitution` must resolve to this project."""

from __future__ import annotations

import importlib
import importlib.metadata
from pathlib import Path

import pytest
from click.testing import CliRunner

from conftest import PROJECT_ROOT


@pytest.mark.parametrize("name", ["simulate", "tracking", "restitution"])
def test_import_resolves_to_this_project(name: str) -> None:
    module = importlib.import_module(name)
    module_dir = Path(module.__file__).resolve().parent
    dist_files = importlib.metadata.files("wetimpact") or []
    installed = {Path(f.locate()).resolve().parent for f in dist_files if f.name == "__init__.py"}
    assert module_dir == PROJECT_ROOT / name or module_dir in installed


def test_every_cli_command_loads() -> None:
    from restitution.cli import COMMANDS, main

    result = CliRunner().invoke(main, ["--help"])
    assert result.exit_code == 0, result.output
    for name in COMMANDS:
        assert name in result.output
        sub = CliRunner().invoke(main, [name, "--help"])
        assert sub.exit_code == 0, sub.output
