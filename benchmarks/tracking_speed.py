"""Tracking time against decode-only time with the same reader, measured in one run.

For each recording format the synthetic camera writes, the script times

* decode: reading every frame of the recording with its tracking.io reader into an array (the
  least any consumer does: for memory-mapped TIFF and MRAW that is a copy, for MJPEG AVI the
  JPEG decode);
* track (all frames): track_recording of a granule that sticks to the wall, with the rest
  criterion switched off, so every one of the 150 frames is analysed;
* track (default): the same recording as users run it: the tracker stops once the granule has
  rested for 20 frames and never reads the rest;
* for MJPEG AVI also track (all frames) with the reader's decoding ahead switched off (and the
  tracker's prefetch hint ignored), to show in the same run what the decode-ahead thread gains.

Repetitions are interleaved (decode, track, decode, track, ...) and the median is kept, so the
ratios compare like with like on a shared machine. Also reported: frames per second of the
tracker on in-memory 512 x 256 8-bit frames, whole runs (background model included) and the
frame loop alone: the extra time of tracking all 150 frames over tracking the first 50 (same
background sampling), per extra frame.

    python benchmarks/tracking_speed.py            # writes benchmarks/results/tracking_speed.*
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from reader_common import RESULTS, markdown_table  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "test_tracking"))
from trk_scenes import CAMERA, rendered  # noqa: E402

from simulate.camera import write_drop  # noqa: E402
from tracking.io import Recording, open_recording, set_decode_ahead  # noqa: E402
from tracking.track import TrackSettings, track_recording  # noqa: E402

REPEATS = 15
#: the short run that, subtracted from the full one, leaves the frame loop's own time
HEAD_FRAMES = 50
#: every frame analysed: the granule sticks and the rest criterion is switched off
ALL_FRAMES = TrackSettings(rest_s=1e3)
#: the AVI run with the reader's decode-ahead thread switched off
NO_AHEAD = "all frames, no decode-ahead"


def _decode(rec) -> int:
    frames = rec.frames
    for i in range(len(frames)):
        np.array(frames[i])
    return len(frames)


def _median_times(make_rec, settings: TrackSettings) -> tuple[float, float, int, int]:
    """Median decode time and median tracking time (s), frames analysed and frames decoded."""
    decode, track = [], []
    for _ in range(REPEATS):
        rec = make_rec()
        t0 = time.perf_counter()
        _decode(rec)
        decode.append(time.perf_counter() - t0)
        rec.close()
        rec = make_rec()
        t0 = time.perf_counter()
        result, meta = track_recording(rec, settings=settings)
        track.append(time.perf_counter() - t0)
        rec.close()  # a reader's decoding ahead past the last frame asked for ends here
    return statistics.median(decode), statistics.median(track), len(result), meta.n_decoded


def _loop_fps(frames: np.ndarray, fps: float) -> tuple[int, int]:
    """Frames per second of the frame loop alone and the number of extra frames it is measured
    on: the median over interleaved pairs of (time of all frames - time of the first
    HEAD_FRAMES), both with every frame analysed and the same background sampling."""
    extra = len(frames) - HEAD_FRAMES
    differences = []
    for _ in range(REPEATS):
        times = []
        for subset in (frames, frames[:HEAD_FRAMES]):
            rec = Recording.from_array(subset, fps=fps)
            t0 = time.perf_counter()
            track_recording(rec, settings=ALL_FRAMES)
            times.append(time.perf_counter() - t0)
        differences.append(times[0] - times[1])
    return round(extra / statistics.median(differences)), extra


def plot(table: pd.DataFrame) -> None:
    """benchmarks/results/tracking_speed.png: the ratios of ``table`` (the results CSV) by reader
    and run, with the target."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for run, group in table.groupby("run"):
        short = {NO_AHEAD: "all, no ahead"}.get(run, run.split(" ")[0])
        ax.bar([f"{r}\n{short}" for r in group["reader"]], group["track/decode"], label=run)
    ax.set_yscale("log")
    ax.axhline(1.3, color="k", lw=0.8, ls="--", label="target 1.3 (AVI, every frame)")
    ax.set_ylabel("tracking time / decode time")
    ax.legend(fontsize=7)
    ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "tracking_speed.png", dpi=120)


def main() -> None:
    stuck, _ = rendered("stuck", 0)  # 150 frames, every one with the granule in view
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in ("memory", "avi", "tiff", "mraw"):
            runs = [("all frames", ALL_FRAMES), ("default (stops at rest)", TrackSettings())]
            if fmt == "avi":
                runs.append((NO_AHEAD, ALL_FRAMES))
            for label, settings in runs:
                drop = stuck
                if fmt == "memory":
                    def make(drop=drop):
                        return Recording.from_array(drop.frames, fps=drop.camera.fps)
                else:
                    path = write_drop(drop, Path(tmp) / f"{fmt}_{len(drop.frames)}", fmt=fmt)

                    def make(path=path):
                        return open_recording(path, fps=CAMERA.fps)
                set_decode_ahead(label != NO_AHEAD)
                try:
                    t_dec, t_trk, n_track, n_dec = _median_times(make, settings)
                finally:
                    set_decode_ahead(True)
                n = len(drop.frames)
                rows.append({
                    "reader": fmt, "run": label, "frames": n, "frames_tracked": n_track,
                    "frames_decoded": n_dec, "decode_ms": round(1e3 * t_dec, 1),
                    "track_ms": round(1e3 * t_trk, 1), "track/decode": round(t_trk / t_dec, 2),
                    "track_fps": round(n_track / t_trk),
                })
                print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "tracking_speed.csv", index=False)
    mem = table[(table["reader"] == "memory") & table["run"].str.startswith("all")].iloc[0]
    loop_fps, extra = _loop_fps(stuck.frames, stuck.camera.fps)
    text = [
        "# Tracking speed: time / decode-only time with the same reader",
        "",
        f"Synthetic drops of the camera ({CAMERA.rows} x {CAMERA.cols} px, 8-bit, 4000 fps), "
        f"medians of {REPEATS} interleaved repetitions in one run (`python benchmarks/tracking_speed.py`).",
        "",
        markdown_table(table),
        "",
        f"In-memory frames: **{mem['track_fps']} frames/s** tracked on one core "
        f"(all {mem['frames_tracked']} frames of the stuck-granule recording, background model included); "
        f"the frame loop alone ({extra} frames more: median over {REPEATS} interleaved pairs of the "
        f"time of all {len(stuck.frames)} frames minus that of the first {HEAD_FRAMES}): **{loop_fps} frames/s**.",
        "",
        "For in-memory frames the 'decode' is a bare copy, so the ratio there only shows the "
        "tracker's own cost.",
        "`track/decode` compares tracking with reading every frame of the same file; in the "
        "default run the tracker stops at rest and reads only `frames_decoded` frames "
        "(background samples included).",
        "The AVI reader decodes up to 8 MiB of frames (64 here) ahead on a second thread for a "
        "consumer that works between frames (the tracker, which also asks for it before its "
        "background model), not for one that only reads (the decode-only run): the AVI ratio "
        f"gains from a free second core; the row '{NO_AHEAD}' is the same run with it switched off.",
        "The machine is shared (2 cores, several jobs): absolute times scatter, the ratios less.",
    ]
    (RESULTS / "tracking_speed.md").write_text("\n".join(text) + "\n")
    plot(table)
    print((RESULTS / "tracking_speed.md").read_text())


if __name__ == "__main__":
    main()
