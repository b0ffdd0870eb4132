"""The compiled inner loops (tracking/_edgefit.c) against their NumPy twins in tracking/granule.py.

The NumPy code is the reference (it runs where the extension was not built). Ray samples agree
bit for bit (the same float32 and double operations in the same order). The C code sums in
another order than NumPy's pairwise sums and BLAS products, so the rest agrees to rounding: edge
points to 1e-9 px (in practice bit for bit: the float32 steps are done in float32 in both),
circle fits to 1e-9 px, and whole tracks to 1e-8 px (rounding differences of the fits feed the
next frame's prediction, i.e. where its rays are cast, which moves the edge points by far less).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from trk_scenes import recording, rendered

from tracking import granule
from tracking.granule import RayGrid, edge_points, refine_circle, taubin_circle
from tracking.track import track_recording

pytestmark = pytest.mark.skipif(granule._native is None, reason="tracking._edgefit was not built")


def _disc_roi(centre, radius, size=(120, 110), blur=1.2, core=0.0):
    """Background-normalised ROI of a dark disc (1 = empty scene), float32, with a bright core."""
    rows, cols = np.mgrid[: size[0], : size[1]].astype(float)
    dist = np.hypot(rows - centre[0], cols - centre[1])
    img = np.clip(0.5 + (dist - radius) / (2.0 * blur), 0.0, 1.0)
    img += core * np.exp(-((dist / (0.3 * radius)) ** 2))
    return img.astype(np.float32)


@pytest.mark.parametrize("kind", ["wet", "filament", "dry", "stuck"])
def test_whole_tracks_agree(monkeypatch, kind):
    drop, _ = rendered(kind, 0)
    native, _ = track_recording(recording(drop))
    with monkeypatch.context() as patch:
        patch.setattr(granule, "_native", None)
        reference, _ = track_recording(recording(drop))
    assert len(native) == len(reference)
    for column in ("bridge", "in_film", "touching_wall", "quality", "n_edge_points"):
        assert (native[column] == reference[column]).all(), column
    for column in ("row_px", "col_px", "radius_px", "row_err_px", "neck_px"):
        np.testing.assert_allclose(native[column], reference[column], rtol=0, atol=1e-8, err_msg=column)


@settings(max_examples=60, deadline=None)
@given(
    d_row=st.floats(-0.5, 0.5), d_col=st.floats(-0.5, 0.5), radius=st.floats(20.0, 40.0),
    guess_err=st.floats(-3.0, 3.0), blur=st.floats(0.6, 2.5), core=st.floats(0.0, 1.5),
    excluded=st.sampled_from([0.0, 0.8, 1.4]), cut=st.floats(0.0, 1.2),
    seed=st.integers(0, 2**16),
)
def test_edge_points_agree(d_row, d_col, radius, guess_err, blur, core, excluded, cut, seed):
    # Whole outlines (second pass), partial ones (film surface cut, bridge sector excluded), a
    # granule near the ROI's border (rays outside it), noise and a bright specular core.
    centre = (60.0 + d_row, 55.0 + d_col)
    roi = _disc_roi(centre, radius, blur=blur, core=core)
    roi += np.random.default_rng(seed).normal(0.0, 0.02, roi.shape).astype(np.float32)
    grid = RayGrid.make(96, 7.0)
    args = (roi, (3.0, -2.0), (centre[0] + 3.0, centre[1] - 2.0), radius + guess_err, grid)
    kwargs = {"max_row_px": centre[0] + 3.0 + radius * (1.0 - cut) if cut else np.inf,
              "excluded_half_angle_rad": excluded}
    native = edge_points(*args, **kwargs)
    saved, granule._native = granule._native, None  # hypothesis: no function-scoped fixtures
    try:
        reference = edge_points(*args, **kwargs)
    finally:
        granule._native = saved
    assert native[3] == reference[3]
    np.testing.assert_array_equal(native[2], reference[2])
    np.testing.assert_allclose(native[0], reference[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(native[1], reference[1], rtol=0, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(12, 120), span=st.floats(0.6, 2 * np.pi), noise=st.floats(0.0, 0.5),
    n_out=st.integers(0, 6), with_shape=st.booleans(), seed=st.integers(0, 2**16),
)
def test_circle_fits_agree(n, span, noise, n_out, with_shape, seed):
    # Outliers are a minority, as the biweight assumes (at half the points on a 0.6 rad arc the
    # fit is ill-conditioned and a meaningless circle of twice the radius comes out of both,
    # agreeing to 2e-11 relative: rounding, amplified).
    n_out = min(n_out, n // 4)
    rng = np.random.default_rng(seed)
    a = np.linspace(-span / 2, span / 2, n) + np.pi
    rows = 40.3 + 35.0 * np.cos(a) + rng.normal(0, noise, n)
    cols = -12.7 + 35.0 * np.sin(a) + rng.normal(0, noise, n)
    rows[:n_out] += rng.uniform(3, 8, n_out)  # outliers the biweight rejects
    shape = rng.normal(0, 0.1, n) if with_shape else None
    saved = granule._native
    results = []
    for native in (saved, None):
        granule._native = native
        try:
            seed_fit = taubin_circle(rows, cols)
            results.append((seed_fit, refine_circle(rows, cols, seed_fit, shape_px=shape)))
        finally:
            granule._native = saved
    (seed_c, (p_c, cov_c, w_c, rms_c)), (seed_n, (p_n, cov_n, w_n, rms_n)) = results
    np.testing.assert_allclose(seed_c, seed_n, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(p_c, p_n, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cov_c, cov_n, rtol=1e-6, atol=1e-15)
    np.testing.assert_allclose(w_c, w_n, rtol=0, atol=1e-9)
    assert rms_c == pytest.approx(rms_n, rel=1e-6, abs=1e-12)


def test_degenerate_points_raise_like_numpy(monkeypatch):
    # All points on a line: no circle. Both paths raise the exceptions fit_granule catches.
    rows, cols = np.linspace(0, 10, 20), np.linspace(0, 5, 20)
    for patch_native in (False, True):
        if patch_native:
            monkeypatch.setattr(granule, "_native", None)
        with pytest.raises((ZeroDivisionError, np.linalg.LinAlgError, FloatingPointError)):
            refine_circle(rows, cols, taubin_circle(rows, cols))
        with pytest.raises(np.linalg.LinAlgError):
            refine_circle(rows, cols, (1e9, 0.0, 1e9))


def test_bad_buffers_are_refused_not_read_out_of_bounds():
    native = granule._native
    rows, cols = np.arange(5.0), np.arange(5.0)
    with pytest.raises(ValueError, match="rows"):
        native.taubin(rows.astype(np.float32), cols, 5)  # wrong dtype
    with pytest.raises(ValueError, match="cols"):
        native.taubin(rows, cols[:4].copy(), 5)  # shorter than claimed
    with pytest.raises(ValueError, match="contiguous"):
        native.taubin(rows[::2], cols[::2], 3)  # not contiguous
    w, cov = np.empty(5), np.empty(9)
    with pytest.raises(ValueError, match="cov_out"):
        native.refine(rows, cols, 5, None, 0.0, 0.0, 1.0, 5, w, np.empty(8))
    with pytest.raises(BufferError):
        native.refine(rows, cols, 5, None, 0.0, 0.0, 1.0, 5, w, cov.tobytes())  # read-only output
    prof = np.zeros((4, 6), np.float32)
    ok = np.ones(4, bool)
    d = np.zeros(4)
    ids = np.arange(4)
    out = np.empty(4)
    with pytest.raises(ValueError, match="offsets"):
        native.edge_scan(prof, 4, 6, ok, d, d, ids, np.zeros(5), 10.0, 0.5, 0.0, 0.0, np.inf, 3.6,
                         1, 1, 1, out, out.copy(), ids.copy())


@settings(max_examples=60, deadline=None)
@given(
    dtype=st.sampled_from(["uint8", "uint16", "float32"]), c_row=st.floats(-20.0, 140.0),
    c_col=st.floats(-20.0, 130.0), radius=st.floats(5.0, 40.0), gain=st.floats(0.5, 2.0),
    bounds=st.tuples(st.integers(0, 40), st.integers(2, 80), st.integers(0, 40), st.integers(2, 70)),
    seed=st.integers(0, 2**16),
)
def test_ray_samples_agree(dtype, c_row, c_col, radius, gain, bounds, seed):
    # Straight from the camera frame (normalised on the fly) against the normalised region in
    # NumPy: any region in the frame, rays running off its border (replicated), any gain.
    rng = np.random.default_rng(seed)
    top = 4095 if dtype == "uint16" else 255
    frame = rng.integers(0, top + 1, (130, 120)).astype(dtype)
    inv_bg = (1.0 / rng.uniform(0.5 * top, top, frame.shape)).astype(np.float32)
    r0, h, c0, w = bounds
    roi = granule.FrameROI(frame, inv_bg, gain, r0, r0 + h, c0, c0 + w)
    grid = RayGrid.make(48, 7.0)
    radii = radius + grid.offsets_px
    centre = (c_row, c_col)
    native = granule._sample_rays(roi, roi.origin, centre, radii, grid.d_row, grid.d_col)
    reference = granule._sample_rays_numpy(roi.image, c_row - r0, c_col - c0, radii, grid.d_row, grid.d_col)
    np.testing.assert_array_equal(native, reference)


def test_ray_samples_are_bilinear_and_replicate_the_border():
    # A linear ramp is reproduced exactly by bilinear interpolation; beyond the region's edge
    # the edge pixel's value holds.
    image = np.add.outer(np.arange(20.0), 0.5 * np.arange(30.0)).astype(np.float32)
    d_row, d_col = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    radii = np.array([0.25, 3.5, 50.0])
    for native in (granule._native, None):
        saved, granule._native = granule._native, native
        try:
            prof = granule._sample_rays(image, (0.0, 0.0), (5.0, 6.0), radii, d_row, d_col)
        finally:
            granule._native = saved
        np.testing.assert_allclose(prof[0], [5.25 + 3.0, 8.5 + 3.0, 19.0 + 3.0], rtol=1e-6)
        np.testing.assert_allclose(prof[1], [5.0 + 3.125, 5.0 + 4.75, 5.0 + 14.5], rtol=1e-6)


def _both_paths(function, *args, **kwargs):
    """``function`` with the extension, then with the NumPy code."""
    saved = granule._native
    try:
        native = function(*args, **kwargs)
        granule._native = None
        reference = function(*args, **kwargs)
    finally:
        granule._native = saved
    return native, reference


@pytest.mark.parametrize("centre, radius", [((float("nan"), 30.0), 10.0), ((30.0, float("inf")), 10.0),
                                            ((30.0, 30.0), float("nan"))])
def test_a_non_finite_guess_gives_no_edge_points(centre, radius):
    # A NaN coordinate would index out of the frame (it once crashed the interpreter).
    frame = np.full((64, 99), 200, np.uint8)
    roi = granule.FrameROI(frame, np.full(frame.shape, 1 / 200, np.float32), 1.0, 4, 60, 4, 60)
    for rows, cols, rays, _ in _both_paths(edge_points, roi, roi.origin, centre, radius, RayGrid.make(32, 7.0)):
        assert rows.size == cols.size == rays.size == 0


def test_the_sampler_stays_inside_the_region_for_any_coordinate():
    # Called directly with NaN and huge coordinates: every sample is a pixel of the region.
    frame = np.arange(10 * 99, dtype=np.uint8).reshape(10, 99)
    out = np.empty((3, 2), np.float32)
    d = np.array([1.0, -1.0, 0.0])
    granule._native.sample_rays(frame, 10, 99, None, 1.0, 2, 3, 5, 6, float("nan"), 1e300, d, d,
                                np.array([0.0, -1e300]), 3, 2, out)
    assert np.isin(out, frame[2:7, 3:9]).all()


def test_sizes_that_overflow_are_refused():
    frame, out, d = np.zeros(0, np.uint8), np.empty((1, 1), np.float32), np.ones(1)
    with pytest.raises(ValueError):  # 2**32 x 2**32 px would wrap to the empty buffer's size
        granule._native.sample_rays(frame, 2**32, 2**32, None, 1.0, 0, 0, 2, 2, 0.5, 0.5, d, d, np.zeros(1), 1, 1, out)
    frame = np.zeros((10, 99), np.uint8)
    with pytest.raises(ValueError):  # r0 + h would overflow
        granule._native.sample_rays(frame, 10, 99, None, 1.0, 2**63 - 2, 0, 2, 99, 0.0, 0.0, d, d, np.zeros(1), 1, 1, out)


def test_nan_pixels_give_the_same_edge_points():
    # Masked (NaN) pixels: the medians order NaN last as numpy.sort does, the crossing keeps
    # np.maximum's NaN.
    rng = np.random.default_rng(5)
    grid = RayGrid.make(96, 7.0)
    for _ in range(20):
        roi = _disc_roi((60.0, 55.0), 30.0)
        roi[rng.integers(0, roi.shape[0], 60), rng.integers(0, roi.shape[1], 60)] = np.nan
        native, reference = _both_paths(edge_points, roi, (0.0, 0.0), (60.3, 54.8), 30.5, grid)
        np.testing.assert_array_equal(native[2], reference[2])
        np.testing.assert_allclose(native[0], reference[0], rtol=0, atol=1e-9)


def test_a_float64_background_is_read_by_the_numpy_path():
    frame = _disc_roi((40.0, 40.0), 20.0)
    inv64 = np.ones(frame.shape)  # not float32: the compiled sampler cannot take it
    roi = granule.FrameROI(frame, inv64, 1.0, 0, 80, 0, 80)
    native, reference = _both_paths(edge_points, roi, roi.origin, (40.0, 40.0), 20.0, RayGrid.make(64, 6.0))
    assert native[0].size == 64
    np.testing.assert_array_equal(native[0], reference[0])


def test_no_rays_left_gives_no_edge_points():
    roi = _disc_roi((60.0, 55.0), 30.0)
    for rows, _, _, _ in _both_paths(edge_points, roi, (0.0, 0.0), (60.0, 55.0), 30.0, RayGrid.make(32, 7.0),
                                     excluded_half_angle_rad=3.2):
        assert rows.size == 0


@pytest.mark.parametrize("n", [0, 1, 2])
def test_too_few_points_for_a_circle_raise_alike(n):
    rows, cols = np.arange(float(n)), np.arange(float(n)) ** 2
    saved = granule._native
    try:
        for native in (saved, None):
            granule._native = native
            with pytest.raises(ZeroDivisionError):
                taubin_circle(rows, cols)
    finally:
        granule._native = saved


@settings(max_examples=60, deadline=None)
@given(
    dtype=st.sampled_from(["uint8", "uint16", "float32"]), c_row=st.floats(-60.0, 190.0),
    c_col=st.floats(-60.0, 180.0), radius=st.floats(3.0, 60.0), gain=st.floats(0.5, 2.0),
    seed=st.integers(0, 2**16),
)
def test_ring_contrasts_agree(dtype, c_row, c_col, radius, gain, seed):
    # The compiled inside/outside contrast against the NumPy reference, bit for bit, for circles
    # anywhere: inside the frame, cut by its border, or outside it (NaN in both).
    rng = np.random.default_rng(seed)
    top = 4095 if dtype == "uint16" else 255
    frame = rng.integers(0, top + 1, (130, 120)).astype(dtype)
    inv_bg = (1.0 / rng.uniform(0.5 * top, top, frame.shape)).astype(np.float32)
    grid = RayGrid.make(96, 7.0)
    d_row, d_col = np.ascontiguousarray(grid.d_row[::6]), np.ascontiguousarray(grid.d_col[::6])
    radii = np.array([0.35, 0.55, 0.75, 1.3]) * radius
    args = (frame, inv_bg, np.float32(gain), (c_row, c_col), radii, d_row, d_col)
    native = granule.ring_contrast(*args, min_inner=8, min_outer=4)
    reference = granule._ring_contrast_numpy(*args, 8, 4)
    np.testing.assert_array_equal(native, reference)


def test_ring_contrast_of_a_dark_disc_is_its_depth():
    # A disc at 0.4 of the backlight: the inner rings read 0.4, the outer ring 1.0.
    image = _disc_roi((60.0, 55.0), 25.0, blur=0.5) * 0.6 + 0.4
    inv_bg = np.ones(image.shape, np.float32)
    grid = RayGrid.make(96, 7.0)
    radii = np.array([0.35, 0.55, 0.75, 1.3]) * 25.0
    contrast = granule.ring_contrast(image, inv_bg, 1.0, (60.0, 55.0), radii, grid.d_row, grid.d_col,
                                     min_inner=8, min_outer=4)
    assert contrast == pytest.approx(0.6, abs=1e-6)
