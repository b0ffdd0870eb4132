"""Background model and wall / film-surface lines on hand-made scenes with known geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from tracking.errors import TrackFailure
from tracking.scene import Background, estimate_background, find_scene_lines, sorted_median


def _scene(rows=256, cols=200, wall=230.3, surface=214.6, tilt=0.0, ss=8):
    """Background of a tilted scene: air 200, film band 110, wall 30 (anti-aliased rows,
    then the camera's 0.9 px Gaussian blur)."""
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    r = (np.arange(rows)[:, None] + offs[None, :]).reshape(-1)[:, None]
    c = np.arange(cols)[None, :]
    shift = np.tan(tilt) * (c - (cols - 1) / 2)
    img = np.full((rows * ss, cols), 200.0)
    img = np.where(r >= surface + shift, 110.0, img)
    img = np.where(r >= wall + shift, 30.0, img)
    return gaussian_filter(img.reshape(rows, ss, cols).mean(axis=1), 0.9, mode="nearest")


@pytest.mark.parametrize("tilt", [0.0, 0.01, -0.02])
def test_wall_and_surface_rows_and_tilt(tilt):
    img = _scene(tilt=tilt)
    lines = find_scene_lines(Background(img.astype(np.float32), 1.0, 1))
    # Noise-free blurred edges: the half-level crossing is exact up to linear interpolation
    # (~0.01 px), the line fit averages 200 columns; 0.02 px and 2e-4 rad.
    assert lines.wall_row_px == pytest.approx(230.3, abs=0.02)
    assert lines.surface_row_px == pytest.approx(214.6, abs=0.02)
    assert lines.tilt_rad == pytest.approx(tilt, abs=2e-4)
    assert not lines.dry
    assert lines.surface_row_at(0.0) == pytest.approx(214.6 - np.tan(tilt) * 99.5, abs=0.03)


def test_dry_wall_has_surface_on_the_wall():
    img = _scene(surface=230.3)  # no film band
    lines = find_scene_lines(Background(img.astype(np.float32), 1.0, 1))
    assert lines.dry and lines.surface_row_px == lines.wall_row_px
    assert lines.wall_row_px == pytest.approx(230.3, abs=0.02)


def test_background_survives_a_granule_that_sticks():
    # A dark disc falls for 3 of 16 frames and then stays on the wall: only those 3 frames show
    # the scene behind its resting place. Flicker of +-5 % on every frame.
    rng = np.random.default_rng(1)
    empty = _scene()
    rows, cols = np.mgrid[0:256, 0:200]
    frames = []
    for k in range(16):
        centre = 60 + 50 * k if k < 3 else 180.0
        disc = (rows - centre) ** 2 + (cols - 100) ** 2 < 30**2
        gain = 1 + 0.05 * np.sin(k)
        frames.append(np.where(disc, 15.0, empty) * gain + rng.normal(0, 1.5, empty.shape))
    bg = estimate_background(np.array(frames))
    # A list of frames (what the tracker passes: never stacked) gives the same model.
    from_list = estimate_background(frames)
    np.testing.assert_array_equal(from_list.image, bg.image)
    assert from_list.noise == bg.noise
    under = (rows - 180.0) ** 2 + (cols - 100) ** 2 < 30**2
    # Within 3 % of the empty scene where the granule rests (gain normalisation and the noise
    # band keep a few per cent), and the noise estimate is the injected 1.5 grey levels.
    ratio = bg.image[under] / empty[under]
    assert np.all(np.abs(ratio / np.median(bg.image / empty) - 1) < 0.03)
    assert bg.noise == pytest.approx(1.5, rel=0.25)


def test_bad_input():
    with pytest.raises(ValueError, match="needs n >= 2 frames"):
        estimate_background(np.zeros((1, 10, 10)))
    with pytest.raises(ValueError, match="shapes"):
        estimate_background([np.zeros((10, 10)), np.zeros((10, 12))])
    flat = Background(np.full((128, 128), 200.0, np.float32), 1.0, 1)
    with pytest.raises(TrackFailure, match="no wall found"):
        find_scene_lines(flat)


@pytest.mark.parametrize("shape", [(1,), (7,), (8,), (64, 33), (3, 4, 5)])
@pytest.mark.parametrize("axis", [None, -1, 0])
def test_sorted_median_is_numpys_median(shape, axis) -> None:
    # the sort along an axis and the partition of all values (axis=None): numpy's numbers
    values = np.random.default_rng(len(shape)).random(shape).astype(np.float32)
    np.testing.assert_array_equal(sorted_median(values, axis=axis), np.median(values, axis=axis).astype(np.float32))
