"""Approach / rebound fits against the known truth of synthetic track tables.

The tables carry 0.07 px Gaussian centre noise (the tracker's expected precision at 70 px
granule diameter) and an outlier frame of 2-4 px in the free flight. At 0.025 mm/px and
4000 fps that noise gives a speed error of ~1e-3 m/s per fit, so |e_n - e_true| of a few
1e-4 is expected: the issue's tolerances (median 0.005, 95th percentile 0.015) are the
end-to-end budget, which the fit alone must meet with a wide margin.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pandas as pd
import pytest
from rest_synthetic import make_drop

from restitution.drop.fit import FitSettings, fit_impact
from restitution.drop.kinematics import to_physical

CONDITIONS = {
    "dry": dict(layer_m=0.0, e_n=0.735),
    "thin": dict(layer_m=100e-6, e_n=0.55, rupture_height_m=1.4e-3),
    "thick": dict(layer_m=500e-6, e_n=0.2, rupture_height_m=2.5e-3, contact_duration_s=6e-3),
    "slow": dict(layer_m=200e-6, v=1.0, e_n=0.3, rupture_height_m=1.6e-3),
    "stuck": dict(layer_m=800e-6, stuck=True),
}


def _fits(condition: str, seeds: range):
    for seed in seeds:
        track, meta, truth = make_drop(seed=seed, **CONDITIONS[condition])
        yield fit_impact(to_physical(track, meta, mm_per_px=0.025)), truth


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_e_n_and_v_match_the_truth(condition: str) -> None:
    results = list(_fits(condition, range(8)))
    assert all(f.success for f, _ in results), [f.message for f, _ in results]
    assert [f.stuck for f, _ in results] == [t.stuck for _, t in results]
    err = np.abs([f.e_n - t.e_n for f, t in results])
    # a quarter of the end-to-end budget at the paper's 2.36 m/s (module docstring);
    # the fits control the speeds, so at a lower impact speed the same speed error is a
    # larger e_n error: the budget scales with 2.36 / v
    scale = 2.36 / CONDITIONS[condition].get("v", 2.36)
    assert np.median(err) <= 0.005 / 4 * scale
    assert np.max(err) <= 0.015 / 4 * scale
    v_rel = np.abs([(f.v_m_s - t.v_m_s) / t.v_m_s for f, t in results])
    assert np.max(v_rel) <= 0.005 / 2
    for f, t in results:
        # contact instant: an extrapolated position error of <= 0.1 px (2.5 um) at 1 m/s is
        # 2.5 us; allow twice that (2 % of a frame)
        assert f.t_contact_s == pytest.approx(t.t_contact_s, abs=5e-6)
        if not t.stuck and condition != "dry":
            # the tracker's rupture instant is the frame midpoint: error <= half a frame
            assert f.t_rupture_s == pytest.approx(t.t_rupture_s, abs=0.5 / 4000 + 1e-9)
            # height at the quantised rupture instant: <= v_R * half a frame off
            assert f.rupture_height_m == pytest.approx(t.rupture_height_m, abs=t.v_r_m_s * 0.5 / 4000 + 5e-6)


def test_stuck_drop_has_zero_e_n() -> None:
    f, truth = next(_fits("stuck", range(1)))
    assert (f.stuck, f.e_n, f.v_r_m_s, f.e_n_err) == (True, 0.0, 0.0, 0.0)
    assert f.v_m_s == pytest.approx(truth.v_m_s, rel=0.005)


def test_an_outlier_frame_does_not_pull_the_fit() -> None:
    clean = [f.e_n for f, _ in _fits("thin", range(6))]
    for seed in range(6):
        track, meta, _ = make_drop(seed=seed, outliers=3, **CONDITIONS["thin"])
        f = fit_impact(to_physical(track, meta, mm_per_px=0.025))
        assert f.e_n == pytest.approx(clean[seed], abs=1e-3)  # same drop, 3 outliers added
    # without rejection (threshold beyond the outliers) the same drops go wrong: the test can fail
    loose = FitSettings(clip_sigma=1e6)
    worst = max(abs(fit_impact(to_physical(*make_drop(seed=s, outliers=3, **CONDITIONS["thin"])[:2],
                                           mm_per_px=0.025), loose).e_n - clean[s]) for s in range(6))
    assert worst > 1e-3


def test_reported_uncertainty_is_honest() -> None:
    pulls, covered = [], []
    for condition in ("dry", "thin", "thick"):
        for f, t in _fits(condition, range(20, 40)):
            pulls.append((f.e_n - t.e_n) / f.e_n_err)
    pulls = np.asarray(pulls)
    rms = np.sqrt(np.mean(pulls**2))  # RMS, not std: a bias must be covered too
    # not smaller than the real error: the pull RMS must not exceed 1 (+ 20 % for 60
    # samples' sampling error) ...
    assert rms <= 1.2
    assert np.mean(np.abs(pulls) <= 2) >= 0.9
    # ... and not uselessly large either (a sigma 5x too big would hide real errors)
    assert rms >= 0.2


def test_failure_is_a_value_with_a_reason() -> None:
    track, meta, _ = make_drop(seed=0, layer_m=0.0, e_n=0.7)
    f = fit_impact(to_physical(track.iloc[:30], meta, mm_per_px=0.025))  # cut before the impact
    assert not f.success and f.status == "error"
    assert "never reaches" in f.message
    assert np.isnan(f.e_n)
    assert f.as_row()["error"] == f.message


@pytest.mark.parametrize("condition", ["thin", "thick"])
def test_rupture_is_found_from_the_kinematics_when_no_bridge_was_seen(condition: str) -> None:
    errors, lags = [], []
    for seed in range(6):
        track, meta, truth = make_drop(seed=seed, **CONDITIONS[condition])
        blind = dataclasses.replace(meta, rupture_t_s=np.nan, rupture_t_err_s=np.nan, rupture_frame=None)
        f = fit_impact(to_physical(track.assign(bridge=False), blind, mm_per_px=0.025))
        assert f.success and not f.stuck and f.rupture_source == "kinematics"
        errors.append(abs(f.e_n - truth.e_n))
        lags.append(abs(f.t_rupture_s - truth.t_rupture_s) * 4000)
    # the start of free flight is found within 1.5 frames, so v_R is evaluated at most
    # g * 1.5 / fps = 3.7 mm/s away from the rupture: e_n within 0.005 (the median)
    assert max(lags) <= 1.5
    assert max(errors) <= 0.005


def test_a_track_that_ends_while_moving_is_not_called_stuck() -> None:
    track, meta, truth = make_drop(seed=2, **CONDITIONS["thin"])
    cut = track[track["t_s"] < truth.t_contact_s + 2e-3]  # ends inside the bridge phase
    blind = dataclasses.replace(meta, rupture_t_s=np.nan, rupture_t_err_s=np.nan, rupture_frame=None)
    f = fit_impact(to_physical(cut, blind, mm_per_px=0.025))
    assert not f.success and "not at rest" in f.message


@pytest.mark.parametrize("rest_x_m", [400e-6, -2.0e-3])
def test_a_rupture_reported_for_a_resting_granule_means_stuck(rest_x_m: float) -> None:
    # in the film, or hanging above it at the apex where the bridge let go with v_R = 0
    track, meta, truth = make_drop(seed=5, stuck=True, layer_m=800e-6, rest_x_m=rest_x_m)
    late = float(track["t_s"].iloc[-20])
    false_rupture = dataclasses.replace(meta, rupture_t_s=late, rupture_t_err_s=1e-4, rupture_frame=len(track) - 20)
    f = fit_impact(to_physical(track, false_rupture, mm_per_px=0.025))
    assert f.success, f.message
    assert f.stuck and f.e_n == 0.0


def test_a_calibrated_scale_adds_its_error_to_the_speeds_not_to_e_n() -> None:
    # The same drop with the scale given (exact) and calibrated from the diameter (the radius
    # known to 0.02 px of 35 px: 0.057 % of scale): the speeds' errors grow by that share of
    # the speeds in quadrature; e_n and its error do not change (the scale cancels in v_R / v).
    track, meta, _ = make_drop(seed=3, **CONDITIONS["thin"])
    given = fit_impact(to_physical(track, meta, mm_per_px=0.025))
    calibrated = fit_impact(to_physical(track, meta, granule_diameter_mm=2 * meta.radius_free_px * 0.025))
    rel = meta.radius_free_err_px / meta.radius_free_px
    assert calibrated.e_n == pytest.approx(given.e_n, rel=1e-12)
    assert calibrated.e_n_err == pytest.approx(given.e_n_err, rel=1e-9)
    assert calibrated.v_err_m_s == pytest.approx(np.hypot(given.v_err_m_s, given.v_m_s * rel), rel=1e-6)
    assert calibrated.v_r_err_m_s == pytest.approx(np.hypot(given.v_r_err_m_s, given.v_r_m_s * rel), rel=1e-6)
    assert calibrated.v_err_m_s > given.v_err_m_s


def test_a_wrong_fps_is_named_by_the_gravity_check(tmp_path):
    # The bundled dry drop is filmed at 4000 fps: told 8000, both free flights fall at 4 g and
    # the warning names half the fps; told 400, the fit fails and its message says why.
    from click.testing import CliRunner

    from restitution.cli import main

    sample = "sample_videos/dry_v2.36/drop_000.avi"
    for fps, expect in ((8000, r"true fps is 0\.(49|50)\dx the one used"), (400, r"true fps is (9\.9\d|10(\.\d+)?)x the one used")):
        out = tmp_path / str(fps)
        CliRunner().invoke(main, ["process", sample, "--out", str(out), "--fps", str(fps), "--no-figures",
                                  "--no-progress"])
        row = pd.read_csv(out / "drops.csv").iloc[0]
        text = str(row["warning"]) if row["status"] == "ok" else str(row["error"])
        assert re.search(expect, text), text


def test_a_scale_in_other_units_is_refused_with_the_likely_fix(tmp_path):
    from click.testing import CliRunner

    from restitution.cli import main

    out = tmp_path / "res"
    CliRunner().invoke(main, ["process", "sample_videos/dry_v2.36/drop_000.avi", "--out", str(out),
                              "--mm-per-px", "5", "--no-figures", "--no-progress"])
    row = pd.read_csv(out / "drops.csv").iloc[0]
    assert row["status"] == "error" and "not physical" in row["error"] and "mm_per_px in millimetres" in row["error"]


@pytest.mark.parametrize("condition", ["thin", "thick", "slow"])
def test_frames_later_than_the_rebound_span_after_rupture_are_never_fitted(condition: str) -> None:
    """`wetimpact process` stops the tracker FitSettings.rebound_span_s after its third frame
    without the bridge: the fit of the track cut one frame after rupture + span (earlier than
    that stop) is the fit of the whole track."""
    settings = FitSettings()
    assert settings.rebound_span_s == pytest.approx(
        settings.rebound_skip_s + settings.rebound_window_s * max(settings.window_factors))
    for seed in range(4):
        track, meta, _ = make_drop(seed=seed, **CONDITIONS[condition])
        whole = fit_impact(to_physical(track, meta, mm_per_px=0.025), settings)
        frame_s = float(np.median(np.diff(track["t_s"])))
        cut = track[track["t_s"] <= meta.rupture_t_s + settings.rebound_span_s + frame_s]
        assert len(cut) < len(track)
        short = fit_impact(to_physical(cut.reset_index(drop=True), meta, mm_per_px=0.025), settings)
        assert (short.e_n, short.e_n_err, short.v_r_m_s) == (whole.e_n, whole.e_n_err, whole.v_r_m_s)
