"""A drops.csv edited by hand: stats, compare and report name the file, the column and the cell.

Researchers fix or annotate result tables in a spreadsheet; a text cell where a number belongs
must be one clear line, never an "unexpected" error, and a missing optional column is read as
empty.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner
from cmp_helpers import make_results_folder

from restitution.cli import main


@pytest.fixture
def results(tmp_path: Path) -> Path:
    return make_results_folder(tmp_path / "results")


@pytest.mark.parametrize(("column", "cell"), [("e_n_err", "?"), ("v_impact_m_s", "fast"),
                                              ("layer_thickness_mm", "0.2mm")])
@pytest.mark.parametrize("command", ["stats", "compare"])
def test_a_text_cell_is_named(results: Path, command: str, column: str, cell: str) -> None:
    drops = pd.read_csv(results / "drops.csv")
    drops[column] = drops[column].astype(object)
    drops.loc[1, column] = cell
    drops.to_csv(results / "drops.csv", index=False)
    result = CliRunner().invoke(main, [command, str(results), "--no-figures"] if command == "compare"
                                else [command, str(results)])
    assert result.exit_code == 1, result.output
    line = [x for x in result.output.splitlines() if x.startswith("Error:")][0]
    assert "drops.csv" in line and f"column {column}" in line and repr(cell) in line and "thin_02" in line
    assert "unexpected" not in result.output and "Traceback" not in result.output


def test_a_missing_optional_column_is_read_as_empty(results: Path) -> None:
    drops = pd.read_csv(results / "drops.csv")
    assert "rupture_height_mm" not in drops.columns  # an older or trimmed drops table
    result = CliRunner().invoke(main, ["stats", str(results)])
    assert result.exit_code == 0, result.output
    assert pd.read_csv(results / "stats.csv")["rupture_height_mean_mm"].isna().all()


def test_the_report_shows_an_edited_cell_as_it_stands(results: Path) -> None:
    drops = pd.read_csv(results / "drops.csv")
    drops["e_n_err"] = drops["e_n_err"].astype(object)
    drops.loc[0, "e_n_err"] = "?"
    drops.to_csv(results / "drops.csv", index=False)
    result = CliRunner().invoke(main, ["report", str(results)])
    assert result.exit_code == 0, result.output
    assert "± ?" in (results / "report.html").read_text()


def test_the_report_leaves_out_figures_of_recordings_no_longer_in_the_run(results: Path) -> None:
    from cmp_helpers import save_line_figure

    save_line_figure(results / "figures" / "drops" / "gone_01_vx.png")  # a recording of an earlier run
    result = CliRunner().invoke(main, ["report", str(results)])
    assert result.exit_code == 0, result.output
    page = (results / "report.html").read_text()
    assert "gone_01" not in page and "thin_01" in page


def test_a_recording_that_now_fails_leaves_no_outputs_of_its_earlier_run(tmp_path: Path) -> None:
    from restitution.batch.runner import ProcessSettings, process_one

    from restitution.drop.figures import drop_figure_paths

    out = tmp_path / "out"
    for stale in (out / "tracks/drop_7.csv", *drop_figure_paths(out, "drop_7").values(),
                  drop_figure_paths(out, "drop_7_b")["vx"]):
        stale.parent.mkdir(parents=True, exist_ok=True)
        stale.write_text("old")
    broken = tmp_path / "drop_7.avi"
    broken.write_bytes(b"RIFF\x00\x00\x00\x00AVI not a video")
    row = process_one(str(broken), "drop_7", str(out), ProcessSettings())
    assert row["status"] == "error" and "drop_7.avi" in row["error"]
    assert not (out / "tracks" / "drop_7.csv").exists()
    assert not any(p.exists() for p in drop_figure_paths(out, "drop_7").values())
    assert drop_figure_paths(out, "drop_7_b")["vx"].exists()  # another recording's


def test_a_field_that_differs_for_every_drop_is_warned_about(results: Path) -> None:
    drops = pd.read_csv(results / "drops.csv").assign(operator=["Anna", "Ben", "Cem"])
    drops.to_csv(results / "drops.csv", index=False)
    result = CliRunner().invoke(main, ["stats", str(results), "--by", "layer_thickness_mm",
                                       "--by", "operator", "--by", "layer_thickness_mm"])
    assert result.exit_code == 0, result.output
    assert "warning: operator differs for every drop" in result.output
    assert list(pd.read_csv(results / "stats.csv").columns[:2]) == ["layer_thickness_mm", "operator"]
