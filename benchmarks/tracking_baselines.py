"""Centre error and time of granule locators on the same synthetic frames, one run; and what
scikit-image would cost or gain at the other places where the tracker uses OpenCV or NumPy.

Locators (all but ours are given our background model and the film surface's row):

(a) threshold + image moments: pixels darker than half the frame's median above the film
    surface, their centroid (cv2.moments) - the classic quick method;
(b) scikit-image label + regionprops of the same threshold: the largest region's ``centroid``
    and ``equivalent_diameter_area``; and the same with the region's holes filled (the
    specular core is a bright hole in the mask): centroid of ``image_filled``, radius from
    ``area_filled``;
(c) trackpy.locate (benchmark-only dependency) on the background-normalised deficit image above
    the surface (our background model: without it trackpy's blob model locks on the wall band),
    diameter 91 px (larger than the 70 px granule, so its centroid iteration converges),
    max_iterations 40, topn 1; on a subset of frames because it is slow;
(d) scikit-image edges: ``skimage.feature.canny`` (sigma 2 px, ``mode="nearest"``: the default
    zero padding makes the cut at the surface an edge) of the background-normalised frame above
    the surface, then ``skimage.measure.CircleModel`` fitted to the edge pixels by least squares,
    or by ``skimage.measure.ransac`` (3 points a sample, 1 px residual threshold, up to 1000
    trials, stop probability 0.999, rng 0), or ``skimage.transform.hough_circle`` on the edge
    image for the radii within 10 % of the true one (1 px steps) with ``hough_circle_peaks``
    (one peak);
(e) scikit-image sub-pixel outline: ``skimage.measure.find_contours`` of the normalised frame at
    the half level (0.5), the longest contour, ``CircleModel`` by least squares or by ransac
    (settings of (d));
(f) ours: tracking.track.track_recording on the whole recording (background model, scene lines
    and the bridge included in its time).

Frames: two kinematic drops of tests/test_tracking/trk_scenes (wet, seeds 0 and 1) and one drop of
the simulator (render_drop, 500 um film: a wide bridge). Errors are against the camera's truth,
split into free flight (phase "approach") and in the film / with the bridge.

Elsewhere (medians of interleaved repetitions on these frames): connected components
(cv2.connectedComponentsWithStats vs skimage.measure.label + regionprops), inpainting a
granule-sized island of the background (cv2.inpaint Telea vs
skimage.restoration.inpaint_biharmonic, error against the background it hides), and the bridge
neck (tracking.bridge.measure_neck vs per-row widths of the find_contours half-level outline,
error against the camera's drawn neck).

    python benchmarks/tracking_baselines.py      # writes benchmarks/results/tracking_baselines.*
"""

from __future__ import annotations

import math
import os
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
from tracking.bridge import measure_neck  # noqa: E402
from tracking.io import Recording  # noqa: E402
from tracking.scene import estimate_background, find_scene_lines  # noqa: E402
from tracking.track import track_recording  # noqa: E402

FILM_PHASES = ("penetration", "wall_contact", "emergence", "bridge")
TRACKPY_FRAMES_PER_PHASE = 6
CANNY_SIGMA_PX = 2.0
RANSAC_THRESHOLD_PX = 1.0
RANSAC_THRESHOLDS_PX = (0.5, 1.0, 2.0)   # the sensitivity table
RANSAC = {"min_samples": 3, "max_trials": 1000, "stop_probability": 0.999}
HOUGH_RADIUS_SPAN = 0.1
REPEATS = 50

METHODS = (
    "threshold + moments",
    "label + regionprops",
    "label + regionprops, holes filled",
    "trackpy.locate",
    "canny + CircleModel least squares",
    "canny + CircleModel ransac",
    "canny + hough_circle",
    "find_contours + CircleModel least squares",
    "find_contours + CircleModel ransac",
    "ours",
)
NAN3 = (math.nan, math.nan, math.nan)


def _phase_class(phase: str) -> str | None:
    if phase == "approach":
        return "free flight"
    return "film / bridge" if phase in FILM_PHASES else None


# --- the locators: each gives (row, col, radius) in px, NaN where it has none ----------------

def _moments(frame: np.ndarray, surface_row: int) -> tuple[float, float, float]:
    top = frame[:surface_row].astype(np.float32)
    mask = (top < 0.5 * np.median(top)).astype(np.uint8)
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] == 0:
        return NAN3
    return m["m01"] / m["m00"], m["m10"] / m["m00"], math.nan


def _regionprops(frame: np.ndarray, surface_row: int, *, filled: bool) -> tuple[float, float, float]:
    from skimage.measure import label, regionprops

    top = frame[:surface_row].astype(np.float32)
    regions = regionprops(label(top < 0.5 * np.median(top), connectivity=2))
    if not regions:
        return NAN3
    blob = max(regions, key=lambda r: r.area)
    if not filled:
        row, col = blob.centroid
        return float(row), float(col), 0.5 * float(blob.equivalent_diameter_area)
    rows, cols = np.nonzero(blob.image_filled)
    return (blob.bbox[0] + float(rows.mean()), blob.bbox[1] + float(cols.mean()),
            math.sqrt(float(blob.area_filled) / math.pi))


def _trackpy(frame: np.ndarray, background: np.ndarray, surface_row: int) -> tuple[float, float, float]:
    import trackpy as tp

    deficit = np.clip(1.0 - frame / background, 0.0, None).astype(np.float32)
    deficit[surface_row:] = 0.0
    found = tp.locate(deficit, 91, topn=1, max_iterations=40)
    if len(found) == 0:
        return NAN3
    return float(found["y"].iloc[0]), float(found["x"].iloc[0]), math.nan


def _normalised(frame: np.ndarray, background: np.ndarray, surface_row: int) -> np.ndarray:
    return (frame[:surface_row] / background[:surface_row]).astype(np.float32)


def _canny(norm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Canny's edge image and its edge pixels as (x, y) = (col, row), CircleModel's order."""
    from skimage.feature import canny

    edges = canny(norm, sigma=CANNY_SIGMA_PX, mode="nearest")
    rows, cols = np.nonzero(edges)
    return edges, np.column_stack([cols, rows]).astype(float)


def _contour(norm: np.ndarray) -> np.ndarray:
    """The longest half-level contour of the normalised frame as (x, y) points."""
    from skimage.measure import find_contours

    contours = find_contours(norm, 0.5)
    if not contours:
        return np.empty((0, 2))
    return max(contours, key=len)[:, ::-1].astype(float)


def _circle(model) -> tuple[float, float, float]:
    """(row, col, radius) of a CircleModel (``center``/``radius`` from 0.26, ``params`` before)."""
    if not model:
        return NAN3
    if hasattr(model, "center"):
        (x, y), r = model.center, model.radius
    else:  # pragma: no cover - scikit-image < 0.26
        x, y, r = model.params
    return float(y), float(x), float(r)


def _least_squares(xy: np.ndarray) -> tuple[float, float, float]:
    from skimage.measure import CircleModel

    if len(xy) < 3:
        return NAN3
    if hasattr(CircleModel, "from_estimate"):
        return _circle(CircleModel.from_estimate(xy))
    model = CircleModel()  # pragma: no cover - scikit-image < 0.26
    return _circle(model) if model.estimate(xy) else NAN3


def _ransac(xy: np.ndarray, threshold_px: float) -> tuple[float, float, float]:
    from skimage.measure import CircleModel, ransac

    if len(xy) < 3:
        return NAN3
    model, _ = ransac(xy, CircleModel, residual_threshold=threshold_px, rng=0, **RANSAC)
    return NAN3 if model is None else _circle(model)


def _hough(edges: np.ndarray, radii: np.ndarray) -> tuple[float, float, float]:
    from skimage.transform import hough_circle, hough_circle_peaks

    _, cx, cy, r = hough_circle_peaks(hough_circle(edges, radii), radii, total_num_peaks=1)
    if len(cx) == 0:
        return NAN3
    return float(cy[0]), float(cx[0]), float(r[0])


# --- the bridge neck -------------------------------------------------------------------------

def _contour_neck(norm: np.ndarray, top: float, bottom: float, axis_col: float, half_window: float) -> float:
    """Narrowest width of the half-level outline in the gap rows: on each integer row the
    outermost points of find_contours' polylines (marching squares puts a vertex on every pixel
    edge the level crosses, so on a row these are its linearly interpolated crossings)."""
    from skimage.measure import find_contours

    r0, r1 = math.ceil(top), math.floor(bottom)
    c0 = max(round(axis_col - half_window), 0)
    c1 = min(round(axis_col + half_window) + 1, norm.shape[1])
    if r1 - r0 < 1:
        return math.nan
    contours = find_contours(norm[r0: r1 + 1, c0:c1], 0.5)
    if not contours:
        return math.nan
    points = np.concatenate(contours)
    on_row = np.abs(points[:, 0] - np.round(points[:, 0])) < 1e-9
    rows, cols = np.round(points[on_row, 0]).astype(int), points[on_row, 1]
    widths = [np.ptp(cols[rows == r]) for r in np.unique(rows) if np.count_nonzero(rows == r) >= 2]
    return float(min(widths)) if widths else math.nan


# --- helpers ---------------------------------------------------------------------------------

def _median_ms(calls: dict[str, callable], repeats: int = REPEATS) -> dict[str, float]:
    """Median time of each call, ms, the calls interleaved repetition by repetition."""
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(repeats):
        for key, call in calls.items():
            t0 = time.perf_counter()
            call()
            times[key].append(time.perf_counter() - t0)
    return {k: 1e3 * float(np.median(v)) for k, v in times.items()}


def _rms(values) -> float:
    e = np.asarray(values, float)
    return float(np.sqrt(np.nanmean(e**2))) if np.isfinite(e).any() else math.nan


def _drops():
    yield "kinematic wet s0", rendered("wet", 0)[0]
    yield "kinematic wet s1", rendered("wet", 1)[0]
    yield "simulated 500 um", render_drop(ImpactParams.paper_default().replace(layer_thickness_m=500e-6), seed=3)


def _elsewhere(first_drop, neck_rows: list[dict]) -> pd.DataFrame:
    """Connected components and inpainting on the first drop's frames, and the neck."""
    from skimage.measure import label, regionprops
    from skimage.restoration import inpaint_biharmonic

    frames, truth = first_drop.frames, first_drop.truth
    samples = frames[np.unique(np.linspace(0, len(frames) - 1, 32).round().astype(int))]
    background = estimate_background(samples)
    image = background.image
    bright = background.bright_level
    approach = truth.index[truth["phase"] == "approach"].to_numpy()
    norm = (frames[approach[len(approach) // 2]] / image).astype(np.float32)
    surface_row = int(find_scene_lines(background).surface_row_px) - 2
    k = 4
    rows, cols = (norm.shape[0] // k) * k, (norm.shape[1] // k) * k
    blocks = cv2.resize(norm[:rows, :cols], (cols // k, rows // k), interpolation=cv2.INTER_AREA)[: surface_row // k]
    masks = {
        # scene._fill_never_uncovered: the background's dark pixels (the wall band)
        f"connected components: background's dark mask, {image.shape[0]} x {image.shape[1]} "
        "(scene._fill_never_uncovered)": (image < 0.5 * bright).astype(np.uint8),
        # scene.find_mirror_line: a frame's pixels below 0.7 of the background
        f"connected components: a frame's dark mask, {norm.shape[0]} x {norm.shape[1]} "
        "(scene.find_mirror_line)": (norm < 0.7).astype(np.uint8),
        # granule.coarse_find: 4 px block means above the surface
        f"connected components: 4 px blocks, {blocks.shape[0]} x {blocks.shape[1]} "
        "(granule.coarse_find)": np.ascontiguousarray((blocks < 0.5).astype(np.uint8)),
    }
    out = []
    for where, mask in masks.items():
        ms = _median_ms({
            "cv2": lambda m=mask: cv2.connectedComponentsWithStats(m, connectivity=8),
            "skimage": lambda m=mask: [(r.area, r.bbox) for r in regionprops(label(m, connectivity=2))],
        }, repeats=4 * REPEATS)
        n_cv = cv2.connectedComponentsWithStats(mask, connectivity=8)[0] - 1
        n_sk = int(label(mask, connectivity=2).max())
        out.append({"where": where, "now": "cv2.connectedComponentsWithStats (8-conn.)",
                    "scikit-image": "label (connectivity 2) + regionprops area, bbox",
                    "now_ms": round(ms["cv2"], 4), "skimage_ms": round(ms["skimage"], 4),
                    "now_error": int(n_cv), "skimage_error": n_sk, "error_is": "components found"})
    # Inpainting: a granule-sized island (the disc, 2 px wider, dilated 5 x 5 as the tracker
    # does) at each free-flight position of the drop, filled from the background around it;
    # error against the background under it, fraction of the bright level.
    rr, cc = np.mgrid[: image.shape[0], : image.shape[1]]
    err = {"cv2": [], "skimage": []}
    times = {"cv2": [], "skimage": []}
    for i in approach:
        row, col, radius = truth.loc[i, ["row_px", "col_px", "radius_px"]].to_numpy(float)
        island = (((rr - row) ** 2 + (cc - col) ** 2) <= (radius + 2.0) ** 2).astype(np.uint8)
        island = cv2.dilate(island, np.ones((5, 5), np.uint8))
        where = island.astype(bool)
        for key, call in (("cv2", lambda m=island: cv2.inpaint(image, m, 5, cv2.INPAINT_TELEA)),
                          ("skimage", lambda w=where: inpaint_biharmonic(image, w))):
            t0 = time.perf_counter()
            filled = call()
            times[key].append(time.perf_counter() - t0)
            err[key].append((filled[where] - image[where]) / bright)
    out.append({"where": f"inpainting a granule-sized island, {len(approach)} positions (scene._fill_never_uncovered)",
                "now": "cv2.inpaint Telea, radius 5", "scikit-image": "restoration.inpaint_biharmonic",
                "now_ms": round(1e3 * float(np.median(times["cv2"])), 3),
                "skimage_ms": round(1e3 * float(np.median(times["skimage"])), 3),
                "now_error": round(_rms(np.concatenate(err["cv2"])), 4),
                "skimage_error": round(_rms(np.concatenate(err["skimage"])), 4),
                "error_is": "rms of (filled - hidden background) / bright level"})
    ours = np.array([r["ours_px"] - r["true_px"] for r in neck_rows])
    theirs = np.array([r["contour_px"] - r["true_px"] for r in neck_rows])
    both = np.isfinite(ours) & np.isfinite(theirs)
    out.append({"where": f"bridge neck, {len(neck_rows)} frames with a bridge (bridge.measure_neck)",
                "now": "ours: per-row half-deficit crossings, deficit area when thin",
                "scikit-image": "find_contours at 0.5, per-row outermost crossings",
                "now_ms": round(float(np.median([r["ours_ms"] for r in neck_rows])), 4),
                "skimage_ms": round(float(np.median([r["contour_ms"] for r in neck_rows])), 4),
                "now_error": round(_rms(ours[both]), 4), "skimage_error": round(_rms(theirs[both]), 4),
                "error_is": f"rms neck width error px, the {int(both.sum())} frames both measured (ours "
                            f"{int(np.isfinite(ours).sum())}, find_contours {int(np.isfinite(theirs).sum())}; "
                            f"find_contours on all its frames: {_rms(theirs):.4f}; "
                            f"mean {np.nanmean(theirs[both]):+.4f})"})
    # one type a column (components are counts, errors fractions or px)
    return pd.DataFrame(out, dtype=object)


def main() -> None:
    import skimage
    import trackpy as tp

    tp.quiet()
    load_start = os.getloadavg()[0]
    errors = {m: {"free flight": [], "film / bridge": []} for m in METHODS}
    radius_errors = {m: {"free flight": [], "film / bridge": []} for m in METHODS}
    sensitivity = {(pts, thr, cls): [] for pts in ("canny", "find_contours") for thr in RANSAC_THRESHOLDS_PX
                   for cls in ("free flight", "film / bridge")}
    seconds = {m: 0.0 for m in METHODS}
    frames_timed = {m: 0 for m in METHODS}
    neck_rows: list[dict] = []
    true_radii: list[float] = []
    first_drop = None

    def record(method: str, cls: str, found, true, true_radius: float, dt: float) -> None:
        seconds[method] += dt
        frames_timed[method] += 1
        errors[method][cls].append(np.hypot(found[0] - true[0], found[1] - true[1]))
        radius_errors[method][cls].append(found[2] - true_radius)

    for name, drop in _drops():
        first_drop = first_drop or drop
        frames, truth = drop.frames, drop.truth
        samples = frames[np.unique(np.linspace(0, len(frames) - 1, 12).round().astype(int))]
        background = estimate_background(samples)
        bg = background.image
        lines = find_scene_lines(background)
        surface_row = int(lines.surface_row_px) - 2
        true_r = float(truth["radius_px"].median())
        true_radii.append(true_r)
        radii = np.arange(math.floor((1 - HOUGH_RADIUS_SPAN) * true_r), math.ceil((1 + HOUGH_RADIUS_SPAN) * true_r) + 1)
        classes = [_phase_class(p) for p in truth["phase"]]
        t0 = time.perf_counter()
        track, _ = track_recording(Recording.from_array(frames, fps=drop.camera.fps))
        seconds["ours"] += time.perf_counter() - t0
        frames_timed["ours"] += len(track)
        by_frame = track.set_index("frame")
        per_phase = {"free flight": 0, "film / bridge": 0}
        noise_norm = background.noise / background.bright_level
        dark_deficit = 0.8  # the tracker's starting value (tracking/track.py)
        for i, cls in enumerate(classes):
            true = truth.loc[i, ["row_px", "col_px"]].to_numpy(float)
            radius_i = float(truth.loc[i, "radius_px"])
            if bool(truth.loc[i, "bridge"]) and i in by_frame.index and np.isfinite(by_frame.loc[i, "row_px"]):
                # The neck in the tracker's gap (below our fitted granule, above the surface).
                fit = by_frame.loc[i]
                top = fit["row_px"] + fit["radius_px"] + 2.0
                bottom = lines.surface_row_at(fit["col_px"]) - 2.0
                norm_full = (frames[i] / bg).astype(np.float32)
                t_a = time.perf_counter()
                m = measure_neck(norm_full, (0.0, 0.0), top, bottom, fit["col_px"], 1.5 * fit["radius_px"],
                                 noise_norm, dark_deficit, granule=(fit["row_px"], fit["radius_px"]))
                t_b = time.perf_counter()
                width = _contour_neck(norm_full, top, bottom, fit["col_px"], 1.5 * fit["radius_px"])
                t_c = time.perf_counter()
                if m is not None and math.isfinite(m.dark_deficit):
                    dark_deficit = m.dark_deficit
                neck_rows.append({"true_px": float(truth.loc[i, "neck_px"]), "ours_px": float(fit["neck_px"]),
                                  "contour_px": width, "ours_ms": 1e3 * (t_b - t_a), "contour_ms": 1e3 * (t_c - t_b)})
            if cls is None:
                continue
            if i in by_frame.index:
                found = by_frame.loc[i, ["row_px", "col_px", "radius_px"]].to_numpy(float)
                errors["ours"][cls].append(np.hypot(*(found[:2] - true)))
                radius_errors["ours"][cls].append(found[2] - radius_i)
            t0 = time.perf_counter()
            found = _moments(frames[i], surface_row)
            record("threshold + moments", cls, found, true, radius_i, time.perf_counter() - t0)
            for method, filled in (("label + regionprops", False), ("label + regionprops, holes filled", True)):
                t0 = time.perf_counter()
                found = _regionprops(frames[i], surface_row, filled=filled)
                record(method, cls, found, true, radius_i, time.perf_counter() - t0)
            # Edge pixels and the contour once a frame; their time is added to each fit's.
            t0 = time.perf_counter()
            edges, edge_xy = _canny(_normalised(frames[i], bg, surface_row))
            t_canny = time.perf_counter() - t0
            t0 = time.perf_counter()
            contour_xy = _contour(_normalised(frames[i], bg, surface_row))
            t_contour = time.perf_counter() - t0
            for method, fit_circle, points, t_points in (
                ("canny + CircleModel least squares", _least_squares, edge_xy, t_canny),
                ("canny + CircleModel ransac", lambda xy: _ransac(xy, RANSAC_THRESHOLD_PX), edge_xy, t_canny),
                ("canny + hough_circle", lambda e, r=radii: _hough(e, r), edges, t_canny),
                ("find_contours + CircleModel least squares", _least_squares, contour_xy, t_contour),
                ("find_contours + CircleModel ransac", lambda xy: _ransac(xy, RANSAC_THRESHOLD_PX), contour_xy,
                 t_contour),
            ):
                t0 = time.perf_counter()
                found = fit_circle(points)
                record(method, cls, found, true, radius_i, t_points + time.perf_counter() - t0)
            for (pts, thr, c), errs in sensitivity.items():
                if c == cls:
                    found = _ransac(edge_xy if pts == "canny" else contour_xy, thr)
                    errs.append(np.hypot(found[0] - true[0], found[1] - true[1]))
            if per_phase[cls] < TRACKPY_FRAMES_PER_PHASE:
                per_phase[cls] += 1
                t0 = time.perf_counter()
                found = _trackpy(frames[i], bg, surface_row)
                record("trackpy.locate", cls, found, true, radius_i, time.perf_counter() - t0)
        print(f"{name}: done", flush=True)
    ours_ms = 1e3 * seconds["ours"] / frames_timed["ours"]
    rows = []
    for method, per_class in errors.items():
        ms = 1e3 * seconds[method] / max(frames_timed[method], 1)
        for cls, errs in per_class.items():
            e = np.asarray(errs, float)
            r_err = _rms(radius_errors[method][cls])
            rows.append({
                "method": method, "frames": cls, "n": int(np.isfinite(e).sum()),
                "rms_error_px": round(_rms(e), 4),
                "max_error_px": round(float(np.nanmax(e)), 4),
                "radius_rms_error_px": round(r_err, 4) if math.isfinite(r_err) else "-",
                "ms_per_frame": round(ms, 3), "time / ours": round(ms / ours_ms, 2),
            })
    table = pd.DataFrame(rows)
    sens = pd.DataFrame([
        {"points": pts, "residual_threshold_px": thr, "frames": cls, "n": int(np.isfinite(errs).sum()),
         "rms_error_px": round(_rms(errs), 4), "max_error_px": round(float(np.nanmax(errs)), 4)}
        for (pts, thr, cls), errs in sensitivity.items()])
    elsewhere = _elsewhere(first_drop, neck_rows)
    load_end = os.getloadavg()[0]
    RESULTS.mkdir(exist_ok=True)
    table.to_csv(RESULTS / "tracking_baselines.csv", index=False)
    elsewhere.to_csv(RESULTS / "tracking_baselines.elsewhere.csv", index=False)

    def row(method: str, cls: str) -> pd.Series:
        return table[(table["method"] == method) & (table["frames"] == cls)].iloc[0]

    text = [
        "# Granule centre: threshold + moments, scikit-image, trackpy.locate and ours",
        "",
        "Same synthetic frames (two kinematic wet drops of `tests/test_tracking/trk_scenes.py`, one "
        "`render_drop` drop on a 500 um film), error against the camera's truth, one run "
        "(`python benchmarks/tracking_baselines.py`; scikit-image "
        f"{skimage.__version__}, trackpy {tp.__version__}, OpenCV {cv2.__version__}; the machine's "
        f"1-minute load average {load_start:.1f} at the start, {load_end:.1f} at the end, on "
        f"{os.cpu_count()} cores: the times scale with it, their ratios less). Our time is "
        "the whole `track_recording` per analysed frame (background, scene lines, bridge included); "
        "the baselines' times are per located frame, given our background model and the surface "
        f"row; trackpy ran on {TRACKPY_FRAMES_PER_PHASE} frames per phase and drop. canny: sigma "
        f"{CANNY_SIGMA_PX:g} px; ransac: {RANSAC['min_samples']} points a sample, residual threshold "
        f"{RANSAC_THRESHOLD_PX:g} px, up to {RANSAC['max_trials']} trials, stop probability "
        f"{RANSAC['stop_probability']}, rng 0; hough_circle: radii within "
        f"{100 * HOUGH_RADIUS_SPAN:g} % of the true radius, 1 px steps (it is told the radius; its "
        "centre and radius are whole pixels; the true radius, "
        f"{' / '.join(f'{r:g}' for r in sorted(set(true_radii)))} px, is on its grid), on every "
        "frame. The time of canny or find_contours is in each of its fits' times. "
        "radius_rms_error_px: the fitted radius (regionprops: from the area) against the true "
        "one; motion blur lengthens the free-flight outline.",
        "",
        markdown_table(table),
        "",
        "In the film and with the bridge, the film band, the bridge and the menisci add dark "
        "pixels to the blob that threshold + moments, label + regionprops and trackpy average "
        "over; none can leave them out (the largest region is the granule with its bridge and "
        "film band, so regionprops' centroid is the moments' one but for a few detached pixels). "
        "Filling the mask's holes (the specular core) takes regionprops' free-flight error from "
        f"{row('label + regionprops', 'free flight')['rms_error_px']} to "
        f"{row('label + regionprops, holes filled', 'free flight')['rms_error_px']} px rms: the "
        "core, off the centre, is what moved the blob centroids in free flight. A least-squares "
        "circle through all Canny edge pixels is pulled by the core's edges (and by the bridge's). "
        "Through the sub-pixel half-level contour it is "
        f"{row('find_contours + CircleModel least squares', 'free flight')['rms_error_px']} px rms "
        f"in free flight (ours {row('ours', 'free flight')['rms_error_px']}), but the contour runs "
        "down the bridge once there is one. RANSAC keeps the arc and drops the bridge, but fits "
        "the points within its threshold of one sampled circle, a random part of the blurred arc; "
        "how well it does depends on that threshold (the same frames and fits, rng 0):",
        "",
        markdown_table(sens),
        "",
        "## Elsewhere in the tracker: OpenCV or NumPy now, scikit-image's function",
        "",
        f"Connected components: medians of {4 * REPEATS} interleaved repetitions; inpainting: "
        "medians over the islands, one call each; both on the first drop (kinematic wet s0). The "
        "neck: every frame of the three "
        "drops with a bridge that our tracker fitted, one call each, our gap (below our fitted "
        "granule, above the surface), against the camera's drawn neck; ours is the tracker's "
        "neck of that frame (its time: one `measure_neck` call on the same frame). "
        "now_error / skimage_error: what error_is says. find_contours' neck is at the fixed "
        "level 0.5; ours at each row's half deficit (halfway between the backlight and the row's "
        "darkest value: the bridge's core is not opaque on this camera).",
        "",
        markdown_table(elsewhere),
    ]
    (RESULTS / "tracking_baselines.md").write_text("\n".join(text) + "\n")
    fig, ax = plt.subplots(figsize=(10.0, 4.2))
    width = 0.8 / len(METHODS)
    for k, method in enumerate(METHODS):
        sub = table[table["method"] == method]
        ax.bar(np.arange(len(sub)) + k * width, sub["rms_error_px"], width,
               label=f"{method} ({sub['ms_per_frame'].iloc[0]:.2g} ms/frame)")
    ax.set_xticks(np.arange(2) + 0.4 - 0.5 * width)
    ax.set_xticklabels(list(errors["ours"]))
    ax.set_yscale("log")
    ax.set_ylabel("centre RMS error, px")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    fig.savefig(RESULTS / "tracking_baselines.png", dpi=120)
    print((RESULTS / "tracking_baselines.md").read_text())


if __name__ == "__main__":
    main()
