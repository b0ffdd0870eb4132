"""The AVI reader's decode-ahead thread must hand out exactly the frames a plain decode gives.

The read-ahead engages only for a consumer that spends time between frames (like the
tracker), so the consumer here sleeps between reads; jumps back and forward, writes into
returned frames, a close in the middle, the prefetch hint and a fork must not mix frames up.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import pytest
import numpy as np
from io_files import make_frames, write_video

from tracking.io import open_frames, set_decode_ahead
from tracking.io._opencv import PAUSE_AHEAD_FRAMES

SHAPE = (48, 64)
N_FRAMES = 40


def _plain_decode(path: Path) -> np.ndarray:
    cap = cv2.VideoCapture(str(path))
    cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    cap.release()
    return np.stack(frames)


def test_frames_decoded_ahead_equal_a_plain_decode(tmp_path: Path) -> None:
    path = write_video(tmp_path / "rec.avi", make_frames(N_FRAMES, SHAPE), 0)  # raw: exact
    expected = _plain_decode(path)
    assert len(expected) == N_FRAMES
    source = open_frames(path)
    order = [*range(0, 25), 3, 4, 5, *range(30, 40), 10, 11, 39, 0]
    for index in order:
        frame = source[index]
        np.testing.assert_array_equal(frame, expected[index], err_msg=f"frame {index}")
        frame[:] = 0  # a consumer may scribble on what it got: the reader's cache must not care
        time.sleep(5e-4)  # a consumer that works between frames: the read-ahead engages
    # the path under test was taken: the reader's decode-ahead thread exists
    assert any(t.name.startswith("decode-ahead") for t in threading.enumerate())
    np.testing.assert_array_equal(source[24], expected[24])
    source.close()


def test_prefetch_decodes_ahead_without_changing_frames_or_seeking(tmp_path: Path, monkeypatch) -> None:
    path = write_video(tmp_path / "rec.avi", make_frames(N_FRAMES, SHAPE), 0)
    expected = _plain_decode(path)
    source = open_frames(path)
    head = np.stack([source[i] for i in range(10)])  # read straight through: no read-ahead yet
    seeks = []
    original_set = cv2.VideoCapture.set
    monkeypatch.setattr(cv2.VideoCapture, "set", lambda cap, prop, value: seeks.append(value) or original_set(cap, prop, value))
    source.prefetch(25)  # not where the decoder stands: a hint never makes it seek or decode
    assert source._queued() == 0 and not seeks
    source.prefetch(10)
    # the consumer pauses: up to PAUSE_AHEAD_FRAMES, not past the file's end
    assert source._queued() == min(PAUSE_AHEAD_FRAMES, N_FRAMES - 10)
    rest = np.stack([source[i] for i in range(10, N_FRAMES)])  # no work between: still in order
    np.testing.assert_array_equal(np.concatenate([head, rest]), expected)
    assert not seeks
    source.close()


def _read_in_child(source, indices, out) -> None:
    out.put([source[i].tobytes() for i in indices])


@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")  # Python >= 3.12
def test_a_forked_child_reads_a_source_whose_parent_was_decoding_ahead(tmp_path: Path) -> None:
    # The child has a copy of the reader, not its decode-ahead thread: it must not wait for
    # frames that thread would have given, and must read the right ones (by seeking).
    context = pytest.importorskip("multiprocessing").get_context("fork")
    path = write_video(tmp_path / "rec.avi", make_frames(N_FRAMES, SHAPE), 0)
    expected = _plain_decode(path)
    source = open_frames(path)
    for index in range(5):
        source[index]
        time.sleep(5e-4)  # engages the read-ahead: reads of frames 5... are pending
    assert source._queued() > 0
    out = context.Queue()
    child = context.Process(target=_read_in_child, args=(source, [5, 6, 20], out))
    child.start()
    got = out.get(timeout=30)
    child.join(timeout=30)
    assert child.exitcode == 0
    for index, frame in zip([5, 6, 20], got):
        assert frame == expected[index].tobytes(), f"frame {index}"
    np.testing.assert_array_equal(source[5], expected[5])  # the parent goes on as before
    source.close()


def test_a_source_left_open_with_reads_pending_does_not_abort_the_interpreter(tmp_path: Path) -> None:
    # OpenCV aborts the process ("terminate called without an active exception") when it is
    # torn down under a running decode: an unclosed source must end its thread at exit.
    path = write_video(tmp_path / "rec.avi", make_frames(200, (256, 256)), 0)  # reads take a while
    script = f"""
import time
from tracking.io import open_frames, set_decode_ahead
from tracking.io._opencv import AHEAD_FRAMES
source = open_frames({str(path)!r})
for i in range(5):
    source[i]
    time.sleep(5e-4)
assert source._queued() > 0
raise SystemExit(3)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 3, done.stderr
    assert "terminate" not in done.stderr


def _engaged(source, n: int = 5) -> None:
    """Read the first ``n`` frames like the tracker (working between them): reads ahead pend."""
    for index in range(n):
        source[index]
        time.sleep(5e-4)


@pytest.fixture
def long_video(tmp_path: Path):
    path = write_video(tmp_path / "long.avi", make_frames(100, (128, 128)), 0)
    return path, _plain_decode(path)


def test_an_interrupted_hand_over_does_not_misnumber_later_frames(long_video) -> None:
    # Ctrl-C while waiting for a frame decoded ahead: the reader drops its thread, the next
    # request seeks, and every frame after it is still the right one.
    path, expected = long_video
    source = open_frames(path)
    _engaged(source)
    results = source._ahead._results

    class Interrupting:
        def get(self):
            raise KeyboardInterrupt

        def put(self, item):
            results.put(item)

    source._ahead._results = Interrupting()
    with pytest.raises(KeyboardInterrupt):
        source[5]
    for index in [*range(5, 20), *range(2, 30)]:
        np.testing.assert_array_equal(source[index], expected[index], err_msg=f"frame {index}")
        time.sleep(5e-4)
    source.close()


def test_a_failed_decode_makes_the_next_request_seek(long_video, monkeypatch) -> None:
    path, expected = long_video
    source = open_frames(path)
    source[0]
    original_read = cv2.VideoCapture.read
    calls = []

    def failing_once(cap, *args):
        calls.append(1)
        if len(calls) == 1:
            original_read(cap, *args)  # the packet is consumed, the frame lost
            return False, None
        return original_read(cap, *args)

    monkeypatch.setattr(cv2.VideoCapture, "read", failing_once)
    with pytest.raises(Exception, match="cannot decode frame 10"):
        source[10]
    np.testing.assert_array_equal(source[11], expected[11])
    source.close()


def test_a_far_jump_with_reads_pending_gives_the_right_frames(long_video) -> None:
    path, expected = long_video
    source = open_frames(path)
    source[1]
    source.prefetch(2)
    assert source._queued() > 0
    for index in (95, 3, 60):  # past the queue, back before it, into the middle
        np.testing.assert_array_equal(source[index], expected[index], err_msg=f"frame {index}")
    source.close()


def _read_in_child_after_prefetch(source, start, out) -> None:
    source.prefetch(start)  # the child's first call
    out.put(source[start].tobytes())


@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")  # Python >= 3.12
def test_parent_and_forked_child_read_at_once_without_disturbing_each_other(long_video) -> None:
    # They would share one file offset through the inherited capture: the child opens its own.
    context = pytest.importorskip("multiprocessing").get_context("fork")
    path, expected = long_video
    source = open_frames(path)
    _engaged(source)
    out = context.Queue()
    child = context.Process(target=_read_in_child, args=(source, [90, 40, 70, 10, 90, 40], out))
    child.start()
    for index in range(5, 100):
        np.testing.assert_array_equal(source[index], expected[index], err_msg=f"parent frame {index}")
        time.sleep(2e-4)
    got = out.get(timeout=60)
    child.join(timeout=60)
    assert [frame == expected[i].tobytes() for i, frame in zip([90, 40, 70, 10, 90, 40], got)] == [True] * 6
    second = context.Process(target=_read_in_child_after_prefetch, args=(source, 10, out))
    second.start()
    assert out.get(timeout=60) == expected[10].tobytes()
    second.join(timeout=60)
    source.close()


def test_decoding_ahead_can_be_switched_off(long_video) -> None:
    path, expected = long_video
    set_decode_ahead(False)
    try:
        source = open_frames(path)
        source[1]
        source.prefetch(2)
        _engaged(source, 10)
        assert source._ahead is None
        np.testing.assert_array_equal(source[10], expected[10])
        source.close()
    finally:
        set_decode_ahead(True)
