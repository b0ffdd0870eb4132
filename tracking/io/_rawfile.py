"""Positioned reads of raw frame bytes (MRAW, CINE, uncompressed TIFF).

Frames are read with ``pread`` into fresh arrays instead of through a memory map: pages of
a map stay mapped into the process once touched and count towards its resident memory, so a
read-through of a 2 GB map shows ~2 GB resident (benchmarks/reader_memory.py measures both).
A positioned read costs one system call per frame, keeps nothing of the file mapped, and is
safe to call from several threads at once.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from tracking.errors import RecordingError


class RawFile:
    """A file opened for positioned reads.

    Parameters
    ----------
    path : Path
        The file; opened read-only until :meth:`close`.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self._fd: int | None = os.open(path, os.O_RDONLY)
        except OSError as exc:
            raise RecordingError(path, f"cannot open: {exc.strerror}") from exc
        self.size = os.fstat(self._fd).st_size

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
        got = os.preadv(self._fd, [out], offset) if out.nbytes else 0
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
    triples = packed.reshape(-1, 3).astype(np.uint16)
    out = np.empty(2 * len(triples), dtype=np.uint16)
    out[0::2] = (triples[:, 0] << 4) | (triples[:, 1] >> 4)
    out[1::2] = ((triples[:, 1] & 0x0F) << 8) | triples[:, 2]
    return out
