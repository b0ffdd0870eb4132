"""Positioned reads of raw frame bytes (MRAW, CINE, uncompressed TIFF).

Frames are read with ``pread`` into fresh arrays instead of through a memory map: pages of
a map stay mapped into the process once touched and count towards its resident memory, so a
read-through of a 2 GB map shows ~2 GB resident (benchmarks/reader_memory.py measures both).
A positioned read costs one system call per frame, keeps nothing of the file mapped, and is
safe to call from several threads at once.

How a positioned read is done is chosen once, at import (:data:`READ_METHOD`): ``os.preadv``
straight into the array where the platform has it (Linux, macOS, the BSDs); else ``os.pread``
and one copy; else (Windows, which has neither) a seek and ``readinto`` under a lock of the
file's own. All three give the same bytes (tests/test_tracking/test_platform_rawfile.py).
"""

from __future__ import annotations

import io
import os
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tracking.errors import RecordingError


def _preadv_into(raw: RawFile, buffer: memoryview, offset: int) -> int:
    return os.preadv(raw._fd, [buffer], offset)


def _pread_into(raw: RawFile, buffer: memoryview, offset: int) -> int:
    got = 0
    while got < len(buffer):  # a read may stop short of what was asked (not at the end)
        chunk = os.pread(raw._fd, len(buffer) - got, offset + got)
        if not chunk:
            break
        buffer[got:got + len(chunk)] = chunk
        got += len(chunk)
    return got


def _seek_readinto(raw: RawFile, buffer: memoryview, offset: int) -> int:
    got = 0
    with raw._lock:  # the file position is shared by the threads reading this file
        raw._stream.seek(offset)
        while got < len(buffer):
            n = raw._stream.readinto(buffer[got:])
            if not n:
                break
            got += n
    return got


def _choose_read() -> tuple[str, Callable[[RawFile, memoryview, int], int]]:
    if hasattr(os, "preadv"):
        return "preadv", _preadv_into
    if hasattr(os, "pread"):
        return "pread", _pread_into
    return "seek+readinto", _seek_readinto


#: How this platform's positioned reads are done: ``"preadv"``, ``"pread"`` or
#: ``"seek+readinto"`` (see the module docstring).
READ_METHOD, _read_into = _choose_read()


class RawFile:
    """A file opened for positioned reads.

    Parameters
    ----------
    path : Path
        The file; opened read-only until :meth:`close`.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        try:  # O_BINARY: Windows would otherwise translate line ends
            self._fd: int | None = os.open(path, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        except OSError as exc:
            raise RecordingError(path, f"cannot open: {exc.strerror}") from exc
        self.size = os.fstat(self._fd).st_size
        # for the seek-and-read fallback: an unbuffered stream on the descriptor, one reader at a time
        self._stream = io.FileIO(self._fd, "rb", closefd=False)
        self._lock = threading.Lock()

    def read(self, offset: int, count: int, dtype: np.dtype | str = np.uint8) -> np.ndarray:
        """Read ``count`` items of ``dtype`` starting at byte ``offset`` into a new 1-D array.

        Raises
        ------
        RecordingError
            The file ends before the last item (a truncated recording).
        """
        if self._fd is None:
            raise RecordingError(self.path, "the recording has been closed")
        out = np.empty(count, dtype=dtype)
        got = _read_into(self, memoryview(out.reshape(-1).view(np.uint8)), offset) if out.nbytes else 0
        if got != out.nbytes:
            raise RecordingError(
                self.path,
                f"file is truncated: {out.nbytes} bytes wanted at offset {offset}, "
                f"only {max(got, 0)} there (file size {self.size} bytes)",
            )
        return out

    def close(self) -> None:
        """Close the file descriptor (idempotent)."""
        if self._fd is not None:
            self._stream.close()  # closefd=False: the descriptor is closed below
            os.close(self._fd)
            self._fd = None


def unpack_12bit(packed: np.ndarray) -> np.ndarray:
    """Unpack big-endian 12-bit pixels (3 bytes -> 2 pixels, Photron / Phantom P12) to uint16.

    Parameters
    ----------
    packed : ndarray of uint8, shape (3 k,)
        ``b0 b1 b2`` holds pixel ``p0 = b0 << 4 | b1 >> 4`` and ``p1 = (b1 & 15) << 8 | b2``.

    Returns
    -------
    ndarray of uint16, shape (2 k,)
        Values in 0..4095.
    """
    # Read each triple twice as a big-endian uint16 (bytes b0 b1, then b1 b2): p0 is the
    # first >> 4, p1 the second & 0xFFF. Strided views, no temporaries: ~1 ms per 1024^2 px.
    packed = np.ascontiguousarray(packed, dtype=np.uint8)
    k = len(packed) // 3
    high = np.ndarray((k,), dtype=">u2", buffer=packed, offset=0, strides=(3,))
    low = np.ndarray((k,), dtype=">u2", buffer=packed, offset=1, strides=(3,))
    out = np.empty(2 * k, dtype=np.uint16)
    np.right_shift(high, 4, out=out[0::2])
    np.bitwise_and(low, 0x0FFF, out=out[1::2])
    return out
