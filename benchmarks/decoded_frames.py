"""Frames the tracker of ``wetimpact process`` asks for and frames the reader decodes.

For every AVI below DIR (default: sample_videos), ``track_recording`` with the settings of
``wetimpact process`` in this process (decoding ahead as the machine allows: on a spare core
only), counting every frame OpenCV decodes (``read``/``grab``, the open's included). Prints
one line: drops, frames asked for (TrackMeta.n_decoded) and frames decoded, per drop, and the
tracker's wall time per drop. Command: ``python benchmarks/decoded_frames.py [DIR]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import reader_common  # noqa: F401 (puts tests/test_tracking, the home of io_files, on the path)
from io_files import CountingCapture

import tracking.io._opencv as opencv_reader
from restitution.batch.runner import ProcessSettings
from tracking.io import open_recording
from tracking.track import track_recording

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", type=Path, default=ROOT / "sample_videos")
    args = parser.parse_args()
    made: list[CountingCapture] = []
    original = opencv_reader._capture
    opencv_reader._capture = lambda path: (made.append(CountingCapture(original(path))), made[-1])[1]
    settings = ProcessSettings().track
    paths = sorted(args.folder.rglob("*.avi"))
    asked = decoded = 0
    wall = 0.0
    for path in paths:
        made.clear()
        with open_recording(path) as rec:
            start = time.perf_counter()
            _, meta = track_recording(rec, settings=settings)
            wall += time.perf_counter() - start
            time.sleep(0.05)  # the decode-ahead thread's last frames
            asked += meta.n_decoded
            decoded += sum(c.decoded for c in made)
    n = max(len(paths), 1)
    print(f"{len(paths)} drops: {asked / n:.1f} frames asked for, {decoded / n:.1f} decoded a drop "
          f"(the open's included); tracker {wall / n * 1e3:.1f} ms a drop")


if __name__ == "__main__":
    main()
