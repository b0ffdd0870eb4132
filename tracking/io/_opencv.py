"""Video containers (AVI, MP4, MOV, MKV) through OpenCV's FFmpeg backend.

Decoded with ``CAP_PROP_CONVERT_RGB = 0`` so grey data stays what the codec stored: 8-bit for
MJPEG/H.264 (the luma plane), 16-bit exact for FFV1 ``gray16le``. Colour-only codecs give
three channels, which are converted to grey.

Access: frames asked for in order are decoded sequentially; a jump of up to
``SKIP_BY_DECODING`` frames forward is decoded through; longer jumps and any jump back seek.
The last ``CACHE_FRAMES`` decoded frames are kept, so a tracker looking back a few frames
does not trigger a seek.

The container's frame rate is a *playback* rate (camera exports write 30 fps for a 4000 fps
recording); it is reported as ``container_fps`` and never used as the recording fps.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np

from tracking.errors import RecordingError
from tracking.io.base import FrameSource, bit_depth_of

SKIP_BY_DECODING = 32
CACHE_FRAMES = 16


class VideoSource(FrameSource):
    """Frames of a video file decoded by OpenCV (see the module docstring).

    Parameters
    ----------
    path : Path
        The video file.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        if path.stat().st_size == 0:
            raise RecordingError(path, "file is empty")
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
        if not cap.isOpened():
            raise RecordingError(
                path, "OpenCV/FFmpeg cannot open it (not a video, or an unknown container)"
            )
        self._cap = cap
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        ok, first = cap.read()
        if not ok or first is None:
            cap.release()
            raise RecordingError(
                path, "no frame could be decoded (unreadable codec or corrupt file)"
            )
        first = _grey(first)
        self._shape = (int(first.shape[0]), int(first.shape[1]))
        self._dtype = first.dtype
        self._bit_depth = bit_depth_of(first.dtype)
        container_fps = float(cap.get(cv2.CAP_PROP_FPS))
        self._header = {"container_fps": container_fps} if container_fps > 0 else {}
        self._n_frames = _count_frames(cap, int(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0
        self._remember(0, first)

    def _read_frame(self, index: int) -> np.ndarray:
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index].copy()
            cap = self._cap
            if cap is None:
                raise self._error("the recording has been closed")
            if not self._next <= index <= self._next + SKIP_BY_DECODING:
                cap.set(cv2.CAP_PROP_POS_FRAMES, index)
                self._next = index
            while self._next < index:
                if not cap.grab():
                    raise self._error(f"cannot decode frame {self._next} (truncated file?)")
                self._next += 1
            ok, frame = cap.read()
            if not ok or frame is None:
                raise self._error(f"cannot decode frame {index} (truncated file?)")
            self._next = index + 1
            frame = _grey(frame)
            self._remember(index, frame)
            return frame.copy()

    def _remember(self, index: int, frame: np.ndarray) -> None:
        self._cache[index] = frame
        if len(self._cache) > CACHE_FRAMES:
            self._cache.popitem(last=False)

    def close(self) -> None:
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            self._cache.clear()


def _grey(frame: np.ndarray) -> np.ndarray:
    """A decoded frame as 2-D grey (BGR(A) from colour-only codecs is converted)."""
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    if frame.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if frame.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        return cv2.cvtColor(frame, code)
    return frame


def _count_frames(cap: cv2.VideoCapture, hint: int) -> int:
    """The true number of frames: the container's count is checked by decoding at its end.

    Containers without an index (MKV, some MP4) estimate the count from duration x rate;
    grabbing from the estimated last frame on corrects it either way.
    """
    if hint > 0:
        cap.set(cv2.CAP_PROP_POS_FRAMES, hint - 1)
        extra = 0
        while cap.grab():
            extra += 1
        if extra:
            return hint - 1 + extra
    cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
    count = 0
    while cap.grab():
        count += 1
    return count
