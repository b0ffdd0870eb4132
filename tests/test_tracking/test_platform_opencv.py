"""OpenCV's "BGR conversion turned OFF" / "unsupported picture format: yuvj420p" warnings are
silenced while our reader opens and decodes (they only say that grey is read as grey), with
every OpenCV release the floors allow (the log setter moved between 4.x and 5.x), and only
there: the log level is OpenCV's own again afterwards, and one the user set wins."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from io_files import make_frames, write_video

READ_EVERY_FRAME = """
import sys, cv2
from tracking.io import open_frames
logging = getattr(getattr(cv2, "utils", None), "logging", None)
set_level = getattr(logging, "setLogLevel", None) or cv2.setLogLevel
set_level(3)  # WARNING, OpenCV's default
with open_frames(sys.argv[1]) as source:
    for i in range(len(source)):
        source[i]
    source[0]  # a seek back
source = open_frames(sys.argv[1])
for i in range(len(source)):  # read in order while working between frames: decoded ahead
    source[i]
    sum(range(20000))
source.close()
sys.stderr.flush()
print("level", set_level(3))  # what the level was after the reads
"""


def _mjpeg(tmp_path: Path) -> Path:
    return write_video(tmp_path / "rec.avi", make_frames(40, (64, 48), bits=8), "MJPG")


def _run(path: Path, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if k != "OPENCV_LOG_LEVEL"}
    return subprocess.run([sys.executable, "-c", READ_EVERY_FRAME, str(path)], capture_output=True,
                          text=True, timeout=120, env={**environ, **env}, check=True)


def test_our_reads_of_an_mjpeg_file_leave_stderr_empty_and_the_level_as_it_was(tmp_path: Path) -> None:
    done = _run(_mjpeg(tmp_path))
    assert done.stderr == ""
    assert done.stdout.split() == ["level", "3"]


def test_a_level_the_user_set_is_left_alone(tmp_path: Path) -> None:
    done = _run(_mjpeg(tmp_path), OPENCV_LOG_LEVEL="WARNING")
    assert "unsupported picture format" in done.stderr.lower() or "conversion turned off" in done.stderr.lower()


def test_quiet_scopes_nest_across_threads() -> None:
    import threading

    from tracking.io import _opencv

    quiet = _opencv._QuietOpenCV()
    levels: list[int] = []
    quiet._active, quiet._set = True, lambda level: levels.append(level) or 3
    entered, release = threading.Event(), threading.Event()

    def other() -> None:
        with quiet:
            entered.set()
            release.wait(10)

    thread = threading.Thread(target=other)
    thread.start()
    entered.wait(10)
    with quiet:  # the other thread holds the level lowered: nothing set here
        pass
    assert levels == [_opencv._LOG_LEVEL_ERROR]
    release.set()
    thread.join()
    assert levels == [_opencv._LOG_LEVEL_ERROR, 3]  # put back once, when the last scope ends
    assert np.isscalar(quiet._depth) and quiet._depth == 0
