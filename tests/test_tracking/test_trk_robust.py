"""Robustness on recordings this project did not render (issue 10).

Every drop here comes from tests/indep_render, a second renderer that shares no code with the
synthetic camera (its own kinematics, photometry, noise and file writers), so that no claim rests
on one renderer's habits. Each case carries one nuisance that broke the pipeline before: a granule
entering through the top border or after many empty frames, low contrast, burned-in text and dust,
few frames of a fast granule, a sticking drop at 20000 fps, a granule sunk below the surface of a
thick film, an illumination gradient with flicker. The whole analysis runs as in ``wetimpact
process`` (reader, tracker, kinematics, fit).

Tolerances: the issue's acceptance for a single drop, |e_n error| <= 0.005 (its maximum over a
batch; the batch medians are in benchmarks/results/robustness.md), the impact speed within
0.5 % (a scale given in the sidecar: only the tracker and the fit are tested), stuck or bouncing
exactly right.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from indep_render import DropSpec, render_drop
from indep_render.make_batch import analysable
from indep_render.render import Renderer

from restitution.drop.fit import FitSettings, fit_flight, fit_impact
from restitution.drop.kinematics import to_physical
from restitution.errors import FitError, KinematicsError
from tracking.errors import TrackFailure
from tracking.io import Recording, open_recording
from tracking.track import track_recording

CASES = {
    "enters_through_the_top": dict(start_row_px=-20.0),
    "enters_after_empty_frames": dict(start_row_px=-260.0),
    "low_contrast": dict(granule_opacity=0.12, film_opacity=0.06, bridge_opacity=0.1, rows=162, cols=98),
    "text_and_dust": dict(text=True, specks=5, rows=182, cols=132),
    "fast_few_frames": dict(v_impact_m_s=4.5, mm_per_px=0.03, rows=301, cols=101, radius_px=20.0,
                            wall_row_px=280.5, start_row_px=-10.0, rupture_height_mm=2.5),
    "sticks_at_20000_fps": dict(fps=20000.0, layer_thickness_mm=0.3, e_n=0.0, v_impact_m_s=1.0),
    "sunk_in_a_thick_film": dict(layer_thickness_mm=1.0, e_n=0.0, v_impact_m_s=1.0, radius_px=14.0),
    "gradient_and_flicker": dict(gradient_row=0.15, gradient_col=-0.08, falloff=0.2, flicker=0.03),
    "dry_wall_mraw": dict(layer_thickness_mm=0.0, e_n=0.7, bit_depth=12),
}
FORMATS = {"dry_wall_mraw": "mraw", "low_contrast": "avi", "text_and_dust": "avi"}


def analyse(path: Path) -> tuple[dict, object]:
    """The analysis of ``wetimpact process`` for one recording: its truth and its fit."""
    truth = json.loads(path.with_name(path.stem + ".truth.json").read_text())
    with open_recording(path) as rec:
        track, meta = track_recording(rec)
        kin = to_physical(track, meta, mm_per_px=rec.mm_per_px,
                          granule_diameter_mm=rec.conditions.get("granule_diameter_mm"))
    return truth, fit_impact(kin)


def _render(spec: DropSpec, folder: Path, fmt: str) -> Path:
    """Render one drop; the test's claim is about drops that can be analysed, so the spec must be
    one (the renderer's own criterion: 3 whole frames of free flight on each side, 2 bridge
    frames, 3 ms of rest when stuck)."""
    ok, counts = analysable(Renderer(spec))
    assert ok, f"the test's drop cannot be analysed: {counts}"
    return render_drop(spec, folder, fmt).recording


@pytest.mark.parametrize("case", sorted(CASES))
def test_other_renderers_drops_are_measured(case, tmp_path):
    truth, fit = analyse(_render(DropSpec(seed=7, **CASES[case]), tmp_path, FORMATS.get(case, "tiff")))
    assert fit.success, fit.message
    assert fit.stuck == truth["stuck"]
    assert abs(fit.e_n - truth["e_n"]) <= 0.005
    assert abs(fit.v_m_s / truth["v_impact_m_s"] - 1.0) <= 0.005


@pytest.mark.parametrize("fps", [1000.0, 12000.0, 50000.0])
def test_frame_rules_hold_in_time_from_1000_to_50000_fps(fps, tmp_path):
    # A sticking drop is told from a rebound only once the granule has rested long enough for
    # the fit's rest window (2 ms): rules written in frames (20 frames at rest) gave up at
    # 12000 fps and above. At 1000 fps a 1 m/s granule moves 40 px a frame: a taller view.
    tall = dict(rows=261, wall_row_px=240.5) if fps < 4000 else {}
    spec = DropSpec(fps=fps, layer_thickness_mm=0.3, e_n=0.0, v_impact_m_s=1.0, seed=3,
                    exposure_s=min(50e-6, 0.5 / fps), **tall)
    truth, fit = analyse(_render(spec, tmp_path, "tiff"))
    assert fit.success and fit.stuck, fit.message


def _scene(n_frames: int = 40, rows: int = 160, cols: int = 96) -> np.ndarray:
    """Backlit empty frames with a dark wall band at the bottom and a little noise."""
    rng = np.random.default_rng(0)
    frames = np.full((n_frames, rows, cols), 200.0) + rng.normal(0.0, 2.0, (n_frames, rows, cols))
    frames[:, rows - 20:] = 30.0
    return frames


def _disc(frames: np.ndarray, k: int, row: float, col: float, radius: float) -> None:
    rr, cc = np.mgrid[: frames.shape[1], : frames.shape[2]]
    inside = np.clip(radius + 0.5 - np.hypot(rr - row, cc - col), 0.0, 1.0)
    frames[k] = frames[k] * (1.0 - 0.85 * inside)


def _kinematics(frames: np.ndarray, fps: float = 4000.0):
    rec = Recording.from_array(np.clip(frames, 0, 255).astype(np.uint8), fps=fps)
    track, meta = track_recording(rec)
    return to_physical(track, meta, mm_per_px=0.025)


def test_a_static_dark_object_is_never_the_granule():
    # A holder, a label or a dust blob in every frame: no granule, never an "ok" drop.
    frames = _scene()
    for k in range(len(frames)):
        _disc(frames, k, 60.0, 48.0, 12.0)
    with pytest.raises((TrackFailure, KinematicsError), match="no granule found|static object"):
        _kinematics(frames)


def test_an_empty_recording_has_no_granule():
    with pytest.raises(TrackFailure, match="no granule found"):
        _kinematics(_scene())


def test_a_granule_that_never_reaches_the_wall_is_an_error():
    frames = _scene()
    for k in range(len(frames)):
        _disc(frames, k, 15.0 + 1.5 * k, 48.0, 10.0)  # 1.5 px a frame: at frame 39 still 70 px above
    fit = fit_impact(_kinematics(frames))
    assert not fit.success and "never reaches" in fit.message


def test_three_free_flight_frames_suffice_and_two_are_refused_by_name():
    t = np.arange(4) / 4000.0
    x = -1e-3 + 2.0 * t + 0.5 * 9.81 * t**2
    err = np.full(4, 2e-6)
    fit = fit_flight(t[:3], x[:3], err[:3], t_ref_s=float(t[2]), settings=FitSettings())
    assert fit.params[1] + fit.params[2] * 0 == pytest.approx(2.0 + 9.81 * t[2], rel=1e-6)
    with pytest.raises(FitError, match="2 frames of free flight before the impact: fewer than the 3 needed"):
        fit_flight(t[:2], x[:2], err[:2], t_ref_s=0.0, settings=FitSettings(),
                   what="frames of free flight before the impact")


def test_short_windows_are_widened_by_the_student_t_factor():
    # The same noisy points: the velocity's sigma from 3 frames carries t_1(0.84) = 1.84 on the
    # noise scale judged from one degree of freedom; from 20 frames almost none.
    rng = np.random.default_rng(1)
    t = np.arange(20) / 4000.0
    x = 2.0 * t + 0.5 * 9.81 * t**2 + rng.normal(0.0, 1e-6, t.size)
    err = np.full(t.size, 1e-6)
    short = fit_flight(t[:3], x[:3], err[:3], t_ref_s=0.0, settings=FitSettings())
    sigma = max(math.sqrt(np.sum((x[:3] - short.position(t[:3])) ** 2) / 1), 1e-6)
    design = np.column_stack([np.ones(3), t[:3], 0.5 * t[:3] ** 2])
    prior = np.array([[0.0, 0.0, 1.0 / FitSettings().gravity_sigma_m_s2]])
    plain = np.linalg.inv(np.vstack([design / sigma, prior]).T @ np.vstack([design / sigma, prior]))
    assert short.cov[1, 1] > 2.0 * plain[1, 1]
