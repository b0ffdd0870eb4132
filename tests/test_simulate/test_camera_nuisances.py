"""The scene-variation fields of the camera, each checked in the pixels it draws.

Entry through the top border, 16-bit read-out, burned-in text and scale bar, ruler, wall
plate with a holder, surface texture and spin, liquid cap, faint granules and the frame-rate
range of the exposure rules. Closed-form motions (camera_motions.py) keep every expected value
exact; noise is switched off where a test measures geometry.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from simulate.camera import compose as cc
from simulate.camera.compose import DropSpec, render_motion
from simulate.camera.render import Instants, SceneGeometry, SceneRenderer
from simulate.camera.settings import CameraSettings
from simulate.camera.timeline import DropTimeline

from camera_motions import KinkedMotion

SMALL = CameraSettings(rows=300, cols=120, col_centre_px=59.6, max_frames=40, approach_frames=8)
QUIET = SMALL.replace(noise=False, dust_specks=0, pixel_gain_sd=0.0)
RADIUS_PX = 35.0
MOTION = KinkedMotion()
SPEC = DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=MOTION.v)


def _empty_frame(camera: CameraSettings) -> np.ndarray:
    """The scene without the granule, noise-free, as read out (float)."""
    geometry = SceneGeometry(RADIUS_PX, camera.wall_row_px - 8.0, camera.wall_row_px)
    renderer = SceneRenderer(camera, geometry, rig_seed=0)
    return renderer.expose(renderer.static_blurred, 0.0, 0.0,
                           np.random.default_rng(0)).astype(np.float64)


def _instants(row: float, col: float, **extra: float) -> Instants:
    nan, zero = np.full(1, np.nan), np.zeros(1)
    fields = dict(row_px=np.full(1, row), col_px=np.full(1, col), neck_radius_px=nan,
                  neck_height_px=nan, upper_remnant_px=zero, lower_remnant_px=zero,
                  satellite_row_px=nan, satellite_col_px=nan)
    fields.update({key: np.full(1, value) for key, value in extra.items()})
    return Instants(**fields)


# ---------------------------------------------------------------------------- entry
def test_start_on_the_top_border_shows_part_of_the_granule_in_frame_0() -> None:
    drop = render_motion(MOTION, SPEC, QUIET.replace(start_row_px=0.0), seed=3)
    travel = MOTION.v / QUIET.fps / QUIET.m_per_px  # px per frame near the film
    first = drop.truth.iloc[0]
    assert -travel <= first.row_px <= 0.0  # the camera's phase moves frame 0 earlier
    dark = _empty_frame(QUIET) - drop.frames[0]
    covered = (dark > 20).sum()
    # the visible cap of a disc whose centre is at most one frame's fall above row 0
    assert 0 < covered < 0.5 * math.pi * RADIUS_PX**2
    # and it reaches the film as the free fall says: truth and event times agree
    contact = drop.summary["t_surface_s"] * QUIET.fps
    assert drop.truth.phase.iloc[int(math.floor(contact))] == "approach"
    assert drop.truth.phase.iloc[int(math.ceil(contact))] != "approach"


def test_late_entry_leaves_the_first_frames_empty() -> None:
    travel = MOTION.v / SMALL.fps / SMALL.m_per_px
    camera = QUIET.replace(start_row_px=-RADIUS_PX - 20 * travel, max_frames=60)
    drop = render_motion(MOTION, SPEC, camera, seed=3)
    empty = _empty_frame(camera)
    first_seen = next(i for i, frame in enumerate(drop.frames)
                      if np.abs(empty - frame).max() > 20)
    # the centre starts 20 frames' fall above the border, frame 0 up to a frame earlier and
    # the granule shows from its first pixel rows: 20-22 frames empty
    assert 19 <= first_seen <= 23
    assert drop.truth.row_px.iloc[first_seen - 1] + RADIUS_PX < 1.0
    assert drop.truth.row_px.iloc[first_seen] + RADIUS_PX > -1.0


@pytest.mark.parametrize("start, message", [(400.0, "below the granule centre"),
                                            (-1e6, "above the highest row")])
def test_unreachable_start_rows_are_refused(start: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        render_motion(MOTION, SPEC, QUIET.replace(start_row_px=start), seed=0)


# ---------------------------------------------------------------------------- sensor
def test_16bit_frames_use_the_whole_range() -> None:
    drop = render_motion(MOTION, SPEC, SMALL.replace(bit_depth=16, max_frames=10), seed=1)
    assert drop.frames.dtype == np.uint16 and drop.camera.full_scale == 65535
    background = float(np.median(drop.frames[0, :40]))
    assert background > 4095 * 8  # not 12-bit values in a 16-bit container
    # the same scene read out at 8 bits: the same fraction of full scale (1 %: rounding, noise)
    eight = render_motion(MOTION, SPEC, SMALL.replace(max_frames=10), seed=1)
    assert background / 65535 == pytest.approx(np.median(eight.frames[0, :40]) / 255, rel=0.01)


def test_burned_in_text_and_scale_bar_are_static_and_in_their_corners() -> None:
    camera = SMALL.replace(overlay_text="4000 fps #12", scale_bar_mm=1.0,
                           scale_bar_corner="bottom_right", max_frames=12)
    drop = render_motion(MOTION, SPEC, camera, seed=2)
    frames = drop.frames
    mask = SceneRenderer(camera, SceneGeometry(RADIUS_PX, 250.0, camera.wall_row_px),
                         0).burn_in.mask
    assert np.all(frames[:, mask] == frames[0, mask])  # identical in every noisy frame
    assert frames[0, mask].max() == 255 and frames[0, mask].min() == 0  # white on black
    rows, cols = np.nonzero(mask)
    top_left = (rows < 40) & (cols < 100)
    bottom_right = (rows > camera.rows - 40) & (cols > camera.cols - 60)
    assert top_left.any() and bottom_right.any() and np.all(top_left | bottom_right)
    bar = frames[0, rows[bottom_right].max() - 6: rows[bottom_right].max() + 1,
                 cols[bottom_right].min(): cols[bottom_right].max() + 1]
    # the bar: a white run of 1 mm / 0.025 mm per px = 40 px
    assert (bar == 255).sum(axis=1).max() == 40
    with pytest.raises(ValueError, match="does not fit"):
        render_motion(MOTION, SPEC, SMALL.replace(overlay_text="x" * 60), seed=0)


# ---------------------------------------------------------------------------- fixtures
RULER = QUIET.replace(ruler_col_px=100.0, ruler_width_px=16.0, blur_sigma_px=0.5,
                      gradient=0.0, vignetting=0.0)


def ruler_ticks(camera: CameraSettings = RULER) -> tuple[list[float], list[float]]:
    """The ruler's ticks found (darkness centroids down column 94, above the film) and where
    they belong (wall row - k x pitch), px (also measured by benchmarks/accuracy.py)."""
    line = _empty_frame(camera)[: int(camera.wall_row_px) - 12, 94]  # in the shortest ticks
    dark = np.clip(np.median(line) - line, 0.0, None)
    dark[dark < 0.1 * dark.max()] = 0.0
    runs = np.split(np.arange(line.size), np.flatnonzero(np.diff(dark > 0)) + 1)
    ticks = [float(np.sum(run * dark[run]) / dark[run].sum()) for run in runs if dark[run].any()]
    pitch = camera.ruler_tick_mm / camera.mm_per_px
    expected = [camera.wall_row_px - k * pitch for k in range(int(camera.wall_row_px // pitch), 0, -1)]
    return ticks, expected


def test_ruler_ticks_are_every_millimetre_up_from_the_wall() -> None:
    camera = RULER
    frame = _empty_frame(camera)
    assert frame[100, 100] == pytest.approx(camera.ruler_transmission * frame[100, 20], rel=0.02)
    ticks, expected = ruler_ticks(camera)
    # 0.05 px: the darkness centroid of a 1 px line blurred symmetrically
    np.testing.assert_allclose(ticks, expected, atol=0.05)


def test_holder_is_dark_below_a_thin_wall_plate() -> None:
    camera = QUIET.replace(wall_band_px=40.0, wall_thickness_px=10.0, holder_width_px=30.0,
                           gradient=0.0, vignetting=0.0)
    frame = _empty_frame(camera)
    below = int(camera.wall_row_px + 20)  # under the plate
    background = frame[100, 10]
    assert frame[below, 10] == pytest.approx(background, rel=0.01)  # backlight beside it
    assert frame[below, int(camera.col_centre_px)] == pytest.approx(
        camera.holder_transmission * background, abs=2.0)
    assert frame[int(camera.wall_row_px) + 5, 10] < 0.3 * background  # the plate itself
    edges = np.flatnonzero(np.abs(np.diff(frame[below])) > 0.25 * background)
    assert edges.min() == pytest.approx(camera.col_centre_px - 15, abs=1.5)
    assert edges.max() == pytest.approx(camera.col_centre_px + 15, abs=1.5)


def test_wall_band_of_3_px_renders_a_drop() -> None:
    drop = render_motion(MOTION, SPEC, SMALL.replace(wall_band_px=3.0), seed=1)
    assert drop.summary["wall_row_px"] == pytest.approx(SMALL.rows - 3.5)
    bottom = drop.truth.row_px + RADIUS_PX
    travel = MOTION.v / SMALL.fps / SMALL.m_per_px
    assert bottom.max() == pytest.approx(drop.summary["wall_row_px"], abs=travel)  # it bounces there
    assert drop.frames[:, -2:].mean() < 0.5 * drop.frames[:, 100].mean()  # the wall stays dark


# ---------------------------------------------------------------------------- granule
def _granule(camera: CameraSettings, row: float, col: float, **extra: float) -> np.ndarray:
    geometry = SceneGeometry(RADIUS_PX, 280.0, 290.0, shape_phase_rad=(0.4, 1.3), granule_seed=7)
    return SceneRenderer(camera, geometry, rig_seed=0).transmission(_instants(row, col, **extra))


def test_texture_and_lobes_turn_with_the_spin() -> None:
    camera = QUIET.replace(surface_texture=0.3, asphericity=0.02, specular_core=0.0,
                           limb_glow=0.0, cols=160, col_centre_px=80.0)
    angle = 0.6
    still = _granule(camera, 120.0, 80.0, angle_rad=0.0)
    turned = _granule(camera, 120.0, 80.0, angle_rad=angle)
    # turning the first image by the angle (clockwise in the image) gives the second
    matrix = cv2.getRotationMatrix2D((80.0, 120.0), -math.degrees(angle), 1.0)
    rotated = cv2.warpAffine(still, matrix, (still.shape[1], still.shape[0]),
                             flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    rows, cols = np.indices(still.shape)
    inside = np.hypot(rows - 120.0, cols - 80.0) < 0.85 * RADIUS_PX

    def correlation(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a[inside], b[inside])[0, 1])

    assert correlation(rotated, turned) > 0.95
    assert correlation(still, turned) < 0.6  # the texture did change
    edge_band = np.abs(np.hypot(rows - 120.0, cols - 80.0) - RADIUS_PX) < 2.0
    assert np.abs(rotated - turned)[edge_band].mean() < 0.3 * np.abs(still - turned)[edge_band].mean()


def test_liquid_cap_hangs_below_the_granule() -> None:
    camera = QUIET.replace(specular_core=0.0, mirror_strength=0.0)
    row, col, cap = 100.0, 60.0, 6.0
    plain = _granule(camera, row, col)
    capped = _granule(camera, row, col, cap_px=cap)
    column = capped[:250, 60]  # above the film and the wall
    lowest_dark = np.flatnonzero(column < 0.5 * (column[20] + camera.liquid_transmission
                                                 * column[20]))
    assert lowest_dark.max() == pytest.approx(row + RADIUS_PX + cap, abs=1.0)
    # above the wetted circle the silhouette is the granule's own
    np.testing.assert_array_equal(capped[: int(row) + 20], plain[: int(row) + 20])


def test_the_cap_grows_after_rupture_and_the_spin_stops_at_rest() -> None:
    camera = SMALL.replace(liquid_cap=0.3, spin_hz=100.0)
    renderer = SceneRenderer(camera, SceneGeometry(RADIUS_PX, 250.0, 258.0), rig_seed=0)
    composer = cc._Composer(DropTimeline(MOTION, MOTION.v, 9.80665), SPEC, camera, renderer)
    t = np.array([MOTION.t_rupture_s - 1e-4, MOTION.t_rupture_s + 1e-4, MOTION.t_rupture_s + 5e-3])
    instants = composer.instants(t)
    assert instants.cap_px[0] == 0.0 and 0 < instants.cap_px[1] < instants.cap_px[2]
    assert instants.cap_px[2] == pytest.approx(0.3 * RADIUS_PX, rel=1e-4)  # 12 retraction times
    np.testing.assert_allclose(instants.angle_rad, 2 * math.pi * 100.0 * t)
    stuck = KinkedMotion(ruptures=False)
    composer = cc._Composer(DropTimeline(stuck, stuck.v, 9.80665), SPEC, camera, renderer)
    angles = composer.spin_angle_rad(np.array([stuck.t_end_s, stuck.t_end_s + 1e-3]))
    assert angles[0] == angles[1]


def test_a_faint_granule_stays_a_faint_dark_disc() -> None:
    camera = QUIET.replace(gradient=0.0, vignetting=0.0, asphericity=0.0).with_granule_contrast(0.1)
    assert camera.granule_transmission == pytest.approx(0.9)
    disc = _granule(camera, 120.0, 60.0) / _granule(camera, -500.0, -500.0)[120, 60]
    rows, cols = np.indices(disc.shape)
    distance = np.hypot(rows - 120.0, cols - 60.0)
    assert disc[distance < RADIUS_PX - 2].min() == pytest.approx(0.9, abs=0.005)
    assert disc[distance < RADIUS_PX - 2].mean() < 0.93  # darker than the background overall
    ring = (distance > 0.5 * RADIUS_PX) & (distance < RADIUS_PX - 1)
    assert disc[ring].max() < 0.95  # no bright limb: the default glow would give 2.25 there
    with pytest.raises(ValueError, match="contrast"):
        QUIET.with_granule_contrast(0.0)


# ---------------------------------------------------------------------------- frame rates
@pytest.mark.parametrize("fps, exposure_s", [(1000.0, 1e-3), (20000.0, 50e-6)])
def test_exposure_rules_hold_from_1000_to_20000_fps(fps: float, exposure_s: float) -> None:
    camera = QUIET.replace(fps=fps, exposure_s=exposure_s, approach_frames=2 if fps < 2000 else 30,
                           rows=400, max_frames=200)
    drop = render_motion(MOTION, SPEC, camera, seed=4)
    truth = drop.truth
    np.testing.assert_allclose(truth.t_s, np.arange(len(truth)) / fps)
    approach = truth[truth.phase == "approach"]
    # the blur is the path during the exposure: v x exposure in free fall
    np.testing.assert_allclose(approach.blur_px, MOTION.v * exposure_s / camera.m_per_px,
                               rtol=0.01)
    offsets = cc._offsets_for_path(float(approach.blur_px.max()), camera)
    assert approach.blur_px.max() / len(offsets) <= camera.blur_step_px
    # the record reaches past the rupture at both rates
    assert truth.t_s.iloc[-1] > drop.summary["t_rupture_s"]
