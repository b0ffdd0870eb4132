"""Sub-pixel centre and radius of the granule from edge points on its visible arc.

The granule is an opaque disc, dark against the backlight. On the background-normalised image
(1 = empty scene, 0 = opaque) its outline is where the profile crosses the half level. Edge points
are found along rays cast from a predicted centre, only where the arc is visible (not below the
film surface, not in the bridge attachment, not cut by the frame border); a Taubin algebraic fit
seeds a geometric (orthogonal-distance) fit with robust weights.

Coordinates: ``row_px`` grows downward, ``col_px`` to the right; the centre of pixel (0, 0) is at
row 0.0, col 0.0.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass

import cv2
import numpy as np

try:  # the compiled inner loops (setup.py); without a C compiler at install the NumPy code runs
    from tracking import _edgefit as _native
except ImportError:  # pragma: no cover - depends on the install
    _native = None
# Said once per run: the flag in the environment keeps worker processes started afresh quiet.
if _native is None and not os.environ.get("WETIMPACT_NUMPY_LOOPS_TOLD"):
    os.environ["WETIMPACT_NUMPY_LOOPS_TOLD"] = "1"
    logging.getLogger(__name__).warning(
        "tracking._edgefit was not built (no C compiler at install): the granule fit runs its "
        "NumPy code, ~3x slower per frame, same results; reinstall with a C compiler for speed")

# Error of the fit that does not average out over the edge points of one frame (interpolation
# of the half-level crossing, the non-circular half-level contour of a motion-blurred disc, and
# where the centre of a slightly aspherical granule lies): 0.01-0.03 px measured on the
# synthetic camera (1 % asphericity), added in quadrature to the statistical part.
SYSTEMATIC_PX = 0.02
# A fit is "lost" below this many edge points: a circle has 3 unknowns and the robust weights
# need redundancy to find outliers.
MIN_EDGE_POINTS = 12


@dataclass(frozen=True)
class CircleFit:
    """One frame's granule outline.

    Attributes
    ----------
    row_px, col_px : float
        Centre, px.
    radius_px : float
        Radius, px.
    row_err_px, col_err_px, radius_err_px : float
        One-sigma uncertainties, px: the statistical part from the fit residuals and the point
        geometry, plus ``SYSTEMATIC_PX`` in quadrature.
    n_edge_points : int
        Edge points that carried weight in the final fit.
    rms_px : float
        Robust RMS distance of the edge points from the circle, px.
    arc_fraction : float
        Fraction of the rays that gave a usable edge point (1 = the whole outline).
    ray_residuals_px : ndarray, (n_rays,)
        Distance of each ray's edge point from the fitted circle (outward positive; NaN where
        a ray gave no point), px: the granule's shape as seen in this frame.
    """

    row_px: float
    col_px: float
    radius_px: float
    row_err_px: float
    col_err_px: float
    radius_err_px: float
    n_edge_points: int
    rms_px: float
    arc_fraction: float
    ray_residuals_px: np.ndarray


@dataclass(frozen=True)
class RayGrid:
    """Unit directions of the rays and the radial sample offsets along them.

    Attributes
    ----------
    angles : ndarray, (n_rays,)
        Ray angles, rad, measured from straight down (+row) towards +col.
    offsets_px : ndarray, (n_samples,)
        Radial offsets of the samples from the predicted radius, px.
    d_row, d_col : ndarray, (n_rays,)
        Row and column components of the unit ray directions.
    from_down_rad : ndarray, (n_rays,)
        Angle of each ray from straight down, in [0, pi], rad.
    """

    angles: np.ndarray
    offsets_px: np.ndarray
    d_row: np.ndarray
    d_col: np.ndarray
    from_down_rad: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "_subsets", {})

    def rays_outside(self, excluded_half_angle_rad: float) -> "_RaySubset":
        """The rays at least ``excluded_half_angle_rad`` from straight down (built once per
        distinct subset)."""
        if excluded_half_angle_rad <= 0.0:  # every angle from straight down is >= 0: all rays
            key = self.from_down_rad.size
            keep = None
        else:
            keep = self.from_down_rad >= excluded_half_angle_rad
            key = int(np.count_nonzero(keep))
        subset = self._subsets.get(key)
        if subset is None:
            subset = _RaySubset.make(self, self.from_down_rad >= excluded_half_angle_rad if keep is None else keep)
            self._subsets[key] = subset
        return subset

    @classmethod
    def make(cls, n_rays: int, half_width_px: float, step_px: float = 0.5) -> "RayGrid":
        """Rays evenly spaced in angle (the first half a step off straight down) and samples
        every ``step_px`` over +-``half_width_px`` around the predicted radius."""
        angles = (np.arange(n_rays) + 0.5) * (2.0 * np.pi / n_rays)
        n_half = int(np.ceil(half_width_px / step_px))
        from_down = np.abs(np.angle(np.exp(1j * angles)))
        return cls(angles, np.arange(-n_half, n_half + 1) * step_px, np.cos(angles), np.sin(angles), from_down)


@dataclass(frozen=True)
class _RaySubset:
    """The rays of a RayGrid that an exclusion leaves, laid out for :func:`edge_points`.

    ``ids`` index the grid; ``d_row``, ``d_col`` are their unit directions; ``dirs_xy`` (n, 2)
    the same as (col, row); ``reach_xy`` (n, 2) how far a ray's ends lie from its point at the
    predicted radius along each axis, and ``half_length_px`` along the ray, px; ``all_true``
    (n,) a mask of all rays (read-only).
    """

    ids: np.ndarray
    d_row: np.ndarray
    d_col: np.ndarray
    dirs_xy: np.ndarray
    reach_xy: np.ndarray
    half_length_px: float
    all_true: np.ndarray

    @classmethod
    def make(cls, grid: RayGrid, keep: np.ndarray) -> "_RaySubset":
        ids = np.nonzero(keep)[0]
        d_row, d_col = grid.d_row[ids], grid.d_col[ids]
        dirs_xy = np.stack([d_col, d_row], axis=1)
        half_length = float(np.abs(grid.offsets_px).max())
        all_true = np.ones(ids.size, bool)
        all_true.flags.writeable = False
        return cls(ids, d_row, d_col, dirs_xy, np.abs(dirs_xy) * half_length, half_length, all_true)


class FrameROI:
    """A region of interest of a camera frame, normalised by the background only where read.

    The normalised value of a pixel is ``float32(float32(pixel) * inv_background) * inv_gain``
    (1 = empty scene, 0 = opaque), each product rounded to float32. :func:`edge_points` samples
    it along its rays straight from the frame; :attr:`image` is the whole region (the bridge's
    neck search), computed once when first asked for.

    Parameters
    ----------
    frame : ndarray, (rows, cols)
        The camera frame (uint8 / uint16 read straight by the compiled sampler; other dtypes
        through :attr:`image`).
    inv_background : ndarray, float32, (rows, cols)
        1 / the background model.
    inv_gain : float
        1 / this frame's lamp gain.
    r0, r1, c0, c1 : int
        Rows ``r0:r1`` and columns ``c0:c1`` of the frame, at least 2 x 2.
    """

    __slots__ = ("frame", "inv_background", "inv_gain", "r0", "r1", "c0", "c1", "_image")

    def __init__(self, frame: np.ndarray, inv_background: np.ndarray, inv_gain: float,
                 r0: int, r1: int, c0: int, c1: int) -> None:
        self.frame, self.inv_background, self.inv_gain = frame, inv_background, np.float32(inv_gain)
        self.r0, self.r1, self.c0, self.c1 = r0, r1, c0, c1
        self._image: np.ndarray | None = None

    @property
    def origin(self) -> tuple[float, float]:
        """Row and column of the region's first pixel in the frame, px."""
        return float(self.r0), float(self.c0)

    @property
    def shape(self) -> tuple[int, int]:
        """Rows and columns of the region, px."""
        return self.r1 - self.r0, self.c1 - self.c0

    @property
    def image(self) -> np.ndarray:
        """The normalised region, float32, (r1 - r0, c1 - c0)."""
        if self._image is None:
            rows, cols = slice(self.r0, self.r1), slice(self.c0, self.c1)
            self._image = np.multiply(self.frame[rows, cols], self.inv_background[rows, cols], dtype=np.float32)
            self._image *= self.inv_gain
        return self._image


def _sample_rays(norm: np.ndarray | FrameROI, origin: tuple[float, float], centre: tuple[float, float],
                 radii: np.ndarray, d_row: np.ndarray, d_col: np.ndarray) -> np.ndarray:
    """The normalised region along each ray at the radii ``radii``, float32 (n_rays, n_radii):
    bilinear interpolation, the region's border replicated beyond its edge."""
    cy, cx = centre[0] - origin[0], centre[1] - origin[1]
    if _native is not None:
        if isinstance(norm, FrameROI):
            frame, inv, gain, r0, c0 = norm.frame, norm.inv_background, norm.inv_gain, norm.r0, norm.c0
        else:
            frame, inv, gain, r0, c0 = norm, None, 1.0, 0, 0
        inv_ok = inv is None or (inv.dtype == np.float32 and inv.flags.c_contiguous)
        if frame.dtype in _SAMPLED_DTYPES and frame.flags.c_contiguous and inv_ok:
            h, w = norm.shape
            out = np.empty((d_row.size, radii.size), np.float32)
            _native.sample_rays(frame, frame.shape[0], frame.shape[1], inv, gain, r0, c0, h, w, cy, cx,
                                d_row, d_col, radii, d_row.size, radii.size, out)
            return out
    image = norm.image if isinstance(norm, FrameROI) else norm
    return _sample_rays_numpy(np.asarray(image, np.float32), cy, cx, radii, d_row, d_col)


def ring_contrast(frame: np.ndarray, inv_background: np.ndarray, inv_gain: float, centre: tuple[float, float],
                  radii: np.ndarray, d_row: np.ndarray, d_col: np.ndarray, *, min_inner: int,
                  min_outer: int) -> float:
    """How much darker a circle's inside is than its surroundings.

    Parameters
    ----------
    frame : ndarray
        The camera frame (rows, cols).
    inv_background : ndarray
        1 / background, float32, the frame's shape.
    inv_gain : float
        1 / the frame's lamp gain.
    centre : (row, col)
        Centre of the rings in the frame, px.
    radii : ndarray
        Ring radii, px: the inner rings first, the outer ring last.
    d_row, d_col : ndarray
        Unit directions of the rays the rings are sampled on.
    min_inner, min_outer : int
        Fewest samples inside the frame on the inner rings and on the outer ring.

    Returns
    -------
    float
        Median of the normalised frame on the outer ring minus that on the inner rings
        (fraction of the backlight; upper medians), over the samples inside the frame; NaN with
        fewer than ``min_inner`` / ``min_outer`` of them there.
    """
    if (_native is not None and frame.dtype in _SAMPLED_DTYPES and frame.flags.c_contiguous
            and inv_background.dtype == np.float32 and inv_background.flags.c_contiguous):
        return _native.ring_contrast(frame, frame.shape[0], frame.shape[1], inv_background, inv_gain, centre[0],
                                     centre[1], d_row, d_col, d_row.size, radii, radii.size, min_inner, min_outer)
    return _ring_contrast_numpy(frame, inv_background, inv_gain, centre, radii, d_row, d_col, min_inner, min_outer)


def _ring_contrast_numpy(frame: np.ndarray, inv_background: np.ndarray, inv_gain: float,
                         centre: tuple[float, float], radii: np.ndarray, d_row: np.ndarray, d_col: np.ndarray,
                         min_inner: int, min_outer: int) -> float:
    """:func:`ring_contrast` in NumPy (the reference of tracking/_edgefit.c's ``ring_contrast``):
    the rings sampled in the frame's box around them (the same bilinear samples as in the
    whole frame: every sample used has its neighbours inside the box)."""
    rows = centre[0] + d_row[:, None] * radii[None, :]
    cols = centre[1] + d_col[:, None] * radii[None, :]
    h, w = frame.shape
    inside = (rows >= 0) & (rows <= h - 1) & (cols >= 0) & (cols <= w - 1)
    ring_in, ring_out = inside[:, :-1], inside[:, -1]
    if np.count_nonzero(ring_in) < max(min_inner, 1) or np.count_nonzero(ring_out) < max(min_outer, 1):
        return math.nan
    r0, c0 = int(rows[inside].min()), int(cols[inside].min())
    r1, c1 = min(max(int(rows[inside].max()) + 2, r0 + 2), h), min(max(int(cols[inside].max()) + 2, c0 + 2), w)
    r0, c0 = min(r0, r1 - 2), min(c0, c1 - 2)
    box = FrameROI(frame, inv_background, inv_gain, r0, r1, c0, c1)
    norm = _sample_rays_numpy(box.image, centre[0] - r0, centre[1] - c0, radii, d_row, d_col)
    return fast_median(norm[:, -1][ring_out]) - fast_median(norm[:, :-1][ring_in])


#: Frame dtypes the compiled sampler reads itself.
_SAMPLED_DTYPES = (np.dtype(np.uint8), np.dtype(np.uint16), np.dtype(np.float32))


def _sample_rays_numpy(image: np.ndarray, cy: float, cx: float, radii: np.ndarray,
                       d_row: np.ndarray, d_col: np.ndarray) -> np.ndarray:
    """:func:`_sample_rays` in NumPy (the reference of tracking/_edgefit.c's ``sample_rays``),
    on the normalised region ``image``, the centre at (``cy``, ``cx``) in its pixels."""
    h, w = image.shape
    y = np.clip(cy + d_row[:, None] * radii[None, :], 0.0, h - 1.0)
    x = np.clip(cx + d_col[:, None] * radii[None, :], 0.0, w - 1.0)
    y0 = np.minimum(y.astype(np.intp), h - 2)  # truncation is the floor: y >= 0
    x0 = np.minimum(x.astype(np.intp), w - 2)
    fy, fx = y - y0, x - x0
    flat = image.ravel()
    at = y0 * w + x0
    top = (1.0 - fx) * flat[at] + fx * flat[at + 1]
    bottom = (1.0 - fx) * flat[at + w] + fx * flat[at + w + 1]
    return ((1.0 - fy) * top + fy * bottom).astype(np.float32)


def edge_points(
    norm: np.ndarray | FrameROI,
    origin: tuple[float, float],
    centre: tuple[float, float],
    radius_px: float,
    grid: RayGrid,
    *,
    max_row_px: float = np.inf,
    excluded_half_angle_rad: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Half-level crossings of the outline along rays from a predicted centre.

    Parameters
    ----------
    norm : ndarray, float32, (h, w), or FrameROI
        Background-normalised region of interest (1 = empty scene, 0 = opaque), at least 2 x 2.
    origin : (float, float)
        Row and column of ``norm[0, 0]`` in the frame (a FrameROI's :attr:`~FrameROI.origin`), px.
    centre : (float, float)
        Predicted centre (row, col) in frame coordinates, px.
    radius_px : float
        Predicted radius, px.
    grid : RayGrid
        Ray directions and radial samples.
    max_row_px : float
        Edge points at or below this row (film surface minus a margin) are excluded.
    excluded_half_angle_rad : float
        Rays within this angle of straight down are skipped (the bridge attachment).

    Returns
    -------
    rows, cols : ndarray
        Edge points in frame coordinates, px.
    rays : ndarray of int
        Index into ``grid`` of the ray each point lies on.
    n_rays_tried : int
        Rays that were not excluded up front (the denominator of the arc fraction).
    """
    rays = grid.rays_outside(excluded_half_angle_rad)
    d_row, d_col, ray_ids = rays.d_row, rays.d_col, rays.ids
    if not (ray_ids.size and math.isfinite(centre[0]) and math.isfinite(centre[1]) and math.isfinite(radius_px)):
        # Every ray excluded, or nothing to cast them from: no edge points.
        return np.empty(0), np.empty(0), np.empty(0, np.intp), int(d_row.size)
    radii = radius_px + grid.offsets_px
    h, w = norm.shape
    # A ray is a straight segment: it lies in the region iff both its ends do.
    # Every ray lies within radius + its half length of the centre: test that disc first.
    r_out = radius_px + rays.half_length_px
    y, x = centre[0] - origin[0], centre[1] - origin[1]
    if r_out <= x <= w - 1.0 - r_out and r_out <= y <= h - 1.0 - r_out:
        inside = rays.all_true
    else:
        # Each ray's point at the predicted radius, region coordinates (col, row).
        base_xy = np.array([x, y]) + rays.dirs_xy * radius_px
        inside = np.all((base_xy >= rays.reach_xy) & (base_xy <= np.array([w - 1.0, h - 1.0]) - rays.reach_xy), axis=1)
    prof = _sample_rays(norm, origin, centre, radii, d_row, d_col)
    # The edge of a dark disc under any symmetric blur is where the profile crosses halfway
    # between the disc's level just inside the edge and the background's just outside. The
    # first pass takes the levels at the ends of the rays (medians over the rays). A backlit
    # sphere brightens towards its limb, so that level is low and the outline reads small by a
    # uniform ~0.15 px: harmless for the centre of a whole outline, and on a partial arc the
    # fit absorbs a uniform shift in the radius. For the radius (the scale calibration) a
    # second pass runs when the whole outline is visible: levels 3 px either side of the first
    # crossings (beyond the blur), the inner one extrapolated linearly to the edge from 3 and
    # 4 px inside. On a partial arc it would move the centre: a level other than the end-level
    # shifts the motion-blurred top and bottom edges differently from the sharp sides.
    step = float(radii[1] - radii[0])
    if _native is not None:
        n_rays = d_row.size
        rows, cols, ids = np.empty(n_rays), np.empty(n_rays), np.empty(n_rays, np.intp)
        back3 = round(3.0 / step)
        n = _native.edge_scan(prof, n_rays, prof.shape[1], inside, d_row, d_col, ray_ids, grid.offsets_px,
                              radius_px, step, centre[0], centre[1], max_row_px, 0.9 * grid.d_row.size,
                              back3, round(4.0 / step), back3, rows, cols, ids)
        return rows[:n], cols[:n], ids[:n], n_rays
    # The ravel of a column slice is a copy: sorted in place.
    level = 0.5 * (fast_median(prof[:, :2].ravel(), overwrite=True) + fast_median(prof[:, -2:].ravel(), overwrite=True))
    idx, k, r_edge = _crossings(prof, radii, level, inside)
    rows = centre[0] + d_row[idx] * r_edge
    full = idx.size >= 0.9 * grid.d_row.size and not (rows >= max_row_px).any()
    if full:
        n_s = prof.shape[1]
        k3, k4 = np.maximum(k - round(3.0 / step), 0), np.maximum(k - round(4.0 / step), 0)
        k_out = np.minimum(k + 1 + round(3.0 / step), n_s - 1)
        in3, in4 = fast_median(prof[idx, k3], overwrite=True), fast_median(prof[idx, k4], overwrite=True)
        level = 0.5 * (in3 + 3.0 * (in3 - in4) + fast_median(prof[idx, k_out], overwrite=True))
        idx, k, r_edge = _crossings(prof, radii, level, inside)
        rows = centre[0] + d_row[idx] * r_edge
    cols = centre[1] + d_col[idx] * r_edge
    above_surface = rows < max_row_px
    if above_surface.all():
        return rows, cols, ray_ids[idx], int(d_row.size)
    return rows[above_surface], cols[above_surface], ray_ids[idx][above_surface], int(d_row.size)


def _crossings(
    prof: np.ndarray, radii: np.ndarray, level: float, inside: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outermost dark-to-bright crossing of ``level`` on each ray: the rays that have one, the
    sample index just inside it and its sub-sample radius (linear interpolation), px.

    Taking the last sample below the level on each ray, a bright specular core further in
    cannot create a crossing; rays that start bright or never turn bright are dropped.
    """
    below_reversed = prof[:, ::-1] < level  # each ray from its outer end: a C-contiguous mask
    n_s = below_reversed.shape[1]
    last_dark = n_s - 1 - below_reversed.argmax(axis=1)
    idx = (inside & below_reversed[:, -1] & (last_dark < n_s - 1)).nonzero()[0]
    k = last_dark[idx]
    flat = prof.ravel()  # prof is C-contiguous (a new array): a view
    at = idx * n_s + k
    p0 = flat[at]
    p1 = flat[at + 1]
    frac = (level - p0) / np.maximum(p1 - p0, 1e-6)
    # float32 fraction, float64 radius (explicitly: NumPy 1.x would keep the product float32)
    return idx, k, radii[k] + frac.astype(np.float64) * (radii[1] - radii[0])


def fast_median(values: np.ndarray, *, overwrite: bool = False) -> float:
    """Median of a small 1-D array (the upper median for an even count); much cheaper per call
    than :func:`numpy.median` for the few hundred values of one frame. ``overwrite``: sort
    ``values`` in place (a temporary the caller does not need) instead of a copy."""
    ordered = values if overwrite else np.sort(values)
    if overwrite:
        ordered.sort()
    return float(ordered[ordered.size // 2])


def taubin_circle(rows: np.ndarray, cols: np.ndarray) -> tuple[float, float, float]:
    """Algebraic circle fit of Taubin (1991), unbiased on partial arcs unlike Kasa's.

    Parameters
    ----------
    rows, cols : ndarray
        Points on (or near) the circle, px.

    Returns
    -------
    (row, col, radius) : tuple of float
        Centre and radius, px.

    Notes
    -----
    Newton's method on Taubin's characteristic polynomial, started at 0 (Chernov's TaubinNewton),
    on coordinates centred at the points' mean.

    Raises
    ------
    ZeroDivisionError
        If the points are degenerate (all on a line).
    """
    if _native is not None:
        fit = _native.taubin(np.ascontiguousarray(rows, float), np.ascontiguousarray(cols, float), rows.size)
        if fit is None:
            raise ZeroDivisionError("degenerate points in the Taubin circle fit")
        return fit
    return _taubin_circle_numpy(rows, cols)


def _taubin_circle_numpy(rows: np.ndarray, cols: np.ndarray) -> tuple[float, float, float]:
    """:func:`taubin_circle` in NumPy (the reference of tracking/_edgefit.c's ``taubin``)."""
    n = rows.size
    mr, mc = float(rows.sum()) / n, float(cols.sum()) / n
    xyz = np.empty((3, n))
    x, y, z = xyz
    np.subtract(cols, mc, out=x)
    np.subtract(rows, mr, out=y)
    np.multiply(x, x, out=z)
    z += y * y
    # All second moments in one product.
    (mxx, mxy, mxz), (_, myy, myz), (_, _, mzz) = ((xyz @ xyz.T) * (1.0 / n)).tolist()
    mz = mxx + myy
    cov_xy = mxx * myy - mxy * mxy
    a3 = 4.0 * mz
    a2 = -3.0 * mz * mz - mzz
    a1 = mzz * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz - mz * mz * mz
    a0 = mxz * mxz * myy + myz * myz * mxx - mzz * cov_xy - 2.0 * mxz * myz * mxy + mz * mz * cov_xy
    xn, yn = 0.0, np.inf
    for _ in range(20):
        y_old = yn
        yn = a0 + xn * (a1 + xn * (a2 + xn * a3))
        if abs(yn) > abs(y_old):
            xn = 0.0
            break
        x_old = xn
        xn = x_old - yn / (a1 + xn * (2.0 * a2 + 3.0 * xn * a3))
        if xn != 0.0 and abs((xn - x_old) / xn) < 1e-12:
            break
    det = xn * xn - xn * mz + cov_xy
    cx = (mxz * (myy - xn) - myz * mxy) / det / 2.0
    cy = (myz * (mxx - xn) - mxz * mxy) / det / 2.0
    return float(cy + mr), float(cx + mc), math.sqrt(cx * cx + cy * cy + mz)


def refine_circle(
    rows: np.ndarray, cols: np.ndarray, seed: tuple[float, float, float], *,
    shape_px: np.ndarray | None = None, n_iter: int = 5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Geometric circle fit: minimise the orthogonal distances with Tukey biweights.

    Parameters
    ----------
    rows, cols : ndarray
        Edge points, px.
    seed : (row, col, radius)
        Starting circle (the Taubin fit), px.
    shape_px : ndarray, optional
        Known deviation of the outline from a circle at each point (outward positive), px:
        the fit then places the granule's own shape, not a circle.
    n_iter : int
        Most Gauss-Newton iterations (2-3 from a Taubin seed reach the 1e-3 px step limit).

    Returns
    -------
    params : ndarray, (3,)
        Centre row, centre col, radius, px.
    cov : ndarray, (3, 3)
        Covariance of ``params``, px^2 (residual variance times the inverse normal matrix).
    weights : ndarray
        Final robust weight of every point (0 = rejected as an outlier).
    rms : float
        Weighted RMS residual, px.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the normal matrix is singular (all points on a line, or too few of them).
    """
    if _native is not None:
        n = rows.size
        weights, cov = np.empty(n), np.empty(9)
        shape = None if shape_px is None else np.ascontiguousarray(shape_px, float)
        fit = _native.refine(np.ascontiguousarray(rows, float), np.ascontiguousarray(cols, float), n, shape,
                             float(seed[0]), float(seed[1]), float(seed[2]), n_iter, weights, cov)
        if fit is None:
            raise np.linalg.LinAlgError("singular normal matrix in the circle fit")
        return np.array(fit[:3]), cov.reshape(3, 3), weights, fit[3]
    return _refine_circle_numpy(rows, cols, seed, shape_px=shape_px, n_iter=n_iter)


def _refine_circle_numpy(
    rows: np.ndarray, cols: np.ndarray, seed: tuple[float, float, float], *,
    shape_px: np.ndarray | None = None, n_iter: int = 5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`refine_circle` in NumPy (the reference of tracking/_edgefit.c's ``refine``)."""
    p0, p1, p2 = (float(v) for v in seed)
    # Rows 0-2: the negated Jacobian (d dist / d centre = -(unit vector), d / d radius = -1);
    # row 3: the residuals. One weighted product with its transpose gives the normal matrix
    # (columns 0-2) and the gradient (column 3).
    # The buffers of all iterations are allocated once.
    work = np.empty((4, rows.size))
    work[2] = 1.0
    dr, dc, resid = work[0], work[1], work[3]
    dist, w, spare = np.empty(rows.size), np.empty(rows.size), np.empty(rows.size)
    weighted = np.empty((3, rows.size))
    for it in range(n_iter):
        np.subtract(rows, p0, out=dr)
        np.subtract(cols, p1, out=dc)
        np.hypot(dr, dc, out=dist)
        dist += 1e-12
        np.subtract(dist, p2, out=resid)
        if shape_px is not None:
            resid -= shape_px
        # Tukey biweight with c = 4.685 robust sigmas; the 0.05 px floor keeps noise-free
        # synthetic edges from rejecting everything.
        scale = max(1.4826 * fast_median(np.abs(resid, out=spare), overwrite=True), 0.05)
        np.multiply(resid, 1.0 / (4.685 * scale), out=w)
        w *= w
        np.subtract(1.0, w, out=w)
        np.maximum(w, 0.0, out=w)
        w *= w
        work[:2] /= dist  # the unit vectors replace the differences
        np.multiply(work[:3], w, out=weighted)
        (a, b, c, g0), (_, e, f, g1), (_, _, i, g2) = (weighted @ work.T).tolist()
        inverse = _inverse_3x3(a, b, c, e, f, i)
        s0, s1, s2 = (row[0] * g0 + row[1] * g1 + row[2] * g2 for row in inverse)
        p0, p1, p2 = p0 + s0, p1 + s1, p2 + s2
        if max(abs(s0), abs(s1), abs(s2)) < 1e-3 or it == n_iter - 1:
            break
    # Covariance at the last linearisation (the final step is below 1e-3 px).
    dof = max(float(w.sum()) - 3.0, 1.0)
    var = float(w @ (resid * resid)) / dof
    return np.array([p0, p1, p2]), np.array(inverse) * var, w, math.sqrt(var)


def _inverse_3x3(a: float, b: float, c: float, e: float, f: float, i: float) -> list[list[float]]:
    """Inverse of the symmetric positive-definite matrix [[a, b, c], [b, e, f], [c, f, i]] by
    cofactors, in plain floats (a fraction of the cost of :func:`numpy.linalg.inv` for one
    small matrix per iteration).

    Raises
    ------
    numpy.linalg.LinAlgError
        If the matrix is singular (all points on a line, or too few of them).
    """
    co_a, co_b, co_c = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * co_a + b * co_b + c * co_c
    if not abs(det) > 1e-12 * abs(a * e * i):
        raise np.linalg.LinAlgError("singular normal matrix in the circle fit")
    k = 1.0 / det
    co_bf = (b * c - a * f) * k
    return [[co_a * k, co_b * k, co_c * k], [co_b * k, (a * i - c * c) * k, co_bf], [co_c * k, co_bf, (a * e - b * b) * k]]


def fit_granule(
    norm: np.ndarray,
    origin: tuple[float, float],
    centre: tuple[float, float],
    radius_px: float,
    grid: RayGrid,
    *,
    max_row_px: float = np.inf,
    excluded_half_angle_rad: float = 0.0,
    shape_px: np.ndarray | None = None,
    shape_below_arc: float | None = None,
    excluded_rows_px: tuple[float, float] | None = None,
) -> CircleFit | None:
    """Centre and radius of the granule in one region of interest.

    Parameters are those of :func:`edge_points`, and

    shape_px : ndarray, (n_rays,), optional
        The granule's known deviation from a circle per ray (see :func:`refine_circle`), px.
    shape_below_arc : float, optional
        Use ``shape_px`` only when a plain circle fitted to the same edge points has an arc
        fraction below this (a part of the outline only); None: always use it. The edge points
        are found once for both fits.
    excluded_rows_px : (float, float), optional
        Edge points with ``lo <= row < hi`` are not used (the film surface's band, when the arc
        inside a see-through film is used below it).

    Returns
    -------
    CircleFit or None
        None when fewer than ``MIN_EDGE_POINTS`` edge points are found or the fit diverges.
    """
    rows, cols, rays, _ = edge_points(
        norm, origin, centre, radius_px, grid, max_row_px=max_row_px,
        excluded_half_angle_rad=excluded_half_angle_rad,
    )
    if excluded_rows_px is not None:
        keep = (rows < excluded_rows_px[0]) | (rows >= excluded_rows_px[1])
        rows, cols, rays = rows[keep], cols[keep], rays[keep]
    if rows.size < MIN_EDGE_POINTS:
        return None
    try:
        seed = taubin_circle(rows, cols)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError):
        return None
    n_rays = grid.angles.size
    if shape_px is not None and shape_below_arc is not None and rows.size >= shape_below_arc * n_rays:
        # The whole outline may be in view: the plain circle decides.
        plain = _refined_fit(rows, cols, rays, seed, None, radius_px, n_rays)
        if plain is None or plain.arc_fraction >= shape_below_arc:
            return plain
    return _refined_fit(rows, cols, rays, seed, None if shape_px is None else shape_px[rays], radius_px, n_rays)


def _refined_fit(
    rows: np.ndarray, cols: np.ndarray, rays: np.ndarray, seed: tuple[float, float, float],
    shape_px: np.ndarray | None, radius_px: float, n_rays: int,
) -> CircleFit | None:
    """The geometric fit from a seed as a CircleFit; None if it fails or leaves the radius range."""
    try:
        params, cov, weights, rms = refine_circle(rows, cols, seed, shape_px=shape_px)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError):
        return None
    row, col, radius = params.tolist()
    if not (math.isfinite(row) and math.isfinite(col) and 0.5 * radius_px < radius < 2.0 * radius_px):
        return None
    errs = [math.sqrt(max(v, 0.0) + SYSTEMATIC_PX**2) for v in cov.diagonal().tolist()]
    n_used = int(np.count_nonzero(weights > 0))
    residuals = np.full(n_rays, np.nan)
    residuals[rays] = np.hypot(rows - row, cols - col) - radius
    return CircleFit(row, col, radius, errs[0], errs[1], errs[2], n_used, rms, n_used / max(n_rays, 1), residuals)


def coarse_find(
    norm: np.ndarray, *, max_row_px: float, stride: int = 4, subsampled: bool = False,
    seed_level: float | None = None,
) -> tuple[float, float, float] | None:
    """Rough centre and radius of the largest dark blob above ``max_row_px``.

    Parameters
    ----------
    norm : ndarray, (rows, cols)
        Background-normalised full frame (or, with ``subsampled``, its ``[::stride, ::stride]``
        or its ``stride``-px block means).
    max_row_px : float
        Only rows above this (the film surface) are searched, px of the full frame.
    stride : int
        Sub-sampling step; the result is good to about one ``stride``.
    subsampled : bool
        ``norm`` is already sub-sampled by ``stride`` (only those pixels were normalised).
    seed_level : float, optional
        Pixels below this level are candidates (see :func:`seed_level`): the largest connected
        set of them is the granule, and its outline is then taken at the level halfway between
        the background (1) and the blob's own darkest pixels, so that a granule of low contrast
        (only 10 % darker than the backlight) is found like an opaque one and a small darker
        object elsewhere (text, dust) does not set the level. None: 0.5 (an opaque granule).

    Returns
    -------
    (row, col, radius) or None
        From the blob's bounding box (a bright specular core does not move it), px; a blob cut
        by the frame's border (a granule entering the view) is completed from its chord. None
        if no blob of at least 3 x 3 sub-sampled pixels is found.
    """
    if subsampled:
        limit = int(max(min(max_row_px, stride * norm.shape[0]), 0))
        small = norm[: -(-limit // stride)]
    else:
        limit = int(max(min(max_row_px, norm.shape[0]), 0))
        small = norm[:limit:stride, ::stride]
    mask = (small < (0.5 if seed_level is None else seed_level)).astype(np.uint8)
    blob = _largest_component(mask)
    if blob is None:
        return None
    if seed_level is not None:
        half = 0.5 * (1.0 + float(small[blob].min()))
        blob = _largest_component((blob & (small < half)).astype(np.uint8))
        if blob is None:
            return None
    rows, cols = np.nonzero(blob)
    y0, x0 = int(rows.min()), int(cols.min())
    bh, bw = int(rows.max()) - y0 + 1, int(cols.max()) - x0 + 1
    if bw < 3 or bh < 3:
        return None
    width, height = stride * bw, stride * bh
    radius = 0.5 * width
    col = stride * (x0 + 0.5 * (bw - 1))
    row = stride * (y0 + 0.5 * (bh - 1))
    if y0 == 0 and bh < bw:
        # Cut by the top border: a circle through the chord's ends and the lowest point.
        radius = _radius_from_chord(width, height)
        row = height - radius
    elif (x0 == 0 or x0 + bw == small.shape[1]) and bw < bh:
        # Cut by a side border.
        radius = _radius_from_chord(height, width)
        col = width - radius if x0 == 0 else stride * x0 + radius
    elif bh < 0.8 * bw:
        # A blob cut by the search limit (the surface) is taller than its visible part.
        row = stride * y0 + radius
    return float(row), float(col), float(radius)


def _largest_component(mask: np.ndarray) -> np.ndarray | None:
    """The largest 8-connected set of a uint8 mask's nonzero pixels (the lowest label of those
    of equal size, as OpenCV numbers them), as a boolean image; None if the mask is empty.
    The labels alone and their sizes by counting: connectedComponentsWithStats took 5x longer
    on the coarse search's 64 x 128 px."""
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    if n < 2:
        return None
    return labels == 1 + int(np.argmax(np.bincount(labels.ravel(), minlength=n)[1:]))


def _radius_from_chord(chord_px: float, depth_px: float) -> float:
    """Radius of the circle whose segment of depth ``depth_px`` has a chord ``chord_px`` long;
    at least half the chord (a segment deeper than a half disc is bounded by its width)."""
    return max((depth_px**2 + 0.25 * chord_px**2) / (2.0 * depth_px), 0.5 * chord_px)


def seed_level(noise_norm: float, *, min_contrast: float = 0.04) -> float:
    """The level below which a background-normalised pixel may belong to the granule: darker
    than the backlight by ``min_contrast`` and by six noise sigmas.

    Parameters
    ----------
    noise_norm : float
        Temporal noise of one normalised (or block-averaged) pixel, fraction of the bright level.
    min_contrast : float
        Least darkening that counts (a granule 10 % darker than the backlight passes), fraction.

    Returns
    -------
    float
    """
    return 1.0 - max(min_contrast, 6.0 * noise_norm)
