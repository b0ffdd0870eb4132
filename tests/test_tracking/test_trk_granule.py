"""Circle fits and edge points: Taubin on partial arcs, geometric refinement, coordinate convention."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tracking.granule import RayGrid, edge_points, fit_granule, refine_circle, taubin_circle


def _arc(n: int, span_rad: float, noise: float, seed: int = 0, centre=(40.3, -12.7), radius=35.0):
    rng = np.random.default_rng(seed)
    a = np.linspace(-span_rad / 2, span_rad / 2, n) + np.pi  # arc centred on the top of the circle
    rows = centre[0] + radius * np.cos(a) + rng.normal(0, noise, n)
    cols = centre[1] + radius * np.sin(a) + rng.normal(0, noise, n)
    return rows, cols


def _kasa(rows, cols):
    a = np.column_stack([cols, rows, np.ones_like(rows)])
    b = cols**2 + rows**2
    sol = np.linalg.lstsq(a, b, rcond=None)[0]
    cc, cr = sol[0] / 2, sol[1] / 2
    return cr, cc, np.sqrt(sol[2] + cc**2 + cr**2)


def test_taubin_exact_on_noise_free_points():
    rows, cols = _arc(40, 2 * np.pi, 0.0)
    r, c, rad = taubin_circle(rows, cols)
    # Noise-free points: only rounding error remains.
    assert (r, c, rad) == pytest.approx((40.3, -12.7, 35.0), abs=1e-8)


def test_taubin_unbiased_on_partial_arc_where_kasa_is_not():
    # A 90 degree arc (a granule half sunk in the film, bridge sector excluded) with 0.3 px
    # edge noise, 400 draws: Kasa's bias toward small circles is about -0.23 px here; Taubin's
    # mean error must stay within 0.06 px, 3 standard errors of the mean of 400 draws (~0.02).
    taubin, kasa = [], []
    for seed in range(400):
        rows, cols = _arc(60, np.pi / 2, 0.3, seed)
        taubin.append(taubin_circle(rows, cols)[2])
        kasa.append(_kasa(rows, cols)[2])
    assert abs(np.mean(taubin) - 35.0) < 0.06
    assert np.mean(kasa) - 35.0 < -0.15


def test_refine_rejects_outliers_and_reports_honest_errors():
    rng = np.random.default_rng(3)
    errs, reported = [], []
    for seed in range(100):
        rows, cols = _arc(80, 1.5 * np.pi, 0.2, seed)
        rows[:5] += rng.uniform(3, 8, 5)  # dust / bridge points far off the circle
        seed_fit = taubin_circle(rows, cols)
        p, cov, w, _ = refine_circle(rows, cols, seed_fit)
        assert np.all(w[:5] == 0)  # the biweight gives the outliers no weight
        errs.append(p[0] - 40.3)
        reported.append(np.sqrt(cov[0, 0]))
    # The reported sigma must match the true scatter within 30 % (100 draws: the sample
    # standard deviation itself scatters by ~7 %).
    assert np.std(errs) == pytest.approx(np.mean(reported), rel=0.3)


def _disc_image(centre, radius, shape=(120, 110), inside=0.1, ss=8, blur_px=0.9):
    """Anti-aliased disc (``ss`` x ``ss`` sub-samples per pixel) on a flat background of 1,
    blurred like the camera's optics (Gaussian, ``blur_px`` sigma).

    Pixel (0, 0)'s centre is at (0.0, 0.0): sub-samples of pixel (r, c) sit at r + (k + 0.5)/ss - 0.5.
    """
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    rr = (np.arange(shape[0])[:, None] + offs[None, :]).reshape(-1)
    cc = (np.arange(shape[1])[:, None] + offs[None, :]).reshape(-1)
    inside_mask = (rr[:, None] - centre[0]) ** 2 + (cc[None, :] - centre[1]) ** 2 < radius**2
    img = np.where(inside_mask, inside, 1.0).reshape(shape[0], ss, shape[1], ss).mean(axis=(1, 3))
    return cv2.GaussianBlur(img.astype(np.float32), (0, 0), blur_px)


@pytest.mark.parametrize("centre", [(60.0, 55.0), (60.25, 54.5), (59.7, 55.9)])
def test_coordinate_convention_pixel_centres_at_integers(centre):
    # A disc drawn with pixel centres at integer coordinates must be found there: this fixes the
    # sign and the half-pixel offset of the convention (row down, col right, (0, 0) = centre of
    # the first pixel). No noise: 0.01 px bounds the linear interpolation of the half-level
    # crossing; the radius reads sigma^2 / (2 R) = 0.014 px small (the half-level contour of a
    # blurred disc), so it gets 0.03 px.
    img = _disc_image(centre, 30.0)
    fit = fit_granule(img, (0.0, 0.0), (centre[0] + 1.5, centre[1] - 2.0), 29.0, RayGrid.make(96, 6.0))
    assert fit is not None
    assert fit.row_px == pytest.approx(centre[0], abs=0.01)
    assert fit.col_px == pytest.approx(centre[1], abs=0.01)
    assert fit.radius_px == pytest.approx(30.0, abs=0.03)


def test_roi_origin_offsets_the_result():
    # The same disc cut out at an origin gives frame coordinates, not ROI coordinates.
    img = _disc_image((60.3, 55.2), 30.0)
    roi = img[20:110, 15:100]
    fit = fit_granule(roi, (20.0, 15.0), (60.0, 55.0), 30.0, RayGrid.make(64, 6.0))
    assert (fit.row_px, fit.col_px) == pytest.approx((60.3, 55.2), abs=0.01)


def test_points_below_surface_and_in_bridge_sector_are_excluded():
    img = _disc_image((60.0, 55.0), 30.0)
    grid = RayGrid.make(96, 6.0)
    rows, _, _, tried = edge_points(img, (0.0, 0.0), (60.0, 55.0), 30.0, grid, max_row_px=70.0)
    assert rows.max() < 70.0 and tried == 96
    rows, cols, rays, tried = edge_points(img, (0.0, 0.0), (60.0, 55.0), 30.0, grid, excluded_half_angle_rad=0.8)
    assert np.all(grid.from_down_rad[rays] >= 0.8)
    angle_from_down = np.abs(np.arctan2(cols - 55.0, rows - 60.0))
    assert angle_from_down.min() >= 0.8 - 1e-9 and tried < 96
    # A fit from the visible part only is still exact.
    fit = fit_granule(img, (0.0, 0.0), (60.0, 55.0), 30.0, grid, max_row_px=70.0, excluded_half_angle_rad=0.8)
    assert (fit.row_px, fit.col_px, fit.radius_px) == pytest.approx((60.0, 55.0, 30.0), abs=0.03)


def test_rays_cut_by_the_border_are_dropped():
    img = _disc_image((20.0, 55.0), 30.0)  # top of the disc is outside the image
    rows, _, _, _ = edge_points(img, (0.0, 0.0), (20.0, 55.0), 30.0, RayGrid.make(96, 6.0))
    assert rows.size > 12 and rows.min() >= 0.0
    fit = fit_granule(img, (0.0, 0.0), (20.0, 55.0), 30.0, RayGrid.make(96, 6.0))
    assert fit.arc_fraction < 0.8
    assert (fit.row_px, fit.radius_px) == pytest.approx((20.0, 30.0), abs=0.03)


def random_disc_fits(n: int = 200, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Fitted and true (row, col) centres of ``n`` discs at uniformly random sub-pixel
    positions, 1 % noise (also measured by benchmarks/accuracy.py)."""
    rng = np.random.default_rng(seed)
    grid = RayGrid.make(64, 6.0)
    found, true = [], []
    for _ in range(n):
        centre = (60.0 + rng.uniform(0, 1), 55.0 + rng.uniform(0, 1))
        img = _disc_image(centre, 30.0, ss=4) + rng.normal(0, 0.01, (120, 110)).astype(np.float32)
        fit = fit_granule(img, (0.0, 0.0), (60.5, 55.5), 30.0, grid)
        found.append((fit.row_px, fit.col_px))
        true.append(centre)
    return np.array(found), np.array(true)


def test_fractional_parts_flat_for_uniform_positions():
    # 200 discs at uniformly random sub-pixel positions, 1 % noise: a pixel-locking fitter
    # would pile the fractional parts of its centres up; the chi-square test of
    # tracking.diagnostics must accept the histogram as flat (10 bins, 20 per bin).
    import pandas as pd

    from tracking.diagnostics import subpixel_bias

    found, true = random_disc_fits()
    track = pd.DataFrame(found, columns=["row_px", "col_px"])
    for column in ("row_px", "col_px"):
        assert subpixel_bias(track, column).flat
    # A pixel-locked tracker (positions rounded to the pixel centre) is caught.
    locked = track.assign(row_px=np.round(track["row_px"] * 2) / 2)
    assert not subpixel_bias(locked, "row_px").flat
    err = found - true
    assert np.sqrt(np.mean(err**2)) <= 0.02  # 1 % noise on 64 rays: ~0.005 px expected


def test_subpixel_bias_rejects_bad_input():
    import pandas as pd

    from tracking.diagnostics import subpixel_bias

    with pytest.raises(ValueError, match="no column 'x_px'"):
        subpixel_bias(pd.DataFrame({"row_px": np.arange(100.0)}), "x_px")
    with pytest.raises(ValueError, match="too few"):
        subpixel_bias(pd.DataFrame({"row_px": np.arange(10.0)}), "row_px")


def test_shape_template_places_an_aspherical_outline():
    # A slightly elliptical granule (1.5 % lobes) seen only on its upper 200 degrees: a plain
    # circle fit is pulled off by a large fraction of the 0.45 px deviation; with the shape
    # learnt from its whole outline the centre is right to 0.03 px.
    centre, radius = (60.0, 55.0), 30.0
    offs = (np.arange(8) + 0.5) / 8 - 0.5
    rr = (np.arange(120)[:, None] + offs[None, :]).reshape(-1)[:, None]
    cc = (np.arange(110)[:, None] + offs[None, :]).reshape(-1)[None, :]
    ang = np.arctan2(cc - centre[1], rr - centre[0])
    edge = radius * (1 + 0.015 * np.cos(2 * (ang - 0.6)))
    inside = np.hypot(rr - centre[0], cc - centre[1]) < edge
    img = np.where(inside, 0.1, 1.0).reshape(120, 8, 110, 8).mean(axis=(1, 3))
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.9)
    grid = RayGrid.make(96, 6.0)
    whole = fit_granule(img, (0.0, 0.0), centre, radius, grid)
    plain = fit_granule(img, (0.0, 0.0), centre, radius, grid, excluded_half_angle_rad=1.4)
    shaped = fit_granule(img, (0.0, 0.0), centre, radius, grid, excluded_half_angle_rad=1.4,
                         shape_px=np.nan_to_num(whole.ray_residuals_px))
    assert np.hypot(plain.row_px - 60.0, plain.col_px - 55.0) > 0.1
    assert np.hypot(shaped.row_px - 60.0, shaped.col_px - 55.0) <= 0.03


@pytest.mark.parametrize("max_row_px", [140.0, 101.0, 97.0])
def test_coarse_find_on_a_subsampled_image_matches_the_full_one(max_row_px):
    # The tracker normalises only every 4th pixel for the coarse search: the same blob must be
    # found as from the whole image (identical numbers: the same pixels are looked at).
    from tracking.granule import coarse_find

    img = np.ones((203, 150), np.float32)
    cv2.circle(img, (70, 80), 30, 0.1, -1)
    img[150:] = 0.05  # a dark wall band below the search limits (the surface)
    full = coarse_find(img, max_row_px=max_row_px)
    small = coarse_find(img[::4, ::4].copy(), max_row_px=max_row_px, subsampled=True)
    assert full is not None and small == full
    assert full[0] == pytest.approx(80, abs=4) and full[1] == pytest.approx(70, abs=4)
