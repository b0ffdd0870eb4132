"""Video containers (AVI, MP4, MOV, MKV) through OpenCV's FFmpeg backend.

Decoded with ``CAP_PROP_CONVERT_RGB = 0`` so grey data stays what the codec stored: 8-bit for
MJPEG/H.264 (the luma plane), 16-bit exact for FFV1 ``gray16le``. Colour-only codecs give
three channels, which are converted to grey.

Access: frames asked for in order are decoded sequentially; a jump of up to
``SKIP_BY_DECODING`` frames forward is decoded through; longer jumps and any jump back seek.
The last ``CACHE_FRAMES`` decoded frames are kept, so a tracker looking back a few frames
does not trigger a seek. When frames are asked for in order by a consumer that works on each
one for at least ``READ_AHEAD_MIN_GAP_S`` before asking for the next (the tracker), the next
``AHEAD_FRAMES`` frames (at most ``READ_AHEAD_BYTES``) are decoded ahead on a worker thread
(OpenCV releases the GIL while decoding), so the consumer's work on frame i overlaps the decode
of the frames after it, and a consumer that stops leaves at most that many frames decoded for
nothing (the tracker's ``prefetch(len(src))`` at its stop skips the reads not yet started).
A consumer that only reads gains nothing from decoding ahead and would pay the hand-over
between the threads, so it is not done for it, nor in a process that may run on one core only
(its CPU affinity): the thread would only take turns with the consumer.
:meth:`VideoSource.prefetch` starts it before a pause (the tracker's background model), so the
frames after the pause are ready.

Opening costs a header read and one decoded frame where the file vouches for its frame count:
an AVI whose RIFF chunks end exactly at the end of the file (:func:`_whole_riff`) was closed
by its writer, and its index counts the frames. Other files are counted by decoding at the
stated end (OpenCV's seek decodes up to 16 frames before its target: 4-5 ms on the lab's
512 x 256 MJPEG files, more than the rest of the open), which also finds a truncated file.

FFmpeg's own decoder threads are off (``DECODER_THREADS``): on the lab's 512 x 256 MJPEG frames
one thread decodes 1.6x faster than FFmpeg's default threading, and on the H.264 clips of
shared/realdata it is as fast or faster (0.30 against 0.39 ms per 800 x 384 frame); the second
core is the decode-ahead thread's.

The container's frame rate is a *playback* rate (camera exports write 30 fps for a 4000 fps
recording); it is reported as ``container_fps`` and never used as the recording fps.
"""

from __future__ import annotations

import os
import queue
import threading
import time
import weakref
from collections import OrderedDict
from collections.abc import Iterator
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
#: ``VideoSource._next`` when where the decoder stands is not known: the next request seeks.
_UNKNOWN = -SKIP_BY_DECODING - 1
#: Decoding ahead on (see :func:`set_decode_ahead`).
_DECODE_AHEAD = True
CACHE_FRAMES = 16
#: Least time between handing out a frame and being asked for the next one that makes decoding
#: ahead worth the hand-over between threads (tens of microseconds), s.
READ_AHEAD_MIN_GAP_S = 100e-6
#: Most bytes of frames decoded ahead and held until asked for (64 of the lab's 128 KiB 8-bit
#: frames).
READ_AHEAD_BYTES = 8 * 2**20
#: Frames decoded ahead of the last one handed out to a consumer working between frames: the
#: window moves on with every frame the consumer takes, so the decoder stays ahead of a
#: consumer slower than it, and a consumer that stops (the tracker at rest, after a rupture,
#: ...) leaves at most this many frames decoded for nothing; one that says so
#: (``prefetch(len(src))``, the tracker at its stop) has the reads not yet started skipped.
#: 64 frames ahead decoded 16.6 frames per drop past the tracker's stop on sample_videos (66.6
#: decoded for 50.0 asked), a third of its decoding; 8 decode 7.6 past it.
AHEAD_FRAMES = 8
#: Frames decoded ahead after a :meth:`VideoSource.prefetch` hint (within
#: ``READ_AHEAD_BYTES``): the consumer pauses (the tracker's background model) and the second
#: core fills the pause. A trade-off, measured in one session (benchmarks/tracking_speed.py,
#: tracking every frame of an MJPEG AVI against decoding it; benchmarks/decoded_frames.py on
#: sample_videos, 44.2 frames asked for a drop): with 8 frames 1.89x and 46.9 frames decoded a
#: drop, with 24 1.48x and 51.9, with 64 1.43x and 62.9 (repeated runs of 24 and 64 in
#: alternation scatter over 1.4-1.9x alike; the tracker stops soon after its pause on these
#: short clips, so a longer fill is mostly decoded for nothing). Decoding ahead runs
#: only where a core is spare (never on one core, nor in ``--jobs`` workers that fill the
#: cores), so the frames it decodes past a stop cost no wall time.
PAUSE_AHEAD_FRAMES = 24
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


class _QuietOpenCV:
    """OpenCV's log at errors only while a capture of ours opens or decodes.

    OpenCV warns on every MJPEG capture opened with RGB conversion off ("BGR conversion turned
    OFF", then "Unknown/unsupported picture format: yuvj420p, will be treated as 8UC1" on a
    frame: on every frame before OpenCV 4.12): both only say that grey data is read as grey, as
    asked. The level is one for the whole process, so it is lowered while at least one of our
    opens or decodes runs (any thread: the decode-ahead thread's reads warn too) and put back
    when the last ends; OpenCV's other warnings outside our reads keep the level they had. A
    level the user set with ``OPENCV_LOG_LEVEL`` is left alone. Works with both places of the
    setter (``cv2.utils.logging.setLogLevel`` from 4.12 on, ``cv2.setLogLevel`` before).
    """

    def __init__(self) -> None:
        logging = getattr(getattr(cv2, "utils", None), "logging", None)
        self._set = getattr(logging, "setLogLevel", None) or getattr(cv2, "setLogLevel", None)
        self._active = self._set is not None and "OPENCV_LOG_LEVEL" not in os.environ
        self._lock = threading.Lock()
        self._depth = 0
        self._previous = 0

    def __enter__(self) -> None:
        if self._active:
            with self._lock:
                if self._depth == 0:
                    self._previous = self._set(_LOG_LEVEL_ERROR)
                self._depth += 1

    def __exit__(self, *exc: object) -> None:
        if self._active:
            with self._lock:
                self._depth -= 1
                if self._depth == 0:
                    self._set(self._previous)

    def after_fork(self) -> None:
        """In a forked child: the reads of the parent's other threads are not running here."""
        self._lock = threading.Lock()
        if self._active and self._depth:
            self._depth = 0
            self._set(self._previous)


#: OpenCV's ``LOG_LEVEL_ERROR`` (the same number in every 4.x and 5.x release)
_LOG_LEVEL_ERROR = 2
_quiet = _QuietOpenCV()
os.register_at_fork(after_in_child=_quiet.after_fork)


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
        _check_signature(path)
        with _quiet:
            self._open(path)

    def _open(self, path: Path) -> None:
        cap = _capture(path)
        if not cap.isOpened():
            raise RecordingError(
                path,
                "OpenCV/FFmpeg cannot open it (not a video, an unknown container, "
                "or a codec it cannot decode)",
            )
        self._cap = cap
        self._pid = os.getpid()
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._ahead: _DecodeAhead | None = None  # started on the first read ahead
        self._end_ahead: weakref.finalize | None = None
        self._last_read = -2  # the frame last handed out after a decode
        self._handed_out_s = 0.0  # perf_counter() when it was handed out
        ok, first = cap.read()
        if not ok or first is None:
            cap.release()
            raise RecordingError(
                path, "no frame could be decoded (unreadable codec or corrupt file)"
            )
        self._decoded_like = (first.shape, first.dtype)  # what cap.read() fills
        in_bytes = max(READ_AHEAD_BYTES // first.nbytes, 1)
        self._ahead_most = min(in_bytes, AHEAD_FRAMES)  # frames decoded ahead at most, working
        self._pause_most = min(in_bytes, PAUSE_AHEAD_FRAMES)  # ... and after a prefetch hint
        self._spare_core = _second_core()  # once: _queue_ahead runs for every frame
        first = _grey(first)
        self._shape = (int(first.shape[0]), int(first.shape[1]))
        self._dtype = first.dtype
        self._bit_depth = bit_depth_of(first.dtype)
        container_fps = float(cap.get(cv2.CAP_PROP_FPS))
        self._header = {"container_fps": container_fps} if container_fps > 0 else {}
        stated = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self._remember(0, first)
        if stated > 0 and path.suffix.lower() == ".avi" and _whole_riff(path):
            # A complete AVI: its index counts the frames; the decoder stays after frame 0.
            self._n_frames = stated
            self._next = 1
            return
        # frame 0 is decoded: at least one frame (FFmpeg cannot seek back in a 1-frame file,
        # so counting from the start finds none after it)
        self._n_frames = max(_count_frames(cap, stated), 1)
        if self._n_frames < stated and path.suffix.lower() in INDEXED_CONTAINERS:
            cap.release()
            raise RecordingError(
                path,
                f"file is truncated: the container lists {stated} frames, "
                f"only {self._n_frames} can be decoded",
            )
        cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._next = 0

    def _read_frame(self, index: int) -> np.ndarray:
        asked_s = time.perf_counter()
        self._after_fork()
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                frame = self._cache[index]
            else:
                frame = self._fetch(index)
            working = asked_s - self._handed_out_s >= READ_AHEAD_MIN_GAP_S
            if index == self._last_read + 1 and working:
                self._queue_ahead()
            self._last_read = index
            frame = frame.copy()
            self._handed_out_s = time.perf_counter()
            return frame

    def _fetch(self, index: int) -> np.ndarray:
        """Frame ``index`` (not cached): from the frames decoded ahead when it is among them or
        a short way after, else decoded here (the decode-ahead thread stopped first)."""
        cap = self._cap
        if cap is None:
            raise self._error("the recording has been closed")
        if index < self._next + self._queued() + SKIP_BY_DECODING:
            while self._queued() and self._next <= index:
                self._take_ahead()
        if index in self._cache:
            return self._cache[index]
        self._stop_ahead()
        with _quiet:
            return self._decode(cap, index)

    def _decode(self, cap: cv2.VideoCapture, index: int) -> np.ndarray:
        """Decode frame ``index`` here (the decode-ahead thread idle), seeking if it is not
        a short way ahead, and cache it."""
        if not self._next <= index <= self._next + SKIP_BY_DECODING:
            cap.set(cv2.CAP_PROP_POS_FRAMES, index)
            self._next = index
        while self._next < index:
            if not cap.grab():
                failed, self._next = self._next, _UNKNOWN
                raise self._error(f"cannot decode frame {failed} (truncated file?)")
            self._next += 1
        ok, frame = cap.read()
        if not ok or frame is None:
            self._next = _UNKNOWN  # the decoder may have consumed the frame's packet
            raise self._error(f"cannot decode frame {index} (truncated file?)")
        self._next = index + 1
        frame = _grey(frame)
        self._remember(index, frame)
        return frame

    def prefetch(self, start: int) -> None:
        """Start decoding frames ``start``, ``start + 1``, ... ahead on the worker thread when
        the decoder stands at ``start`` (nothing otherwise: a hint never makes it seek);
        ``start >= len(self)`` (no frame will be asked for) skips the reads ahead not yet
        started."""
        self._after_fork()
        with self._lock:
            if start >= self._n_frames:
                self._stop_ahead()
            elif self._cap is not None and self._next <= start <= self._next + self._queued():
                self._last_read = start - 1
                self._queue_ahead(self._pause_most)

    def _after_fork(self, *, reopen: bool = True) -> None:
        """In a forked child: a capture of its own (unless ``reopen`` is False: closing). The
        inherited one shares its file offset with the parent's (reading it would move the
        parent's decoder too), so it is kept unused, never released; the parent's decode-ahead
        thread and lock are not the child's."""
        if self._pid == os.getpid():
            return
        self._pid = os.getpid()
        self._lock = threading.Lock()
        self._inherited = (self._cap, self._ahead, self._end_ahead)
        if self._end_ahead is not None:
            self._end_ahead.detach()
        self._ahead, self._end_ahead = None, None
        if self._cap is not None:
            with _quiet:
                self._cap = _capture(self.path) if reopen else None
            self._next = 0

    def _queued(self) -> int:
        """Frames asked of the decode-ahead thread and not yet taken."""
        return self._ahead.pending if self._ahead is not None else 0

    def _queue_ahead(self, most: int | None = None) -> None:
        """Ask for the frames after the last one asked for, up to ``most`` (default
        ``AHEAD_FRAMES``, at most ``READ_AHEAD_BYTES``) ahead of the decoder's position (nothing
        while the position is unknown, with decoding ahead switched off, or on one core: the
        thread would only take turns with the consumer and cost it the hand-overs)."""
        if self._next < 0 or not _DECODE_AHEAD or not self._spare_core:
            return
        if self._ahead is None:
            self._ahead = _DecodeAhead(self._cap)
            # A source dropped without close(), or still open at exit, ends its thread (which
            # holds only the capture) before the capture goes: OpenCV aborts the process if
            # it is torn down under a running decode.
            self._end_ahead = weakref.finalize(self, self._ahead.shutdown)
        shape, dtype = self._decoded_like
        queued = self._next + self._ahead.pending
        most = self._ahead_most if most is None else most
        for _ in range(min(most - self._ahead.pending, self._n_frames - queued)):
            self._ahead.ask(np.empty(shape, dtype))

    def _take_ahead(self) -> None:
        """Wait for the oldest frame decoded ahead and cache it as frame ``self._next``. A
        failed read leaves the position unknown: the rest is dropped and the next request
        seeks."""
        with self._abandon_ahead_on_interrupt():
            ok, frame = self._ahead.take()
            if ok and frame is not None:
                self._remember(self._next, _grey(frame))
                self._next += 1
                return
        self._stop_ahead(keep=False)
        self._next = _UNKNOWN

    def _stop_ahead(self, keep: bool = True) -> None:
        """Skip the reads ahead not yet started and wait for the one running. Its frame is
        cached (``keep``), so the decoder is then idle at ``self._next``; a dropped or failed
        frame leaves the position unknown and the next request seeks."""
        if self._ahead is None:
            return
        with self._abandon_ahead_on_interrupt():
            self._ahead.skipping = True
            lost = False
            while self._ahead.pending:
                ok, frame = self._ahead.take()
                if ok is None:  # skipped, never decoded
                    continue
                if keep and not lost and ok and frame is not None:
                    self._remember(self._next, _grey(frame))
                    self._next += 1
                else:
                    lost = True
            self._ahead.skipping = False
        if lost:
            self._next = _UNKNOWN

    @contextmanager
    def _abandon_ahead_on_interrupt(self) -> Iterator[None]:
        """An exception while frames are handed over (Ctrl-C in a wait) would leave the count
        of frames in flight wrong and every later frame misnumbered: the thread is ended and
        waited for, and the next request seeks."""
        try:
            yield
        except BaseException:
            if self._end_ahead is not None:
                self._end_ahead()
            self._ahead, self._end_ahead = None, None
            self._next = _UNKNOWN
            raise

    def _remember(self, index: int, frame: np.ndarray) -> None:
        self._cache[index] = frame
        if len(self._cache) > CACHE_FRAMES:
            self._cache.popitem(last=False)

    def close(self) -> None:
        self._after_fork(reopen=False)
        with self._lock:
            if self._end_ahead is not None:
                self._end_ahead()
            self._ahead, self._end_ahead = None, None
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            self._cache.clear()


def set_decode_ahead(enabled: bool) -> None:
    """Switch decoding ahead on or off for the videos of this process (on by default).

    A worker of a pool that already keeps every core busy gains nothing from a second thread
    per recording and loses to the hand-overs (5 % on the 50-drop batch with ``--jobs 2`` on
    2 cores, benchmarks/results/process_batch.md): ``restitution.batch.executor`` switches it off there.

    Parameters
    ----------
    enabled : bool
        Decode ahead for consumers that work between frames, and on ``prefetch``.
    """
    global _DECODE_AHEAD
    _DECODE_AHEAD = bool(enabled)


def _second_core() -> bool:
    """This process may run on more than one CPU (its affinity; the CPU count where the
    platform has none)."""
    cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else range(os.cpu_count() or 1)
    return len(cpus) > 1


def _capture(path: Path) -> cv2.VideoCapture:
    """An OpenCV capture of ``path``: grey data as stored, FFmpeg on ``DECODER_THREADS``."""
    return cv2.VideoCapture(
        str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0, cv2.CAP_PROP_N_THREADS, DECODER_THREADS]
    )


class _DecodeAhead:
    """The decode-ahead thread of one capture: ``cap.read(buffer)`` for each buffer asked for,
    in order, its ``(ok, frame)`` taken back in the same order.

    Lean on purpose: the thread needs the GIL only to pass a buffer in and a result out (two
    C-level ``SimpleQueue`` calls), and decodes into a buffer the consumer allocated, so OpenCV
    never takes the GIL inside the decode to allocate one. Every hand-over of the GIL between
    the threads costs the consumer time, which a thread pool's futures and locks multiply.
    While ``skipping`` is set, buffers not yet started are answered ``(None, None)`` undecoded.
    """

    def __init__(self, cap: cv2.VideoCapture) -> None:
        self._cap = cap
        self._pid = os.getpid()
        self._requests: queue.SimpleQueue[np.ndarray | None] = queue.SimpleQueue()
        self._results: queue.SimpleQueue[tuple[bool | None, np.ndarray | None]] = queue.SimpleQueue()
        self.pending = 0
        self.skipping = False
        self._thread = threading.Thread(target=self._run, name="decode-ahead", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (buffer := self._requests.get()) is not None:
            if self.skipping:
                self._results.put((None, None))
                continue
            try:
                with _quiet:
                    result = self._cap.read(buffer)
                self._results.put(result)
            except Exception:  # noqa: BLE001 - the consumer sees a failed read and seeks; the thread lives on
                self._results.put((False, None))

    def alive(self) -> bool:
        """The thread runs in this process (a forked child has the object, not the thread)."""
        return self._pid == os.getpid() and self._thread.is_alive()

    def ask(self, buffer: np.ndarray) -> None:
        self.pending += 1
        self._requests.put(buffer)

    def take(self) -> tuple[bool | None, np.ndarray | None]:
        result = self._results.get()  # counted only once taken: an interrupted wait leaves it
        self.pending -= 1
        return result

    def shutdown(self) -> None:
        """Skip the reads not yet started, end the thread and wait for the read running."""
        self.skipping = True
        self._requests.put(None)
        if self.alive() and threading.current_thread() is not self._thread:
            self._thread.join()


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


def _whole_riff(path: Path) -> bool:
    """The AVI file ends where its RIFF chunks say: the ``RIFF AVI `` chunk and the OpenDML
    ``RIFF AVIX`` chunks after it (each size padded to even) add up to the file's size exactly.

    Only a file written to its end (the writer set the sizes when it closed it) passes; a
    truncated copy, a file still being written or anything unexpected does not, and is then
    counted by decoding (:func:`_count_frames`). Reads 12 bytes per chunk.
    """
    size = path.stat().st_size
    offset, form = 0, b"AVI "
    with path.open("rb") as file:
        while offset < size:
            file.seek(offset)
            head = file.read(12)
            if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != form:
                return False
            offset += 8 + int.from_bytes(head[4:8], "little")
            offset += offset % 2
            form = b"AVIX"
    return offset == size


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
