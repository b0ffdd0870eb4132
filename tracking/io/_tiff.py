"""Multi-page TIFF stacks (every camera's export, Fiji, the synthetic camera).

Uncompressed stacks whose frames lie contiguously in the file (tifffile's ``series.dataoffset``)
are read by position, one frame per system call; other stacks (compressed, scattered pages)
are decoded page by page through tifffile.

What the file itself may state, used as "header" metadata: ``fps`` from tifffile's shaped
metadata (``imwrite(..., metadata={"fps": 4000})``) or from ImageJ's ``finterval`` (s);
``bit_depth`` from shaped metadata (12-bit data in a 16-bit TIFF).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import tifffile

from tracking.errors import RecordingError
from tracking.io._rawfile import RawFile
from tracking.io.base import FrameSource, bit_depth_of


def open_tiff(path: Path) -> tifffile.TiffFile:
    """Open a TIFF with tifffile, turning every failure into a :class:`RecordingError`."""
    if path.stat().st_size == 0:
        raise RecordingError(path, "file is empty")
    try:
        return tifffile.TiffFile(path)
    except Exception as exc:  # tifffile raises TiffFileError, ValueError, struct.error ...
        raise RecordingError(path, f"not a readable TIFF: {exc}") from exc


def grey_frame_shape(path: Path, shape: tuple[int, ...], colour: bool) -> tuple[int, int, int]:
    """(n, rows, cols) of a grey stack; a single 2-D image is one frame.

    ``colour`` says that the last axis holds colour samples (then the data is rejected).
    """
    if not colour and len(shape) == 2:
        return (1, int(shape[0]), int(shape[1]))
    if not colour and len(shape) == 3:
        return (int(shape[0]), int(shape[1]), int(shape[2]))
    raise RecordingError(
        path, f"expected grey frames (n, rows, cols), found image data of shape {shape}"
    )


class TiffSource(FrameSource):
    """Frames of a multi-page TIFF (see the module docstring).

    Parameters
    ----------
    path : Path
        The ``.tif``/``.tiff`` file.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._raw: RawFile | None = None
        self._tif: tifffile.TiffFile | None = None
        tif = open_tiff(path)
        try:
            series = tif.series[0]
            n, rows, cols = grey_frame_shape(path, tuple(series.shape), "S" in series.axes)
            dtype = np.dtype(series.dtype)
            if dtype.kind not in "ui":
                raise RecordingError(path, f"frames must be integer grey values, got {dtype}")
            self._n_frames, self._shape = n, (rows, cols)
            self._dtype = dtype.newbyteorder("=")
            self._header, bits = _tiff_header(tif)
            self._bit_depth = bits or bit_depth_of(dtype)
            offset = series.dataoffset
        except RecordingError:
            tif.close()
            raise
        except Exception as exc:
            tif.close()
            raise RecordingError(path, f"cannot read the TIFF structure: {exc}") from exc
        if offset is not None:
            tif.close()
            self._offset = int(offset)
            self._file_dtype = dtype.newbyteorder(tif.byteorder)
            self._raw = RawFile(path)
            needed = self._offset + n * rows * cols * dtype.itemsize
            if self._raw.size < needed:
                self._raw.close()
                raise RecordingError(
                    path,
                    f"file is truncated: {n} frames need {needed} bytes, the file holds "
                    f"{self._raw.size}",
                )
        else:
            self._tif = tif
            try:
                self._read_frame(n - 1)  # fail now, not mid-run, on a truncated or odd file
            except RecordingError:
                self.close()
                raise

    def _read_frame(self, index: int) -> np.ndarray:
        if self._raw is not None:
            pixels = self._shape[0] * self._shape[1]
            offset = self._offset + index * pixels * self._file_dtype.itemsize
            frame = self._raw.read(offset, pixels, self._file_dtype)
            return frame.reshape(self._shape).astype(self._dtype, copy=False)
        if self._tif is None:
            raise self._error("the recording has been closed")
        try:
            frame = self._tif.asarray(key=index, series=0)
        except Exception as exc:
            raise self._error(f"cannot decode frame {index}: {exc}") from exc
        return np.asarray(frame, dtype=self._dtype).reshape(self._shape)

    def close(self) -> None:
        if self._raw is not None:
            self._raw.close()
        if self._tif is not None:
            self._tif.close()
            self._tif = None


def _tiff_header(tif: tifffile.TiffFile) -> tuple[dict[str, Any], int | None]:
    """Frame rate and bit depth the TIFF states, if any."""
    header: dict[str, Any] = {}
    bits: int | None = None
    shaped = tif.shaped_metadata[0] if tif.shaped_metadata else {}
    imagej = tif.imagej_metadata or {}
    fps = shaped.get("fps")
    if fps is None and imagej.get("finterval"):
        fps = 1.0 / float(imagej["finterval"])
    if isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0:
        header["fps"] = float(fps)
    if isinstance(shaped.get("bit_depth"), int):
        bits = int(shaped["bit_depth"])
    return header, bits
