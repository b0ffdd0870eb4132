"""The AVI reader's decode-ahead thread must hand out exactly the frames a plain decode gives.

The read-ahead engages only for a consumer that spends time between frames (like the
tracker), so the consumer here sleeps between reads; jumps back and forward, writes into
returned frames and a close in the middle must not mix frames up.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
from io_files import make_frames, write_video

from tracking.io import open_frames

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
