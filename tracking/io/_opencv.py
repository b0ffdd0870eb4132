"""Video containers (AVI, MP4, MOV, MKV) through OpenCV's FFmpeg backend.

Decoded with ``CAP_PROP_CONVERT_RGB = 0`` so grey data stays what the codec stored: 8-bit for
MJPEG/H.264 (the luma plane), 16-bit exact for FFV1 ``gray16le``. Colour-only codecs give
three channels, which are converted to grey.

Access: frames asked for in order are decoded sequentially; a jump of up to
``SKIP_BY_DECODING`` frames forward is decoded through; longer jumps and any jump back seek.
The last ``CACHE_FRAMES`` decoded frames are kept, so a tracker looking back a few frames
does not trigger a seek. When frames are asked for in order by a consumer that works on each
one for at least ``READ_AHEAD_MIN_GAP_S`` before asking for the next (the tracker), up to
``READ_AHEAD_BYTES`` of the next frames are decoded ahead on a worker thread (OpenCV releases
the GIL while decoding), so the consumer's work on frame i overlaps the decode of the frames
after it. A consumer that only reads gains nothing from it and would pay the hand-over between
the threads, so it is not done for it. :meth:`VideoSource.prefetch` starts it before a pause
(the tracker's background model), so the decoder works through the pause.

FFmpeg's own decoder threads are off (``DECODER_THREADS``): on the lab's 512 x 256 MJPEG frames
one thread decodes 1.6x faster than FFmpeg's default threading, and on the H.264 clips of
shared/realdata it is as fast or faster (0.30 against 0.39 ms per 800 x 384 frame); the second
core is the decode-ahead thread's.

The container's frame rate is a *playback* rate (camera exports write 30 fps for a 4000 fps
recording); it is reported as ``container_fps`` and never used as the recording fps.
"""

from __future__ import annotations

import os
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

# FFmpeg's decoder chatter ("[mjpeg @ 0x...] overread 8") goes straight to stderr and only
# repeats what the RecordingError of a damaged file says; quiet (-8) unless the user sets it.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import cv2  # noqa: E402  (after the log level: OpenCV reads it when FFmpeg starts)
import numpy as np

from tracking.errors import RecordingError
from tracking.io.base import FrameSource, bit_depth_of

#: FFmpeg decoder threads per video (see the module docstring).
DECODER_THREADS = 1
SKIP_BY_DECODING = 32
CACHE_FRAMES = 16
#: Least time between handing out a frame and being asked for the next one that makes decoding
#: ahead worth the hand-over between threads (tens of microseconds), s.
READ_AHEAD_MIN_GAP_S = 100e-6
#: Most bytes of frames decoded ahead and held until asked for (64 of the lab's 128 KiB 8-bit
#: frames: a consumer's pause of ~10 ms, e.g. the tracker's background model, is filled).
READ_AHEAD_BYTES = 8 * 2**20
#: First bytes of each container (FFmpeg would happily read a PNG renamed to .avi).
_SIGNATURES = {
    ".avi": ("RIFF....AVI ", lambda head: head[:4] == b"RIFF" and head[8:12] == b"AVI "),
    ".mkv": ("the EBML magic 1A 45 DF A3", lambda head: head[:4] == b"\x1a\x45\xdf\xa3"),
    ".mp4": ("an ISO-BMFF box (ftyp, moov, ...)", lambda head: head[4:8] in _BMFF_BOXES),
    ".mov": ("an ISO-BMFF box (ftyp, moov, ...)", lambda head: head[4:8] in _BMFF_BOXES),
}
_BMFF_BOXES = {b"ftyp", b"moov", b"mdat", b"wide", b"free", b"skip", b"pnot"}
#: Containers whose frame count is an index, not an estimate from duration x rate.
INDEXED_CONTAINERS = frozenset({".avi", ".mp4", ".mov"})


class VideoSource(FrameSource):
    """Frames of a video file decoded by OpenCV (see the module docstring).

    Parameters
    ----------
    path : Path
        The video file.
    """

    def __init__(self, path: Path) -> None:
        with _opencv_errors_only():
            self._open(path)

    def _open(self, path: Path) -> None:
        self.path = path
        if path.stat().st_size == 0:
            raise RecordingError(path, "file is empty")
        _check_signature(path)
        cap = cv2.VideoCapture(
            str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0, cv2.CAP_PROP_N_THREADS, DECODER_THREADS]
        )
        if not cap.isOpened():
            raise RecordingError(
                path,
                "OpenCV/FFmpeg cannot open it (not a video, an unknown container, "
                "or a codec it cannot decode)",
            )
        self._cap = cap
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._reader: ThreadPoolExecutor | None = None  # started on the first read ahead
        self._reader_pid = os.getpid()
        # cap.read() of frames self._next, self._next + 1, ... queued on the worker in order
        self._ahead: deque[Future] = deque()
        self._last_read = -2  # the frame last handed out after a decode
        self._handed_out_s = 0.0  # perf_counter() when it was handed out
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
        stated = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self._n_frames = _count_frames(cap, stated)
        if self._n_frames < stated and path.suffix.lower() in INDEXED_CONTAINERS:
            cap.release()
            raise RecordingError(
                path,
                f"file is truncated: the container lists {stated} frames, "
                f"only {self._n_frames} can be decoded",
            )
        cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0
        self._remember(0, first)

    def _read_frame(self, index: int) -> np.ndarray:
        asked_s = time.perf_counter()
        with self._lock, _opencv_errors_only():
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index].copy()
            cap = self._cap
            if cap is None:
                raise self._error("the recording has been closed")
            while self._ahead and self._next <= index:
                self._take_ahead()
            if index in self._cache:
                frame = self._cache[index]
            else:
                self._stop_ahead()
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
            working = asked_s - self._handed_out_s >= READ_AHEAD_MIN_GAP_S
            if index == self._last_read + 1 and working:
                self._queue_ahead()
            self._last_read = index
            frame = frame.copy()
            self._handed_out_s = time.perf_counter()
            return frame

    def prefetch(self, start: int) -> None:
        """Start decoding frames ``start``, ``start + 1``, ... ahead on the worker thread when
        the decoder stands at ``start`` (nothing otherwise: a hint never makes it seek)."""
        with self._lock:
            if self._cap is not None and self._next <= start <= self._next + len(self._ahead):
                self._last_read = start - 1
                self._queue_ahead()

    def _queue_ahead(self) -> None:
        """Queue reads of the frames after the last one queued, up to ``READ_AHEAD_BYTES``."""
        queued = self._next + len(self._ahead)
        most = max(READ_AHEAD_BYTES // (self._shape[0] * self._shape[1] * self._dtype.itemsize), 2)
        for _ in range(min(most - len(self._ahead), self._n_frames - queued)):
            self._ahead.append(self._worker().submit(self._cap.read))

    def _take_ahead(self) -> None:
        """Wait for the oldest frame decoded ahead and cache it as frame ``self._next``. A
        failed read leaves the position unknown: the rest is stopped and the next request
        seeks."""
        try:
            ok, frame = self._ahead.popleft().result()
        except cv2.error:
            ok, frame = False, None
        if ok and frame is not None:
            self._remember(self._next, _grey(frame))
            self._next += 1
        else:
            self._drop_ahead()
            self._next = -SKIP_BY_DECODING - 1

    def _stop_ahead(self) -> None:
        """Cancel the reads ahead not yet started and cache the others: the decoder is then
        idle and positioned at ``self._next``."""
        for future in self._ahead:
            future.cancel()
        while self._ahead and not self._ahead[0].cancelled():
            self._take_ahead()
        self._ahead.clear()

    def _drop_ahead(self) -> None:
        """Cancel the reads ahead and wait for the one running; their frames are dropped."""
        for future in self._ahead:
            future.cancel()
        for future in self._ahead:
            if not future.cancelled():
                future.exception()
        self._ahead.clear()

    def _worker(self) -> ThreadPoolExecutor:
        """The decode-ahead thread of this process (a forked child starts its own)."""
        if self._reader is None or self._reader_pid != os.getpid():
            self._reader = ThreadPoolExecutor(max_workers=1, thread_name_prefix="decode-ahead")
            self._reader_pid = os.getpid()
        return self._reader

    def _remember(self, index: int, frame: np.ndarray) -> None:
        self._cache[index] = frame
        if len(self._cache) > CACHE_FRAMES:
            self._cache.popitem(last=False)

    def close(self) -> None:
        with self._lock:
            self._drop_ahead()
            if self._reader is not None and self._reader_pid == os.getpid():
                self._reader.shutdown(wait=True)
            self._reader = None
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            self._cache.clear()


@contextmanager
def _opencv_errors_only() -> Iterator[None]:
    """Silence OpenCV's warnings that RGB conversion is off and planar YUV is read as grey."""
    previous = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(previous)


def _check_signature(path: Path) -> None:
    """Reject a file whose first bytes are not the container its extension names."""
    expected = _SIGNATURES.get(path.suffix.lower())
    with path.open("rb") as file:
        head = file.read(12)
    if expected is not None and not expected[1](head):
        raise RecordingError(
            path,
            f"not an {path.suffix.lower()[1:].upper()} file: it does not start with "
            f"{expected[0]} (wrong extension?)",
        )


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
