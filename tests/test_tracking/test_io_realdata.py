"""Real recordings of other labs (../shared/realdata, licensed sets only; skipped when absent)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from io_files import unpack_12bit_reference

from tracking.io import RecordingError, open_recording

pytestmark = pytest.mark.realdata


def test_photron_mraw_ball_30kfps(realdata: Path) -> None:
    folder = realdata / "pymraw-ball-30kfps"
    rec = open_recording(folder / "ball_12bit.mraw")
    assert (rec.fps, rec.fps_source) == (30000, "header")  # cihx recordRate
    assert rec.metadata["exposure_s"].value == pytest.approx(20e-6)  # shutterSpeedNsec 20000
    assert rec.metadata["start_frame"].value == 52
    src = rec.frames
    assert (len(src), src.shape, src.dtype, src.bit_depth) == (15, (384, 384), np.uint16, 12)
    raw = (folder / "ball_12bit.mraw").read_bytes()
    frame_bytes = 384 * 384 * 3 // 2
    for index in (0, 7, 14):
        packed = np.frombuffer(raw[index * frame_bytes : (index + 1) * frame_bytes], np.uint8)
        expected = unpack_12bit_reference(packed).reshape(384, 384)
        np.testing.assert_array_equal(src[index], expected)
    frames = src[:]
    assert frames.max() == 4095 and frames.min() > 0  # 12-bit values, not rescaled to 16 bit


def test_phantom_cine_fps_from_timestamps(realdata: Path) -> None:
    path = realdata / "pims-cine-coalescence-9kfps" / "cine_781.cine"
    rec = open_recording(path)
    assert rec.fps_source == "timestamps"
    assert rec.metadata["header_fps"].value == 90000  # saved with decimation 10
    # the stored stamps jitter by 0.2 % on 2 of 14 intervals; their mean rate is within 0.05 %
    assert rec.fps == pytest.approx(9000, rel=1e-3)
    assert np.diff(rec.times_s) == pytest.approx(1 / 9000, rel=3e-3)
    src = rec.frames
    assert (len(src), src.shape, src.dtype, src.bit_depth) == (15, (256, 256), np.uint16, 12)
    frames = src[:]
    assert frames.max() < 4096
    # orientation: frame 0 equals the stored rows read bottom-up (offset table parsed here)
    data = path.read_bytes()
    offsets_at = int(np.frombuffer(data, "<u4", count=1, offset=32)[0])
    first = int(np.frombuffer(data, "<i8", count=1, offset=offsets_at)[0])
    annotation = int(np.frombuffer(data, "<u4", count=1, offset=first)[0])
    stored = np.frombuffer(data, "<u2", count=256 * 256, offset=first + annotation).reshape(256, 256)
    np.testing.assert_array_equal(frames[0], stored[::-1])


def test_phantom_cine_matches_pims(realdata: Path) -> None:
    pims = pytest.importorskip("pims")
    path = realdata / "pims-cine-coalescence-9kfps" / "cine_781.cine"
    reference = pims.Cine(str(path))
    rec = open_recording(path)
    for index in range(len(reference)):
        np.testing.assert_array_equal(rec.frames[index], np.asarray(reference[index]))


@pytest.mark.parametrize(
    ("name", "n_frames", "shape"),
    [("Movie1_drop_generation_pinchoff.mp4", 353, (480, 480)),
     ("Movie6_rebound_oil_coated_slide.mp4", 444, (400, 640))],
)
def test_mp4_playback_fps_refused_then_given(realdata: Path, name: str, n_frames: int, shape) -> None:
    path = realdata / "harris-lowwe-drop-rebound" / name
    with pytest.raises(RecordingError, match=rf"{name}: the file states only a playback rate of 30 fps"):
        open_recording(path)
    rec = open_recording(path, fps=16000)  # README: played at 3/1600 x real speed
    assert (rec.fps, rec.fps_source) == (16000, "cli")
    src = rec.frames
    assert (len(src), src.shape, src.dtype, src.bit_depth) == (n_frames, shape, np.uint8, 8)
    # in order (after the seek back that counting the frames made) and by random access
    # (seeks), the frames must be those a plain sequential decode gives
    wanted = [n_frames - 1, 3, 200, 201, 150]
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
    kept = {}
    for index, frame in enumerate(src):
        ok, reference = capture.read()
        assert ok
        np.testing.assert_array_equal(frame, reference)
        if index in wanted:
            kept[index] = reference
    capture.release()
    for index in wanted:
        np.testing.assert_array_equal(src[index], kept[index])


def test_find_recordings_in_the_licensed_sets(realdata: Path) -> None:
    from tracking.io import find_recordings

    folders = [realdata / name for name in
               ("pymraw-ball-30kfps", "pims-cine-coalescence-9kfps", "harris-lowwe-drop-rebound")]
    found = find_recordings(folders)
    assert [p.name for p in found] == [
        "ball_12bit.mraw", "cine_781.cine",
        "Movie1_drop_generation_pinchoff.mp4", "Movie6_rebound_oil_coated_slide.mp4",
    ]
