"""What every command shares: -j/--jobs wherever several processes can work, the renamed
options' old spellings (hidden, with a notice), one name per quantity, and a closed pipe."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main

#: the command lines whose work can be spread over several processes
PARALLEL = ["process", "track", "run", "render", "simulate sweep", "simulate sticking"]


@pytest.mark.parametrize("command", PARALLEL)
def test_every_parallel_command_takes_jobs(command: str) -> None:
    text = CliRunner().invoke(main, [*command.split(), "--help"]).output
    assert "-j, --jobs INTEGER RANGE" in text and "in parallel" in text, text


def test_a_quantity_has_one_name_in_simulate_and_render() -> None:
    def options(*command: str) -> set[str]:
        text = CliRunner().invoke(main, [*command, "--help"], terminal_width=200).output
        return {line.split()[0] for line in text.splitlines() if line.startswith("  --")}

    shared = options("simulate") & options("render")
    assert {"--layer-um", "--viscosity-mpas", "--surface-tension-mn-m", "--velocity-m-s",
            "--rupture-height-mm", "--alpha-d"} <= shared
    assert not {"--velocity", "--rupture-mm", "--density", "--gravity", "--velocity-sd",
                "--processes"} & (options("simulate") | options("render")
                                  | options("simulate", "sweep"))


def _render(out: Path, *options: str):
    return CliRunner().invoke(main, ["render", "--out", str(out), "--drops", "1", "--rows", "160",
                                     "--cols", "64", "--mm-per-px", "0.1", "--approach-frames",
                                     "4", "--no-progress", *options])


def test_render_takes_the_old_spellings_with_a_notice(tmp_path: Path) -> None:
    current = _render(tmp_path / "new", "--velocity-m-s", "1.8", "--velocity-sd-m-s", "0.1")
    former = _render(tmp_path / "old", "--velocity", "1.8", "--velocity-sd", "0.1")
    assert current.exit_code == former.exit_code == 0, former.output
    truth = [pd.read_csv(tmp_path / name / "batch.truth.csv") for name in ("new", "old")]
    pd.testing.assert_frame_equal(*truth)
    assert truth[0]["v_impact_m_s"].iloc[0] != pytest.approx(1.8, abs=1e-9)  # scattered by sd
    assert abs(truth[0]["v_impact_m_s"].iloc[0] - 1.8) < 0.4  # 4 sd: the 1.8 given, not 2.36
    assert current.stderr == ""
    assert former.stderr.splitlines() == [
        "warning: --velocity is deprecated, use --velocity-m-s (same value)",
        "warning: --velocity-sd is deprecated, use --velocity-sd-m-s (same value)"]


def test_a_closed_pipe_ends_the_output_quietly() -> None:
    read_end, write_end = os.pipe()
    os.close(read_end)  # before the command starts: every write it makes is refused (EPIPE)
    try:
        done = subprocess.run([sys.executable, "-c", "from restitution.cli import main; main()",
                               "simulate", "--max-time-ms", "5"], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=300, check=False)
    finally:
        os.close(write_end)
    assert done.stderr == ""  # no "unexpected BrokenPipeError", no "Exception ignored"
    assert done.returncode == 1
