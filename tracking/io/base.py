"""The lazy frame-source contract every reader implements.

A :class:`FrameSource` is a read-only, indexable sequence of 2-D grey frames. Readers implement
four things (:meth:`FrameSource._read_frame`, ``__len__`` via ``n_frames``, ``shape``, ``dtype``);
indexing, slicing, iteration and bounds checks live here once. Frames are decoded only when
asked for, so opening a 2 GB recording costs a header read.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from tracking.errors import RecordingError


class FrameSource(ABC):
    """Read-only sequence of 2-D grey frames, decoded on demand.

    Subclasses set ``path``, ``_n_frames``, ``_shape`` (rows, cols), ``_dtype`` and
    ``_bit_depth`` in their constructor and implement :meth:`_read_frame`. They may override
    :meth:`_read_many` when a batch read is cheaper than a loop (memory maps, sequential
    decoders) and fill ``_header`` with what the file itself says (see :attr:`header`).

    Indexing
    --------
    ``src[i]`` returns one frame, shape (rows, cols); negative ``i`` counts from the end.
    ``src[a:b:c]`` and ``src[[i, j, ...]]`` return a new array, shape (n, rows, cols).
    Returned arrays never alias the file: they may be written to freely.
    """

    path: Path | None = None
    _n_frames: int
    _shape: tuple[int, int]
    _dtype: np.dtype
    _bit_depth: int
    _header: dict[str, Any]
    _timestamps_s: np.ndarray | None = None
    _frame_numbers: np.ndarray | None = None

    # -- what a reader implements ---------------------------------------------------------
    @abstractmethod
    def _read_frame(self, index: int) -> np.ndarray:
        """Decode frame ``index`` (0 <= index < len(self)) into a new (rows, cols) array."""

    def _read_many(self, indices: np.ndarray) -> np.ndarray:
        """Decode several frames; the default loops over :meth:`_read_frame`."""
        out = np.empty((len(indices), *self._shape), dtype=self._dtype)
        for k, index in enumerate(indices):
            out[k] = self._read_frame(int(index))
        return out

    # -- the public contract --------------------------------------------------------------
    def __len__(self) -> int:
        return self._n_frames

    @property
    def shape(self) -> tuple[int, int]:
        """Frame shape (rows, cols) in pixels."""
        return self._shape

    @property
    def dtype(self) -> np.dtype:
        """NumPy dtype of one frame (uint8 or uint16 for camera data)."""
        return self._dtype

    @property
    def bit_depth(self) -> int:
        """Significant bits per pixel (e.g. 12 for 12-bit data in uint16); values < 2**bit_depth."""
        return self._bit_depth

    @property
    def timestamps_s(self) -> np.ndarray | None:
        """Per-frame capture times in s relative to frame 0 (shape (n,)), or None.

        Only formats that store a time per frame (Phantom CINE) have them.
        """
        if self._timestamps_s is None:
            return None
        return self._timestamps_s.copy()

    @property
    def frame_numbers(self) -> np.ndarray | None:
        """The camera's number of every frame (shape (n,), increasing), or None if implicit.

        Set where the file names the frames and the numbers may have gaps (a folder holding
        every 10th exported image): frame ``i`` was taken ``frame_numbers[i] -
        frame_numbers[0]`` camera periods after frame 0.
        """
        if self._frame_numbers is None:
            return None
        return self._frame_numbers.copy()

    @property
    def header(self) -> Mapping[str, Any]:
        """What the file itself states, as metadata keys (read-only).

        Possible keys: ``fps`` (camera frame rate in Hz, trusted), ``fps_source`` ("header"
        or "timestamps"), ``container_fps`` (a video container's *playback* rate in Hz,
        never trusted), ``exposure_s``, ``header_fps`` (the header's rate when timestamps
        overrode it), and format-specific informational keys (``camera``, ``start_frame``...).
        """
        return MappingProxyType(getattr(self, "_header", {}))

    def __getitem__(self, key: int | slice | Any) -> np.ndarray:
        if isinstance(key, (int, np.integer)):
            return self._read_frame(self._normalise_index(int(key)))
        if isinstance(key, slice):
            indices = np.arange(*key.indices(self._n_frames))
        else:
            indices = np.asarray(key)
            if indices.ndim != 1 or not np.issubdtype(indices.dtype, np.integer):
                raise TypeError(
                    f"frame index must be an int, a slice or a 1-D sequence of ints, got {key!r}"
                )
            indices = np.array([self._normalise_index(int(i)) for i in indices], dtype=np.int64)
        if len(indices) == 0:
            return np.empty((0, *self._shape), dtype=self._dtype)
        return self._read_many(indices)

    def __iter__(self) -> Iterator[np.ndarray]:
        for index in range(self._n_frames):
            yield self._read_frame(index)

    def prefetch(self, start: int) -> None:
        """Hint that frames ``start``, ``start + 1``, ... will be asked for next, in order.

        A source that must decode (a video) may start decoding them on a worker thread while
        the caller does other work; the default does nothing. Frames are still handed out only
        when asked for, so the hint never changes what is read. ``start >= len(self)`` says
        that no frame will be asked for any more (a tracker that stopped): decoding ahead stops.

        Parameters
        ----------
        start : int
            The next frame the caller will ask for; ``len(self)`` or more for none.
        """

    def close(self) -> None:
        """Release file handles (memory maps, decoders); the source is unusable afterwards."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        where = f" {self.path}" if self.path is not None else ""
        return (
            f"<{type(self).__name__}{where}: {self._n_frames} frames of "
            f"{self._shape[0]}x{self._shape[1]} {self._dtype} ({self._bit_depth}-bit)>"
        )

    # -- helpers for readers --------------------------------------------------------------
    def _normalise_index(self, index: int) -> int:
        n = self._n_frames
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError(f"frame {index} out of range for a recording of {n} frames")
        return index

    def _error(self, problem: str) -> RecordingError:
        return RecordingError(self.path if self.path is not None else "<memory>", problem)


def bit_depth_of(dtype: np.dtype) -> int:
    """Bits of an unsigned integer dtype (8, 16); the default bit depth of a frame dtype."""
    return int(np.dtype(dtype).itemsize * 8)


class ArraySource(FrameSource):
    """Frames held in memory: a (n, rows, cols) array (tests, the synthetic camera).

    Parameters
    ----------
    frames : array_like, shape (n, rows, cols)
        Grey frames; unsigned integer or float. Not copied.
    bit_depth : int, optional
        Significant bits per pixel; default: all bits of an unsigned integer dtype, 16 for
        float data. Must not exceed the dtype's width, and integer values must fit in it.
    timestamps_s : array_like, shape (n,), optional
        Capture times in s; shifted so that frame 0 is at 0.
    """

    def __init__(
        self,
        frames: np.ndarray,
        bit_depth: int | None = None,
        timestamps_s: np.ndarray | None = None,
    ) -> None:
        array = np.asarray(frames)
        if array.ndim != 3:
            raise ValueError(
                f"frames must have shape (n, rows, cols), got an array of shape {array.shape}"
            )
        if array.shape[0] == 0:
            raise ValueError("frames must hold at least one frame")
        kind = array.dtype.kind
        if kind not in "uf":
            raise ValueError(f"frames must be unsigned integers or floats, got dtype {array.dtype}")
        width = bit_depth_of(array.dtype) if kind == "u" else 16
        if bit_depth is None:
            bit_depth = width
        if not 1 <= bit_depth <= width:
            raise ValueError(f"bit_depth {bit_depth} does not fit dtype {array.dtype}")
        if kind == "u" and bit_depth < width and int(array.max()) >= 2**bit_depth:
            raise ValueError(f"frame values reach {int(array.max())}, beyond {bit_depth}-bit")
        self._frames = array
        self._n_frames = array.shape[0]
        self._shape = (int(array.shape[1]), int(array.shape[2]))
        self._dtype = array.dtype
        self._bit_depth = int(bit_depth)
        self._header = {}
        if timestamps_s is not None:
            stamps = np.asarray(timestamps_s, dtype=float)
            if stamps.shape != (self._n_frames,):
                raise ValueError(
                    f"timestamps_s must have shape ({self._n_frames},), got {stamps.shape}"
                )
            self._timestamps_s = stamps - stamps[0]

    def _read_frame(self, index: int) -> np.ndarray:
        return self._frames[index].copy()

    def _read_many(self, indices: np.ndarray) -> np.ndarray:
        return self._frames[indices]
