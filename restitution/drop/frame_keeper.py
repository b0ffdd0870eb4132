"""Keep the frames the tracker reads, so a drop's overlay figure decodes none of them again.

A video decoder reads forward: after tracking, the overlay's key frames (approach, contact,
rupture, rebound) would each cost a seek and a decode again, ~2.5 ms a frame on the lab's
MJPEG files, as much as the figure itself. :func:`keep_frames` wraps a recording's frame
source so that every frame handed out is also remembered (up to a byte budget); what is not
remembered is read from the source as before.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from tracking.io import FrameSource, Recording

#: Most bytes of frames remembered per recording (the lab's drops: ~50-150 frames of 128 KiB)
KEEP_BYTES = 64 * 2**20


class KeptFrames(FrameSource):
    """A frame source handing out another's frames and remembering them.

    The frames are kept as handed out, not copied: the tracker reads them and never writes to
    them. Frames beyond ``budget_bytes`` are not kept (they are read again when asked for).

    Parameters
    ----------
    source : FrameSource
        The recording's frames.
    budget_bytes : int
        Most bytes of frames kept.
    """

    def __init__(self, source: FrameSource, budget_bytes: int = KEEP_BYTES) -> None:
        self._source = source
        self.path = source.path
        self._n_frames = len(source)
        self._shape = source.shape
        self._dtype = source.dtype
        self._bit_depth = source.bit_depth
        self._kept: dict[int, np.ndarray] = {}
        self._room = budget_bytes

    def _read_frame(self, index: int) -> np.ndarray:
        kept = self._kept.get(index)
        if kept is not None:
            return kept.copy()
        frame = self._source[index]
        if frame.nbytes <= self._room:
            self._kept[index] = frame
            self._room -= frame.nbytes
        return frame

    @property
    def kept(self) -> frozenset[int]:
        """Indices of the frames remembered."""
        return frozenset(self._kept)

    @property
    def timestamps_s(self) -> np.ndarray | None:
        return self._source.timestamps_s

    @property
    def frame_numbers(self) -> np.ndarray | None:
        return self._source.frame_numbers

    @property
    def header(self) -> Mapping[str, Any]:
        return self._source.header

    def prefetch(self, start: int) -> None:
        self._source.prefetch(start)

    def close(self) -> None:
        self._kept.clear()
        self._source.close()


def keep_frames(recording: Recording, budget_bytes: int = KEEP_BYTES) -> Recording:
    """The same recording, its frames remembered as they are read (see :class:`KeptFrames`).

    Parameters
    ----------
    recording : Recording
        An open recording; closing either closes both.
    budget_bytes : int
        Most bytes of frames kept.

    Returns
    -------
    Recording
    """
    return replace(recording, frames=KeptFrames(recording.frames, budget_bytes))
