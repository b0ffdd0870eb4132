"""The accuracy tables of docs/tracking.md, docs/camera.md and docs/restitution.md, measured (issue 15).

The same measurements the accuracy tests make (tests/test_tracking/test_trk_accuracy.py,
test_trk_simulated.py, test_trk_sweep.py (slow), test_trk_granule.py, test_trk_inputs.py;
tests/test_restitution/test_rest_end_to_end.py (slow); tests/test_simulate/test_camera_*.py),
on the same drops, built by the tests' own scene builders (imported, not copied: ``trk_scenes``,
``test_trk_granule.random_disc_fits``,
``test_rest_end_to_end.SIMULATED`` / ``_simulated_batch``), against the synthetic camera's
ground truth; the tests assert the issue's targets, this prints the values.

Parts (``--only``, default all):

* ``tracking``: the kinematic stand-in drops of ``trk_scenes`` (free-flight and in-film centre
  RMS, the sub-pixel bias, rupture time, neck width, the sub-pixel filament, radius, wall and
  surface rows, a 12-bit and three worse cameras); 200 random discs for the chi-square test of
  ``tracking.diagnostics.subpixel_bias``; a simulated 200 um drop in memory (8 and 12 bit) and
  through the writers (MJPEG AVI, TIFF, MRAW); the slow sweep (``render_drop`` of the paper's
  model, films 0-1000 um x seeds 10-15 = 36 drops); the real Photron ball of
  ../shared/realdata (MIT licence; left out when the folder is absent).
* ``camera``: the camera's own accuracy (docs/camera.md's table), the measurements of
  tests/test_simulate/test_camera_{geometry,render_drop,nuisances,writers}.py on their scenes
  (their settings and helpers imported: ``CLEAN``, ``_darkness``, ``simple_centroid_errors``,
  ``ruler_ticks``, ``_granule``, ``_decoded``, ``camera_motions.KinkedMotion``).
* ``restitution``: the whole chain on ``render_batch`` drops (the paper's model with
  drop-to-drop scatter, AVI + sidecar -> ``process_recordings``): dry, 500 um, 30 and
  100 mPa s at 20 drops each and the 50-drop paper case (200 um, 4.5 mPa s), seed 11.

    python benchmarks/accuracy.py [--only tracking,restitution] [--jobs 2]

writes benchmarks/results/accuracy_<part>.md and accuracy_<part>.csv (part, quantity, case,
value, unit) for each part run. Measured on this 2-core machine while it ran others' jobs (load
average ~12): tracking 136 s wall (40 s CPU), camera 5 s, restitution 360 s wall (99 s CPU in
the main process, which renders, plus the two process workers); run the parts one at a time
with ``--only`` to keep each under 5 minutes on a busy machine.
"""

from __future__ import annotations

import argparse
import math
import os

os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")     # the MJPEG decodes of the camera part
import platform
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
REALDATA = ROOT.parent / "shared" / "realdata"
for sub in ("test_tracking", "test_restitution", "test_simulate"):
    if str(ROOT / "tests" / sub) not in sys.path:
        sys.path.insert(0, str(ROOT / "tests" / sub))

FRAME_S = 1.0 / 4000.0
IN_FILM = ("penetration", "wall_contact", "emergence", "bridge")


class Results:
    """Measured values (rows of accuracy.csv) and the markdown lines that print them."""

    def __init__(self) -> None:
        self.rows: list[dict] = []
        self.lines: list[str] = []

    def add(self, part: str, quantity: str, case: str, value: float, unit: str = "") -> float:
        self.rows.append({"part": part, "quantity": quantity, "case": case, "value": float(value), "unit": unit})
        return float(value)

    def say(self, *lines: str) -> None:
        self.lines.extend(lines)


def f(x: float, digits: int = 4) -> str:
    """A value with ``digits`` significant digits (more than the docs quote)."""
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.{digits}g}"


def rms(values: Iterable[float]) -> float:
    v = np.asarray(list(values), float)
    v = v[np.isfinite(v)]
    return float(np.sqrt(np.mean(v**2))) if v.size else math.nan


# ----------------------------------------------------------------------------------- tracking
def _kinematic(res: Results) -> None:
    import trk_scenes as ts
    from trk_scenes import centre_error, rendered, tracked

    from tracking.track import track_recording

    part = "tracking"
    wet = [("wet", 0), ("wet", 1), ("wet_late", 0), ("wet_late", 1), ("snap", 0), ("filament", 0)]

    def frames(kinds, phases):
        t = pd.concat([tracked(k, s)[1] for k, s in kinds], ignore_index=True)
        return t[t["true_phase"].isin(phases) & (t["quality"] != "lost") & ~t["event_in_exposure"]]

    free = frames([("wet", 0), ("wet", 1), ("dry", 0), ("dry", 1)], ("approach",))
    free_rms = res.add(part, "free-flight centre RMS", "kinematic wet 0-1, dry 0-1", rms(centre_error(free)), "px")
    ratios = {a: rms(free[f"{a}_px"] - free[f"true_{a}_px"]) / free[f"{a}_err_px"].mean() for a in ("row", "col")}
    for a, r in ratios.items():
        res.add(part, f"free-flight RMS error / mean reported sigma, {a}", "kinematic", r)
    film = frames(wet, IN_FILM)
    film_rms = res.add(part, "in-film centre RMS", "kinematic wet drops", rms(centre_error(film)), "px")
    per_drop = [rms(centre_error(frames([kd], IN_FILM))) for kd in wet]
    for (k, s), r in zip(wet, per_drop):
        res.add(part, "in-film centre RMS", f"kinematic {k} {s}", r, "px")
    res.say("## Tracking: the kinematic stand-in drops (tests/test_tracking/trk_scenes.py)", "",
            f"- free-flight centre RMS (wet 0-1, dry 0-1; {len(free)} frames): {f(free_rms)} px; RMS error / mean "
            f"reported sigma: {f(ratios['row'])} (rows), {f(ratios['col'])} (cols)",
            f"- in-film / bridge centre RMS over the {len(wet)} wet drops: {f(film_rms)} px; per drop "
            f"{f(min(per_drop))}-{f(max(per_drop))} px")

    moving = frames([("wet", 0), ("wet", 1), ("dry", 2), ("dry", 3), ("dry", 4)], ("approach",))
    err = (moving["row_px"] - moving["true_row_px"]).to_numpy()
    bins = np.floor((moving["true_row_px"] % 1.0) * 5).astype(int).to_numpy()
    dev = max(abs(err[bins == k].mean() - err.mean()) for k in range(5))
    res.add(part, "sub-pixel bias: largest |mean row error of a fifth of a pixel - overall mean|", "kinematic", dev, "px")
    res.say(f"- sub-pixel bias: per fifth of a pixel the mean row error is within {f(dev)} px of the overall "
            f"mean ({len(moving)} approach frames of 5 drops)")

    rupture_drops = wet + [("filament", 1)]
    rupt, pulls, sig = [], [], []
    for k, s in rupture_drops:
        drop, _, meta = tracked(k, s)
        e = (meta.rupture_t_s - drop.summary["t_rupture_s"]) / FRAME_S
        rupt.append(e)
        pulls.append(abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) / meta.rupture_t_err_s)
        sig.append(meta.rupture_t_err_s / FRAME_S)
        res.add(part, "rupture time error", f"kinematic {k} {s}", e, "frame")
    res.add(part, "rupture time: largest |error|", "kinematic", max(map(abs, rupt)), "frame")
    res.add(part, "rupture time: largest |error| / reported sigma", "kinematic", max(pulls))
    res.say(f"- rupture time over {len(rupture_drops)} drops: errors "
            + ", ".join(f"{k} {s}: {e:+.3f}" for (k, s), e in zip(rupture_drops, rupt))
            + f" frame; largest |error| {f(max(map(abs, rupt)))} frame, {f(max(pulls))} reported sigma; "
            f"reported sigma {f(min(sig))}-{f(max(sig))} frame")

    t = pd.concat([tracked(k, s)[1] for k, s in wet], ignore_index=True)
    wide = t[(t["true_neck_px"] > 3.0) & t["neck_px"].notna()]
    neck_err = np.abs(wide["neck_px"] - wide["true_neck_px"]).to_numpy()
    neck_ratio = rms(wide["neck_px"] - wide["true_neck_px"]) / wide["neck_err_px"].mean()
    res.add(part, "neck width while > 3 px: largest |error|", "kinematic", neck_err.max(), "px")
    res.add(part, "neck width while > 3 px: RMS error / mean reported sigma", "kinematic", neck_ratio)
    thin_true, thin_read = [], []
    for s in (0, 1):
        _, tt, _ = tracked("filament", s)
        thin = tt[(tt["true_neck_px"] > 0) & (tt["true_neck_px"] < 1.0)]
        thin_true += thin["true_neck_px"].tolist()
        thin_read += thin["neck_px"].tolist()
    res.add(part, "sub-pixel filament: true width", "kinematic filament 0-1", float(np.mean(thin_true)), "px")
    res.add(part, "sub-pixel filament: read width, least", "kinematic filament 0-1", min(thin_read), "px")
    res.add(part, "sub-pixel filament: read width, most", "kinematic filament 0-1", max(thin_read), "px")
    res.say(f"- neck width while > 3 px ({len(wide)} frames): largest |error| {f(neck_err.max())} px, "
            f"{100 * np.mean(neck_err <= 0.15):.0f} % of the frames within 0.15 px; RMS error / mean reported "
            f"sigma {f(neck_ratio)}",
            f"- the sub-pixel filament ({f(float(np.mean(thin_true)))} px, {len(thin_true)} frames of 2 drops) reads "
            f"{f(min(thin_read))}-{f(max(thin_read))} px, connected in "
            f"{sum(np.isfinite(thin_read))} of {len(thin_read)} frames")

    radius = [tracked("wet", s)[2].radius_free_px / tracked("wet", s)[0].summary["radius_px"] - 1 for s in (0, 1)]
    res.add(part, "free-flight radius: largest |error|", "kinematic wet 0-1", 100 * max(map(abs, radius)), "%")
    lines = []
    for kind in ("wet", "dry", "stuck"):
        drop, _, meta = tracked(kind, 0)
        lines.append((abs(meta.wall_row_px - drop.summary["wall_row_px"]),
                      abs(meta.surface_row_px - drop.summary["surface_row_px"])))
    wall_err = max(x for x, _ in lines)
    surf_err = max(y for _, y in lines)
    res.add(part, "wall row: largest |error|", "kinematic wet, dry, stuck", wall_err, "px")
    res.add(part, "surface row: largest |error|", "kinematic wet, dry, stuck", surf_err, "px")
    res.say(f"- free-flight radius (wet 0-1): within {f(100 * max(map(abs, radius)))} %; wall / surface rows "
            f"(wet, dry, stuck): within {f(wall_err)} / {f(surf_err)} px")

    # a 12-bit camera and three worse cameras (test_twelve_bit_camera, test_robust_to_a_worse_camera)
    variants = {"12-bit": (2, {"bit_depth": 12}),
                "flicker 5 % + 25 dust specks": (3, {"flicker_amplitude": 0.05, "dust_specks": 25}),
                "3x shot noise": (3, {"full_well_e": 2000.0, "read_noise_e": 40.0}),
                "2 px defocus": (3, {"blur_sigma_px": 2.0})}
    res.say("", "| camera (wet drop) | free-flight centre RMS (px) | radius error (%) | rupture error (frame) |",
            "| --- | --- | --- | --- |")
    for name, (seed, changes) in variants.items():
        drop, _ = rendered("wet", seed, ts.CAMERA.replace(**changes))
        trk, meta = track_recording(ts.recording(drop))
        truth = drop.truth.set_index("frame").loc[trk["frame"]]
        free_mask = (truth["phase"] == "approach").to_numpy() & ~ts.exposure_spans_event(drop, trk["frame"].to_numpy())
        e = np.hypot(trk["row_px"].to_numpy() - truth["row_px"].to_numpy(), trk["col_px"].to_numpy() - truth["col_px"].to_numpy())
        c = res.add(part, "free-flight centre RMS", f"camera {name}", rms(e[free_mask]), "px")
        r = res.add(part, "free-flight radius error", f"camera {name}", 100 * (meta.radius_free_px / drop.summary["radius_px"] - 1), "%")
        ru = res.add(part, "rupture time error", f"camera {name}", (meta.rupture_t_s - drop.summary["t_rupture_s"]) / FRAME_S, "frame")
        res.say(f"| {name} | {f(c)} | {r:+.3g} | {ru:+.3g} |")
    res.say("")


def _discs(res: Results) -> None:
    from test_trk_granule import random_disc_fits

    from tracking.diagnostics import subpixel_bias

    n = 200
    found, true = random_disc_fits(n)
    track = pd.DataFrame(found, columns=["row_px", "col_px"])
    tests = {c: subpixel_bias(track, c) for c in ("row_px", "col_px")}
    locked = subpixel_bias(track.assign(row_px=np.round(track["row_px"] * 2) / 2), "row_px")
    err = rms((found - true).ravel()) * math.sqrt(2)
    for c, b in tests.items():
        res.add("tracking", "chi-square p of the fractional parts", f"{n} random discs, {c}", b.p_value)
    res.add("tracking", "chi-square p of the fractional parts", f"{n} random discs, pixel-locked copy", locked.p_value)
    res.add("tracking", "centre RMS", f"{n} random discs, 1 % noise", err, "px")
    res.say(f"- {n} random discs (tests/test_tracking/test_trk_granule.py's, 1 % noise): chi-square p of the "
            f"fractional parts {f(tests['row_px'].p_value)} (rows), {f(tests['col_px'].p_value)} (cols): "
            f"{'flat' if all(b.flat for b in tests.values()) else 'NOT flat'}; a pixel-locked copy p = "
            f"{f(locked.p_value)}: {'flat' if locked.flat else 'rejected'}; centre RMS {f(err)} px", "")


def _simulated_drop(layer_um: float, seed: int, camera=None):
    from simulate.camera import CameraSettings, render_drop
    from simulate.params import ImpactParams

    params = ImpactParams.paper_default().replace(layer_thickness_m=layer_um * 1e-6)
    return render_drop(params, camera or CameraSettings(), seed=seed)


def _track_vs_truth(drop, rec=None):
    from tracking.io import Recording
    from tracking.track import track_recording

    rec = rec or Recording.from_array(drop.frames, fps=drop.camera.fps)
    trk, meta = track_recording(rec)
    truth = drop.truth.set_index("frame").loc[trk["frame"]]
    err = np.hypot(trk["row_px"].to_numpy() - truth["row_px"].to_numpy(),
                   trk["col_px"].to_numpy() - truth["col_px"].to_numpy())
    return trk, meta, truth, err


def _formats(res: Results, folder: Path) -> None:
    from simulate.camera import CameraSettings, write_drop
    from tracking.io import open_recording

    res.say("## Tracking: one simulated 200 um drop (seed 5) in memory and through the writers", "",
            "| recording | free-flight centre RMS (px) | radius error (%) | rupture error (frame) |", "| --- | --- | --- | --- |")
    values = []
    for bits in (8, 12):
        drop = _simulated_drop(200, 5, CameraSettings(bit_depth=bits))
        fmts = ("memory", "avi", "tiff", "mraw") if bits == 8 else ("memory", "tiff", "mraw")
        for fmt in fmts:
            rec = None if fmt == "memory" else open_recording(write_drop(drop, folder / f"fmt_{bits}_{fmt}", fmt=fmt))
            _, meta, truth, err = _track_vs_truth(drop, rec)
            free = truth["phase"].to_numpy() == "approach"
            name = f"{bits}-bit {'MJPEG AVI' if fmt == 'avi' else fmt.upper() if fmt != 'memory' else 'in memory'}"
            c = res.add("tracking", "free-flight centre RMS", name, rms(err[free]), "px")
            r = res.add("tracking", "free-flight radius error", name, 100 * (meta.radius_free_px / drop.summary["radius_px"] - 1), "%")
            ru = res.add("tracking", "rupture time error", name, (meta.rupture_t_s - drop.summary["t_rupture_s"]) / FRAME_S, "frame")
            values.append(c)
            res.say(f"| {name} | {f(c)} | {r:+.3g} | {ru:+.3g} |")
    res.say("", f"- free-flight centre RMS over these recordings: {f(min(values))}-{f(max(values))} px", "")


def _sweep(res: Results) -> None:
    from trk_scenes import exposure_spans_event

    part = "tracking"
    res.say("## Tracking: the slow sweep (tests/test_tracking/test_trk_sweep.py: `render_drop`, paper model, seeds 10-15)", "",
            "| film (um) | drops | free-flight RMS (px) | in-film RMS (px) | worst in-film frame (px) | its exposure spans an event | "
            "radius, largest abs error (%) | rupture errors (frame) | neck > 3 px, largest abs error (px) | true neck at rupture (px) | "
            "wall / surface row, largest abs error (px) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    all_free, all_radius, all_rupture, all_neck, all_necks_at, lines_err, film_rms, frames_event = [], [], [], [], [], [], {}, []
    for layer in (0, 100, 200, 350, 500, 1000):
        free, film, film_frames, radius, rupture, neck, neck_at, wall = [], [], [], [], [], [], [], []
        for seed in range(10, 16):
            drop = _simulated_drop(layer, seed)
            trk, meta, truth, err = _track_vs_truth(drop)
            phase = truth["phase"].to_numpy()
            event = exposure_spans_event(drop, trk["frame"].to_numpy())
            free.extend(err[phase == "approach"])
            in_film = np.isin(phase, IN_FILM)
            film.extend(err[in_film])
            film_frames.extend(zip(err[in_film], event[in_film]))
            frames_event.extend(err[event & np.isfinite(err)])
            radius.append(100 * (meta.radius_free_px / drop.summary["radius_px"] - 1))
            wall.append((abs(meta.wall_row_px - drop.summary["wall_row_px"]),
                         abs(meta.surface_row_px - drop.summary["surface_row_px"])))
            if np.isfinite(drop.summary["t_rupture_s"]):
                rupture.append((meta.rupture_t_s - drop.summary["t_rupture_s"]) / FRAME_S)
                tn = truth["neck_px"].to_numpy()
                wide = (tn > 3.0) & trk["neck_px"].notna().to_numpy()
                neck.extend(np.abs(trk["neck_px"].to_numpy()[wide] - tn[wide]))
                bridge = drop.truth[drop.truth["bridge"].astype(bool)]
                neck_at.append(float(bridge["neck_px"].iloc[-1]))
        worst = max(film_frames, key=lambda p: np.nan_to_num(p[0])) if film_frames else (math.nan, False)
        case = f"sweep {layer} um"
        fr = res.add(part, "free-flight centre RMS", case, rms(free), "px")
        fi = res.add(part, "in-film centre RMS", case, rms(film), "px") if film else math.nan
        if film:
            res.add(part, "in-film worst frame error", case, worst[0], "px")
            film_rms[layer] = fi
        ra = res.add(part, "free-flight radius: largest |error|", case, max(map(abs, radius)), "%")
        wl = res.add(part, "wall row: largest |error|", case, max(w for w, _ in wall), "px")
        sl = res.add(part, "surface row: largest |error|", case, max(s for _, s in wall), "px")
        ne = res.add(part, "neck width while > 3 px: largest |error|", case, max(neck), "px") if neck else math.nan
        if rupture:
            res.add(part, "rupture time: largest |error|", case, max(map(abs, rupture)), "frame")
        all_free.append(fr)
        all_radius.append(ra)
        all_rupture += rupture
        all_neck += neck
        all_necks_at += neck_at
        lines_err.append((wl, sl))
        res.say(f"| {layer} | 6 | {f(fr)} | {f(fi)} | {f(worst[0])} | {'yes' if worst[1] else 'no'} | {f(ra)} | "
                f"{', '.join(f'{x:+.2f}' for x in rupture) or '-'} | {f(ne)} | "
                f"{', '.join(f'{x:.0f}' for x in neck_at) or '-'} | {f(wl)} / {f(sl)} |")
    res.add(part, "rupture time: largest |error|", "sweep, all wet drops", max(map(abs, all_rupture)), "frame")
    res.add(part, "neck width while > 3 px: largest |error|", "sweep, all", max(all_neck), "px")
    res.add(part, "free-flight radius: largest |error|", "sweep, all", max(all_radius), "%")
    res.add(part, "frames whose exposure spans an event: largest centre error", "sweep, all", max(frames_event), "px")
    wet_rms = [v for k, v in film_rms.items() if k >= 200]
    res.say("", f"- over the 36 drops: free-flight centre RMS {f(min(all_free))}-{f(max(all_free))} px per film; in-film "
            f"RMS {f(film_rms[100])} px at 100 um, {f(min(wet_rms))}-{f(max(wet_rms))} px at 200-1000 um; rupture "
            f"within {f(max(map(abs, all_rupture)))} frame on all {len(all_rupture)} wet drops; neck while > 3 px within "
            f"{f(max(all_neck))} px ({100 * np.mean(np.asarray(all_neck) <= 0.15):.0f} % of {len(all_neck)} frames within "
            f"0.15 px); true neck at rupture {f(min(all_necks_at))}-{f(max(all_necks_at))} px wide; radius within "
            f"{f(max(all_radius))} %; wall rows within {f(max(w for w, _ in lines_err))} px, surface rows within "
            f"{f(max(s for _, s in lines_err[2:]))} px from 200 um up ({f(lines_err[1][1])} px at 100 um); the frames whose exposure "
            f"spans the surface or wall contact or the rupture are off the mid-exposure truth by up to "
            f"{f(max(frames_event))} px", "")


def _realdata(res: Results) -> None:
    folder = REALDATA / "pymraw-ball-30kfps"
    if not folder.is_dir():
        res.say("## Tracking: the real Photron ball", "", f"- {folder} absent: not measured", "")
        return
    from tracking.io import open_recording
    from tracking.track import track_recording

    trk, meta = track_recording(open_recording(folder / "ball_12bit.cihx"))
    rows = res.add("tracking", "frame-to-frame displacement scatter, rows", "real MRAW ball", np.diff(trk["row_px"]).std(ddof=1), "px")
    cols = res.add("tracking", "frame-to-frame displacement scatter, cols", "real MRAW ball", np.diff(trk["col_px"]).std(ddof=1), "px")
    res.add("tracking", "diameter", "real MRAW ball", 2 * meta.radius_free_px, "px")
    res.say("## Tracking: the real Photron ball (../shared/realdata/pymraw-ball-30kfps, MIT licence; tests/test_tracking/test_trk_inputs.py)", "",
            f"- {len(trk)} frames at 30 kfps: frame-to-frame displacement scatter {f(rows)} px (rows, the motion "
            f"direction), {f(cols)} px (cols); diameter {2 * meta.radius_free_px:.1f} px", "")


def tracking(res: Results, folder: Path) -> None:
    _kinematic(res)
    _discs(res)
    _formats(res, folder)
    _sweep(res)
    _realdata(res)


# ------------------------------------------------------------------------------------- camera
def camera(res: Results, folder: Path) -> None:
    """The camera's own accuracy (docs/camera.md's table): the measurements of
    tests/test_simulate/test_camera_*.py on their scenes (their settings and helpers imported)."""
    import cv2
    import test_camera_geometry as geo
    import test_camera_nuisances as nui
    import test_camera_render_drop as rdr
    import test_camera_writers as wri
    from camera_motions import KinkedMotion

    from simulate.camera.compose import DropSpec, render_motion
    from simulate.camera.render import SceneGeometry, SceneRenderer
    from simulate.camera.writers import ffmpeg_executable, write_avi, write_avi_ffmpeg
    from simulate.params import ImpactParams

    part = "camera"
    rows_out = []

    def row(prop: str, text: str, *values: tuple[str, float, str]) -> None:
        for quantity, value, unit in values:
            res.add(part, quantity, prop, value, unit)
        rows_out.append(f"| {prop} | {text} |")

    def centroid(dark):
        r, c = np.indices(dark.shape)
        return np.sum(r * dark) / dark.sum(), np.sum(c * dark) / dark.sum()

    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=2.36)
    # 1. darkness centroid of a disc, noise-free (test_dark_centroid_is_the_true_centre)
    g = SceneGeometry(radius_px=35.0, surface_row_px=460.0, wall_row_px=471.5)
    renderer = SceneRenderer(geo.CLEAN, g, rig_seed=0)
    errs = []
    for r0, c0 in [(150.0, 100.0), (150.25, 100.5), (151.73, 99.11)]:
        cr, cc_ = centroid(geo._darkness(renderer, geo._instants(r0, c0)))
        errs += [abs(cr - r0), abs(cc_ - c0)]
    row("darkness centroid of a disc vs its true centre (noise-free)", f"{f(max(errs))} px",
        ("largest error", max(errs), "px"))
    # 2. lobed granules (test_a_lobed_granule_keeps_its_centroid_on_the_truth)
    lobed = {}
    for a, phases in [(0.02, (1.0, 2.0)), (0.05, (0.3, 2.5))]:
        gl = SceneGeometry(radius_px=35.0, surface_row_px=460.0, wall_row_px=471.5, shape_phase_rad=phases)
        cr, cc_ = centroid(geo._darkness(SceneRenderer(geo.CLEAN.replace(asphericity=a), gl, rig_seed=0),
                                         geo._instants(150.25, 100.4)))
        lobed[a] = max(abs(cr - 150.25), abs(cc_ - 100.4))
    row("same for a lobed granule (centroid correction)", f"{f(lobed[0.02])} px (2 %), {f(lobed[0.05])} px (5 %)",
        ("largest error, 2 % lobes", lobed[0.02], "px"), ("largest error, 5 % lobes", lobed[0.05], "px"))
    # 3. half-level edge (test_half_level_edge_lies_on_the_circle)
    edge = []
    for radius in (20.0, 35.3):
        rend = SceneRenderer(geo.CLEAN, SceneGeometry(radius_px=radius, surface_row_px=460.0, wall_row_px=471.5), rig_seed=0)
        r0, c0 = 200.0, 120.4
        line = rend.transmission(geo._instants(r0, c0))[int(r0)].astype(np.float64)
        half = 0.5 * (1.0 + geo.CLEAN.granule_transmission)
        right = np.flatnonzero((line[:-1] < half) & (line[1:] >= half))[-1]
        left = np.flatnonzero((line[:-1] >= half) & (line[1:] < half))[0]

        def crossing(i: int, line: np.ndarray = line, half: float = half) -> float:
            return i + (half - line[i]) / (line[i + 1] - line[i])

        edge += [abs(crossing(right) - c0 - radius), abs(c0 - crossing(left) - radius)]
    row("half-level edge vs the true circle (blur, linear interpolation)", f"{f(max(edge))} px",
        ("largest error", max(edge), "px"))
    # 4. neck area (test_bridge_neck_keeps_its_area)
    cam = geo.CLEAN.replace(liquid_lens_core=0.0, blur_sigma_px=0.0)
    rend = SceneRenderer(cam, g, rig_seed=0)
    rel = []
    for neck in (0.3, 1.7, 6.0):
        granule_row = g.surface_row_px - 35.0 - 60.0
        height = float(round(0.4 * rend.attach_height_px(granule_row, neck)))
        dark = geo._darkness(rend, geo._instants(granule_row, 128.0, neck_radius_px=neck, neck_height_px=height))
        removed = dark[int(g.surface_row_px - height)].sum()
        rel.append(abs(removed / (2 * neck * (1 - cam.liquid_transmission)) - 1))
    row("light removed by a row through the neck vs 2 r (1 - t), r = 0.3-6 px", f"{f(max(rel))} relative",
        ("largest relative error", max(rel), ""))
    # 5. motion blur (test_motion_blur_is_centred_on_mid_exposure)
    cam = geo.CLEAN.replace(blur_step_px=0.25)
    motion = KinkedMotion(h=200e-6)
    drop = render_motion(motion, spec, cam, seed=3)
    rend = SceneRenderer(cam, SceneGeometry(radius_px=35.0, surface_row_px=drop.summary["surface_row_px"],
                                            wall_row_px=cam.wall_row_px), rig_seed=0)
    empty = rend.expose(rend.static_blurred, 0.0, 0.0, np.random.default_rng(0))
    blur = max(abs(centroid(empty.astype(np.float64) - drop.frames[k])[0] - drop.truth.iloc[k].row_px) for k in (3, 8))
    row("blurred silhouette centroid vs mid-exposure truth (5 px smear)", f"{f(blur)} px", ("largest error", blur, "px"))
    # 6. a bounce frame (test_exposure_mean_centre_is_what_a_bounce_frame_shows)
    cam = geo.CLEAN.replace(exposure_s=200e-6, max_frames=30)
    drop = render_motion(KinkedMotion(h=0.0, e=0.7), DropSpec(radius_m=0.875e-3, layer_thickness_m=0.0, v_impact_m_s=2.36),
                         cam, seed=2)
    i = int(np.argmin(np.abs(drop.truth.t_s - drop.summary["t_wall_s"])))
    rend = SceneRenderer(cam, SceneGeometry(35.0, cam.wall_row_px, cam.wall_row_px), rig_seed=0)
    dark = rend.expose(rend.static_blurred, 0.0, 0.0, np.random.default_rng(0)).astype(np.float64) - drop.frames[i]
    dark[int(cam.wall_row_px) - 1:] = 0
    bounce = abs(centroid(dark)[0] - drop.truth.iloc[i].row_mean_px)
    row("blurred silhouette vs `row_mean_px` in a bounce frame", f"{f(bounce)} px ({f(drop.truth.iloc[i].blur_px)} px smear)",
        ("error", bounce, "px"), ("smear", drop.truth.iloc[i].blur_px, "px"))
    # 7. a tilted camera (test_a_tilted_camera_tilts_the_wall_and_rotates_the_truth)
    tilt = 0.02
    cam = geo.CLEAN.replace(tilt_rad=tilt, max_frames=20)
    drop = render_motion(KinkedMotion(h=0.0), DropSpec(radius_m=0.875e-3, layer_thickness_m=0.0, v_impact_m_s=2.36), cam, seed=1)
    frame = drop.frames[0].astype(np.float64)
    level = 0.5 * (frame[400, 10] + frame[-3, 10])
    cols = np.arange(20, cam.cols - 20)
    wall_edge = []
    for col in cols:
        line = frame[:, col]
        k = np.flatnonzero((line[:-1] >= level) & (line[1:] < level))[-1]
        wall_edge.append(k + (line[k] - level) / (line[k] - line[k + 1]))
    slope, intercept = np.polyfit(cols, wall_edge, 1)
    wall_err = abs(slope * (cam.cols - 1) / 2 + intercept - drop.summary["wall_row_px"])
    rend = SceneRenderer(cam, SceneGeometry(35.0, cam.wall_row_px, cam.wall_row_px), rig_seed=0)
    empty = rend.expose(rend.transmission(geo._instants(-500.0, -500.0)), 0.0, 0.0, np.random.default_rng(0)).astype(np.float64)
    dark = empty - frame
    dark[int(drop.summary["wall_row_px"]) - 30:] = 0
    cr, cc_ = centroid(dark)
    centre_err = max(abs(cr - drop.truth.iloc[0].row_px), abs(cc_ - drop.truth.iloc[0].col_px))
    row(f"tilted camera ({tilt} rad): wall slope, wall row, rotated truth centre",
        f"{f(abs(slope - np.tan(tilt)))}, {f(wall_err)} px, {f(centre_err)} px",
        ("wall slope error", abs(slope - np.tan(tilt)), ""), ("wall row error", wall_err, "px"),
        ("centre error", centre_err, "px"))
    # 8-10. a simulated drop: a simple edge fit, the noise, the flicker (test_camera_render_drop.py)
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    from simulate.camera import render_drop

    wet = render_drop(params, rdr.NARROW, seed=4)
    frames = wet.frames
    simple = np.abs(rdr.simple_centroid_errors(wet)).ravel().tolist()
    row("a simple grey-deficit centroid on noisy frames vs truth", f"max {f(max(simple))} px",
        ("largest error", max(simple), "px"))
    c = wet.camera
    patch = frames[:, 5:40, 104:124].astype(np.float64)
    electrons = patch.mean() / c.full_scale * c.full_well_e
    expected = math.sqrt((math.sqrt(electrons + c.read_noise_e**2) / c.full_well_e * c.full_scale) ** 2 + 1 / 12)
    measured = (patch[1:] - patch[:-1]).std() / math.sqrt(2)
    row("background noise vs sqrt(signal + read²)", f"{f(measured)} vs {f(expected)} DN",
        ("measured", measured, "DN"), ("expected", expected, "DN"))
    flick = render_drop(params.replace(viscosity_pa_s=0.2), rdr.NARROW.replace(flicker_amplitude=0.02, max_frames=120), seed=2)
    mean = flick.frames[:, 5:60, 5:120].mean(axis=(1, 2))
    t = flick.truth.t_s.to_numpy()
    design = np.column_stack([np.ones_like(t), np.sin(2 * np.pi * 100 * t), np.cos(2 * np.pi * 100 * t)])
    coef, *_ = np.linalg.lstsq(design, mean, rcond=None)
    amp = math.hypot(coef[1], coef[2]) / coef[0]
    row("lamp flicker amplitude recovered at 100 Hz (2 % set)", f"{f(100 * amp)} %", ("amplitude", 100 * amp, "%"))
    # 11. ruler (test_ruler_ticks_are_every_millimetre_up_from_the_wall)
    ticks, expected_ticks = nui.ruler_ticks()
    tick = float(np.max(np.abs(np.asarray(ticks) - expected_ticks)))
    row("ruler ticks: darkness centroid vs wall row - k x pitch (noise-free)", f"{tick:.3f} px", ("largest error", tick, "px"))
    # 12. faint granule (test_a_faint_granule_stays_a_faint_dark_disc)
    cam = nui.QUIET.replace(gradient=0.0, vignetting=0.0, asphericity=0.0).with_granule_contrast(0.1)
    disc = nui._granule(cam, 120.0, 60.0) / nui._granule(cam, -500.0, -500.0)[120, 60]
    rr, cc2 = np.indices(disc.shape)
    dist = np.hypot(rr - 120.0, cc2 - 60.0)
    inner = disc[dist < nui.RADIUS_PX - 2]
    ring = disc[(dist > 0.5 * nui.RADIUS_PX) & (dist < nui.RADIUS_PX - 1)]
    row("faint granule (`with_granule_contrast(0.1)`): darkest / mean / limb ring, of the backlight",
        f"{inner.min():.3f} / {inner.mean():.3f} / {ring.max():.3f}",
        ("darkest", inner.min(), ""), ("mean", inner.mean(), ""), ("limb ring", ring.max(), ""))
    # 13. spin (test_texture_and_lobes_turn_with_the_spin)
    cam = nui.QUIET.replace(surface_texture=0.3, asphericity=0.02, specular_core=0.0, limb_glow=0.0, cols=160, col_centre_px=80.0)
    angle = 0.6
    still = nui._granule(cam, 120.0, 80.0, angle_rad=0.0)
    turned = nui._granule(cam, 120.0, 80.0, angle_rad=angle)
    rotated = cv2.warpAffine(still, cv2.getRotationMatrix2D((80.0, 120.0), -math.degrees(angle), 1.0),
                             (still.shape[1], still.shape[0]), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    rr, cc2 = np.indices(still.shape)
    inside = np.hypot(rr - 120.0, cc2 - 80.0) < 0.85 * nui.RADIUS_PX
    corr_turned = float(np.corrcoef(rotated[inside], turned[inside])[0, 1])
    corr_still = float(np.corrcoef(still[inside], turned[inside])[0, 1])
    row(f"spinning texture: correlation with the still image turned by {angle} rad / not turned",
        f"{corr_turned:.4f} / {corr_still:.2f}", ("turned", corr_turned, ""), ("not turned", corr_still, ""))
    # 14. liquid cap (test_liquid_cap_hangs_below_the_granule)
    cam = nui.QUIET.replace(specular_core=0.0, mirror_strength=0.0)
    r0, cap = 100.0, 6.0
    column = nui._granule(cam, r0, 60.0, cap_px=cap)[:250, 60]
    level = 0.5 * (column[20] + cam.liquid_transmission * column[20])
    lowest = int(np.flatnonzero(column < level).max())     # the test's: the last dark row
    bottom = lowest + (level - column[lowest]) / (column[lowest + 1] - column[lowest])   # its half-level crossing
    cap_err = abs(bottom - (r0 + nui.RADIUS_PX + cap))
    row(f"liquid cap of {cap:.0f} px: half-level bottom of the silhouette vs R + cap below the centre",
        f"{f(cap_err)} px (the last dark row: {abs(lowest - (r0 + nui.RADIUS_PX + cap)):.0f} px)",
        ("error", cap_err, "px"), ("error of the last dark row", abs(lowest - (r0 + nui.RADIUS_PX + cap)), "px"))
    # 15. MJPEG decode error (test_ffmpeg_avi_decodes_with_opencv_at_an_odd_frame_size)
    cam = wri.SMALL.replace(rows=251, cols=127, col_centre_px=63.2, max_frames=20, approach_frames=6)
    drop = render_motion(KinkedMotion(), spec, cam, seed=2)
    try:
        ffmpeg_executable()
        ff = wri._decoded(write_avi_ffmpeg(drop.frames, folder / "f.avi"))[0]
        e_ff = float(np.abs(ff[7].astype(int) - drop.frames[7]).mean())
    except OSError:
        e_ff = math.nan
    cv = wri._decoded(write_avi(drop.frames, folder / "o.avi"))[0]
    e_cv = float(np.abs(cv[7].astype(int) - drop.frames[7, :250, :126]).mean())
    row("FFmpeg / OpenCV MJPEG, mean absolute decode error on a noisy frame", f"{f(e_ff, 2)} / {f(e_cv, 2)} grey levels",
        ("FFmpeg", e_ff, "grey levels"), ("OpenCV", e_cv, "grey levels"))
    res.say("## The camera itself (tests/test_simulate/test_camera_*.py's scenes)", "", "| property | measured |",
            "| --- | --- |", *rows_out, "")


# -------------------------------------------------------------------------------- restitution
#: (condition of test_rest_end_to_end.SIMULATED, drops, label)
CONDITIONS = [("dry", 20, "dry"), ("thin", 50, "200 um, 4.5 mPa s (paper case)"), ("thick", 20, "500 um, 4.5 mPa s"),
              ("border", 20, "200 um, 30 mPa s (sticking border)"), ("sticking", 20, "1 mm, 100 mPa s (all stick)")]


def restitution(res: Results, folder: Path, jobs: int) -> None:
    from test_rest_end_to_end import _simulated_batch

    from restitution.condition.stats import per_condition

    part = "restitution"
    res.say("## Restitution: the whole chain (tests/test_restitution/test_rest_end_to_end.py's `_simulated_batch`: "
            "`render_batch`, seed 11, AVI -> `process_recordings`)", "",
            "| condition (2.36 m/s) | drops | median abs(e_n - e_true) | 95th pct | mean e_n - e_true | "
            "max abs(v/v_true - 1) (%) | RMS of (e_n - e_true)/e_n_err | stuck (measured / truth) | true mean in the batch's 95 % CI |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    pulls_all, grav = [], []
    for name, n, label in CONDITIONS:
        drops, truth = _simulated_batch(folder / name, name, n_drops=n, jobs=jobs)
        e = drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float)
        stuck_m, stuck_t = drops["stuck"].astype(bool).to_numpy(), truth["stuck"].astype(bool).to_numpy()
        v_rel = 100 * np.abs(drops["v_impact_m_s"].to_numpy(float) / truth["v_impact_m_s"].to_numpy(float) - 1)
        bouncing = ~stuck_t
        pulls = e[bouncing] / drops["e_n_err"].to_numpy(float)[bouncing]
        pulls_all += pulls.tolist()
        for w in ("approach", "rebound"):
            a, s = drops[f"a_{w}_m_s2"].to_numpy(float), drops[f"a_{w}_err_m_s2"].to_numpy(float)
            ok = np.isfinite(a) & np.isfinite(s) & (s > 0)
            grav += ((a[ok] - 9.80665) / s[ok]).tolist()
        stats = per_condition(drops, ["layer_thickness_mm", "viscosity_mPas"])
        inside = bool(stats.loc[0, "e_n_ci_low"] <= truth["e_n"].mean() <= stats.loc[0, "e_n_ci_high"])
        case = label
        med = res.add(part, "median |e_n - e_true|", case, np.median(np.abs(e)))
        p95 = res.add(part, "95th percentile |e_n - e_true|", case, np.percentile(np.abs(e), 95))
        mean = res.add(part, "mean e_n - e_true", case, e.mean())
        vmax = res.add(part, "max |v / v_true - 1|", case, v_rel.max(), "%")
        prms = res.add(part, "RMS of the pulls (e_n - e_true) / e_n_err", case, rms(pulls)) if pulls.size else math.nan
        res.add(part, "stuck measured", case, stuck_m.sum())
        res.add(part, "stuck in the truth", case, stuck_t.sum())
        res.add(part, "stuck classification right", case, (stuck_m == stuck_t).sum())
        if pulls.size:
            res.add(part, "1 / RMS of the pulls", case, 1 / prms)
        res.say(f"| {label} | {n} | {f(med)} | {f(p95)} | {mean:+.3g} | {f(vmax)} | {f(prms)} (1/RMS {f(1 / prms) if pulls.size else '-'}) | "
                f"{stuck_m.sum()} / {stuck_t.sum()} ({(stuck_m == stuck_t).sum()} of {n} right) | {'yes' if inside else 'no'} |")
    g = np.asarray(grav)
    res.add(part, "gravity pulls (a - g) / sigma: standard deviation", "all windows", g.std(ddof=1))
    res.add(part, "gravity pulls (a - g) / sigma: windows", "all windows", g.size)
    res.say("", f"- the gravity check's pulls (a - g) / sigma of the approach and rebound windows without the prior "
            f"({g.size} windows of {sum(n for _, n, _ in CONDITIONS)} drops): standard deviation {f(g.std(ddof=1))}, "
            f"mean {g.mean():+.3g}", "")


# ---------------------------------------------------------------------------------------- main
PARTS = {"tracking": tracking, "camera": camera, "restitution": restitution}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default=",".join(PARTS), help="comma-separated parts (default: all)")
    ap.add_argument("--jobs", type=int, default=2, help="processes for the restitution part's process step")
    args = ap.parse_args(argv)
    parts = [p for p in args.only.split(",") if p]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        ap.error(f"unknown part(s) {unknown}; choose from {sorted(PARTS)}")
    from tracking import NATIVE

    RESULTS.mkdir(exist_ok=True)
    for p in parts:
        res = Results()
        start, cpu = time.perf_counter(), time.process_time()
        with tempfile.TemporaryDirectory(prefix=f"wetimpact_acc_{p}_") as tmp:
            if p == "restitution":
                restitution(res, Path(tmp), args.jobs)
            else:
                PARTS[p](res, Path(tmp))
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        head = [f"# Accuracy against the synthetic camera's truth: {p}", "",
                f"`python benchmarks/accuracy.py --only {p}` (Python {platform.python_version()}, "
                f"{os.cpu_count()} cores, compiled tracker loops: {NATIVE}; {wall:.0f} s wall, {cpu:.0f} s CPU "
                "in the main process, on a shared machine). Every number of this file from this run; every "
                f"value also in accuracy_{p}.csv.", ""]
        (RESULTS / f"accuracy_{p}.md").write_text("\n".join(head + res.lines))
        pd.DataFrame(res.rows).to_csv(RESULTS / f"accuracy_{p}.csv", index=False)
        print("\n".join(head + res.lines), flush=True)


if __name__ == "__main__":
    main()
