"""`wetimpact run` when a recording is broken: the others go through, the exit status says so."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from click.testing import CliRunner

from restitution.cli import main
from simulate.camera import render_drop, write_drop
from simulate.params import ImpactParams


def test_run_keeps_going_past_a_broken_recording_and_exits_1(tmp_path: Path) -> None:
    folder = tmp_path / "recordings"
    folder.mkdir()
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    write_drop(render_drop(params, seed=1), folder / "good")
    (folder / "broken.avi").write_bytes(b"RIFF\x00\x00\x00\x00AVI not really")
    out = tmp_path / "results"
    outcome = CliRunner().invoke(main, ["run", str(folder), "--out", str(out), "--no-progress",
                                        "--drop-figures", "0"])
    assert outcome.exit_code == 1, outcome.output
    assert "broken" in outcome.output and "Traceback" not in outcome.output
    drops = pd.read_csv(out / "drops.csv").set_index("video")
    assert drops.loc["good", "status"] == "ok" and drops.loc["broken", "status"] == "error"
    compare = pd.read_csv(out / "compare.csv")
    assert len(compare) == 1 and compare["layer_thickness_mm"].iloc[0] == 0.2
    assert (out / "report.html").is_file()


def test_run_stops_cleanly_when_there_is_nothing_to_process(tmp_path: Path) -> None:
    outcome = CliRunner().invoke(main, ["run", str(tmp_path), "--out", str(tmp_path / "out")])
    assert outcome.exit_code == 1
    assert "no recordings found" in outcome.output
    assert not (tmp_path / "out" / "report.html").exists()
