"""Issue 10's acceptance table: wetimpact and a simple baseline on two independent renderers.

Sources (each recording with its ``<stem>.truth.json``):

(a) ``indep_render``: ``tests/indep_render/make_batch.py`` (its own geometry, photometry,
    noise and writers; 2000-10000 fps, entry through the border, low contrast, AVI/TIFF/MRAW);
(b) the project's camera through its scene-variation matrix, ``python -m simulate.camera.matrix``
    (one folder per nuisance case and combination).

Trackers, scored against the truth on the same files:

* **wetimpact**: ``wetimpact process FOLDER --out RES --no-figures --no-progress`` (a subprocess,
  as a user runs it), then RES/drops.csv;
* **baseline**: :func:`baseline_drop`, the issue's "simple threshold + contour + circle-fit
  tracker" written here with OpenCV (frames and sidecar metadata read by ``tracking.io``, its
  only use of the project). Background: per-pixel brightest value over all frames (a median
  keeps a granule that rests in most frames); per frame a gain, the darkening 1 - frame /
  background, an Otsu threshold (at least 6 noise sigmas), the largest contour, a least-squares
  (Kasa) circle on its points from the top down to 60 deg below its widest row (a bridge, cap
  or remnant hangs lower), points on the frame border or at the film left out, one refit
  without points 1.5 px off. Wall: the top of the lowest band of background rows darker than
  half the bright level; film surface: the largest 4-row step of the row profile within 150 px
  above it (none above 3 %: dry). Plausibility: the granule's radius is the median of the
  whole-outline fits; a fit more than 10 % off is no granule (burned-in text), one more than
  1 % off is not used in a fit. Physics: a parabola with g = 9.81 m/s^2 fixed (scale from the
  sidecar or from the granule diameter) through the whole-outline frames before the first frame
  at the surface (or the first frame moving up: a bounce between frames), evaluated where the
  lowest point reaches the surface; rupture = the first frame after the impact, 8 px or more
  above the surface, whose gap holds no dark column near the centre (the bridge); v_R from a
  parabola through the free frames after it until the granule falls back, evaluated mid-way
  between the last bridge frame and the rupture frame (no bridge seen: where it leaves the
  surface); a window loses its end (approach) or start (rebound) frames while one is 1 px off
  the parabola; stuck when the granule never rises 3 px above the surface again.

Scores per renderer and per case: success (status ok), stuck/bounce right, |e_n error| median /
p95 / max over ok drops whose truth rebounds (a stuck truth has e_n 0 and is judged by
stuck/bounce), |v_impact error| median in %; issue 10's acceptance line per renderer.

    python benchmarks/robustness.py [--quick] [--out DIR] [--jobs N]

writes benchmarks/results/robustness.md, robustness.csv (the summary) and robustness.drops.csv
(every drop, both trackers).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
from reader_common import markdown_table  # noqa: E402

from tracking.io import open_recording  # noqa: E402

G_M_S2 = 9.81
#: issue 10's acceptance: |e_n error| median, p95, max; |v_impact error| median in %
ACCEPT = {"e_n_median": 0.0005, "e_n_p95": 0.002, "e_n_max": 0.005, "v_median_pct": 0.1}
OFF_E_N = 0.005
TRACKERS = ("wetimpact", "baseline")
QUICK_CASES = ("baseline", "entry_above", "speed_0p3", "contrast_10pct", "bit12_mraw")


# ------------------------------------------------------------------------------------ baseline
def _circle(points: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle through (col, row) points: centre row, col and radius."""
    x, y = points[:, 0], points[:, 1]
    sol = np.linalg.lstsq(np.c_[2 * x, 2 * y, np.ones_like(x)], x * x + y * y, rcond=None)[0]
    return sol[1], sol[0], math.sqrt(max(sol[2] + sol[0] ** 2 + sol[1] ** 2, 0.0))


def _scene(background: np.ndarray) -> tuple[float, float]:
    """Wall row and film-surface row (equal: dry) from the background's row profile."""
    profile = np.convolve(np.median(background, axis=1), np.ones(3) / 3, mode="same")
    dark = np.flatnonzero(profile < 0.5 * np.percentile(profile, 90))
    if len(dark) == 0 or dark[-1] < 0.5 * len(profile):
        raise ValueError("baseline: no wall (no dark band of rows in the lower half)")
    wall = int(dark[-1])
    while wall - 1 in dark:  # up to the top of the lowest dark band
        wall -= 1
    lo = max(5, wall - 150)
    steps = profile[lo - 4:wall - 7] - profile[lo:wall - 3]   # drop over 4 rows ending at r
    if len(steps) and steps.max() > 0.03 * profile[lo]:
        return float(wall), float(lo + int(np.argmax(steps)) - 2)
    return float(wall), float(wall)


def _find(deficit: np.ndarray, surface: float, thr: float) -> tuple[float, float, float, bool]:
    """Centre row, col, radius of the largest dark blob above the surface; whole outline?"""
    mask = (deficit > thr).astype(np.uint8)
    stop = max(int(surface) - 1, 0)
    mask[stop:] = 0
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return math.nan, math.nan, math.nan, False
    biggest = max(contours, key=cv2.contourArea)
    if cv2.contourArea(biggest) < 30:
        return math.nan, math.nan, math.nan, False
    pts = biggest[:, 0, :].astype(float)
    rows, cols = deficit.shape
    cut = (pts[:, 0] < 1) | (pts[:, 0] > cols - 2) | (pts[:, 1] < 1) | (pts[:, 1] >= stop - 2)
    # the outline from the widest row up to 60 deg below it (a bridge, cap or remnant hangs below)
    rows_of, inverse = np.unique(pts[:, 1], return_inverse=True)
    left, right = np.full(len(rows_of), np.inf), np.full(len(rows_of), -np.inf)
    np.minimum.at(left, inverse, pts[:, 0])
    np.maximum.at(right, inverse, pts[:, 0])
    width = right - left
    equator = rows_of[width >= width.max() - 1].mean()
    keep = pts[~(cut | (pts[:, 1] > equator + width.max() / 4))]
    if len(keep) < 10:
        return math.nan, math.nan, math.nan, False
    row, col, radius = _circle(keep)
    resid = np.abs(np.hypot(keep[:, 0] - col, keep[:, 1] - row) - radius)
    if (resid < 1.5).sum() >= 10:  # one refit without outliers (remnants, dust)
        row, col, radius = _circle(keep[resid < 1.5])
    whole = (not cut.any() and row - radius > 1 and row + radius < surface - 2
             and col - radius > 1 and col + radius < cols - 2)
    return row, col, radius, whole


def _bridge(deficit: np.ndarray, row: float, col: float, radius: float, surface: float,
            thr: float) -> bool:
    """A dark column joins the granule to the surface (False where the gap is too short)."""
    top, bottom = int(math.ceil(row + radius + 3)), int(surface) - 2
    if bottom - top < 2:
        return False
    c0, c1 = max(int(col - radius / 2), 0), int(col + radius / 2) + 1
    return bool((deficit[top:bottom + 1, c0:c1] > thr / 2).all(axis=0).any())


def baseline_track(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Per-frame circle of the baseline tracker and what it needs for the fits."""
    with open_recording(path) as rec:
        background = None
        for frame in rec.frames:
            background = frame.copy() if background is None else np.maximum(background, frame)
        background = cv2.GaussianBlur(background.astype(np.float32), (5, 5), 0) + 1e-3
        wall, surface = _scene(background)
        rows = []
        for k, frame in enumerate(rec.frames):
            ratio = cv2.GaussianBlur(frame.astype(np.float32), (3, 3), 0) / background
            top = ratio[:max(int(surface) - 2, 8)]
            deficit = 1.0 - ratio / np.median(top)
            above = deficit[:max(int(surface) - 2, 8)]
            sigma = 1.4826 * np.median(np.abs(above - np.median(above)))
            scaled = np.clip(above / max(float(above.max()), 1e-6) * 255, 0, 255).astype(np.uint8)
            otsu = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0]
            thr = max(otsu / 255 * float(above.max()), 6 * sigma)
            row, col, radius, whole = _find(deficit, surface, thr)
            bridge = (math.isfinite(row)
                      and _bridge(deficit, row, col, radius, surface, thr))
            rows.append((k, row, col, radius, whole, bridge))
        track = pd.DataFrame(rows, columns=["frame", "row_px", "col_px", "radius_px", "whole",
                                            "bridge"])
        track["t_s"] = rec.times_s
        mm = rec.mm_per_px
        diameter = rec.metadata.get("granule_diameter_mm")
    info = {"wall_row_px": wall, "surface_row_px": surface, "mm_per_px": mm,
            "diameter_mm": None if diameter is None else float(diameter.value)}
    return track, info


def _parabola(t: np.ndarray, row: np.ndarray, accel: float,
              from_end: bool) -> tuple[float, float, int]:
    """Least-squares row = a + b t + accel t^2 / 2, acceleration fixed: (a, b, points used).

    While a point is more than 1 px off, the window loses its last point (``from_end``: an
    approach that reached a frame past a bounce) or its first (a rebound's remnant frames),
    down to 3 points.
    """
    lo, hi = 0, len(t)
    while True:
        tt, rr = t[lo:hi], row[lo:hi]
        b, a = np.polyfit(tt, rr - 0.5 * accel * tt**2, 1)
        off = np.abs(rr - (a + b * tt + 0.5 * accel * tt**2)).max()
        if hi - lo <= 3 or off <= 1.0:
            return float(a), float(b), hi - lo
        hi, lo = (hi - 1, lo) if from_end else (hi, lo + 1)


def _reach(a: float, b: float, accel: float, level: float, near: float) -> float:
    """Time nearest ``near`` where a + b t + accel t^2 / 2 = level."""
    roots = np.roots([0.5 * accel, b, a - level])
    roots = roots[np.isreal(roots)].real
    return float(roots[np.argmin(np.abs(roots - near))]) if len(roots) else near


def baseline_fit(track: pd.DataFrame, info: dict[str, Any]) -> dict[str, Any]:
    """e_n, v, v_R and stuck of a baseline track (raises ValueError with the reason)."""
    t, row = track["t_s"].to_numpy(), track["row_px"].to_numpy()
    whole, bridge = track["whole"].to_numpy(), track["bridge"].to_numpy()
    surface = info["surface_row_px"]
    found = np.flatnonzero(np.isfinite(row))
    if len(found) == 0:
        raise ValueError("baseline: no granule found in any frame")
    radii = track["radius_px"].to_numpy()
    if not whole.any():
        raise ValueError("baseline: no frame shows the whole granule")
    radius = float(np.median(radii[whole & (radii >= 0.5 * radii[whole].max())]))
    whole = whole & (np.abs(radii - radius) <= max(0.5, 0.01 * radius))  # the granule, not text
    row = np.where(np.abs(radii - radius) <= 0.1 * radius, row, np.nan)
    found = np.flatnonzero(np.isfinite(row))
    lowest = row + radius
    seen = np.flatnonzero(whole)  # reversal between two whole frames: a bounce between frames
    turn = next((k for j, k in enumerate(seen) if j and row[k] < row[seen[j - 1]] - 0.3), None)
    impact = next((k for k in found if lowest[k] >= surface - 1), None)
    impact = turn if impact is None or (turn is not None and turn < impact) else impact
    if impact is None:
        raise ValueError("baseline: the granule never reaches the surface")
    mm = info["mm_per_px"] or (info["diameter_mm"] and info["diameter_mm"] / (2 * radius))
    if not mm:
        raise ValueError("baseline: no scale (neither mm_per_px nor a granule diameter)")
    m_px = mm * 1e-3
    accel = G_M_S2 / m_px
    free = whole & (lowest < surface - 2)
    approach = np.flatnonzero(free[:impact])
    if len(approach) < 3:
        raise ValueError(f"baseline: {len(approach)} whole free-fall frames before the surface")
    t0 = t[approach[-1]]
    a, b, n_approach = _parabola(t[approach] - t0, row[approach], accel, True)
    t_c = _reach(a, b, accel, surface - radius, t[impact] - t0)
    v = (b + accel * t_c) * m_px
    later = found[found >= impact]
    if not (lowest[later] < surface - 3).any():
        return {"e_n": 0.0, "v_impact_m_s": v, "v_rebound_m_s": 0.0, "stuck": True,
                "n_approach": n_approach, "n_rebound": 0}
    rupture = next((k for k in later if lowest[k] < surface - 8 and not bridge[k]), None)
    if rupture is None:
        raise ValueError("baseline: the granule rises but its bridge never ruptures in view")
    back = next((k for k in found if k > rupture and lowest[k] >= surface - 3), len(t))
    rebound = [k for k in range(rupture, back) if free[k]]  # until it falls back
    if len(rebound) < 3:
        raise ValueError(f"baseline: {len(rebound)} whole free frames after the rupture")
    t1 = t[rebound[0]]
    a, b, n_rebound = _parabola(t[rebound] - t1, row[rebound], accel, False)
    wet = bool(bridge[impact:rupture].any())
    t_r = (0.5 * (t[rupture - 1] + t[rupture]) - t1 if wet
           else _reach(a, b, accel, surface - radius, t[rupture - 1] - t1))
    v_r = -(b + accel * t_r) * m_px
    return {"e_n": v_r / v, "v_impact_m_s": v, "v_rebound_m_s": v_r, "stuck": False,
            "n_approach": n_approach, "n_rebound": n_rebound}


def baseline_drop(path: str | Path) -> dict[str, Any]:
    """The baseline on one recording: a drops.csv-like row (status ok or error and why)."""
    start = time.perf_counter()
    row: dict[str, Any] = {"path": str(path), "status": "ok", "error": ""}
    try:
        row |= baseline_fit(*baseline_track(path))
    except Exception as exc:  # the baseline may fail in any way: that is its score
        row |= {"status": "error", "error": str(exc) or type(exc).__name__}
    row["elapsed_s"] = time.perf_counter() - start
    return row


# ------------------------------------------------------------------------------------- sources
def _run(cmd: list[str]) -> float:
    """Run a command from the project root (output shown on failure); its wall time in s."""
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode not in (0, 1):  # 1: wetimpact process with error rows
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return time.perf_counter() - start


def render_indep(out: Path, n: int, seed: int = 1) -> Path:
    """The independent renderer's batch of ``n`` drops in ``out`` (kept if already there)."""
    if (out / "batch.truth.csv").exists():
        print(f"reusing the drops rendered in {out}", file=sys.stderr)
        return out
    _run([sys.executable, "tests/indep_render/make_batch.py", str(out), "--n", str(n),
          "--seed", str(seed), "--no-progress"])
    return out


def render_camera(out: Path, drops: int, only: Iterable[str] | None = None) -> Path:
    """The camera's scene-variation matrix (``drops`` per case) in ``out`` (kept if there)."""
    if (out / "matrix.csv").exists():
        print(f"reusing the matrix rendered in {out}", file=sys.stderr)
        return out
    cmd = [sys.executable, "-m", "simulate.camera.matrix", str(out), "--drops", str(drops)]
    _run(cmd + (["--only", *only] if only else []))
    return out


def run_pipeline(folder: Path, out: Path, jobs: int = 1) -> tuple[pd.DataFrame, float]:
    """``wetimpact process`` on a folder (``out`` emptied first): its drops.csv, wall time."""
    shutil.rmtree(out, ignore_errors=True)
    exe = Path(sys.executable).with_name("wetimpact")
    elapsed = _run([str(exe if exe.exists() else "wetimpact"), "process", str(folder), "--out",
                    str(out), "--no-figures", "--no-progress", "-j", str(jobs)])
    return pd.read_csv(out / "drops.csv", keep_default_na=False, na_values=[""]), elapsed


def run_baseline(paths: list[Path], jobs: int = 1) -> tuple[pd.DataFrame, float]:
    """The baseline on every recording (``jobs`` processes) and the wall time."""
    start = time.perf_counter()
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            rows = list(pool.map(baseline_drop, paths))
    else:
        rows = [baseline_drop(p) for p in paths]
    return pd.DataFrame(rows), time.perf_counter() - start


def recordings(folder: Path) -> list[Path]:
    """Every recording under ``folder`` that has a truth file."""
    found = []
    for truth in sorted(folder.rglob("*.truth.json")):
        stem = truth.name[:-len(".truth.json")]
        found += [p for p in truth.parent.glob(stem + ".*")
                  if p.suffix.lower() in (".avi", ".tif", ".tiff", ".mraw")]
    return found


def truth_of(path: str | Path) -> dict[str, Any]:
    """The truth summary beside a recording."""
    path = Path(path)
    return json.loads((path.parent / (path.stem + ".truth.json")).read_text(encoding="utf-8"))


# ------------------------------------------------------------------------------------- scoring
def _cases(renderer: str, truth: dict[str, Any], path: Path) -> list[str]:
    """The table rows a drop counts in (besides "all")."""
    if renderer == "camera":
        return [path.parent.name]
    notes = truth.get("notes", {})
    kind = "stuck" if truth["stuck"] else ("dry" if truth.get("dry") else "wet")
    cases = [f"start {notes.get('start_mode', '?')}", f"{truth.get('format', '?')}", kind]
    return cases + (["low contrast"] if notes.get("low_contrast") else [])


def score(renderer: str, tracker: str, results: pd.DataFrame) -> pd.DataFrame:
    """One row per recording: truth, measurement and errors (drops.csv-like ``results``)."""
    rows = []
    for rec in results.to_dict("records"):
        path = Path(rec["path"])
        truth = truth_of(path)
        ok = rec["status"] == "ok"
        e_n, v = (float(rec["e_n"]), float(rec["v_impact_m_s"])) if ok else (math.nan, math.nan)
        stuck = (str(rec["stuck"]).lower() in ("true", "1")) if ok else None
        reason = rec.get("error")
        reason = ("" if not isinstance(reason, str)  # without the temporary folder's path
                  else reason.replace(f"{path}: ", "").replace(str(path), path.name))
        warning = rec.get("warning")
        rows.append({
            "renderer": renderer, "tracker": tracker,
            "recording": f"{path.parent.name}/{path.name}" if renderer == "camera" else path.name,
            "cases": ";".join(_cases(renderer, truth, path)), "status": rec["status"],
            "e_n_true": truth["e_n"], "e_n": e_n, "e_n_abs_err": abs(e_n - truth["e_n"]),
            "v_true_m_s": truth["v_impact_m_s"], "v_impact_m_s": v,
            "v_abs_err_pct": abs(v / truth["v_impact_m_s"] - 1) * 100,
            "stuck_true": bool(truth["stuck"]), "stuck": stuck,
            "stuck_right": ok and stuck == bool(truth["stuck"]),
            "reason": reason or (warning if isinstance(warning, str) else ""),
        })
    return pd.DataFrame(rows)


def _stats(group: pd.DataFrame) -> dict[str, Any]:
    ok = group[group["status"] == "ok"]
    err = ok.loc[~ok["stuck_true"], "e_n_abs_err"].dropna()
    pick = (lambda f: float(f(err))) if len(err) else (lambda f: math.nan)
    return {"n": len(group), "n_ok": len(ok), "n_stuck_right": int(group["stuck_right"].sum()),
            "n_e_n": len(err), "e_n_median": pick(np.median),
            "e_n_p95": pick(lambda e: np.percentile(e, 95)), "e_n_max": pick(np.max),
            "v_median_pct": float(ok["v_abs_err_pct"].median()) if len(ok) else math.nan}


def summarize(scored: pd.DataFrame) -> pd.DataFrame:
    """Per renderer, case ("all" first) and tracker: counts and error percentiles."""
    rows = []
    for renderer, drops in scored.groupby("renderer", sort=False):
        names = ["all"] + sorted({c for cs in drops["cases"] for c in cs.split(";") if c})
        for case in names:
            inside = drops if case == "all" else drops[
                drops["cases"].str.split(";").apply(lambda cs, c=case: c in cs)]
            for tracker in TRACKERS:
                part = inside[inside["tracker"] == tracker]
                if len(part):
                    rows.append({"renderer": renderer, "case": case, "tracker": tracker,
                                 **_stats(part)})
    return pd.DataFrame(rows)


def acceptance(summary: pd.DataFrame, renderer: str, tracker: str = "wetimpact") -> str:
    """Issue 10's acceptance line of one renderer's "all" row, each criterion PASS/FAIL."""
    s = summary[(summary["renderer"] == renderer) & (summary["case"] == "all")
                & (summary["tracker"] == tracker)].iloc[0]
    checks = [(f"status ok {s.n_ok}/{s.n}", s.n_ok == s.n),
              (f"stuck/bounce right {s.n_stuck_right}/{s.n}", s.n_stuck_right == s.n)]
    for key, label in (("e_n_median", "|e_n err| median"), ("e_n_p95", "p95"),
                       ("e_n_max", "max"), ("v_median_pct", "|v err| median %")):
        value = s[key]
        checks.append((f"{label} {value:.5f} <= {ACCEPT[key]:g}",
                       bool(np.isfinite(value) and value <= ACCEPT[key])))
    verdict = "PASS" if all(ok for _, ok in checks) else "FAIL"
    return (f"{renderer} / {tracker}: **{verdict}** ("
            + ", ".join(f"{text} {'PASS' if ok else 'FAIL'}" for text, ok in checks) + ")")


def side_by_side(summary: pd.DataFrame) -> pd.DataFrame:
    """The printed table: one row per renderer and case, each cell "wetimpact / baseline"."""
    def cell(w: Any, b: Any, fmt: str) -> str:
        return " / ".join("-" if isinstance(x, float) and not math.isfinite(x) else fmt.format(x)
                          for x in (w, b))
    rows = []
    for (renderer, case), part in summary.groupby(["renderer", "case"], sort=False):
        w, b = (part[part["tracker"] == t].iloc[0] for t in TRACKERS)
        rows.append({
            "renderer": renderer, "case": case, "n": int(w.n),
            "ok": cell(w.n_ok, b.n_ok, "{:d}"),
            "stuck/bounce right": cell(w.n_stuck_right, b.n_stuck_right, "{:d}"),
            "e_n err median": cell(w.e_n_median, b.e_n_median, "{:.4f}"),
            "e_n err p95": cell(w.e_n_p95, b.e_n_p95, "{:.4f}"),
            "e_n err max": cell(w.e_n_max, b.e_n_max, "{:.4f}"),
            "v err median %": cell(w.v_median_pct, b.v_median_pct, "{:.3f}")})
    return pd.DataFrame(rows)


def off_list(scored: pd.DataFrame, tracker: str) -> list[str]:
    """Each failed or off (|e_n err| > 0.005, or stuck/bounce wrong) recording and why."""
    lines = []
    for r in scored[scored["tracker"] == tracker].itertuples():
        if r.status != "ok":
            why = f"status {r.status}: {r.reason or '(no reason given)'}"
        elif not r.stuck_right:
            why = (f"stuck {r.stuck}, truth {r.stuck_true} (e_n {r.e_n:.4f}, truth "
                   f"{r.e_n_true:.4f})" + (f"; warning: {r.reason}" if r.reason else ""))
        elif r.e_n_abs_err > OFF_E_N:
            why = (f"e_n {r.e_n:.4f}, truth {r.e_n_true:.4f} (error {r.e_n_abs_err:.4f})"
                   + (f"; warning: {r.reason}" if r.reason else ""))
        else:
            continue
        lines.append(f"- {r.renderer} `{r.recording}`: {why}")
    return lines or ["- none"]


# ---------------------------------------------------------------------------------------- main
def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "uptime not available"


def _code_state() -> str:
    """Which code the pipeline ran: the package folder, its commit and uncommitted changes."""
    where = subprocess.run([sys.executable, "-c", "import tracking, pathlib; "
                            "print(pathlib.Path(tracking.__file__).parent.parent)"],
                           cwd=ROOT, capture_output=True, text=True).stdout.strip()
    git = ["git", "-C", where or str(ROOT)]
    sha = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip()
    dirty = subprocess.run(git + ["status", "--porcelain", "--", "tracking", "restitution",
                                  "simulate", "tests/indep_render"],
                           capture_output=True, text=True).stdout.split("\n")
    changed = [line[3:] for line in dirty if line.strip()]
    state = ("no uncommitted changes in tracking/ restitution/ simulate/ tests/indep_render/"
             if not changed else "uncommitted changes in " + ", ".join(changed))
    return f"code in {where or '?'} at commit {sha or '?'}, {state}"


def benchmark(work: Path, quick: bool, jobs: int, indep_n: int,
              drops: int) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """Render both sources into ``work``, run both trackers, score: (scored, summary, info)."""
    info: dict[str, Any] = {"uptime_start": _uptime(), "times": {}, "code": _code_state()}
    sources = {"indep_render": render_indep(work / "indep", indep_n),
               "camera": render_camera(work / "camera", drops, QUICK_CASES if quick else None)}
    scored = []
    for renderer, folder in sources.items():
        results, t_pipe = run_pipeline(folder, work / f"results_{renderer}", jobs)
        base, t_base = run_baseline(recordings(folder), jobs)
        info["times"][renderer] = (len(results), t_pipe, t_base)
        scored += [score(renderer, "wetimpact", results), score(renderer, "baseline", base)]
        print(f"{renderer}: {len(results)} recordings, wetimpact {t_pipe:.1f} s, "
              f"baseline {t_base:.1f} s", file=sys.stderr, flush=True)
    info["uptime_end"] = _uptime()
    scored_all = pd.concat(scored, ignore_index=True)
    return scored_all, summarize(scored_all), info


def report(scored: pd.DataFrame, summary: pd.DataFrame, info: dict[str, Any],
           command: str) -> str:
    """The markdown page."""
    renderers = list(dict.fromkeys(summary["renderer"]))
    lines = ["# Robustness: wetimpact and a simple baseline on two independent renderers", "",
             f"`{command}` (issue 10's acceptance table; every number from this run).", "",
             "Sources: `indep_render` = tests/indep_render/make_batch.py (seed 1), `camera` = "
             "`python -m simulate.camera.matrix` (each nuisance case alone and in combinations, "
             "seed 0). Trackers: `wetimpact process --no-figures` against the baseline written in "
             "benchmarks/robustness.py (brightest-value background, Otsu threshold, largest "
             "contour, least-squares circle, wall and surface from the row profile, parabolas "
             "with g fixed; see its docstring). Each cell is **wetimpact / baseline**. "
             "Errors are absolute: |e_n - truth| over the ok drops whose truth rebounds (a "
             "stuck truth is judged by stuck/bounce only), |v_impact / truth - 1| in % over all "
             "ok drops; ok and stuck/bounce right count drops out of n.", "",
             "## Acceptance (issue 10: all ok, stuck/bounce exact, |e_n err| median <= 0.0005, "
             "p95 <= 0.002, max <= 0.005, |v err| median <= 0.1 %)", ""]
    for renderer in renderers:
        lines += [f"- {acceptance(summary, renderer)}",
                  f"- {acceptance(summary, renderer, 'baseline')}"]
    lines += ["", "## Per renderer and case", "", markdown_table(side_by_side(summary)), ""]
    for tracker in TRACKERS:
        lines += [f"## {tracker}: failed or off recordings (|e_n err| > {OFF_E_N}, or "
                  "stuck/bounce wrong)", "", *off_list(scored, tracker), ""]
    lines += ["## Reading the baseline's numbers", "",
              "Both renderers move the granule under gravity alone outside the impact (no air "
              "drag; g = 9.81 in indep_render, 9.80665 m/s^2 in the camera), the baseline's "
              "model (a parabola with g = 9.81 m/s^2 fixed); wetimpact's "
              "fit lets the acceleration vary within a Gaussian prior around g "
              "(restitution.drop.fit.FitSettings.gravity_sigma_m_s2: room for the drag of real "
              "granules), a freedom that on these renderers can only add scatter. The baseline "
              "gives no uncertainty and no warnings and checks nothing beyond the radius: a "
              "drop it gets wrong is reported ok unless a window is too short.", "",
              "## Run", ""]
    for renderer, (n, t_pipe, t_base) in info["times"].items():
        lines.append(f"- {renderer}: {n} recordings; wall time wetimpact {t_pipe:.1f} s "
                     f"(subprocess, -j {info['jobs']}), baseline {t_base:.1f} s")
    lines += [f"- pipeline: {info.get('code', '?')}",
              f"- machine load at the start: `{info['uptime_start']}`",
              f"- machine load at the end: `{info['uptime_end']}` (2 cores shared with other "
              "work: times are indicative only)", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"smoke run: 4 indep drops, 1 drop of cases {', '.join(QUICK_CASES)}")
    parser.add_argument("--out", type=Path, help="keep the rendered data and results here (a "
                        "later run with the same DIR reuses the rendered drops)")
    parser.add_argument("--jobs", "-j", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--indep-n", type=int, help="indep_render drops (default 47; quick 4)")
    parser.add_argument("--drops", type=int, help="drops per camera case (default 2; quick 1)")
    parser.add_argument("--results", type=Path, default=RESULTS,
                        help="where robustness.md/.csv go (default benchmarks/results)")
    args = parser.parse_args(argv)
    indep_n = args.indep_n or (4 if args.quick else 47)
    drops = args.drops or (1 if args.quick else 2)
    command = "python benchmarks/robustness.py" + " ".join(
        [""] + (["--quick"] if args.quick else []) + [f"--jobs {args.jobs}"]
        + ([f"--indep-n {args.indep_n}"] if args.indep_n else [])
        + ([f"--drops {args.drops}"] if args.drops else []))
    with tempfile.TemporaryDirectory(prefix="robustness_") as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        scored, summary, info = benchmark(work, args.quick, args.jobs, indep_n, drops)
    info["jobs"] = args.jobs
    table = side_by_side(summary)
    print(table.to_string(index=False))
    for renderer in dict.fromkeys(summary["renderer"]):
        for tracker in TRACKERS:
            print(acceptance(summary, renderer, tracker).replace("**", ""))
    args.results.mkdir(parents=True, exist_ok=True)
    (args.results / "robustness.md").write_text(report(scored, summary, info, command),
                                                encoding="utf-8")
    summary.to_csv(args.results / "robustness.csv", index=False)
    scored.to_csv(args.results / "robustness.drops.csv", index=False)
    print(f"wrote {args.results / 'robustness.md'}, robustness.csv, robustness.drops.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
