"""Number options of process, run, track, render and simulate refuse bad values alike, before any
work starts.

One shared type (restitution/commands/_options.py): zero or negative where a positive number is
needed, nan and inf anywhere (click's own FloatRange lets both through), and text.
"""

from __future__ import annotations

from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from restitution.cli import main
from restitution.commands._options import NON_NEGATIVE, POSITIVE

CASES = [
    # (command and its required arguments, option, value, words of the message)
    (["process", "{path}", "--out", "{out}"], "--fps", "0", "not in the range x>0"),
    (["process", "{path}", "--out", "{out}"], "--mm-per-px", "-0.01", "not in the range x>0"),
    (["process", "{path}", "--out", "{out}"], "--diameter-mm", "nan", "not a finite number"),
    (["process", "{path}", "--out", "{out}"], "--fps", "inf", "not a finite number"),
    (["run", "{path}", "--out", "{out}"], "--fps", "nan", "not a finite number"),
    (["run", "{path}", "--out", "{out}"], "--mm-per-px", "0", "not in the range x>0"),
    (["run", "{path}", "--out", "{out}"], "--diameter-mm", "abc", "is not a valid float"),
    (["render", "--out", "{out}"], "--viscosity-mpas", "0", "not in the range x>0"),
    (["render", "--out", "{out}"], "--layer-um", "-5", "not in the range x>=0"),
    (["render", "--out", "{out}"], "--velocity-m-s", "inf", "not a finite number"),
    (["render", "--out", "{out}"], "--velocity-sd-m-s", "nan", "not a finite number"),
    (["simulate"], "--layer-um", "-5", "not in the range x>=0"),
    (["simulate", "sweep", "--vary", "layer-um=0", "--out", "{out}"], "--velocity-m-s", "0",
     "not in the range x>0"),
    (["track", "{path}", "--out", "{out}"], "--fps", "nan", "not a finite number"),
    (["track", "{path}", "--out", "{out}"], "--jobs", "0", "not in the range x>=1"),
]


@pytest.mark.parametrize(("command", "option", "value", "words"), CASES)
def test_a_bad_number_is_one_error_line_naming_the_option(tmp_path: Path, command, option, value, words):
    out = tmp_path / "out"
    args = [a.format(path=tmp_path, out=out) for a in command] + [option, value]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output  # a usage error, not a run that failed
    error_lines = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(error_lines) == 1 and f"'{option}'" in error_lines[0] and words in error_lines[0], result.output
    assert "Traceback" not in result.output
    assert not out.exists()  # refused before any work


def test_the_shared_types_accept_their_whole_range():
    # --layer-um 0 renders a dry wall: zero is a valid non-negative value; the bounds are
    # exclusive / inclusive as named, and numbers come back as floats.
    assert NON_NEGATIVE.convert("0", None, None) == 0.0
    assert POSITIVE.convert("1e-9", None, None) == 1e-9
    assert POSITIVE.convert(4000, None, None) == 4000.0
    with pytest.raises(click.BadParameter, match="not in the range x>0"):
        POSITIVE.convert("0", None, None)
