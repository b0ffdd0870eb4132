"""Benchmark: how fast the synthetic camera renders a condition, against decoding it.

For three conditions (dry wall, 200 um / 4.5 mPa s, 200 um / 50 mPa s where the granule
sticks) it renders N drops with scatter (as `wetimpact render` does) and measures, in one
run and per drop:

* simulate: `simulate_impact` (the physics),
* render: the frames (timeline, exposure instants, boxes, blur, sensor noise),
* write: the MJPEG AVI and its sidecar/truth files,
* decode: reading the written AVI back with OpenCV (the floor any consumer pays),
* box vs naive: the scene maps of the first 40 frames of drop 0, rendered as the camera does
  (moving boxes over a cached static scene) and the straightforward way (every exposure
  instant composed over the whole frame), on the same instants.

It reports render / decode and naive / box as ratios, and the time for 50 drops.
Writes benchmarks/results/camera_render.{md,csv,png}.

Run:  /work/venv/bin/python benchmarks/camera_render.py [--drops 10]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
NAIVE_FRAMES = 40

CONDITIONS = {
    "dry": {"layer_thickness_m": 0.0},
    "h200um_eta4.5mPas": {"layer_thickness_m": 200e-6, "viscosity_pa_s": 4.5e-3},
    "h200um_eta50mPas (stuck)": {"layer_thickness_m": 200e-6, "viscosity_pa_s": 50e-3},
}


def _decode(path: Path) -> int:
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_CONVERT_RGB, 0])
    n = 0
    while True:
        ok, _ = capture.read()
        if not ok:
            break
        n += 1
    capture.release()
    return n


def _box_vs_naive(drop_spec, motion, camera, seed: int) -> tuple[float, float]:
    """Seconds for the transmission maps of the first NAIVE_FRAMES frames: boxes vs whole frame.

    Both paths see the same exposure instants; the naive one composes every instant over the
    whole frame (no moving box, no static cache). Sensor noise is left out of both.
    """
    from simulate.camera import compose as cc
    from simulate.camera.render import SceneGeometry, SceneRenderer
    from simulate.camera.timeline import DropTimeline

    geometry = SceneGeometry(radius_px=drop_spec.radius_m / camera.m_per_px,
                             wall_row_px=camera.wall_row_px,
                             surface_row_px=camera.wall_row_px
                             - drop_spec.layer_thickness_m / camera.m_per_px)
    renderer = SceneRenderer(camera, geometry, seed)
    timeline = DropTimeline(motion, drop_spec.v_impact_m_s, drop_spec.gravity_m_s2)
    composer = cc._Composer(timeline, drop_spec, camera, renderer)
    t0 = -(camera.approach_frames - 0.5) / camera.fps
    exposures = [composer.instants(t + cc._exposure_offsets(composer, t, camera))
                 for t in t0 + np.arange(NAIVE_FRAMES) / camera.fps]
    start = time.perf_counter()
    for instants in exposures:
        renderer.transmission(instants)
    t_box = time.perf_counter() - start
    rows, cols = renderer._rows, renderer._cols
    flat = renderer._film_factor(rows, np.zeros_like(cols))
    static = renderer.static.astype(np.float64)
    start = time.perf_counter()
    for instants in exposures:
        mean = np.zeros((camera.rows, camera.cols))
        for k in range(len(instants.row_px)):
            mean += renderer._instant(instants, k, rows, cols, static, flat)
        renderer._blur(mean / len(instants.row_px))
    return t_box, time.perf_counter() - start


def run(n_drops: int) -> pd.DataFrame:
    from simulate.camera import DropScatter, draw_scatter, render_drop, write_drop
    from simulate.camera.compose import DropSpec
    from simulate.camera.settings import CameraSettings
    from simulate.integrate import simulate_impact
    from simulate.params import ImpactParams

    camera = CameraSettings()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, changes in CONDITIONS.items():
            nominal = ImpactParams.paper_default().replace(**changes)
            rng = np.random.default_rng(1)
            for k in range(n_drops):
                params = draw_scatter(nominal, DropScatter(), rng).params
                start = time.perf_counter()
                result = simulate_impact(params)
                t_sim = time.perf_counter() - start
                start = time.perf_counter()
                drop = render_drop(params, camera, seed=k)
                t_total = time.perf_counter() - start
                start = time.perf_counter()
                path = write_drop(drop, Path(tmp) / f"{k:03d}", fmt="avi")
                t_write = time.perf_counter() - start
                start = time.perf_counter()
                n_decoded = _decode(path)
                t_decode = time.perf_counter() - start
                row = {"condition": name, "drop": k, "frames": len(drop.frames),
                       "decoded": n_decoded, "simulate_s": t_sim,
                       "render_s": t_total - t_sim, "write_s": t_write, "decode_s": t_decode}
                if k == 0:
                    spec = DropSpec(radius_m=params.granule.radius_m,
                                    layer_thickness_m=params.layer.thickness_m,
                                    v_impact_m_s=params.impact_velocity_m_s)
                    row["box_s"], row["naive_s"] = _box_vs_naive(spec, result, camera, seed=k)
                rows.append(row)
    return pd.DataFrame(rows)


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    g = table.groupby("condition", sort=False)
    out = pd.DataFrame({
        "frames_per_drop": g["frames"].mean(),
        "simulate_ms": 1e3 * g["simulate_s"].mean(),
        "render_ms": 1e3 * g["render_s"].mean(),
        "write_ms": 1e3 * g["write_s"].mean(),
        "decode_ms": 1e3 * g["decode_s"].mean(),
    })
    out["render_per_frame_ms"] = out["render_ms"] / out["frames_per_drop"]
    out["render_over_decode"] = out["render_ms"] / out["decode_ms"]
    out["naive_over_box"] = g["naive_s"].sum() / g["box_s"].sum()
    out["s_for_50_drops"] = 50 * (out["simulate_ms"] + out["render_ms"] + out["write_ms"]) / 1e3
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drops", type=int, default=10, help="drops per condition")
    args = parser.parse_args()
    table = run(args.drops)
    summary = summarise(table)
    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "camera_render.csv", index=False)
    lines = [
        "# Synthetic camera render time",
        "",
        f"{args.drops} drops per condition with scatter, default camera (512 x 256 px, 8-bit,"
        " 50 us shutter), one process, measured in one run by benchmarks/camera_render.py.",
        "Ratios are within this run. `naive_over_box`: the scene maps of the first",
        f"{NAIVE_FRAMES} frames of drop 0 composed over the whole frame at every exposure instant,",
        "over the same maps rendered in moving boxes on a cached static scene.",
        "",
    ]
    lines.append("```\n" + summary.round(3).to_string() + "\n```")
    (RESULTS / "camera_render.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    parts = ["simulate_ms", "render_ms", "write_ms", "decode_ms"]
    x = np.arange(len(summary))
    for j, part in enumerate(parts):
        ax.bar(x + (j - 1.5) * 0.2, summary[part], width=0.2, label=part.replace("_ms", ""))
    ax.set_xticks(x)
    ax.set_xticklabels(summary.index, fontsize=8)
    ax.set_ylabel("ms per drop")
    ax.legend(fontsize=8)
    ax.set_title("Synthetic camera: time per drop", fontsize=9)
    fig.tight_layout()
    fig.savefig(RESULTS / "camera_render.png", dpi=110)


if __name__ == "__main__":
    main()
