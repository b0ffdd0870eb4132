"""The video reader decodes no frame its consumer does not ask for (but the few it decodes ahead).

Every decode is counted on the capture itself: the reader's ``cv2.VideoCapture`` is wrapped so
that each ``read`` and ``grab`` (in the consumer's thread or the decode-ahead thread) counts.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from io_files import CountingCapture, make_frames, write_video

import tracking.io._opencv as opencv_reader
from tracking.io import open_frames, open_recording
from tracking.io._opencv import AHEAD_FRAMES, PAUSE_AHEAD_FRAMES
from tracking.track import track_recording

SAMPLE = Path(__file__).resolve().parents[2] / "sample_videos" / "h200um_eta50mPas_v2.36" / "drop_000.avi"


@pytest.fixture
def captures(monkeypatch) -> list[CountingCapture]:
    made: list[CountingCapture] = []
    original = opencv_reader._capture

    def counting(path: Path) -> CountingCapture:
        made.append(CountingCapture(original(path)))
        return made[-1]

    monkeypatch.setattr(opencv_reader, "_capture", counting)
    return made


def test_a_consumer_that_stops_leaves_at_most_the_frames_decoded_ahead(tmp_path: Path, captures) -> None:
    path = write_video(tmp_path / "rec.avi", make_frames(60, (48, 64)), 0)
    source = open_frames(path)
    opened = captures[0].decoded  # frame 0 and the frame count (decoding at the end)
    for index in range(20):
        source[index]
        time.sleep(5e-4)  # works between frames: the reader decodes ahead
    time.sleep(0.05)  # time for the decode-ahead thread to run as far as it may
    source.close()
    # frames 1-19 (frame 0 was decoded at the open, and the decoder stayed after it)
    assert 19 <= captures[0].decoded - opened <= 19 + AHEAD_FRAMES


def test_the_tracker_leaves_at_most_the_pause_fill_decoded_past_its_stop(captures) -> None:
    """A stuck drop: the tracker stops at rest after ~35 of the recording's 150 frames, a few
    after its background model's pause, which the reader fills on the spare core with up to
    PAUSE_AHEAD_FRAMES frames (none where there is no spare core)."""
    with open_recording(SAMPLE) as rec:
        opened = captures[0].decoded
        _, meta = track_recording(rec)
        time.sleep(0.05)
    assert meta.n_decoded < len(rec.frames) / 2  # it did stop early
    assert meta.n_decoded <= captures[0].decoded - opened <= meta.n_decoded + PAUSE_AHEAD_FRAMES


def test_a_whole_avi_opens_with_one_decoded_frame_a_truncated_one_is_counted(tmp_path: Path, captures) -> None:
    path = write_video(tmp_path / "rec.avi", make_frames(30, (48, 64)), "MJPG")
    assert opencv_reader._whole_riff(path)
    with open_frames(path) as source:
        assert len(source) == 30 and captures[-1].decoded == 1  # frame 0: no count at the end
    data = path.read_bytes()
    for cut in (1, 2, 100, len(data) // 2):
        short = tmp_path / f"cut{cut}.avi"
        short.write_bytes(data[:-cut])
        assert not opencv_reader._whole_riff(short), cut  # these are counted by decoding


def test_the_tracker_stopping_skips_the_reads_ahead_not_started(tmp_path: Path, captures) -> None:
    path = write_video(tmp_path / "rec.avi", make_frames(60, (48, 64)), 0)
    source = open_frames(path)
    for index in range(5):
        source[index]
        time.sleep(5e-4)  # works between frames: the reader decodes ahead
    source.prefetch(len(source))  # what the tracker says at its stop: no frame any more
    assert source._queued() == 0
    decoded = captures[0].decoded
    time.sleep(0.05)
    assert captures[0].decoded == decoded  # nothing decoded after the stop
    source.close()


def test_one_core_decodes_nothing_ahead(tmp_path: Path, captures, monkeypatch) -> None:
    monkeypatch.setattr(opencv_reader, "_second_core", lambda: False)
    path = write_video(tmp_path / "rec.avi", make_frames(30, (48, 64)), 0)
    with open_frames(path) as source:
        for index in range(10):
            source[index]
            time.sleep(5e-4)
            assert source._queued() == 0
    assert captures[0].decoded == 10  # frame 0 at the open, then 1-9 as asked
