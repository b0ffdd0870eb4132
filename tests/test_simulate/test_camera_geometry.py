"""The camera's pixels against its geometry: sub-pixel centre, edge radius, neck area, blur.

Noise, flicker, dust, the specular core and the mirror image are switched off where a test
measures geometry, so every tolerance below is a statement about the anti-aliasing and blur
model alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from simulate.camera.compose import DropSpec, render_motion
from simulate.camera.render import Instants, SceneGeometry, SceneRenderer, interval_coverage
from simulate.camera.settings import CameraSettings

from camera_motions import KinkedMotion

CLEAN = CameraSettings(noise=False, dust_specks=0, specular_core=0.0, mirror_strength=0.0,
                       limb_glow=0.0, asphericity=0.0, pixel_gain_sd=0.0, gradient=0.0,
                       vignetting=0.0, wall_texture=0.0)


def _instants(row: float, col: float, n: int = 1, **liquid: float) -> Instants:
    nan = np.full(n, np.nan)
    zero = np.zeros(n)
    fields = dict(row_px=np.full(n, row), col_px=np.full(n, col), neck_radius_px=nan,
                  neck_height_px=nan, upper_remnant_px=zero, lower_remnant_px=zero,
                  satellite_row_px=nan, satellite_col_px=nan)
    fields.update({key: np.full(n, value) for key, value in liquid.items()})
    return Instants(**fields)


def _darkness(renderer: SceneRenderer, instants: Instants) -> np.ndarray:
    """How much light the objects take away, relative to the empty scene (noise-free)."""
    return (renderer.static_blurred - renderer.transmission(instants)).astype(np.float64)


@pytest.mark.parametrize("row, col", [(150.0, 100.0), (150.25, 100.5), (151.73, 99.11)])
def test_dark_centroid_is_the_true_centre(row: float, col: float) -> None:
    geometry = SceneGeometry(radius_px=35.0, surface_row_px=460.0, wall_row_px=471.5)
    renderer = SceneRenderer(CLEAN, geometry, rig_seed=0)
    dark = _darkness(renderer, _instants(row, col))
    rows, cols = np.indices(dark.shape)
    # 0.005 px: the disc edge is a signed-distance ramp, symmetric about the true circle,
    # so its darkness centroid is unbiased up to the discretisation of the curved edge.
    assert np.sum(rows * dark) / dark.sum() == pytest.approx(row, abs=0.005)
    assert np.sum(cols * dark) / dark.sum() == pytest.approx(col, abs=0.005)


@pytest.mark.parametrize("asphericity, phases", [(0.02, (1.0, 2.0)), (0.05, (0.3, 2.5))])
def test_a_lobed_granule_keeps_its_centroid_on_the_truth(asphericity: float,
                                                         phases: tuple[float, float]) -> None:
    camera = CLEAN.replace(asphericity=asphericity)
    geometry = SceneGeometry(radius_px=35.0, surface_row_px=460.0, wall_row_px=471.5,
                             shape_phase_rad=phases)
    renderer = SceneRenderer(camera, geometry, rig_seed=0)
    dark = _darkness(renderer, _instants(150.25, 100.4))
    rows, cols = np.indices(dark.shape)
    # 0.008 px: third-order shape terms (< 0.005 px at a = 0.05) plus the 0.003 px edge
    # discretisation; without the centroid correction the error would be 0.044 px at a = 0.05
    assert np.sum(rows * dark) / dark.sum() == pytest.approx(150.25, abs=0.008)
    assert np.sum(cols * dark) / dark.sum() == pytest.approx(100.4, abs=0.008)
    # and the shape really is lobed: the silhouette is wider one way than the other
    widths = [(dark[150] > 0.5 * dark.max()).sum(), (dark[:, 100] > 0.5 * dark.max()).sum()]
    assert abs(widths[0] - widths[1]) >= 1


@pytest.mark.parametrize("radius", [20.0, 35.3])
def test_half_level_edge_lies_on_the_circle(radius: float) -> None:
    geometry = SceneGeometry(radius_px=radius, surface_row_px=460.0, wall_row_px=471.5)
    renderer = SceneRenderer(CLEAN, geometry, rig_seed=0)
    row, col = 200.0, 120.4
    frame = renderer.transmission(_instants(row, col))
    inside = CLEAN.granule_transmission  # flat silhouette: no limb glow, no core
    half = 0.5 * (1.0 + inside)
    line = frame[int(row)].astype(np.float64)
    cols = np.arange(line.size)
    right = np.flatnonzero((line[:-1] < half) & (line[1:] >= half))[-1]
    left = np.flatnonzero((line[:-1] >= half) & (line[1:] < half))[0]

    def crossing(i: int) -> float:
        return cols[i] + (half - line[i]) / (line[i + 1] - line[i])

    # 0.05 px: a Gaussian blur (sigma 0.9 px) pulls the half level of a curved edge
    # inward by about sigma^2 / (2 R) = 0.02 px (R = 20), plus linear interpolation error.
    assert crossing(right) - col == pytest.approx(radius, abs=0.05)
    assert col - crossing(left) == pytest.approx(radius, abs=0.05)


def test_interval_coverage_is_exact_for_subpixel_threads() -> None:
    centres = np.arange(10.0)
    coverage = interval_coverage(centres, np.array(4.8), np.array(5.1))
    assert coverage.sum() == pytest.approx(0.3, abs=1e-12)
    assert coverage[5] == pytest.approx(0.3, abs=1e-12)
    coverage = interval_coverage(centres, np.array(4.3), np.array(5.9))
    np.testing.assert_allclose(coverage[3:7], [0.0, 0.2, 1.0, 0.4], atol=1e-12)


@pytest.mark.parametrize("neck", [0.3, 1.7, 6.0])
def test_bridge_neck_keeps_its_area(neck: float) -> None:
    """A row through the neck takes away 2 r (1 - t_liquid) of light, even for r < 1 px."""
    camera = CLEAN.replace(liquid_lens_core=0.0, blur_sigma_px=0.0)
    geometry = SceneGeometry(radius_px=35.0, surface_row_px=460.0, wall_row_px=471.5)
    renderer = SceneRenderer(camera, geometry, rig_seed=0)
    granule_row = geometry.surface_row_px - 35.0 - 60.0  # bottom 60 px above the film
    attach = renderer.attach_height_px(granule_row, neck)
    neck_height = float(round(0.4 * attach))  # a whole number: the neck on a row centre
    dark = _darkness(renderer, _instants(granule_row, 128.0, neck_radius_px=neck,
                                         neck_height_px=neck_height))
    removed = dark[int(geometry.surface_row_px - neck_height)].sum()
    # 1e-6: the column coverage per row is the exact interval overlap
    assert removed == pytest.approx(2 * neck * (1 - camera.liquid_transmission), rel=1e-6)


def test_motion_blur_is_centred_on_mid_exposure() -> None:
    """A granule moving 5 px during the exposure has its darkness centroid at the truth."""
    camera = CLEAN.replace(blur_step_px=0.25)
    motion = KinkedMotion(h=200e-6)
    drop = render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6,
                                          v_impact_m_s=motion.v), camera, seed=3)
    renderer = SceneRenderer(camera, SceneGeometry(radius_px=35.0,
                                                   surface_row_px=drop.summary["surface_row_px"],
                                                   wall_row_px=camera.wall_row_px), rig_seed=0)
    empty = renderer.expose(renderer.static_blurred, 0.0, 0.0, np.random.default_rng(0))
    for frame in (3, 8):
        dark = empty.astype(np.float64) - drop.frames[frame]
        rows, _ = np.indices(dark.shape)
        truth = drop.truth.iloc[frame]
        # 0.02 px: 8-bit rounding of a noise-free image; the blur itself is symmetric
        # about mid-exposure (gravity changes the speed by 1e-5 within one exposure).
        assert np.sum(rows * dark) / dark.sum() == pytest.approx(truth.row_px, abs=0.02)


def test_a_tilted_camera_tilts_the_wall_and_rotates_the_truth() -> None:
    tilt = 0.02
    camera = CLEAN.replace(tilt_rad=tilt, max_frames=20)
    motion = KinkedMotion(h=0.0)
    drop = render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=0.0,
                                          v_impact_m_s=motion.v), camera, seed=1)
    frame = drop.frames[0].astype(np.float64)
    # wall edge per column: half level between background and wall, linear interpolation
    level = 0.5 * (frame[400, 10] + frame[-3, 10])
    edge = []
    for col in range(20, camera.cols - 20):
        line = frame[:, col]
        i = np.flatnonzero((line[:-1] >= level) & (line[1:] < level))[-1]
        edge.append(i + (line[i] - level) / (line[i] - line[i + 1]))
    cols = np.arange(20, camera.cols - 20)
    slope, intercept = np.polyfit(cols, edge, 1)
    centre = (camera.cols - 1) / 2
    # 2e-4 (slope) and 0.05 px (row): half-level edge of an 8-bit, noise-free image
    assert slope == pytest.approx(np.tan(tilt), abs=2e-4)
    assert slope * centre + intercept == pytest.approx(drop.summary["wall_row_px"], abs=0.05)
    renderer = SceneRenderer(camera, SceneGeometry(35.0, camera.wall_row_px, camera.wall_row_px),
                             rig_seed=0)
    empty = renderer.expose(renderer.transmission(_instants(-500.0, -500.0)), 0.0, 0.0,
                            np.random.default_rng(0)).astype(np.float64)
    dark = empty - frame
    dark[int(drop.summary["wall_row_px"]) - 30:] = 0  # the granule only
    rows, cols = np.indices(dark.shape)
    truth = drop.truth.iloc[0]
    # 0.03 px: bilinear resampling of the rotation plus 8-bit rounding
    assert np.sum(rows * dark) / dark.sum() == pytest.approx(truth.row_px, abs=0.03)
    assert np.sum(cols * dark) / dark.sum() == pytest.approx(truth.col_px, abs=0.03)
    assert truth.col_px != pytest.approx(camera.col_centre_px, abs=1.0)  # rotated, not raw


def test_exposure_mean_centre_is_what_a_bounce_frame_shows() -> None:
    """A frame whose exposure spans the wall contact is centred on the exposure mean."""
    camera = CLEAN.replace(exposure_s=200e-6, max_frames=30)
    motion = KinkedMotion(h=0.0, e=0.7)
    drop = render_motion(motion, DropSpec(radius_m=0.875e-3, layer_thickness_m=0.0,
                                          v_impact_m_s=motion.v), camera, seed=2)
    truth = drop.truth
    i = int(np.argmin(np.abs(truth.t_s - drop.summary["t_wall_s"])))
    frame = truth.iloc[i]
    assert frame.row_px - frame.row_mean_px > 1.0  # the bounce pulls the mean upward
    assert frame.blur_px > 10.0
    renderer = SceneRenderer(camera, SceneGeometry(35.0, camera.wall_row_px, camera.wall_row_px),
                             rig_seed=0)
    empty = renderer.expose(renderer.static_blurred, 0.0, 0.0, np.random.default_rng(0))
    dark = empty.astype(np.float64) - drop.frames[i]
    dark[int(camera.wall_row_px) - 1:] = 0  # the granule, not its touch on the wall edge
    rows, _ = np.indices(dark.shape)
    # 0.05 px: 8-bit rounding of a 20 px smear; the mid-exposure truth is > 1 px away
    assert np.sum(rows * dark) / dark.sum() == pytest.approx(frame.row_mean_px, abs=0.05)


@pytest.mark.parametrize("camera", [
    CameraSettings(pinch_off=True, tilt_rad=0.0),
    CameraSettings(pinch_off=True, liquid_cap=0.3, surface_texture=0.3, spin_hz=400.0),
], ids=["default", "cap_texture_spin"])
def test_moving_boxes_equal_the_whole_frame_composition(camera: CameraSettings) -> None:
    """Pasting boxes on the cached static scene changes nothing against drawing everything
    (the granule's box also holds a liquid cap hanging under it)."""
    from simulate.camera import compose as cc
    from simulate.camera.timeline import DropTimeline

    motion = KinkedMotion()
    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=motion.v)
    renderer = SceneRenderer(camera, SceneGeometry(35.0, camera.wall_row_px - 8.0,
                                                   camera.wall_row_px, (0.4, 1.1), 3), rig_seed=2)
    composer = cc._Composer(DropTimeline(motion, motion.v, 9.80665), spec, camera, renderer)
    rows, cols = renderer._rows, renderer._cols
    flat = renderer._film_factor(rows, np.zeros_like(cols))
    static = renderer.static.astype(np.float64)
    # approach, in the film, bridge, just after rupture (remnants, satellite), flight
    for t in (-1e-3, 0.5 * motion.t_wall_contact_s, 0.5 * (motion.t_emerge_s + motion.t_rupture_s),
              motion.t_rupture_s + 0.2e-3, motion.t_rupture_s + 2e-3):
        instants = composer.instants(t + cc._exposure_offsets(composer, t, camera))
        whole = sum(renderer._instant(instants, k, rows, cols, static, flat)
                    for k in range(len(instants.row_px))) / len(instants.row_px)
        # 1e-5 of the backlight (float32 maps); measured: identical, the margins hold the blur
        np.testing.assert_allclose(renderer.transmission(instants), renderer._blur(whole),
                                   atol=1e-5, rtol=0)
