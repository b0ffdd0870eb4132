"""render_drop on real simulations: truth = simulator, sensor statistics, trackable to 0.1 px."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

pytest.importorskip("simulate.integrate")

from simulate.camera import CameraSettings, render_drop  # noqa: E402
from simulate.integrate import simulate_impact  # noqa: E402
from simulate.params import ImpactParams  # noqa: E402

NARROW = CameraSettings(cols=128, col_centre_px=63.7)


@pytest.fixture(scope="module")
def wet():
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    return params, render_drop(params, NARROW, seed=4)


def test_summary_is_the_simulation(wet) -> None:
    params, drop = wet
    result = simulate_impact(params)
    s = drop.summary
    assert s["e_n"] == pytest.approx(result.e_n, rel=1e-12)
    assert s["v_impact_m_s"] == pytest.approx(result.v_impact_m_s, rel=1e-12)
    assert s["t_rupture_s"] - s["t_surface_s"] == pytest.approx(result.t_rupture_s, rel=1e-12)
    assert s["t_wall_s"] - s["t_surface_s"] == pytest.approx(result.t_wall_contact_s, rel=1e-12)
    assert s["rupture_height_m"] == pytest.approx(2e-3, rel=1e-9)
    assert drop.sidecar["fps"] == 4000.0 and drop.sidecar["layer_thickness_mm"] == 0.2
    truth = drop.truth
    rupture_frame = math.ceil(s["t_rupture_s"] * s["fps"])
    assert truth.bridge.iloc[rupture_frame - 1] and not truth.bridge.iloc[rupture_frame:].any()
    # x at the recorded rupture time is minus the rupture height
    t = truth.t_s.to_numpy()
    x_at_rupture = np.interp(s["t_rupture_s"], t[rupture_frame - 2: rupture_frame + 2],
                             truth.x_m.to_numpy()[rupture_frame - 2: rupture_frame + 2])
    assert x_at_rupture == pytest.approx(-2e-3, abs=0.02e-3)  # 0.02 mm: linear interpolation


def test_same_seed_same_recording_other_seed_other_noise(wet) -> None:
    params, drop = wet
    again = render_drop(params, NARROW, seed=4)
    assert np.array_equal(again.frames, drop.frames)
    other = render_drop(params, NARROW, seed=5)
    assert not np.array_equal(other.frames[0], drop.frames[0])


def test_background_noise_is_shot_plus_read_noise(wet) -> None:
    _, drop = wet
    camera = drop.camera
    patch = drop.frames[:, 5:40, 104:124].astype(np.float64)  # never crossed by the granule
    diff = patch[1:] - patch[:-1]  # removes illumination, dust and flicker differences ~1 DN
    level = patch.mean() / camera.full_scale
    electrons = level * camera.full_well_e
    expected = (math.sqrt(electrons + camera.read_noise_e**2) / camera.full_well_e
                * camera.full_scale)
    expected = math.sqrt(expected**2 + 1 / 12)  # plus 8-bit rounding
    measured = diff.std() / math.sqrt(2)
    # 10 %: frame-to-frame flicker adds < 0.3 DN in quadrature; 30k samples give 0.4 % error
    assert measured == pytest.approx(expected, rel=0.10)


def test_lamp_flicker_has_the_set_amplitude_and_frequency() -> None:
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6, viscosity_pa_s=0.2)
    camera = NARROW.replace(flicker_amplitude=0.02, max_frames=120)
    drop = render_drop(params, camera, seed=2)
    assert drop.summary["stuck"] and len(drop.frames) == 120
    mean = drop.frames[:, 5:60, 5:120].mean(axis=(1, 2))
    t = drop.truth.t_s.to_numpy()
    phase = 2 * np.pi * 100 * t
    design = np.column_stack([np.ones_like(t), np.sin(phase), np.cos(phase)])
    coef, *_ = np.linalg.lstsq(design, mean, rcond=None)
    amplitude = math.hypot(coef[1], coef[2]) / coef[0]
    # 15 %: 3 flicker periods of noisy means (shot noise averages to 0.01 DN per frame)
    assert amplitude == pytest.approx(0.02, rel=0.15)


def test_twelve_bit_frames_use_the_twelve_bit_range() -> None:
    params = ImpactParams.paper_default().replace(layer_thickness_m=0.0)
    drop = render_drop(params, NARROW.replace(bit_depth=12, max_frames=30), seed=1)
    assert drop.frames.dtype == np.uint16
    assert 2000 < drop.frames.max() <= 4095 and drop.frames.min() < 1000


def simple_centroid_errors(drop) -> np.ndarray:
    """(row, col) errors of a simple grey-deficit centroid (a tracker's ROI, a median
    background, the filled outline opaque) against the truth over the approach frames, px
    (also measured by benchmarks/accuracy.py)."""
    frames, truth = drop.frames, drop.truth
    approach = truth.index[(truth.phase == "approach") & (truth.row_px > 40)]
    errors = []
    background = np.median(frames, axis=0).astype(np.float32)  # the granule moves on
    for i in approach:
        r0, c0 = max(int(truth.row_px[i]) - 50, 0), int(truth.col_px[i]) - 50  # a tracker's ROI
        window = (slice(r0, r0 + 101), slice(c0, c0 + 101))
        deficit = 1.0 - cv2.GaussianBlur(frames[i].astype(np.float32), (0, 0), 1.0)[window] / (
            cv2.GaussianBlur(background, (0, 0), 1.0)[window])
        rim = np.percentile(deficit, 99)
        mask = (deficit > 0.5 * rim).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        filled = np.zeros_like(mask)
        cv2.drawContours(filled, [max(contours, key=cv2.contourArea)], -1, 1, thickness=-1)
        # deficit across the edge, the inside (bright core included) counted as opaque
        edge = np.clip(deficit / rim, 0, 1) * cv2.dilate(filled, np.ones((9, 9)))
        weights = np.where(filled > 0, 1.0, edge)
        rows, cols = np.indices(weights.shape)
        errors.append((r0 + np.sum(rows * weights) / weights.sum() - truth.row_px[i],
                       c0 + np.sum(cols * weights) / weights.sum() - truth.col_px[i]))
    return np.array(errors)


def test_a_simple_edge_fit_finds_the_true_centre_within_a_tenth_of_a_pixel(wet) -> None:
    """The rendered edges are exact enough for 0.1 px tracking, noise and blur included."""
    _, drop = wet
    errors = np.abs(simple_centroid_errors(drop))
    assert len(errors) >= 10
    # 0.1 px: the accuracy the tracker is asked for; the camera must not be the limit
    print("max |error| row, col (px):", errors.max(axis=0))
    assert errors.max() < 0.1


def test_a_liquid_without_surface_tension_renders() -> None:
    # gamma = 0 is a valid model (no capillary force); the drawn neck then follows the
    # simulator alone (the pinch-off laws describe a capillary thread)
    params = ImpactParams.paper_default().replace(surface_tension_n_m=0.0)
    drop = render_drop(params, CameraSettings(), seed=0)
    assert drop.summary["e_n"] == pytest.approx(simulate_impact(params).e_n, abs=1e-12)
    necks = drop.truth["neck_px"].to_numpy()
    assert np.isfinite(necks).any() and np.nanmin(necks) > 0
