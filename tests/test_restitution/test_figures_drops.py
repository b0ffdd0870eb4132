"""Per-drop figures: they change no number, reuse the tracker's frames, and draw what they say."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from restitution import tables
from restitution.batch.runner import ProcessSettings, process_recordings
from restitution.drop.chart import LineChart, nice_ticks
from restitution.drop.figures import drop_figure_paths, save_overlay
from restitution.drop.fit import fit_impact
from restitution.drop.frame_keeper import keep_frames
from restitution.drop.kinematics import to_physical
from tracking.diagnostics import OVERLAY_COLOURS, overlay, overlay_key
from tracking.io import open_recording
from tracking.scene import SceneLines
from tracking.track import track_recording

SAMPLES = Path(__file__).resolve().parents[2] / "sample_videos"
#: a dry, a bouncing wet and a stuck drop
RECORDINGS = [SAMPLES / "dry_v2.36" / "drop_000.avi", SAMPLES / "h200um_eta4.5mPas_v2.36" / "drop_001.avi",
              SAMPLES / "h200um_eta50mPas_v2.36" / "drop_000.avi"]
#: columns that legitimately differ between two runs
VARYING = {"elapsed_s", "figure_vx_file", "figure_overlay_file"}


def test_figures_do_not_touch_the_numbers(tmp_path: Path) -> None:
    with_figures = process_recordings(RECORDINGS, tmp_path / "figures", ProcessSettings(figures=True)).drops
    without = process_recordings(RECORDINGS, tmp_path / "bare", ProcessSettings(figures=False)).drops
    assert (with_figures["status"] == "ok").all(), with_figures[["video", "error"]]
    columns = [c for c in tables.DROPS.names() if c not in VARYING and c in without.columns]
    for column in columns:
        a, b = with_figures[column], without[column]
        if pd.api.types.is_numeric_dtype(a) and not pd.api.types.is_bool_dtype(a):
            np.testing.assert_allclose(a.to_numpy(float), b.to_numpy(float), rtol=0, atol=1e-9, err_msg=column)
        else:
            assert a.astype(str).tolist() == b.astype(str).tolist(), column
    for _, row in with_figures.iterrows():
        files = [tmp_path / "figures" / row[f"figure_{kind}_file"] for kind in ("vx", "overlay")]
        assert files == list(drop_figure_paths(tmp_path / "figures", row["video"]).values())
        vx, strip = (cv2.imread(str(f)) for f in files)
        assert vx.shape == (420, 640, 3) and strip is not None and strip.shape[1] % 256 == 0


class _Counting:
    """Counts the frames a source decodes (wraps its ``_read_frame``)."""

    def __init__(self, source) -> None:
        self.reads: list[int] = []
        original = source._read_frame

        def read(index: int) -> np.ndarray:
            self.reads.append(index)
            return original(index)

        source._read_frame = read


def test_the_key_frame_strip_decodes_no_frame_again(tmp_path: Path) -> None:
    with open_recording(RECORDINGS[1]) as rec:
        counting = _Counting(rec.frames)
        kept = keep_frames(rec)
        track, meta = track_recording(kept)
        kin = to_physical(track, meta, mm_per_px=rec.mm_per_px,
                          granule_diameter_mm=rec.conditions.get("granule_diameter_mm"))
        fit = fit_impact(kin)
        decoded = len(counting.reads)
        assert kept.frames.kept >= set(track["frame"])
        save_overlay(kept.frames, track, meta, fit, tmp_path / "strip.jpg", mm_per_px=0.025)
        assert len(counting.reads) == decoded  # every key frame came from the kept ones
    assert cv2.imread(str(tmp_path / "strip.jpg")) is not None


def _meta(tilt_rad: float) -> SceneLines:
    """The lines as inspect draws them (the per-drop strip passes the TrackMeta that keeps them)."""
    return SceneLines(wall_row_px=80.0, surface_row_px=70.0, tilt_rad=tilt_rad, col_ref_px=100.0, dry=False,
                      wall_scatter_px=0.1, surface_scatter_px=0.1)


def _lost_row() -> pd.Series:
    return pd.Series({"frame": 0, "quality": "lost", "bridge": False, "neck_px": math.nan, "neck_row_px": math.nan})


@pytest.mark.parametrize("tilt_rad", [0.0, 0.05, -0.03])
def test_the_wall_and_surface_lines_follow_the_tilt(tilt_rad: float) -> None:
    frame = np.full((100, 201), 128, np.uint8)
    img = overlay(frame, _lost_row(), _meta(tilt_rad))
    blue = (img[:, :, 0] > 200) & (img[:, :, 1] < 100)  # the wall line, (255, 0, 0)
    for col in (5, 100, 195):
        rows = np.flatnonzero(blue[:, col])
        expected = 80.0 + math.tan(tilt_rad) * (col - 100)
        assert rows.size and abs(rows.mean() - expected) < 0.8, (col, rows)


def test_the_key_names_every_colour_and_carries_a_scale_bar() -> None:
    key = overlay_key(1024, mm_per_px=0.025)
    for colour in OVERLAY_COLOURS.values():
        assert (np.abs(key.astype(int) - colour).sum(axis=2) < 60).any(), colour
    black = (key.max(axis=2) < 40).sum(axis=1)
    assert black.max() >= 80  # 2 mm at 0.025 mm/px, the longest bar within 120 px
    narrow = overlay_key(256, mm_per_px=0.025)
    assert narrow.shape[0] > key.shape[0]  # the names wrap onto more lines
    assert overlay_key(512).shape[1] == 512  # no scale known: no bar, still a key


def test_ticks_are_round_numbers_inside_the_range() -> None:
    np.testing.assert_allclose(nice_ticks(-12.3, 0.7), [-12, -10, -8, -6, -4, -2, 0])
    np.testing.assert_allclose(nice_ticks(-1.6, 2.6), [-1.5, -1.0, -0.5, 0, 0.5, 1.0, 1.5, 2.0, 2.5])
    ticks = nice_ticks(0.0031, 0.0049)
    assert ticks.min() >= 0.0031 and ticks.max() <= 0.0049 and len(ticks) >= 3


def test_the_legend_goes_where_the_data_is_not() -> None:
    chart = LineChart((0.0, 10.0), (0.0, 10.0))
    x = np.linspace(0, 10, 50)
    chart.line(x, np.full(50, 9.5), (255, 0, 0), thickness=3, label="a line along the top")
    chart.line(x, np.full(50, 0.5), (255, 0, 0), thickness=3)
    chart.line(x[:5], [np.nan, 1, 2, np.nan, 4], (0, 0, 255), marker=True, label="gaps")  # NaN breaks the line
    before = chart.image.copy()
    chart.legend()
    changed = np.flatnonzero((chart.image != before).any(axis=(1, 2)))
    middle = (chart.top + chart.bottom) / 2
    assert abs(changed.mean() - middle) < 0.15 * (chart.bottom - chart.top)  # beside the middle
    assert cv2.imdecode(np.frombuffer(chart.png(), np.uint8), cv2.IMREAD_COLOR).shape == (420, 640, 3)
