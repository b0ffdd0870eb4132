"""Benchmark: the whole chain on the 50-drop set, run time against e_n error per tracker setting.

The 50-drop set is the one of benchmarks/process_batch.py (the paper's case, 200 um,
4.5 mPa s, 2.36 m/s, rendered once by the synthetic camera and cached in the temp folder
wetimpact_bench/), so both benchmarks measure the same files.

For every tracker setting the per-drop chain (open -> track -> kinematics -> fit -> e_n)
runs over all 50 drops on one core, in one process, and is timed; |e_n - e_true| comes from
the camera's truth files. The settings:

* region of interest (the tracker's default: fit only around the predicted granule) vs a
  full-frame search in every frame (the benchmark drops the prediction, so every frame takes
  the tracker's lost-granule path);
* every frame vs every 2nd / 3rd frame (a strided view of the recording at fps / k);
* edge sampling density: 32 / 96 (default) / 192 rays per circle fit;
* sub-pixel circle fit: the default geometric fit (Taubin seed refined by Gauss-Newton with
  Tukey weights) vs one Gauss-Newton step vs the algebraic Taubin circle alone (the tracker
  has no switch for it: the benchmark wraps tracking.granule.refine_circle).

The time is reported as the ratio to the decode-only floor (every frame of the 50 files
decoded, nothing else) measured in the same run. The rest of the chain (stats + compare +
report over the default run's drops table) does not depend on the tracker setting and is
timed once. Writes benchmarks/results/pipeline_settings.{md,csv,png}.

Run:  /work/venv/bin/python benchmarks/pipeline_settings.py [--drops 50]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from process_batch import _decode, _render  # the same cached 50-drop set

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


@dataclass(frozen=True)
class Variant:
    """One tracker setting of the benchmark."""

    name: str
    stride: int = 1
    full_frame: bool = False
    n_rays: int = 96
    subpixel: str = "geometric"


VARIANTS = (
    Variant("default: ROI, every frame, 96 rays"),
    Variant("full-frame search", full_frame=True),
    Variant("every 2nd frame", stride=2),
    Variant("every 3rd frame", stride=3),
    Variant("32 rays", n_rays=32),
    Variant("192 rays", n_rays=192),
    Variant("every 2nd frame, 32 rays", stride=2, n_rays=32),
    Variant("1 Gauss-Newton step", subpixel="one_step"),
    Variant("algebraic Taubin only", subpixel="algebraic"),
)


class StridedFrames:
    """Every k-th frame of a frame source, lazily (decodes only the frames asked for)."""

    def __init__(self, frames, stride: int) -> None:
        self._frames, self._stride = frames, stride
        self.shape, self.dtype = frames.shape, frames.dtype
        self.timestamps_s = None

    def __len__(self) -> int:
        return (len(self._frames) + self._stride - 1) // self._stride

    def __getitem__(self, i: int):
        return self._frames[int(i) * self._stride]


class StridedRecording:
    """A recording seen at fps / k (what the tracker needs: frames, fps, path)."""

    def __init__(self, rec, stride: int) -> None:
        self.frames = StridedFrames(rec.frames, stride)
        self.fps = rec.fps / stride
        self.path = rec.path


@contextmanager
def _full_frame_search(enabled: bool):
    """Make the tracker forget its prediction, so it searches the whole frame every time."""
    import tracking.track as track_module

    original = track_module._Loop.predict
    if enabled:
        track_module._Loop.predict = lambda self: None
    try:
        yield
    finally:
        track_module._Loop.predict = original


@contextmanager
def _subpixel_method(method: str):
    """Swap the geometric refinement of the tracker's circle fit for a cheaper one."""
    import tracking.granule as granule

    original = granule.refine_circle

    def one_step(rows, cols, seed, **kwargs):
        return original(rows, cols, seed, **{**kwargs, "n_iter": 1})

    def algebraic(rows, cols, seed, **kwargs):
        _, cov, weights, rms = one_step(rows, cols, seed, **kwargs)
        return np.asarray(seed, dtype=float), cov, weights, rms

    granule.refine_circle = {"geometric": original, "one_step": one_step,
                             "algebraic": algebraic}[method]
    try:
        yield
    finally:
        granule.refine_circle = original


def _chain(path: Path, variant: Variant) -> float:
    """e_n of one recording through the per-drop chain with the variant's settings."""
    from restitution.drop.fit import fit_impact
    from restitution.drop.kinematics import to_physical
    from tracking.io import open_recording
    from tracking.track import TrackSettings, track_recording

    with open_recording(path) as rec:
        source = StridedRecording(rec, variant.stride) if variant.stride > 1 else rec
        track, meta = track_recording(source, settings=TrackSettings(n_rays=variant.n_rays))
        kin = to_physical(track, meta, mm_per_px=rec.mm_per_px,
                          granule_diameter_mm=rec.conditions.get("granule_diameter_mm"))
        return fit_impact(kin).e_n


def _truth(paths: list[Path]) -> np.ndarray:
    return np.array([json.loads(p.with_name(p.name.split(".")[0] + ".truth.json").read_text())["e_n"]
                     for p in paths])


def _run_variants(paths: list[Path], e_true: np.ndarray) -> pd.DataFrame:
    """Every variant on every drop, interleaved drop by drop so that load on the shared
    machine hits all variants alike; CPU time of this process, not wall time."""
    e_n = np.full((len(VARIANTS), len(paths)), np.nan)
    cpu_s = np.zeros(len(VARIANTS))
    for j, path in enumerate(paths):
        for i, variant in enumerate(VARIANTS):
            start = time.process_time()
            with _full_frame_search(variant.full_frame), _subpixel_method(variant.subpixel):
                try:
                    e_n[i, j] = _chain(path, variant)
                except Exception as exc:  # a setting that loses a drop is a result, not a crash
                    print(f"  {variant.name}: {path.name} failed: {exc}")
            cpu_s[i] += time.process_time() - start
    rows = []
    for i, variant in enumerate(VARIANTS):
        error = np.abs(e_n[i] - e_true)
        ok = np.isfinite(error)
        rows.append({
            "setting": variant.name, "stride": variant.stride, "full_frame": variant.full_frame,
            "n_rays": variant.n_rays, "subpixel": variant.subpixel, "cpu_s": cpu_s[i], "n_failed": int((~ok).sum()),
            "median_abs_err": float(np.median(error[ok])) if ok.any() else np.nan,
            "p95_abs_err": float(np.percentile(error[ok], 95)) if ok.any() else np.nan,
            "max_abs_err": float(error[ok].max()) if ok.any() else np.nan,
        })
    return pd.DataFrame(rows)


def _chain_tail_s(paths: list[Path]) -> dict[str, float]:
    """stats + compare + report on the default process run of the same drops (one core)."""
    from click.testing import CliRunner

    from restitution.cli import main

    times = {}
    with tempfile.TemporaryDirectory() as out:
        steps = {
            "process": ["process", *map(str, paths), "--out", out, "--no-figures", "--no-progress"],
            "stats": ["stats", out, "--no-figures"],
            "compare": ["compare", out, "--no-progress"],
            "report": ["report", out],
        }
        for name, args in steps.items():
            start = time.process_time()
            outcome = CliRunner().invoke(main, args)
            times[name] = time.process_time() - start
            if outcome.exit_code != 0:
                print(f"  {name} exited {outcome.exit_code}: {outcome.output[-500:]}")
    return times


def _markdown(table: pd.DataFrame) -> str:
    """A GitHub markdown table (pandas' to_markdown needs the tabulate package)."""
    def cell(value) -> str:
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    head = "| " + " | ".join(table.columns) + " |"
    rule = "| " + " | ".join("---" for _ in table.columns) + " |"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def _pareto(table: pd.DataFrame) -> np.ndarray:
    """True for settings that lose no drop and that no such setting beats on both time and
    p95 error."""
    t, e = table["cpu_s"].to_numpy(), table["p95_abs_err"].to_numpy()
    complete = table["n_failed"].to_numpy() == 0
    return np.array([complete[i] and not np.any(complete & (t <= t[i]) & (e <= e[i])
                                                & ((t < t[i]) | (e < e[i])))
                     for i in range(len(t))])


def _plot(table: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    front = table[table["pareto"]].sort_values("time_over_decode")
    ax.plot(front["time_over_decode"], front["p95_abs_err"], "-", color="0.6", zorder=1,
            label="Pareto front")
    for _, row in table.iterrows():
        color = "C3" if row["setting"].startswith("default") else "C0"
        lost = row["n_failed"] > 0
        ax.scatter(row["time_over_decode"], row["p95_abs_err"], s=40, zorder=2,
                   facecolors="none" if lost else color, edgecolors=color)
        label = row["setting"] + (f" (lost {row['n_failed']} drops)" if lost else "")
        ax.annotate(label, (row["time_over_decode"], row["p95_abs_err"]), fontsize=7,
                    xytext=(4, 4), textcoords="offset points")
    ax.set_xlabel("chain CPU time / decode-only CPU time (50 drops, one core)")
    ax.set_ylabel("95th percentile |e_n - e_true|")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("whole per-drop chain: run time vs e_n error per tracker setting", fontsize=9)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drops", type=int, default=50)
    args = parser.parse_args()
    paths = _render(args.drops)
    e_true = _truth(paths)
    start = time.process_time()
    for p in paths:
        _decode(str(p))
    decode_s = time.process_time() - start
    table = _run_variants(paths, e_true)
    table["time_over_decode"] = table["cpu_s"] / decode_s
    table["ms_per_drop"] = table["cpu_s"] / len(paths) * 1e3
    table["pareto"] = _pareto(table)
    tail = _chain_tail_s(paths)
    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "pipeline_settings.csv", index=False)
    _plot(table, RESULTS / "pipeline_settings.png")
    shown = table[["setting", "ms_per_drop", "time_over_decode", "median_abs_err", "p95_abs_err",
                   "max_abs_err", "n_failed", "pareto"]]
    lines = [
        "# Whole chain on the 50-drop set: run time vs e_n error per tracker setting",
        "",
        f"{len(paths)} synthetic drops (paper case, 200 um, 4.5 mPa s, 2.36 m/s; "
        "benchmarks/process_batch.py's set), one core, one process, CPU time (the machine is "
        "shared; the variants run interleaved drop by drop). Per-drop chain: open -> track -> "
        "kinematics -> fit -> e_n. Decode-only floor over the same files: "
        f"{decode_s:.2f} s CPU ({decode_s / len(paths) * 1e3:.1f} ms per drop). "
        "Errors over the drops the setting did not lose (n_failed: no e_n); the Pareto front "
        "counts only settings that lose no drop.",
        "",
        _markdown(shown),
        "",
        "The chain as the CLI runs it on the same 50 drops with the default setting (CPU s of "
        "this process, one core, figures off in process): "
        + ", ".join(f"{k} {v:.2f} s" for k, v in tail.items()) + ".",
        "",
        "Generated by benchmarks/pipeline_settings.py; the machine is shared, so compare the "
        "ratios within this run, not absolute times across runs.",
    ]
    (RESULTS / "pipeline_settings.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
