"""Every reader against the same contract: length, shape, dtype, bit depth, exact pixels,
index/slice/list access in any order, iteration, bounds, and no aliasing of the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from io_files import (
    make_frames,
    write_cine,
    write_image_folder,
    write_mraw,
    write_tiff,
    write_video,
)

from tracking.io import ArraySource, FrameSource, open_frames, open_recording

N = 12
SHAPE = (48, 64)


def _frames(bits: int) -> np.ndarray:
    return make_frames(N, SHAPE, bits=bits)


def _mraw(tmp: Path, storage: int, bits: int, header: str = "cihx") -> Path:
    return write_mraw(tmp / "rec", _frames(bits), N, SHAPE, storage, bits, header=header)


def _cine(tmp: Path, bits: int) -> Path:
    return write_cine(tmp / "rec.cine", _frames(bits), 4000, np.arange(N) / 4000, real_bpp=bits)


# name -> (bit depth of the data, writer(tmp_dir, bits) -> path, exact?)
FORMATS = {
    "mraw8": (8, lambda t, b: _mraw(t, 8, b), True),
    "mraw12-packed": (12, lambda t, b: _mraw(t, 12, b), True),
    "mraw16-cih": (16, lambda t, b: _mraw(t, 16, b, header="cih"), True),
    "mraw16-effective12": (12, lambda t, b: _mraw(t, 16, b), True),
    "tiff16": (16, lambda t, b: write_tiff(t / "rec.tif", _frames(b)), True),
    "tiff16-deflate": (16, lambda t, b: write_tiff(t / "rec.tiff", _frames(b), compression="zlib"), True),
    "cine16": (12, _cine, True),
    "cine8": (8, _cine, True),
    "png16-folder": (16, lambda t, b: write_image_folder(t / "rec", _frames(b)), True),
    "tif8-folder": (8, lambda t, b: write_image_folder(t / "rec", _frames(b), ".tif"), True),
    "avi-raw8": (8, lambda t, b: write_video(t / "rec.avi", _frames(b), 0), True),
    "mkv-ffv1-16": (16, lambda t, b: write_video(t / "rec.mkv", _frames(b), "FFV1"), True),
    "avi-mjpeg": (8, lambda t, b: write_video(t / "rec.avi", _frames(b), "MJPG"), False),
}


@pytest.fixture(params=sorted(FORMATS), scope="module")
def recorded(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    bits, writer, exact = FORMATS[request.param]
    source = open_frames(writer(tmp_path_factory.mktemp(request.param), bits))
    truth = _frames(bits)
    yield source, truth, bits, exact
    source.close()


def _assert_frames(got: np.ndarray, truth: np.ndarray, exact: bool) -> None:
    assert got.shape == truth.shape and got.dtype == truth.dtype
    if exact:
        np.testing.assert_array_equal(got, truth)
    else:
        # MJPEG at OpenCV's default quality: mean error ~1 grey level on this scene; 3 levels
        # is far below the ~40-level change of a frame against its neighbours (checked below).
        error = np.abs(got.astype(float) - truth.astype(float))
        assert error.mean() < 3.0


def _closest_truth(frame: np.ndarray, truth: np.ndarray) -> int:
    errors = [np.abs(frame.astype(float) - t.astype(float)).mean() for t in truth]
    return int(np.argmin(errors))


def test_geometry(recorded) -> None:
    source, truth, bits, _ = recorded
    assert isinstance(source, FrameSource)
    assert len(source) == N
    assert source.shape == SHAPE
    assert source.dtype == truth.dtype
    assert source.bit_depth == bits


def test_every_frame_by_index_and_iteration(recorded) -> None:
    source, truth, _, exact = recorded
    _assert_frames(np.stack([source[i] for i in range(N)]), truth, exact)
    _assert_frames(np.stack(list(source)), truth, exact)


def test_random_order_access_returns_the_right_frame(recorded) -> None:
    source, truth, _, exact = recorded
    for index in [7, 2, 3, 11, 0, 10, 5, 4]:  # back and forth: seeks and short skips
        frame = source[index]
        _assert_frames(frame, truth[index], exact)
        assert _closest_truth(frame, truth) == index


def test_slices_lists_and_negative_indices(recorded) -> None:
    source, truth, _, exact = recorded
    _assert_frames(source[2:9:3], truth[2:9:3], exact)
    _assert_frames(source[::-4], truth[::-4], exact)
    _assert_frames(source[[5, 1, 9]], truth[[5, 1, 9]], exact)
    _assert_frames(source[-1], truth[-1], exact)
    assert source[5:5].shape == (0, *SHAPE)
    with pytest.raises(IndexError):
        source[N]
    with pytest.raises(IndexError):
        source[-N - 1]


def test_frames_do_not_alias_the_file(recorded) -> None:
    source, _, _, _ = recorded
    frame = source[3]
    before = frame.copy()
    frame[...] = 0
    np.testing.assert_array_equal(source[3], before)


def test_array_source_meets_the_contract() -> None:
    truth = make_frames(N, SHAPE, bits=12)
    source = ArraySource(truth, bit_depth=12)
    assert (len(source), source.shape, source.dtype, source.bit_depth) == (N, SHAPE, np.uint16, 12)
    np.testing.assert_array_equal(source[[3, 1]], truth[[3, 1]])
    np.testing.assert_array_equal(np.stack(list(source)), truth)
    assert source.timestamps_s is None


@pytest.mark.parametrize(
    ("frames", "kwargs", "message"),
    [
        (np.zeros((4, 5)), {}, "shape"),
        (np.zeros((0, 4, 5)), {}, "at least one"),
        (np.zeros((2, 4, 5), dtype=np.int16), {}, "unsigned"),
        (np.full((2, 4, 5), 5000, dtype=np.uint16), {"bit_depth": 12}, "beyond 12-bit"),
        (np.zeros((2, 4, 5), dtype=np.uint8), {"bit_depth": 9}, "does not fit"),
    ],
)
def test_array_source_rejects_bad_arrays(frames, kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        ArraySource(frames, **kwargs)


def test_cine_timestamps_give_times_and_fps(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    stamps = np.arange(N) / 2500 + 0.3  # saved decimated: header says 25 kfps
    path = write_cine(tmp_path / "rec.cine", frames, 25000, stamps)
    rec = open_recording(path)
    # TIME64 resolution is 2**-32 s; 1e-9 s is far below one frame period (400 us)
    np.testing.assert_allclose(rec.frames.timestamps_s, stamps - stamps[0], atol=1e-9)
    np.testing.assert_allclose(rec.times_s, stamps - stamps[0], atol=1e-9)
    # stamps are rounded to 2**-32 s (0.23 ns): over the 4.4 ms span that is < 1e-7 relative
    assert rec.fps == pytest.approx(2500, rel=1e-7)
    assert rec.fps_source == "timestamps"
    assert rec.metadata["header_fps"].value == 25000
    assert rec.metadata["exposure_s"].value == pytest.approx(10e-6)


def test_cine_header_fps_kept_when_timestamps_agree(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    path = write_cine(tmp_path / "rec.cine", frames, 4000, np.arange(N) / 4000 * 1.001)
    rec = open_recording(path)
    assert (rec.fps, rec.fps_source) == (4000, "header")


def test_user_fps_replaces_timestamps_in_times(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    path = write_cine(tmp_path / "rec.cine", frames, 25000, np.arange(N) / 2500)
    rec = open_recording(path, fps=5000)
    np.testing.assert_allclose(rec.times_s, np.arange(N) / 5000)


def test_mraw_save_step_divides_the_record_rate(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=8)
    path = write_mraw(tmp_path / "rec", frames, N, SHAPE, 8, header="cih", record_rate=60000, skip=15)
    rec = open_recording(path)
    assert (rec.fps, rec.fps_source) == (4000, "header")
    assert rec.metadata["exposure_s"].value == pytest.approx(1 / 50000)


def test_header_path_opens_the_mraw(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    write_mraw(tmp_path / "rec", frames, N, SHAPE, 12)
    source = open_frames(tmp_path / "rec.cihx")
    assert source.path == tmp_path / "rec.mraw"
    np.testing.assert_array_equal(source[4], frames[4])


def test_tiff_states_fps_and_bit_depth(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    path = write_tiff(tmp_path / "rec.tif", frames, metadata={"fps": 4000.0, "bit_depth": 12})
    rec = open_recording(path)
    assert (rec.fps, rec.fps_source, rec.frames.bit_depth) == (4000, "header", 12)
    imagej = write_tiff(tmp_path / "ij.tif", frames, imagej=True, metadata={"finterval": 1 / 8000})
    assert open_recording(imagej).fps == pytest.approx(8000)


def test_video_frames_in_order_use_no_seek(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import cv2

    frames = make_frames(40, SHAPE, bits=8)
    path = write_video(tmp_path / "rec.avi", frames, 0)
    source = open_frames(path)
    seeks = []
    original_set = cv2.VideoCapture.set

    def counting_set(self, prop, value):
        if prop == cv2.CAP_PROP_POS_FRAMES:
            seeks.append(value)
        return original_set(self, prop, value)

    monkeypatch.setattr(cv2.VideoCapture, "set", counting_set)
    for index in range(40):
        np.testing.assert_array_equal(source[index], frames[index])
    np.testing.assert_array_equal(source[30], frames[30])  # cached: no seek back
    assert seeks == []
    np.testing.assert_array_equal(source[2], frames[2])  # a jump back seeks once
    assert seeks == [2]


def test_image_folder_with_gaps_keeps_camera_numbers(tmp_path: Path) -> None:
    import cv2

    frames = make_frames(4, SHAPE)
    folder = tmp_path / "every_10th"
    folder.mkdir()
    for number, frame in zip([0, 10, 20, 21], frames):
        cv2.imwrite(str(folder / f"{number:04d}.png"), frame)
    rec = open_recording(folder, fps=1000)
    np.testing.assert_array_equal(rec.frames.frame_numbers, [0, 10, 20, 21])
    np.testing.assert_allclose(rec.times_s, [0, 0.010, 0.020, 0.021])
    np.testing.assert_array_equal(rec.frames[2], frames[2])


def test_contiguous_numbers_are_implicit(tmp_path: Path) -> None:
    rec = open_recording(write_image_folder(tmp_path / "rec", _frames(8)), fps=1000)
    assert rec.frames.frame_numbers is None
    np.testing.assert_allclose(rec.times_s, np.arange(N) / 1000)


def test_mraw_effective_bits_in_the_high_end(tmp_path: Path) -> None:
    """12 effective bits stored in the upper bits of 16: values span 16 bits, kept raw."""
    frames = (make_frames(N, SHAPE, bits=12) << 4).astype(np.uint16)
    path = write_mraw(tmp_path / "rec", frames, N, SHAPE, 16, 12, side="Higher")
    source = open_frames(path)
    assert source.bit_depth == 16
    np.testing.assert_array_equal(source[3], frames[3])


def test_old_cine_setup_gives_the_16_bit_frame_rate(tmp_path: Path) -> None:
    frames = make_frames(N, SHAPE, bits=12)
    path = write_cine(tmp_path / "old.cine", frames, 4000, np.arange(N) / 4000, setup_length=400)
    rec = open_recording(path)
    assert (rec.fps, rec.fps_source, rec.frames.bit_depth) == (4000, "header", 16)
    assert "exposure_s" not in rec.metadata
    np.testing.assert_array_equal(rec.frames[5], frames[5])
