"""Benchmark: `wetimpact process` of a 50-drop synthetic condition against the decode floor.

Renders (once, cached in the temp folder wetimpact_bench/) a 50-drop batch of the paper's case
(200 um, 4.5 mPa s, 2.36 m/s) with the synthetic camera, then measures in one run, the runs
interleaved round by round and the best round kept (the machine is shared):

* the decode floor: every frame of every recording decoded once with the same reader, on one
  core (this process pinned to one CPU) and with two worker processes;
* `process --jobs 1` on the same pinned core, with the default figures and with --no-figures;
* `process --jobs 2` (two worker processes), with and without figures;
* the time split of one serial pass (decoding ahead off, so every decode is timed where it
  happens), wall-clock and CPU: open, decode, track, fit, writing (track table and cache
  entry), figures, and the batch tables.

Ratios are pipeline / floor of the same run and the same parallelism; the targets of issue 14
are <= 2.0 (one core, figures), <= 1.2 (--jobs 2, figures), <= 1.3 (one core, no figures).
Accuracy of the same run (|e_n - e_true|, |v - v_true|) is reported beside the times.
Writes benchmarks/results/process_batch.{md,csv,png}.

Run:  python benchmarks/process_batch.py [--drops 50] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
DATA = Path(tempfile.gettempdir()) / "wetimpact_bench"
RESULTS = HERE / "results"
#: the issue's targets: (row, at most this ratio to its floor)
TARGETS = {"process --jobs 1": 2.0, "process --jobs 1 --no-figures": 1.3, "process --jobs 2": 1.2}
#: issue 5's accuracy targets: |e_n - e_true| median and 95th percentile, and |v/v_true - 1|
E_N_TARGETS, V_TARGET = (0.005, 0.015), 0.005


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


@contextmanager
def _cores(cpus: set[int]):
    """Run the block (and processes started in it) on ``cpus`` only."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def _decode_all(paths: list[Path], jobs: int) -> None:
    if jobs == 1:
        for p in paths:
            _decode(str(p))
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(_decode, [str(p) for p in paths]))


def _process(paths: list[Path], jobs: int, figures: bool) -> pd.DataFrame:
    from restitution.batch.runner import ProcessSettings, process_recordings

    with tempfile.TemporaryDirectory() as out:
        return process_recordings(paths, out, ProcessSettings(figures=figures), jobs=jobs).drops


def _runs(paths: list[Path], jobs: int) -> dict[str, tuple]:
    """The timed runs: label -> (function, arguments, pinned to one core)."""
    return {
        "decode only, one core (floor)": (_decode_all, (paths, 1), True),
        "process --jobs 1": (_process, (paths, 1, True), True),
        "process --jobs 1 --no-figures": (_process, (paths, 1, False), True),
        f"decode only, {jobs} processes (floor)": (_decode_all, (paths, jobs), False),
        f"process --jobs {jobs}": (_process, (paths, jobs, True), False),
        f"process --jobs {jobs} --no-figures": (_process, (paths, jobs, False), False),
    }


def _run_here(label: str, drops: int, jobs: int) -> float:
    """Wall time of one run in this (fresh) process, after its imports; pinned if it says so.

    Every run gets a process of its own: a worker pool forked from a process that has already
    run OpenCV's threaded functions can hang in OpenCV (seen on the tracker of the working
    tree), and one run's caches and heap must not help or hurt the next.
    """
    import restitution.batch.runner  # noqa: F401  (imports are not what is measured)
    import tracking.io  # noqa: F401

    func, args, pinned = _runs(_render(drops), jobs)[label]
    with _cores({min(os.sched_getaffinity(0))} if pinned else set(os.sched_getaffinity(0))):
        start = time.perf_counter()
        func(*args)
        return time.perf_counter() - start


def _in_child(*args: str) -> str:
    """Run this script with ``args`` in a fresh interpreter; its last line of output."""
    done = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True, check=True)
    return done.stdout.strip().splitlines()[-1]


def _timed_rounds(drops: int, jobs: int, rounds: int) -> dict[str, float]:
    """Best wall time of every run over ``rounds`` rounds, the runs interleaved in each round."""
    best: dict[str, float] = {}
    for _ in range(rounds):
        for label in _runs([], jobs):
            wall = float(_in_child("--run", label, "--drops", str(drops), "--jobs", str(jobs)))
            best[label] = min(best.get(label, float("inf")), wall)
    return best


class _TimedFrames:
    """A frame source whose reads are timed, wall and CPU (decode share of the tracking time)."""

    def __init__(self, source) -> None:
        self._source = source
        self.seconds = 0.0
        self.cpu_seconds = 0.0

    def __getitem__(self, index):
        start, cpu = time.perf_counter(), time.process_time()
        frame = self._source[index]
        self.seconds += time.perf_counter() - start
        self.cpu_seconds += time.process_time() - cpu
        return frame

    def __getattr__(self, name: str):
        return getattr(self._source, name)

    def __len__(self) -> int:
        return len(self._source)


#: the stages of the time split, in the order of a drop's work
STAGES = ("open", "decode", "track", "fit", "writing", "figures", "batch tables")


def _time_split(paths: list[Path]) -> dict[str, list[float]]:
    """Seconds per stage, wall and CPU, of one serial pass over ``paths``, decoding ahead off,
    figures on: open (the reader), decode (every frame read), track (the rest of the tracker),
    fit (kinematics and fit_impact), writing (the track table and the cache entry), figures
    (both PNG/JPEG files), batch tables (drops.csv and drops.parquet)."""
    from dataclasses import replace

    from restitution.batch.runner import _write_tables, drops_table, physical_columns
    from restitution.drop.figures import save_drop_figures
    from restitution.drop.fit import fit_impact
    from restitution.drop.frame_keeper import keep_frames
    from restitution.drop.kinematics import to_physical
    from restitution.outputs import store_cached_row, write_columns
    from tracking.io import open_recording, set_decode_ahead
    from tracking.track import track_recording

    def now() -> tuple[float, float]:
        return time.perf_counter(), time.process_time()

    split = {stage: [0.0, 0.0] for stage in STAGES}

    def add(stage: str, since: tuple[float, float], until: tuple[float, float]) -> None:
        split[stage][0] += until[0] - since[0]
        split[stage][1] += until[1] - since[1]

    rows = []
    set_decode_ahead(False)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            for k, path in enumerate(paths):
                t0 = now()
                with open_recording(path) as rec:
                    kept = keep_frames(rec)
                    timed = _TimedFrames(kept.frames)
                    t1 = now()
                    track, meta = track_recording(replace(kept, frames=timed))
                    t2 = now()
                    kin = to_physical(track, meta, mm_per_px=rec.mm_per_px,
                                      granule_diameter_mm=rec.conditions.get("granule_diameter_mm"))
                    fit = fit_impact(kin)
                    t3 = now()
                    write_columns(out / "tracks" / f"d{k}.csv", physical_columns(f"d{k}", track, kin.table))
                    row = {"video": f"d{k}", "status": "ok", **fit.as_row()}
                    store_cached_row(out, f"d{k}", "key", row)
                    t4 = now()
                    save_drop_figures(out, f"d{k}", kept.frames, track, meta, kin, fit)
                    t5 = now()
                rows.append(row)
                add("open", t0, t1)
                split["decode"][0] += timed.seconds
                split["decode"][1] += timed.cpu_seconds
                add("track", t1, t2)
                split["track"][0] -= timed.seconds
                split["track"][1] -= timed.cpu_seconds
                add("fit", t2, t3)
                add("writing", t3, t4)
                add("figures", t4, t5)
            t6 = now()
            _write_tables(out, drops_table(rows)[0])
            add("batch tables", t6, now())
    finally:
        set_decode_ahead(True)
    return split


def _in_child_drops(paths: list[Path], out: Path) -> pd.DataFrame:
    """drops.csv of `wetimpact process` (one job, no figures) over ``paths``, run in a fresh process."""
    wetimpact = Path(sys.executable).with_name("wetimpact")
    subprocess.run([str(wetimpact), "process", *map(str, paths), "--out", str(out), "--no-figures", "--no-progress"],
                   capture_output=True, check=False)
    return pd.read_csv(out / "drops.csv").set_index("path").loc[[str(p) for p in paths]].reset_index()


def _truth(path: Path) -> dict:
    return json.loads(path.with_name(path.name.split(".")[0] + ".truth.json").read_text())


def _accuracy(paths: list[Path], drops: pd.DataFrame) -> str:
    truth = pd.DataFrame([_truth(p) for p in paths])
    ok = drops["status"].to_numpy() == "ok"
    err = np.abs(drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float))[ok]
    v_rel = np.abs(drops["v_impact_m_s"].to_numpy(float) / truth["v_impact_m_s"].to_numpy(float) - 1)[ok]
    return (f"{ok.sum()}/{len(paths)} drops ok; median |e_n - e_true| = {np.median(err):.4f}, "
            f"95th pct = {np.percentile(err, 95):.4f}, max |v/v_true - 1| = {100 * v_rel.max():.3f} % "
            f"(issue 5's targets: median <= {E_N_TARGETS[0]}, 95th pct <= {E_N_TARGETS[1]}, "
            f"|v/v_true - 1| <= {100 * V_TARGET:g} %)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drops", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--run", help=argparse.SUPPRESS)  # internal: time one run in this process
    parser.add_argument("--split", action="store_true", help=argparse.SUPPRESS)  # internal: the time split
    args = parser.parse_args()
    paths = _render(args.drops)
    if args.run:
        print(_run_here(args.run, args.drops, args.jobs))
        return
    if args.split:
        with _cores({min(os.sched_getaffinity(0))}):
            print(json.dumps(_time_split(paths)))
        return
    load_before = os.getloadavg()[0]
    _decode_all(paths, 1)  # the page cache, not timed
    best = _timed_rounds(args.drops, args.jobs, args.rounds)
    split = json.loads(_in_child("--split", "--drops", str(args.drops)))
    load_after = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:  # the accuracy of these recordings, this code
        drops = _in_child_drops(paths, Path(out))

    floors = {1: best["decode only, one core (floor)"], args.jobs: best[f"decode only, {args.jobs} processes (floor)"]}
    table = pd.DataFrame([(label, wall) for label, wall in best.items()], columns=["run", "wall_s"])
    table["ratio_to_floor"] = [wall / floors[1 if "one core" in label or "--jobs 1" in label else args.jobs]
                               for label, wall in best.items()]
    table["per_drop_ms"] = 1e3 * table["wall_s"] / len(paths)
    table["target"] = [TARGETS.get(label, np.nan) for label in table["run"]]
    split_table = pd.DataFrame({"stage": list(split), "per_drop_ms": [1e3 * v[0] / len(paths) for v in split.values()],
                                "cpu_per_drop_ms": [1e3 * v[1] / len(paths) for v in split.values()]})
    split_table["share_of_floor"] = split_table["per_drop_ms"] / (1e3 * floors[1] / len(paths))

    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "process_batch.csv", index=False)
    lines = [
        "# process benchmark: 50-drop synthetic condition",
        "",
        f"{len(paths)} AVI recordings of the paper case (200 um, 4.5 mPa s, 2.36 m/s, 512 x 256 px, "
        f"~50 frames each) on a {os.cpu_count()}-core machine shared with other work (load average "
        f"{load_before:.1f} before, {load_after:.1f} after); one run, wall-clock, best of "
        f"{args.rounds} interleaved rounds. 'One core': this process pinned to one CPU (`--jobs 1` "
        "then has no second core for the reader's decode-ahead thread). Command: "
        "`python benchmarks/process_batch.py`.",
        "",
        "| run | wall (s) | ratio to its floor | target | per drop (ms) |",
        "| --- | ---: | ---: | ---: | ---: |",
        *[f"| {r.run} | {r.wall_s:.2f} | {r.ratio_to_floor:.2f} | "
          f"{'' if np.isnan(r.target) else f'<= {r.target:.1f}'} | {r.per_drop_ms:.1f} |" for r in table.itertuples()],
        "",
        "Time split of one serial pass, one core, decoding ahead off (every decode timed where it "
        "happens), per drop, wall-clock and as a share of the one-core floor, and the CPU time of "
        "this process (its wall time less the waiting for the core the machine's other work "
        "holds): open (the reader), decode (every frame read), track (the rest of the tracker), "
        "fit (kinematics and the fits), writing (the track table and the cache entry), figures "
        "(the v(x) PNG and the key-frame JPEG), batch tables (drops.csv and drops.parquet):",
        "",
        "| stage | per drop (ms) | share of the floor | CPU per drop (ms) |",
        "| --- | ---: | ---: | ---: |",
        *[f"| {r.stage} | {r.per_drop_ms:.2f} | {r.share_of_floor:.2f} | {r.cpu_per_drop_ms:.2f} |"
          for r in split_table.itertuples()],
        "",
        f"Accuracy in the same run: {_accuracy(paths, drops)}.",
        "",
    ]
    (RESULTS / "process_batch.md").write_text("\n".join(lines))
    _plot(table, RESULTS / "process_batch.png")
    print("\n".join(lines))


def _plot(table: pd.DataFrame, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = ["0.5" if "floor" in run else "tab:blue" if "no-figures" in run else "tab:orange" for run in table["run"]]
    ax.barh(table["run"], table["wall_s"], color=colours)
    for y, (wall, ratio) in enumerate(zip(table["wall_s"], table["ratio_to_floor"])):
        ax.text(wall, y, f" {ratio:.2f}x", va="center", fontsize=8)
    ax.set_xlabel("wall time (s), ratio to the floor of the same parallelism")
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
