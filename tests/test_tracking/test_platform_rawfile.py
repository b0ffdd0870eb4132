"""Positioned reads on every platform: the fallbacks of tracking/io/_rawfile.py give the bytes
``os.preadv`` gives (Windows has neither ``preadv`` nor ``pread``: MRAW, CINE and uncompressed
TIFF frames are read there with a seek and ``readinto``)."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest
from io_files import make_frames, write_cine, write_mraw, write_tiff

from tracking.errors import RecordingError
from tracking.io import _rawfile, open_frames
from tracking.io._rawfile import RawFile

METHODS = {
    "preadv": _rawfile._preadv_into,
    "pread": _rawfile._pread_into,
    "seek+readinto": _rawfile._seek_readinto,
}


def _available(name: str) -> bool:
    return name == "seek+readinto" or hasattr(os, name)


@pytest.fixture(params=sorted(METHODS))
def method(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every read of the test done the given way (where this platform has it)."""
    if not _available(request.param):
        pytest.skip(f"os.{request.param} does not exist here")
    monkeypatch.setattr(_rawfile, "_read_into", METHODS[request.param])
    return request.param


def test_the_method_is_chosen_once_for_the_platform() -> None:
    expected = "preadv" if hasattr(os, "preadv") else "pread" if hasattr(os, "pread") else "seek+readinto"
    assert _rawfile.READ_METHOD == expected
    assert _rawfile._read_into is METHODS[expected]


@pytest.mark.parametrize("dtype", ["u1", "<u2", ">u2", "<f4"])
def test_every_method_reads_the_same_bytes(tmp_path: Path, method: str, dtype: str) -> None:
    data = np.random.default_rng(3).integers(0, 256, 10_000, dtype=np.uint8).tobytes()
    path = tmp_path / "raw.bin"
    path.write_bytes(data)
    raw = RawFile(path)
    try:
        for offset, count in [(0, 1), (17, 100), (1, 2_000), (9_000 - 8, 4)]:
            got = raw.read(offset, count, dtype)
            size = np.dtype(dtype).itemsize
            np.testing.assert_array_equal(got, np.frombuffer(data[offset:offset + count * size], dtype))
            assert got.dtype == np.dtype(dtype) and got.shape == (count,)
        assert raw.read(5, 0).size == 0
        with pytest.raises(RecordingError, match="truncated"):
            raw.read(9_990, 20)
        with pytest.raises(RecordingError, match="truncated"):
            raw.read(20_000, 1)
    finally:
        raw.close()
    with pytest.raises(RecordingError, match="closed"):
        raw.read(0, 1)


def test_the_seek_fallback_is_safe_from_several_threads(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_rawfile, "_read_into", _rawfile._seek_readinto)
    data = np.arange(200_000, dtype="<u4")
    path = tmp_path / "raw.bin"
    path.write_bytes(data.tobytes())
    raw = RawFile(path)
    errors: list[str] = []

    def reader(seed: int) -> None:
        rng = np.random.default_rng(seed)
        for _ in range(300):
            start = int(rng.integers(0, 199_000))
            got = raw.read(4 * start, 1_000, "<u4")
            if not np.array_equal(got, data[start:start + 1_000]):
                errors.append(f"thread {seed}: wrong bytes at item {start}")

    threads = [threading.Thread(target=reader, args=(seed,)) for seed in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    raw.close()
    assert not errors


def _recordings(tmp: Path) -> dict[str, tuple[Path, np.ndarray]]:
    frames12 = make_frames(6, (24, 40), bits=12)
    frames8 = make_frames(6, (24, 40), bits=8)
    return {
        "mraw12": (write_mraw(tmp / "rec12", frames12, 6, (24, 40), 12), frames12),
        "mraw16": (write_mraw(tmp / "rec16", frames12, 6, (24, 40), 16, 12), frames12),
        "cine": (write_cine(tmp / "rec.cine", frames12, 4000, np.arange(6) / 4000), frames12),
        "tiff": (write_tiff(tmp / "rec.tif", frames8), frames8),
    }


def test_recordings_read_through_the_fallbacks_give_the_same_frames(tmp_path: Path, method: str) -> None:
    for name, (path, truth) in _recordings(tmp_path).items():
        with open_frames(path) as source:
            for index in (0, 5, 2):
                np.testing.assert_array_equal(source[index], truth[index], err_msg=f"{name} frame {index}")
