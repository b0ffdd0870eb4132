"""`wetimpact inspect` and `wetimpact track` (issue 11): what was read and what the tracker sees
in one recording (text and one PNG), tracking only for a folder (a bad file is a row), and
several drops in one camera frame as one named file per drop with its roi_px in conditions.csv."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main

DROP = Path(__file__).resolve().parents[2] / "sample_videos" / "h200um_eta4.5mPas_v2.36" / "drop_000"


def _run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args])


def _colour_pixels(img: np.ndarray, bgr: tuple[int, int, int]) -> int:
    """Pixels of that colour, also where an anti-aliased line blends it with the grey frame:
    the channels the colour holds at least 60 above those it lacks."""
    img = img.astype(int)
    on = [img[..., k] for k in range(3) if bgr[k]]
    off = [img[..., k] for k in range(3) if not bgr[k]]
    return int(np.count_nonzero(np.min(on, axis=0) - np.max(off, axis=0) >= 60))


def test_inspect_prints_what_was_read_and_draws_what_the_tracker_sees(tmp_path):
    png = tmp_path / "look.png"
    result = _run("inspect", DROP.with_suffix(".avi"), "--out", png)
    assert result.exit_code == 0, result.output
    text = result.output
    assert "reader: AVI (VideoSource), 48 frames of 512 x 256 px" in text and "uint8, 8-bit" in text
    assert f"fps: 4000 Hz (sidecar: {DROP.with_suffix('.json')})" in text
    assert "exposure: 50 us (sidecar" in text
    assert "layer_thickness_mm = 0.2  [sidecar:" in text
    assert "view: the whole camera frame" in text
    assert "wall row 479.5 px, film surface row 471.4 px" in text
    assert "granule found in 48 of 48" in text and "bridge ruptured at frame 21" in text
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] >= 300
    # the fitted outline (green), the wall (blue) and the film surface (cyan) are drawn
    assert _colour_pixels(img, (0, 255, 0)) > 500
    assert _colour_pixels(img, (255, 255, 0)) > 300 and _colour_pixels(img, (255, 0, 0)) > 300


def test_inspect_needs_no_fps_and_shows_the_roi(tmp_path, monkeypatch):
    shutil.copy(DROP.with_suffix(".avi"), tmp_path / "nofps.avi")  # no sidecar: no fps, no scale
    monkeypatch.chdir(tmp_path)
    result = _run("inspect", "nofps.avi", "--roi", "0:512:20:236")
    assert result.exit_code == 0, result.output
    assert "fps: not known (the file states only a playback rate" in result.output
    assert "times are shown as frame numbers" in result.output
    assert "roi_px [0, 512, 20, 236]" in result.output and "512 x 216 px seen" in result.output
    img = cv2.imread(str(tmp_path / "nofps_inspect.png"))  # the default name, in the current folder
    assert _colour_pixels(img, (255, 0, 255)) > 200  # the region of interest on the camera frame


def test_inspect_of_a_bad_file_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "broken.avi"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00AVI not really")
    result = _run("inspect", bad, "--out", tmp_path / "x.png")
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [f"Error: {bad}: " + result.output.split(f"{bad}: ", 1)[1].strip()]
    assert "Traceback" not in result.output and not (tmp_path / "x.png").exists()
    missing = _run("inspect", tmp_path / "none.avi")
    assert missing.exit_code == 1 and "none.avi: no such file or folder" in missing.output


def test_track_writes_a_table_per_recording_and_a_summary_row_for_a_bad_one(tmp_path):
    folder = tmp_path / "recordings"
    folder.mkdir()
    for suffix in (".avi", ".json"):
        shutil.copy(DROP.with_suffix(suffix), folder / f"wet{suffix}")
    (folder / "broken.avi").write_bytes(b"RIFF\x00\x00\x00\x00AVI not really")
    out = tmp_path / "tracked"
    result = _run("track", folder, "--out", out, "--no-progress", "-j", "2")
    assert result.exit_code == 1 and "1 of 2 recordings failed" in result.output
    assert "Traceback" not in result.output
    summary = pd.read_csv(out / "track_summary.csv").set_index("video")
    assert summary.loc["broken", "status"] == "error" and "broken.avi" in summary.loc["broken", "error"]
    wet = summary.loc["wet"]
    assert wet["status"] == "ok" and wet["mode"] == "granule" and not wet["dry"] and not wet["static"]
    assert wet["wall_row_px"] == pytest.approx(479.5, abs=0.2) and wet["surface_row_px"] == pytest.approx(471.4, abs=0.3)
    assert wet["col_ref_px"] == 127.5  # where the rows are given: the whole lines are in the summary
    assert wet["rupture_frame"] == 21 and 20 / 4000 < wet["rupture_t_s"] < 21 / 4000
    assert wet["radius_free_px"] == pytest.approx(35.0, abs=0.5) and wet["n_decoded"] == wet["n_frames"] == 48
    table = pd.read_csv(out / "tracks" / "wet.csv")
    assert (table["video"] == "wet").all() and {"t_s", "row_px", "neck_px", "quality"} <= set(table.columns)
    assert "x_m" not in table.columns  # pixels and seconds only
    assert not (out / "tracks" / "broken.csv").exists()


def test_track_refuses_a_process_results_folder(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "drops.csv").write_text("video\n")
    (out / "run.json").write_text("{}")
    result = _run("track", DROP.with_suffix(".avi"), "--out", out)
    assert result.exit_code == 1 and "results folder" in result.output


def _two_drops_in_one_frame(path: Path) -> None:
    """Two rendered drops side by side in one 512 x 512 camera frame, a multi-page TIFF."""
    import tifffile

    from tracking.io import open_recording

    frames = []
    for name in ("dry_v2.36/drop_000.avi", "h200um_eta4.5mPas_v2.36/drop_001.avi"):
        with open_recording(DROP.parents[1] / name) as rec:
            frames.append(rec.frames[0:43])
    tifffile.imwrite(path, np.concatenate(frames, axis=2))


def test_several_drops_in_one_frame_one_name_and_roi_each_in_conditions_csv(tmp_path):
    camera = tmp_path / "camera"
    camera.mkdir()
    _two_drops_in_one_frame(camera / "both.tif")
    drops = tmp_path / "drops"
    drops.mkdir()
    # one name per drop: hard links (a symbolic link is the same file to the search: read once)
    os.link(camera / "both.tif", drops / "left.tif")
    os.link(camera / "both.tif", drops / "right.tif")
    (drops / "experiment.json").write_text('{"fps": 4000, "mm_per_px": 0.025, "granule_diameter_mm": 1.75}')
    (drops / "conditions.csv").write_text('recording,roi_px,layer_thickness_mm\n'
                                          'left.tif,"[0, 512, 0, 256]",0\n'
                                          'right.tif,"[0, 512, 256, 512]",0.2\n')
    out = tmp_path / "tracked"
    result = _run("track", drops, "--out", out, "--no-progress")
    assert result.exit_code == 0, result.output
    summary = pd.read_csv(out / "track_summary.csv").set_index("video")
    assert sorted(summary.index) == ["left", "right"] and (summary["status"] == "ok").all()
    assert summary.loc["left", "dry"] and not summary.loc["right", "dry"]
    assert summary.loc["right", "rupture_frame"] == 21
    for video in ("left", "right"):
        table = pd.read_csv(out / "tracks" / f"{video}.csv")
        seen = table[table["quality"] == "ok"]
        assert seen["col_px"].between(80, 176).all()  # the drop's own region, in its coordinates
    results = tmp_path / "results"
    processed = _run("process", drops, "--out", results, "--no-progress", "--no-figures")
    assert processed.exit_code == 0, processed.output
    table = pd.read_csv(results / "drops.csv").set_index("video")
    assert (table["status"] == "ok").all() and table.loc["right", "layer_thickness_mm"] == 0.2
    assert table.loc["left", "e_n"] == pytest.approx(0.73, abs=0.02)
    # the same two names as symbolic links are one recording to the search: the recipe needs hard links
    (drops / "left.tif").unlink()
    (drops / "right.tif").unlink()
    (drops / "left.tif").symlink_to(camera / "both.tif")
    (drops / "right.tif").symlink_to(camera / "both.tif")
    again = _run("track", drops, "--out", tmp_path / "linked", "--no-progress")
    assert len(pd.read_csv(tmp_path / "linked" / "track_summary.csv")) == 1, again.output
