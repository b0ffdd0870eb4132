"""Centre error and time of three granule locators on the same synthetic frames, one run.

(a) threshold + image moments: pixels darker than half the frame's median above the film
    surface, their centroid (cv2.moments) - the classic quick method;
(b) trackpy.locate (benchmark-only dependency) on the background-normalised deficit image above
    the surface (our background model: without it trackpy's blob model locks on the wall band),
    diameter 91 px (larger than the 70 px granule, so its centroid iteration converges),
    max_iterations 40, topn 1; on a subset of frames because it is slow;
(c) ours: tracking.track.track_recording on the whole recording (background model, scene lines
    and the bridge included in its time).

Frames: two kinematic drops of tests/test_tracking/trk_scenes (wet, seeds 0 and 1) and one drop of
the simulator (render_drop, 500 um film: a wide bridge). Errors are against the camera's truth,
split into free flight (phase "approach") and in the film / with the bridge.

    python benchmarks/tracking_baselines.py      # writes benchmarks/results/tracking_baselines.*
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from reader_common import RESULTS, markdown_table  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "test_tracking"))
from trk_scenes import rendered  # noqa: E402

from simulate.camera import render_drop  # noqa: E402
from simulate.params import ImpactParams  # noqa: E402
from tracking.io import Recording  # noqa: E402
from tracking.scene import estimate_background, find_scene_lines  # noqa: E402
from tracking.track import track_recording  # noqa: E402

FILM_PHASES = ("penetration", "wall_contact", "emergence", "bridge")
TRACKPY_FRAMES_PER_PHASE = 6


def _phase_class(phase: str) -> str | None:
    if phase == "approach":
        return "free flight"
    return "film / bridge" if phase in FILM_PHASES else None


def _moments(frame: np.ndarray, surface_row: int) -> tuple[float, float]:
    top = frame[:surface_row].astype(np.float32)
    mask = (top < 0.5 * np.median(top)).astype(np.uint8)
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] == 0:
        return np.nan, np.nan
    return m["m01"] / m["m00"], m["m10"] / m["m00"]


def _trackpy(frame: np.ndarray, background: np.ndarray, surface_row: int) -> tuple[float, float]:
    import trackpy as tp

    deficit = np.clip(1.0 - frame / background, 0.0, None).astype(np.float32)
    deficit[surface_row:] = 0.0
    found = tp.locate(deficit, 91, topn=1, max_iterations=40)
    if len(found) == 0:
        return np.nan, np.nan
    return float(found["y"].iloc[0]), float(found["x"].iloc[0])


def _drops():
    yield "kinematic wet s0", rendered("wet", 0)[0]
    yield "kinematic wet s1", rendered("wet", 1)[0]
    yield "simulated 500 um", render_drop(ImpactParams.paper_default().replace(layer_thickness_m=500e-6), seed=3)


def main() -> None:
    import trackpy as tp

    tp.quiet()
    errors = {m: {"free flight": [], "film / bridge": []} for m in ("threshold + moments", "trackpy.locate", "ours")}
    seconds = {m: 0.0 for m in errors}
    frames_timed = {m: 0 for m in errors}
    for name, drop in _drops():
        frames, truth = drop.frames, drop.truth
        samples = frames[np.unique(np.linspace(0, len(frames) - 1, 12).round().astype(int))]
        background = estimate_background(samples)
        surface_row = int(find_scene_lines(background).surface_row_px) - 2
        classes = [_phase_class(p) for p in truth["phase"]]
        t0 = time.perf_counter()
        track, _ = track_recording(Recording.from_array(frames, fps=drop.camera.fps))
        seconds["ours"] += time.perf_counter() - t0
        frames_timed["ours"] += len(track)
        by_frame = track.set_index("frame")
        per_phase = {"free flight": 0, "film / bridge": 0}
        for i, cls in enumerate(classes):
            if cls is None:
                continue
            true = truth.loc[i, ["row_px", "col_px"]].to_numpy(float)
            if i in by_frame.index:
                errors["ours"][cls].append(np.hypot(*(by_frame.loc[i, ["row_px", "col_px"]].to_numpy(float) - true)))
            t0 = time.perf_counter()
            found = _moments(frames[i], surface_row)
            seconds["threshold + moments"] += time.perf_counter() - t0
            frames_timed["threshold + moments"] += 1
            errors["threshold + moments"][cls].append(np.hypot(*(np.array(found) - true)))
            if per_phase[cls] < TRACKPY_FRAMES_PER_PHASE:
                per_phase[cls] += 1
                t0 = time.perf_counter()
                found = _trackpy(frames[i], background.image, surface_row)
                seconds["trackpy.locate"] += time.perf_counter() - t0
                frames_timed["trackpy.locate"] += 1
                errors["trackpy.locate"][cls].append(np.hypot(*(np.array(found) - true)))
        print(f"{name}: done", flush=True)
    ours_ms = 1e3 * seconds["ours"] / frames_timed["ours"]
    rows = []
    for method, per_class in errors.items():
        ms = 1e3 * seconds[method] / max(frames_timed[method], 1)
        for cls, errs in per_class.items():
            e = np.asarray(errs, float)
            rows.append({
                "method": method, "frames": cls, "n": int(np.isfinite(e).sum()),
                "rms_error_px": round(float(np.sqrt(np.nanmean(e**2))), 4),
                "max_error_px": round(float(np.nanmax(e)), 4),
                "ms_per_frame": round(ms, 3), "time / ours": round(ms / ours_ms, 2),
            })
    table = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "tracking_baselines.csv", index=False)
    text = [
        "# Granule centre: threshold + moments vs trackpy.locate vs ours",
        "",
        "Same synthetic frames (two kinematic wet drops of `tests/test_tracking/trk_scenes.py`, one "
        "`render_drop` drop on a 500 um film), error against the camera's truth, one run "
        "(`python benchmarks/tracking_baselines.py`). Our time is the whole `track_recording` per "
        "analysed frame (background, scene lines, bridge included); the baselines' times are "
        f"per located frame; trackpy ran on {TRACKPY_FRAMES_PER_PHASE} frames per phase and drop.",
        "",
        markdown_table(table),
        "",
        "In the film and with the bridge, the film band, the bridge and the menisci add dark "
        "pixels to the blob that threshold + moments and trackpy average over; neither can leave "
        "them out. In free flight their blob centroids sit a few tenths of a pixel from the "
        "outline's centre on this camera (its granule is 1 % aspherical, with a specular core "
        "and a limb glow); the causes were not separated.",
    ]
    (RESULTS / "tracking_baselines.md").write_text("\n".join(text) + "\n")
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    width = 0.25
    for k, method in enumerate(errors):
        sub = table[table["method"] == method]
        ax.bar(np.arange(len(sub)) + k * width, sub["rms_error_px"], width, label=f"{method} ({sub['ms_per_frame'].iloc[0]:.2g} ms/frame)")
    ax.set_xticks(np.arange(2) + width)
    ax.set_xticklabels(list(errors["ours"]))
    ax.set_yscale("log")
    ax.set_ylabel("centre RMS error, px")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "tracking_baselines.png", dpi=120)
    print((RESULTS / "tracking_baselines.md").read_text())


if __name__ == "__main__":
    main()
