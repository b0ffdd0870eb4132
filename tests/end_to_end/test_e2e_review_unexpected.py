"""An error nobody anticipated reaches the user as one line (and -vv still shows the traceback)."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from restitution.cli import main


@pytest.fixture()
def broken_stats(monkeypatch: pytest.MonkeyPatch) -> None:
    def explode(*args, **kwargs):
        raise RuntimeError("matplotlib\nwent wrong")

    monkeypatch.setattr("restitution.condition.stats.write_stats", explode)


def test_unexpected_error_is_one_line_naming_it_a_bug(tmp_path: Path, broken_stats: None) -> None:
    outcome = CliRunner().invoke(main, ["stats", str(tmp_path)])
    assert outcome.exit_code == 1
    assert outcome.output.strip() == ("Error: unexpected RuntimeError: matplotlib went wrong (a wetimpact "
                                      "bug: please report it; run with -vv to see the traceback)")


def test_debug_verbosity_lets_the_traceback_through(tmp_path: Path, broken_stats: None) -> None:
    outcome = CliRunner().invoke(main, ["-vv", "stats", str(tmp_path)])
    assert outcome.exit_code == 1
    assert isinstance(outcome.exception, RuntimeError)  # not turned into a message
