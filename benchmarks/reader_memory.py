"""Benchmark: reading through a 2 GB recording with bounded resident memory.

Generates (in a temp folder, deleted afterwards) a 2 GiB 12-bit packed Photron MRAW
(+ .cihx) and a 2 GiB uncompressed 16-bit TIFF stack, 1024 x 1024 px frames, then reads every
frame in a fresh child process and reports the child's peak resident set (VmHWM) and the
decode throughput. For comparison the same files are read through ``np.memmap`` (what
pyMRAW and ``tifffile.memmap`` do): touched pages of a map stay resident, so its peak grows
with the file. The readers in :mod:`tracking.io` use positioned reads instead.

Frames come from the OS page cache (the files were just written), so throughput is the
decode cost, not the disk's.

Writes benchmarks/results/reader_memory.{md,csv,png}.

Run:  /work/venv/bin/python benchmarks/reader_memory.py [--gib 2.0]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from reader_common import RESULTS, markdown_table

from io_files import cihx_text, pack_12bit  # the test-suite writers (see reader_common)

SHAPE = (1024, 1024)
LIMIT_MB = 500.0


def _pattern_frames(n: int, bits: int):
    """n distinct frames without holding more than one: a gradient shifted per frame."""
    base = (np.add.outer(np.arange(SHAPE[0]), np.arange(SHAPE[1])) % 2**bits).astype(np.uint16)
    for i in range(n):
        yield np.roll(base, i, axis=1)


def write_big_mraw(folder: Path, gib: float) -> Path:
    frame_bytes = SHAPE[0] * SHAPE[1] * 3 // 2
    n = int(gib * 2**30 // frame_bytes)
    path = folder / "big12.mraw"
    with path.open("wb") as out:
        for frame in _pattern_frames(n, 12):
            out.write(pack_12bit(frame))
    path.with_suffix(".cihx").write_bytes(cihx_text(n, SHAPE, 12, 12))
    return path


def write_big_tiff(folder: Path, gib: float) -> Path:
    import tifffile

    n = int(gib * 2**30 // (SHAPE[0] * SHAPE[1] * 2))
    path = folder / "big16.tif"
    with tifffile.TiffWriter(path, bigtiff=True) as tif:
        tif.write(_pattern_frames(n, 16), shape=(n, *SHAPE), dtype=np.uint16,
                  photometric="minisblack", metadata={"fps": 4000.0})
    return path


def _peak_rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM in /proc/self/status")


def child(path: Path, mode: str) -> None:
    """Read every frame of ``path`` (mode "reader" or "memmap"), print a JSON line."""
    from tracking.io import open_recording
    from tracking.io._rawfile import unpack_12bit

    rss_start = _peak_rss_mb()
    start = time.perf_counter()
    checksum = 0
    if mode == "reader":
        with open_recording(path) as rec:
            for frame in rec.frames:
                checksum += int(frame[::64, ::64].sum())
            n = rec.n_frames
    else:
        if path.suffix == ".mraw":
            raw = np.memmap(path, dtype=np.uint8, mode="r")
            frames = raw.reshape(-1, SHAPE[0] * SHAPE[1] * 3 // 2)
            for packed in frames:  # the same per-frame unpack, fed from the map
                frame = unpack_12bit(packed).reshape(SHAPE)
                checksum += int(frame[::64, ::64].sum())
        else:
            import tifffile

            frames = tifffile.memmap(path)
            for frame in frames:
                frame = np.array(frame)  # the copy a reader returns
                checksum += int(frame[::64, ::64].sum())
        n = len(frames)
    elapsed = time.perf_counter() - start
    print(json.dumps({"n_frames": n, "elapsed_s": elapsed, "rss_start_mb": rss_start,
                      "rss_peak_mb": _peak_rss_mb(), "checksum": checksum}))


def measure(path: Path, mode: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(path), mode],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gib", type=float, default=2.0, help="size of each recording, GiB")
    parser.add_argument("--child", nargs=2, metavar=("PATH", "MODE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(Path(args.child[0]), args.child[1])
        return
    folder = Path(tempfile.mkdtemp(prefix="wetimpact_reader_memory_"))
    rows = []
    try:
        for label, writer in [("MRAW 12-bit packed", write_big_mraw),
                              ("TIFF 16-bit", write_big_tiff)]:
            path = writer(folder, args.gib)
            size_mb = path.stat().st_size / 2**20
            for mode in ("reader", "memmap"):
                result = measure(path, mode)
                rows.append({
                    "format": label, "mode": "tracking.io" if mode == "reader" else "np.memmap",
                    "file_mb": round(size_mb), "frames": result["n_frames"],
                    "peak_rss_mb": round(result["rss_peak_mb"], 1),
                    "rss_after_imports_mb": round(result["rss_start_mb"], 1),
                    "frames_per_s": round(result["n_frames"] / result["elapsed_s"], 1),
                    "mb_per_s": round(size_mb / result["elapsed_s"], 1),
                })
                print(rows[-1], flush=True)
            path.unlink()
            for side in path.parent.glob(path.stem + ".*"):
                side.unlink()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    write_results(pd.DataFrame(rows))


def write_results(table: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "reader_memory.csv", index=False)
    ours = table[table["mode"] == "tracking.io"]
    verdict = "PASS" if (ours["peak_rss_mb"] < LIMIT_MB).all() else "FAIL"
    lines = [
        "# Reading a 2 GB recording: peak resident memory",
        "",
        f"Frames of {SHAPE[0]} x {SHAPE[1]} px, every frame read once in a fresh process; "
        "peak RSS is the child's VmHWM (includes Python, NumPy, OpenCV: see "
        "`rss_after_imports_mb`). Files served from the page cache.",
        "",
        f"Limit {LIMIT_MB:.0f} MB for tracking.io: **{verdict}**.",
        "",
        markdown_table(table),
        "",
        "np.memmap rows: the same read-through with a memory map; every touched page stays "
        "mapped and resident, so its peak grows with the file.",
        "",
        "Run: `/work/venv/bin/python benchmarks/reader_memory.py`",
    ]
    (RESULTS / "reader_memory.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    labels = [f"{f}\n{m}" for f, m in zip(table["format"], table["mode"])]
    colours = ["tab:blue" if m == "tracking.io" else "tab:grey" for m in table["mode"]]
    ax.barh(labels, table["peak_rss_mb"], color=colours)
    ax.axvline(LIMIT_MB, color="tab:red", linestyle="--", label=f"{LIMIT_MB:.0f} MB limit")
    ax.set_xlabel("peak resident memory (MB)")
    ax.set_title("Reading a 2 GiB recording through")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(RESULTS / "reader_memory.png", dpi=120)
    print((RESULTS / "reader_memory.md").read_text())


if __name__ == "__main__":
    main()
