"""Benchmark: decode throughput of every reader, against the bare library call it wraps.

One recording per format at the synthetic camera's default geometry (512 x 256 px, 400
frames, a moving disk on a noisy gradient), written to a temp folder (deleted afterwards).
Measured in one run, frames per second:

* ``sequential``: every frame in order (``for frame in src``);
* ``stride 4``: every 4th frame forward (a tracker skipping frames);
* ``random``: 40 frames in a random order (seeks for video);
* ``baseline``: the same sequential read with the underlying library alone (OpenCV
  ``VideoCapture.read``, ``tifffile``, ``cv2.imread``, ``np.memmap`` + copy); the ratio
  ``sequential / baseline`` is the cost of the FrameSource layer (> 1: faster than the bare
  call).

Reader and baseline runs alternate; every rate is the best of three. Frames come from the
page cache. Writes benchmarks/results/reader_throughput.{md,csv,png}.

Run:  /work/venv/bin/python benchmarks/reader_throughput.py [--frames 400]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import tifffile
from reader_common import RESULTS, markdown_table

from io_files import make_frames, write_cine, write_image_folder, write_mraw, write_tiff, write_video
from tracking.io import open_frames
from tracking.io._rawfile import unpack_12bit

SHAPE = (512, 256)
RANDOM_FRAMES = 40
REPEATS = 3


def _video_baseline(path: Path) -> int:
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def _memmap_baseline(path: Path, dtype: str, n: int) -> int:
    frames = np.memmap(path, dtype=dtype, mode="r").reshape(n, *SHAPE)
    for frame in frames:
        np.array(frame)
    return n


def _memmap_12bit_baseline(path: Path, n: int) -> int:
    packed = np.memmap(path, dtype=np.uint8, mode="r").reshape(n, -1)
    for frame in packed:
        unpack_12bit(frame)
    return n


def _tiff_baseline(path: Path) -> int:
    with tifffile.TiffFile(path) as tif:
        for page in tif.pages:
            page.asarray()
        return len(tif.pages)


def _folder_baseline(folder: Path, suffix: str) -> int:
    files = sorted(folder.glob(f"*{suffix}"))
    for file in files:
        if suffix == ".png":
            cv2.imread(str(file), cv2.IMREAD_UNCHANGED)
        else:
            tifffile.imread(file)
    return len(files)


def formats(folder: Path, n: int) -> list[tuple[str, Path, str, Callable[[], int]]]:
    """(label, path, baseline name, baseline) for every format, files written into folder."""
    f8, f12, f16 = (make_frames(n, SHAPE, bits=b) for b in (8, 12, 16))
    m8 = write_mraw(folder / "m8", f8, n, SHAPE, 8)
    m12 = write_mraw(folder / "m12", f12, n, SHAPE, 12)
    m16 = write_mraw(folder / "m16", f12, n, SHAPE, 16, 12)
    tif = write_tiff(folder / "raw.tif", f16)
    zlib = write_tiff(folder / "zlib.tif", f16, compression="zlib")
    cine = write_cine(folder / "c.cine", f12, 4000, np.arange(n) / 4000)
    png = write_image_folder(folder / "png", f16)
    tifs = write_image_folder(folder / "tifs", f8, ".tif")
    mjpeg = write_video(folder / "mjpeg.avi", f8, "MJPG")
    raw = write_video(folder / "raw.avi", f8, 0)
    ffv1 = write_video(folder / "ffv1.mkv", f16, "FFV1")
    return [
        ("MRAW 8-bit", m8, "np.memmap copy", lambda: _memmap_baseline(m8, "u1", n)),
        ("MRAW 12-bit packed", m12, "np.memmap + unpack", lambda: _memmap_12bit_baseline(m12, n)),
        ("MRAW 16-bit", m16, "np.memmap copy", lambda: _memmap_baseline(m16, "<u2", n)),
        ("TIFF 16-bit", tif, "tifffile pages", lambda: _tiff_baseline(tif)),
        ("TIFF 16-bit deflate", zlib, "tifffile pages", lambda: _tiff_baseline(zlib)),
        ("CINE 16-bit", cine, "-", lambda: 0),
        ("PNG folder 16-bit", png, "cv2.imread", lambda: _folder_baseline(png, ".png")),
        ("TIFF folder 8-bit", tifs, "tifffile.imread", lambda: _folder_baseline(tifs, ".tif")),
        ("AVI MJPEG 8-bit", mjpeg, "cv2 read", lambda: _video_baseline(mjpeg)),
        ("AVI raw 8-bit", raw, "cv2 read", lambda: _video_baseline(raw)),
        ("MKV FFV1 16-bit", ffv1, "cv2 read", lambda: _video_baseline(ffv1)),
    ]


def _rate(action: Callable[[], int]) -> float:
    start = time.perf_counter()
    count = action()
    return count / (time.perf_counter() - start)


def measure(label: str, path: Path, baseline_name: str, baseline: Callable[[], int]) -> dict:
    """Rates of one format; reader and baseline runs alternate, best of ``REPEATS`` each."""
    source = open_frames(path)
    n = len(source)
    order = np.random.default_rng(0).permutation(n)[:RANDOM_FRAMES]
    actions = {
        "sequential_fps": lambda: sum(1 for _ in source),
        "stride4_fps": lambda: sum(1 for i in range(0, n, 4) if source[i] is not None),
        "random_fps": lambda: sum(1 for i in order if source[int(i)] is not None),
    }
    if baseline_name != "-":
        actions["baseline_fps"] = baseline
    best = dict.fromkeys(actions, 0.0)
    for _ in range(REPEATS):
        for name, action in actions.items():
            best[name] = max(best[name], _rate(action))
    source.close()
    base = best.pop("baseline_fps", float("nan"))
    return {"format": label, "frames": n, **best, "baseline": baseline_name,
            "baseline_fps": base, "sequential_over_baseline": best["sequential_fps"] / base}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=400, help="frames per recording")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="wetimpact_reader_throughput_"))
    try:
        rows = [measure(*spec) for spec in formats(folder, args.frames)]
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    table = pd.DataFrame(rows).round({"sequential_fps": 0, "stride4_fps": 0, "random_fps": 0,
                                      "baseline_fps": 0, "sequential_over_baseline": 2})
    write_results(table)


def write_results(table: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "reader_throughput.csv", index=False)
    lines = [
        "# Reader decode throughput (frames/s)",
        "",
        f"{SHAPE[0]} x {SHAPE[1]} px frames, {int(table['frames'].iloc[0])} per recording, "
        "one process, files in the page cache; reader and baseline runs alternate and every "
        "rate is the best of three, measured in one invocation on a shared 2-core machine "
        "(other work running: expect +-30 % between invocations; the ratios are steadier).",
        "",
        markdown_table(table),
        "",
        "The real-time rate of the lab camera is 4000 frames/s.",
        "",
        "Run: `/work/venv/bin/python benchmarks/reader_throughput.py`",
    ]
    (RESULTS / "reader_throughput.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(7, 4))
    y = np.arange(len(table))
    for offset, column, colour in [(-0.27, "sequential_fps", "tab:blue"),
                                   (0.0, "stride4_fps", "tab:green"),
                                   (0.27, "random_fps", "tab:orange")]:
        ax.barh(y + offset, table[column], height=0.27, color=colour, label=column[:-4])
    ax.set_yticks(y, table["format"])
    ax.set_xscale("log")
    ax.axvline(4000, color="grey", linestyle=":", label="4000 fps")
    ax.set_xlabel("frames per second (log)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "reader_throughput.png", dpi=120)
    print((RESULTS / "reader_throughput.md").read_text())


if __name__ == "__main__":
    main()
