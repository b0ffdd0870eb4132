"""Frame times of the Track table follow the Recording's ``times_s`` (docs/recordings.md)."""

from __future__ import annotations

import cv2
import numpy as np
from io_files import write_cine
from trk_scenes import rendered

from tracking.io import open_recording
from tracking.track import track_recording


def test_given_fps_wins_over_cine_timestamps(tmp_path):
    # A CINE whose timestamps are 1.25 camera periods apart (a 3200 fps clock) opened with
    # --fps 4000: the user's fps is the truth, so t_s = frame / 4000, not the stamps.
    drop, _ = rendered("dry", 0)
    stamps = np.arange(len(drop.frames)) / 3200.0
    path = write_cine(tmp_path / "drop.cine", drop.frames, header_fps=3200, stamps_s=stamps, real_bpp=8)
    with open_recording(path, fps=4000.0) as rec:
        track, _ = track_recording(rec)
    frames = track["frame"].to_numpy()
    # 1e-12 s: float rounding only (the stamps would differ by 0.25 frame = 62 us per frame).
    np.testing.assert_allclose(track["t_s"].to_numpy(), frames / 4000.0, rtol=0, atol=1e-12)
    with open_recording(path) as rec:  # no fps given: the file's clock
        track, _ = track_recording(rec)
    np.testing.assert_allclose(track["t_s"].to_numpy(), track["frame"].to_numpy() / 3200.0, rtol=0, atol=1e-6)


def test_gaps_in_image_numbers_are_time(tmp_path):
    # Every second camera frame exported (img_0, img_2, ...): frame i was taken 2 i periods
    # after frame 0. The granule moves twice as far per frame, which the tracker follows.
    drop, _ = rendered("dry", 0)
    folder = tmp_path / "every_second"
    folder.mkdir()
    kept = drop.frames[::2]
    for i, frame in enumerate(kept):
        assert cv2.imwrite(str(folder / f"img_{2 * i}.png"), frame)
    with open_recording(folder, fps=4000.0) as rec:
        track, _ = track_recording(rec)
    assert (track["quality"] != "lost").sum() >= 10
    # Exact up to float rounding: (2 i) / 4000 s.
    np.testing.assert_allclose(track["t_s"].to_numpy(), 2 * track["frame"].to_numpy() / 4000.0, rtol=0, atol=1e-12)
