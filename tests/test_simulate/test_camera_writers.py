"""Writers: AVI with a wrong 30 fps header, ImageJ TIFF, Photron MRAW + .cihx; sidecar, truth."""

from __future__ import annotations

import importlib.util
import json
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
import tifffile

from simulate.camera.compose import TRUTH_COLUMNS, DropSpec, render_motion
from simulate.camera.settings import CameraSettings
from simulate.camera.writers import (ffmpeg_executable, pack_12bit, write_avi,
                                     write_avi_ffmpeg, write_mraw, write_tiff)

from camera_motions import KinkedMotion

SMALL = CameraSettings(cols=128, col_centre_px=63.6, max_frames=40)


def _unpack_12bit(raw: bytes, shape: tuple[int, ...]) -> np.ndarray:
    """Reference unpacker written from Photron's layout (independent of the writer)."""
    b = np.frombuffer(raw, dtype=np.uint8).reshape(-1, 3).astype(np.uint16)
    out = np.empty((b.shape[0], 2), dtype=np.uint16)
    out[:, 0] = (b[:, 0] << 4) | (b[:, 1] >> 4)
    out[:, 1] = ((b[:, 1] & 0xF) << 8) | b[:, 2]
    return out.reshape(shape)


@pytest.fixture(scope="module")
def drop12():
    camera = SMALL.replace(bit_depth=12)
    motion = KinkedMotion()
    return render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6,
                                          v_impact_m_s=motion.v), camera, seed=5)


def test_12bit_packing_round_trips() -> None:
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 4096, size=(3, 4, 6), dtype=np.uint16)
    assert np.array_equal(_unpack_12bit(pack_12bit(frames), frames.shape), frames)
    with pytest.raises(ValueError, match="4095"):
        pack_12bit(np.full((1, 2, 2), 4096, dtype=np.uint16))


def test_mraw_and_cihx_match_photron_layout(tmp_path: Path, drop12) -> None:
    frames = drop12.frames
    path = write_mraw(frames, tmp_path / "d.mraw", fps=4000.0, exposure_s=50e-6, bit_depth=12)
    assert path.stat().st_size == frames.size * 3 // 2
    assert np.array_equal(_unpack_12bit(path.read_bytes(), frames.shape), frames)
    raw = (tmp_path / "d.cihx").read_bytes()
    assert raw.startswith(b"!!! This file can not be edited. !!!")
    root = ElementTree.fromstring(raw[raw.find(b"<cih>"): raw.rfind(b"</cih>") + 6])
    assert root.findtext("recordInfo/recordRate") == "4000"
    assert root.findtext("recordInfo/shutterSpeedNsec") == "50000"
    assert root.findtext("frameInfo/totalFrame") == str(len(frames))
    assert root.findtext("imageDataInfo/colorInfo/bit") == "12"
    assert root.findtext("imageDataInfo/resolution/width") == str(frames.shape[2])


def test_tiff_keeps_12bit_values_and_frame_interval(tmp_path: Path, drop12) -> None:
    path = write_tiff(drop12.frames, tmp_path / "d.tif", fps=4000.0, mm_per_px=0.025)
    with tifffile.TiffFile(path) as tif:
        assert np.array_equal(tif.asarray(), drop12.frames)
        assert tif.imagej_metadata["finterval"] == pytest.approx(1 / 4000.0)


def test_avi_is_mjpeg_with_a_wrong_playback_rate(tmp_path: Path) -> None:
    camera = SMALL
    motion = KinkedMotion()
    drop = render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6,
                                          v_impact_m_s=motion.v), camera, seed=2)
    path = write_avi(drop.frames, tmp_path / "d.avi")
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
    assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(30.0)
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == len(drop.frames)
    fourcc = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode()
    assert fourcc == "MJPG"
    ok, first = capture.read()
    capture.release()
    assert ok
    first = first if first.ndim == 2 else first[..., 0]
    # FFmpeg MJPEG on a noisy 8-bit image: measured 2.2 grey levels mean absolute error;
    # 3 allows for the scene, and fails for a wrong frame or a broken decode
    error = np.abs(first.astype(int) - drop.frames[0]).mean()
    assert error < 3.0
    with pytest.raises(ValueError, match="8-bit"):
        write_avi(drop.frames.astype(np.uint16), tmp_path / "e.avi")


def _decoded(path: Path) -> tuple[list[np.ndarray], float, str]:
    """All frames of an AVI as OpenCV decodes them (grey), its container fps and fourcc."""
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
    fps = capture.get(cv2.CAP_PROP_FPS)
    fourcc = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode()
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame if frame.ndim == 2 else frame[..., 0])
    capture.release()
    return frames, fps, fourcc


def test_ffmpeg_avi_decodes_with_opencv_at_an_odd_frame_size(tmp_path: Path) -> None:
    try:
        ffmpeg_executable()
    except OSError as exc:
        pytest.skip(str(exc))
    camera = SMALL.replace(rows=251, cols=127, col_centre_px=63.2, max_frames=20,
                           approach_frames=6)
    motion = KinkedMotion()
    drop = render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6,
                                          v_impact_m_s=motion.v), camera, seed=2)
    frames, fps, fourcc = _decoded(write_avi_ffmpeg(drop.frames, tmp_path / "f.avi"))
    assert len(frames) == len(drop.frames) and fps == pytest.approx(30.0) and fourcc == "MJPG"
    assert frames[0].shape == (251, 127)  # FFmpeg keeps odd sizes
    # quantiser 5 on a noisy 8-bit image: measured 1.7 grey levels mean absolute error (OpenCV
    # 1.5); 3.5 fails for a wrong frame or a shifted decode
    assert np.abs(frames[7].astype(int) - drop.frames[7]).mean() < 3.5
    # OpenCV's writer crops an odd frame by its last row and column, it does not resample
    cropped, _, _ = _decoded(write_avi(drop.frames, tmp_path / "o.avi"))
    assert cropped[0].shape == (250, 126) and len(cropped) == len(drop.frames)
    assert np.abs(cropped[7].astype(int) - drop.frames[7, :250, :126]).mean() < 3.5
    with pytest.raises(ValueError, match="quality"):
        write_avi_ffmpeg(drop.frames, tmp_path / "q.avi", quality=40)


def test_write_drop_files_round_trip_through_tracking_io(tmp_path: Path) -> None:
    pytest.importorskip("simulate.integrate")
    from simulate.camera import render_drop, write_drop
    from simulate.params import ImpactParams

    if importlib.util.find_spec("tracking.io") is None:
        pytest.skip("tracking.io not available")
    from tracking.io import open_recording

    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    drop = render_drop(params, SMALL.replace(bit_depth=12), seed=1)
    for fmt in ("tiff", "mraw"):
        path = write_drop(drop, tmp_path / f"drop_{fmt}", fmt=fmt)
        recording = open_recording(path)
        assert recording.fps == pytest.approx(4000.0)
        assert recording.mm_per_px == pytest.approx(0.025)
        assert len(recording.frames) == len(drop.frames)
        assert np.array_equal(recording.frames[5], drop.frames[5])
    for bits, frames in ((16, drop.frames), (8, (drop.frames >> 4).astype(np.uint8))):
        path = write_mraw(frames, tmp_path / f"d{bits}.mraw", fps=4000.0, exposure_s=50e-6,
                          bit_depth=bits)
        recording = open_recording(path, mm_per_px=0.025)
        assert recording.fps == pytest.approx(4000.0) and recording.fps_source == "header"
        assert np.array_equal(recording.frames[3], frames[3])
    drop8 = render_drop(params, SMALL, seed=1)
    avi = open_recording(write_drop(drop8, tmp_path / "drop_avi", fmt="avi"))
    assert avi.fps == pytest.approx(4000.0) and avi.fps_source == "sidecar"  # not the 30 fps
    assert len(avi.frames) == len(drop8.frames)
    assert np.abs(avi.frames[5].astype(int) - drop8.frames[5]).mean() < 3.0  # MJPEG, as above
    truth = pd.read_csv(tmp_path / "drop_mraw.truth.csv")
    assert tuple(truth.columns) == TRUTH_COLUMNS
    summary = json.loads((tmp_path / "drop_mraw.truth.json").read_text())
    assert summary["e_n"] == pytest.approx(drop.summary["e_n"])
    sidecar = json.loads((tmp_path / "drop_mraw.json").read_text())
    assert sidecar["layer_thickness_mm"] == pytest.approx(0.2)
