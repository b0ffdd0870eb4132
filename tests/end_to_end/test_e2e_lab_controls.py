"""A lab steers the tracker on its own files (issue 11): --settings, --roi and the view options
from the command line, recorded in run.json; Harris Movie 6's three drops against the published
restitution (skipped when ../shared/realdata is absent)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main
from restitution.batch.settings_file import SettingsFileError, read_settings

MOVIE6 = "harris-lowwe-drop-rebound/Movie6_rebound_oil_coated_slide.mp4"
#: The three drops side by side (Oh = 0.03, 0.29, 0.71 from left to right): one ROI each.
MOVIE6_DROPS = {0.03: "0:400:0:213", 0.29: "0:400:213:426", 0.71: "0:400:426:640"}


def test_a_settings_file_reaches_the_tracker_and_the_fit(tmp_path):
    path = tmp_path / "lab.toml"
    path.write_text("[track]\nedge_search_px = 20\nlost_s = 2.5e-3\n[fit]\nsurface_margin_m = 3e-5\n"
                    "window_factors = [0.5, 2.0]\n[view]\nroi_px = [0, 400, 426, 640]\n")
    track, fit, view = read_settings(path)
    assert (track.edge_search_px, track.lost_s, fit.surface_margin_m, fit.window_factors) == (20, 2.5e-3, 3e-5, (0.5, 2.0))
    assert view.roi_px == (0, 400, 426, 640)


@pytest.mark.parametrize("text,match", [
    ("[track]\nedge_serch_px = 20\n", r"\[track\] has no setting 'edge_serch_px'; did you mean 'edge_search_px'"),
    ("[fits]\n", r"unknown section \[fits\]"),
    ("[track]\nlost_s = -1.0\n", r"\[track\] TrackSettings.lost_s must be a positive"),
    ("[view]\nrotate_deg = 45\n", r"\[view\] rotate_deg must be 0, 90, 180 or 270"),
    ("[track\n", "invalid TOML"),
])
def test_a_bad_settings_file_names_the_section_key_and_rule(tmp_path, text, match):
    path = tmp_path / "lab.toml"
    path.write_text(text)
    with pytest.raises(SettingsFileError, match=match):
        read_settings(path)


def _movie6_epsilon(xlsx: Path) -> dict[float, tuple[float, float]]:
    """The published experimental epsilon per Oh (sheet "Figure 5(a)"): mean and standard
    deviation over the measured drops within 25 % of that Oh and at We <= 1 (the movie's drops
    have We ~0.25-0.3)."""
    sheet = pd.read_excel(xlsx, sheet_name="Figure 5(a)", header=None)
    exp = sheet.iloc[2:, 1:7].astype(float).dropna()
    exp.columns = ["We", "We_err", "eps", "eps_err", "Oh", "Bo"]
    out = {}
    for oh in MOVIE6_DROPS:
        near = exp[((exp["Oh"] / oh - 1).abs() < 0.25) & (exp["We"] <= 1.0)]
        out[oh] = (float(near["eps"].mean()), float(near["eps"].std()))
    return out


@pytest.mark.realdata
def test_harris_movie6_drops_from_the_command_line_against_the_published_epsilon(realdata, tmp_path):
    pytest.importorskip("openpyxl")
    movie = realdata / MOVIE6
    settings = tmp_path / "lab.toml"
    settings.write_text("[track]\nedge_search_px = 20\nlost_s = 2.5e-3\n[fit]\nsurface_margin_m = 3e-5\n")
    published = _movie6_epsilon(realdata / "harris-lowwe-drop-rebound" / "LowWeberDropRebound_Data.xlsx")
    for oh, roi in MOVIE6_DROPS.items():
        out = tmp_path / f"oh{oh}"
        # No image editing: the drop's region of interest, the movie's 16000 fps and 4.40 um/px
        # (SOURCE.txt: 3/1600 playback, a 0.4 mm bar of 91 px), the transparent slide found from
        # the mirror images, a settings file for the drops' small rebound.
        result = CliRunner().invoke(main, ["process", str(movie), "--out", str(out), "--fps", "16000",
                                           "--mm-per-px", "0.0044", "--roi", roi, "--settings", str(settings),
                                           "--no-figures", "--no-progress"])
        assert result.exit_code == 0, result.output
        row = pd.read_csv(out / "drops.csv").iloc[0]
        assert row["status"] == "ok" and not row["stuck"]
        run = json.loads((out / "run.json").read_text())
        assert run["settings"]["view"]["roi_px"] == [int(v) for v in roi.split(":")]
        assert run["settings"]["track"]["edge_search_px"] == 20
        mean, sd = published[oh]
        # Within two standard deviations of the published scatter: the drops deform (a circle
        # fitted to the outline is not their centre of mass), the fps is inferred from the
        # playback factor, and the approach accelerates at ~2 g (the warning column says so),
        # so no closer agreement is claimed; measured 0.684 / 0.405 / 0.193 against
        # 0.81 +- 0.07 / 0.51 +- 0.07 / 0.22 +- 0.05.
        assert abs(row["e_n"] - mean) <= 2.0 * sd, (oh, row["e_n"], mean, sd)
        assert "not g" in str(row["warning"])
