"""Benchmark: `wetimpact process` of a 50-drop synthetic condition with --jobs 2.

Renders (once, cached in the temp folder wetimpact_bench/) a 50-drop batch of the paper's case
(200 um, 4.5 mPa s, 2.36 m/s) with the synthetic camera, then measures in one run:

* the decode-only floor: every frame of every recording decoded and discarded, with the
  same two worker processes (and, for reference, serially);
* `process --jobs 2` (track + fit + per-drop tables, figures off and on), and figures off with
  the workers' decode-ahead threads forced on (the executor switches them off where the
  workers already use every core).

The ratio pipeline / floor says how much the analysis costs on top of reading the frames.
Accuracy of the same run (|e_n - e_true|, |v - v_true|) is reported beside the times.
Writes benchmarks/results/process_batch.{md,csv,png}.

Run:  /work/venv/bin/python benchmarks/process_batch.py [--drops 50]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
DATA = Path(tempfile.gettempdir()) / "wetimpact_bench"
RESULTS = HERE / "results"


def _decode(path: str) -> int:
    from tracking.io import open_recording

    n = 0
    with open_recording(Path(path)) as rec:
        for frame in rec.frames:
            n += frame.shape[0] > 0
    return n


def _render(n_drops: int) -> list[Path]:
    from simulate.camera import render_batch
    from simulate.params import ImpactParams

    folder = DATA / f"paper_case_{n_drops}"
    done = folder / "done.json"
    if done.is_file():
        return [Path(p) for p in json.loads(done.read_text())]
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    paths = render_batch(params, n_drops, folder, fmt="avi", seed=7)
    done.write_text(json.dumps([str(p) for p in paths]))
    return paths


def _timed(func, *args, repeat: int = 1) -> float:
    """Best wall time of ``repeat`` calls (the machine is shared: the minimum is the least disturbed)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        func(*args)
        best = min(best, time.perf_counter() - start)
    return best


def _decode_all(paths: list[Path], jobs: int) -> None:
    if jobs == 1:
        for p in paths:
            _decode(str(p))
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(_decode, [str(p) for p in paths]))


def _process(paths: list[Path], jobs: int, figures: bool) -> pd.DataFrame:
    from restitution.batch import ProcessSettings, process_recordings

    with tempfile.TemporaryDirectory() as out:
        result = process_recordings(paths, out, ProcessSettings(figures=figures), jobs=jobs)
        return result.drops


def _interleaved_best(paths: list[Path], jobs: int, repeat: int) -> tuple[float, float]:
    """Best wall times of process --no-figures as the executor sets it up and with the workers'
    decode-ahead thread forced on, the two runs alternating."""
    from restitution import executor

    rule = executor.workers_decode_ahead
    times: dict[bool, float] = {False: float("inf"), True: float("inf")}
    try:
        for _ in range(repeat):
            for forced in (False, True):
                executor.workers_decode_ahead = (lambda w, c: True) if forced else rule
                start = time.perf_counter()
                _process(paths, jobs, False)
                times[forced] = min(times[forced], time.perf_counter() - start)
    finally:
        executor.workers_decode_ahead = rule
    return times[False], times[True]


def _truth(path: Path) -> dict:
    return json.loads(path.with_name(path.name.split(".")[0] + ".truth.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drops", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    paths = _render(args.drops)
    rows = []
    _decode_all(paths[:4], 1)  # warm-up: imports and the page cache, not timed
    floor_serial = _timed(_decode_all, paths, 1, repeat=3)
    rows.append(("decode only, serial", floor_serial))
    floor = _timed(_decode_all, paths, args.jobs, repeat=3)
    rows.append((f"decode only, {args.jobs} processes (floor)", floor))
    drops = _process(paths, args.jobs, figures=False)
    t_process, t_ahead = _interleaved_best(paths, args.jobs, repeat=3)
    rows.append((f"process --jobs {args.jobs} --no-figures", t_process))
    rows.append((f"the same, workers decoding ahead (the default only with a core to spare)", t_ahead))
    t_figures = _timed(_process, paths, args.jobs, True, repeat=2)
    rows.append((f"process --jobs {args.jobs} (with figures)", t_figures))
    table = pd.DataFrame(rows, columns=["run", "wall_s"])
    table["ratio_to_floor"] = table["wall_s"] / floor
    table["per_drop_ms"] = 1e3 * table["wall_s"] / len(paths)

    truth = pd.DataFrame([_truth(p) for p in paths])
    ok = drops["status"].to_numpy() == "ok"
    err = np.abs(drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float))[ok]
    v_rel = np.abs(drops["v_impact_m_s"].to_numpy(float) / truth["v_impact_m_s"].to_numpy(float) - 1)[ok]
    accuracy = (f"{ok.sum()}/{len(paths)} drops ok; median |e_n - e_true| = {np.median(err):.4f}, "
                f"95th pct = {np.percentile(err, 95):.4f}, max |v/v_true - 1| = {100 * v_rel.max():.3f} %")

    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "process_batch.csv", index=False)
    lines = [
        "# process benchmark: 50-drop synthetic condition",
        "",
        f"{len(paths)} AVI recordings of the paper case (200 um, 4.5 mPa s, 2.36 m/s), "
        f"{args.jobs} worker processes on a {__import__('os').cpu_count()}-core machine shared "
        "with other work; one run, wall-clock, best of 3 (figures: best of 2).",
        "",
        "| run | wall (s) | ratio to floor | per drop (ms) |",
        "| --- | ---: | ---: | ---: |",
        *[f"| {r.run} | {r.wall_s:.2f} | {r.ratio_to_floor:.2f} | {r.per_drop_ms:.0f} |" for r in table.itertuples()],
        "",
        f"Accuracy in the same run: {accuracy}.",
        "",
    ]
    (RESULTS / "process_batch.md").write_text("\n".join(lines))
    _plot(table, RESULTS / "process_batch.png")
    print("\n".join(lines))


def _plot(table: pd.DataFrame, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 3.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.barh(table["run"], table["wall_s"], color=["0.6", "0.4", "tab:blue", "tab:cyan", "tab:orange"])
    for y, (wall, ratio) in enumerate(zip(table["wall_s"], table["ratio_to_floor"])):
        ax.text(wall, y, f" {ratio:.1f}x", va="center", fontsize=8)
    ax.set_xlabel("wall time (s)")
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
