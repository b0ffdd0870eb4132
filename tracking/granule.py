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

from dataclasses import dataclass

import cv2
import numpy as np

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
        # Sample offsets along every ray (float32), so a frame needs one addition per axis.
        object.__setattr__(self, "_row_offsets", (self.d_row[:, None] * self.offsets_px[None, :]).astype(np.float32))
        object.__setattr__(self, "_col_offsets", (self.d_col[:, None] * self.offsets_px[None, :]).astype(np.float32))

    @classmethod
    def make(cls, n_rays: int, half_width_px: float, step_px: float = 0.5) -> "RayGrid":
        """Rays evenly spaced in angle (the first half a step off straight down) and samples
        every ``step_px`` over +-``half_width_px`` around the predicted radius."""
        angles = (np.arange(n_rays) + 0.5) * (2.0 * np.pi / n_rays)
        n_half = int(np.ceil(half_width_px / step_px))
        from_down = np.abs(np.angle(np.exp(1j * angles)))
        return cls(angles, np.arange(-n_half, n_half + 1) * step_px, np.cos(angles), np.sin(angles), from_down)


def edge_points(
    norm: np.ndarray,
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
    norm : ndarray, float32, (h, w)
        Background-normalised region of interest (1 = empty scene, 0 = opaque).
    origin : (float, float)
        Row and column of ``norm[0, 0]`` in the frame, px.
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
    d_row, d_col = grid.d_row, grid.d_col
    row_off, col_off = grid._row_offsets, grid._col_offsets
    ray_ids = np.arange(d_row.size)
    if excluded_half_angle_rad > 0:
        keep = grid.from_down_rad >= excluded_half_angle_rad
        d_row, d_col, ray_ids = d_row[keep], d_col[keep], ray_ids[keep]
        row_off, col_off = row_off[keep], col_off[keep]
    radii = radius_px + grid.offsets_px
    h, w = norm.shape
    base_row = ((centre[0] - origin[0]) + d_row * radius_px).astype(np.float32)
    base_col = ((centre[1] - origin[1]) + d_col * radius_px).astype(np.float32)
    map_row = row_off + base_row[:, None]
    map_col = col_off + base_col[:, None]
    # A ray is a straight segment: it lies in the region iff both its ends do.
    lo_r, hi_r = np.minimum(map_row[:, 0], map_row[:, -1]), np.maximum(map_row[:, 0], map_row[:, -1])
    lo_c, hi_c = np.minimum(map_col[:, 0], map_col[:, -1]), np.maximum(map_col[:, 0], map_col[:, -1])
    inside = (lo_r >= 0) & (hi_r <= h - 1) & (lo_c >= 0) & (hi_c <= w - 1)
    prof = cv2.remap(norm, map_col, map_row, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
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
    level = 0.5 * (fast_median(prof[:, :2].ravel()) + fast_median(prof[:, -2:].ravel()))
    idx, k, r_edge = _crossings(prof, radii, level, inside)
    full = idx.size >= 0.9 * grid.d_row.size and not np.any(centre[0] + d_row[idx] * r_edge >= max_row_px)
    if full:
        n_s = prof.shape[1]
        k3, k4 = np.maximum(k - round(3.0 / step), 0), np.maximum(k - round(4.0 / step), 0)
        k_out = np.minimum(k + 1 + round(3.0 / step), n_s - 1)
        in3, in4 = fast_median(prof[idx, k3]), fast_median(prof[idx, k4])
        level = 0.5 * (in3 + 3.0 * (in3 - in4) + fast_median(prof[idx, k_out]))
        idx, k, r_edge = _crossings(prof, radii, level, inside)
    rows = centre[0] + d_row[idx] * r_edge
    cols = centre[1] + d_col[idx] * r_edge
    above_surface = rows < max_row_px
    return rows[above_surface], cols[above_surface], ray_ids[idx][above_surface], int(d_row.size)


def _crossings(
    prof: np.ndarray, radii: np.ndarray, level: float, inside: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outermost dark-to-bright crossing of ``level`` on each ray: the rays that have one, the
    sample index just inside it and its sub-sample radius (linear interpolation), px.

    Taking the last sample below the level on each ray, a bright specular core further in
    cannot create a crossing; rays that start bright or never turn bright are dropped.
    """
    below = prof < level
    n_s = below.shape[1]
    last_dark = n_s - 1 - np.argmax(below[:, ::-1], axis=1)
    idx = np.nonzero(inside & below[:, 0] & (last_dark < n_s - 1))[0]
    k = last_dark[idx]
    p0 = prof[idx, k]
    p1 = prof[idx, k + 1]
    frac = (level - p0) / np.maximum(p1 - p0, 1e-6)
    return idx, k, radii[k] + frac * (radii[1] - radii[0])


def fast_median(values: np.ndarray) -> float:
    """Median of a small 1-D array (the upper median for an even count); much cheaper per call
    than :func:`numpy.median` for the few hundred values of one frame."""
    ordered = np.sort(values)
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
    """
    mr, mc = rows.mean(), cols.mean()
    x, y = cols - mc, rows - mr
    xyz = np.stack([x, y, x * x + y * y])
    moments = (xyz @ xyz.T) / rows.size  # all second moments in one product
    mxx, myy, mxy = moments[0, 0], moments[1, 1], moments[0, 1]
    mxz, myz, mzz = moments[0, 2], moments[1, 2], moments[2, 2]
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
    return float(cy + mr), float(cx + mc), float(np.sqrt(cx * cx + cy * cy + mz))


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
    """
    p = np.array(seed, dtype=float)
    jac = np.empty((rows.size, 3))
    jac[:, 2] = -1.0
    shape = 0.0 if shape_px is None else shape_px
    for it in range(n_iter):
        dr, dc = rows - p[0], cols - p[1]
        dist = np.hypot(dr, dc) + 1e-12
        resid = dist - p[2] - shape
        # Tukey biweight with c = 4.685 robust sigmas; the 0.05 px floor keeps noise-free
        # synthetic edges from rejecting everything.
        scale = max(1.4826 * fast_median(np.abs(resid)), 0.05)
        u2 = np.square(resid * (1.0 / (4.685 * scale)))
        w = np.square(np.maximum(1.0 - u2, 0.0))
        np.divide(dr, dist, out=jac[:, 0])
        np.divide(dc, dist, out=jac[:, 1])
        jac[:, :2] *= -1.0
        jw = jac * w[:, None]
        inverse = _inverse_3x3(jac.T @ jw)
        step = inverse @ -(jw.T @ resid)
        p += step
        if np.abs(step).max() < 1e-3 or it == n_iter - 1:
            break
    # Covariance at the last linearisation (the final step is below 1e-3 px).
    dof = max(float(w.sum()) - 3.0, 1.0)
    var = float((w * resid * resid).sum()) / dof
    return p, inverse * var, w, float(np.sqrt(var))


def _inverse_3x3(m: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive-definite 3 x 3 matrix by cofactors (a fraction of the
    cost of :func:`numpy.linalg.inv` for one small matrix per frame).

    Raises
    ------
    numpy.linalg.LinAlgError
        If the matrix is singular (all points on a line, or too few of them).
    """
    (a, b, c), (_, e, f), (_, _, i) = m.tolist()
    co_a, co_b, co_c = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * co_a + b * co_b + c * co_c
    if not abs(det) > 1e-12 * abs(a * e * i):
        raise np.linalg.LinAlgError("singular normal matrix in the circle fit")
    inv = [[co_a, co_b, co_c], [co_b, a * i - c * c, b * c - a * f], [co_c, b * c - a * f, a * e - b * b]]
    return np.array(inv) / det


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
) -> CircleFit | None:
    """Centre and radius of the granule in one region of interest.

    Parameters are those of :func:`edge_points`, and ``shape_px`` (n_rays,): the granule's
    known deviation from a circle per ray (see :func:`refine_circle`), px.

    Returns
    -------
    CircleFit or None
        None when fewer than ``MIN_EDGE_POINTS`` edge points are found or the fit diverges.
    """
    rows, cols, rays, _ = edge_points(
        norm, origin, centre, radius_px, grid, max_row_px=max_row_px,
        excluded_half_angle_rad=excluded_half_angle_rad,
    )
    if rows.size < MIN_EDGE_POINTS:
        return None
    try:
        seed = taubin_circle(rows, cols)
        params, cov, weights, rms = refine_circle(
            rows, cols, seed, shape_px=None if shape_px is None else shape_px[rays])
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError):
        return None
    if not np.all(np.isfinite(params)) or not (0.5 * radius_px < params[2] < 2.0 * radius_px):
        return None
    errs = np.sqrt(np.clip(np.diag(cov), 0.0, None) + SYSTEMATIC_PX**2)
    n_used = int((weights > 0).sum())
    residuals = np.full(grid.angles.size, np.nan)
    residuals[rays] = np.hypot(rows - params[0], cols - params[1]) - params[2]
    return CircleFit(
        float(params[0]), float(params[1]), float(params[2]), float(errs[0]), float(errs[1]),
        float(errs[2]), n_used, rms, n_used / max(grid.angles.size, 1), residuals,
    )


def coarse_find(norm: np.ndarray, *, max_row_px: float, stride: int = 4) -> tuple[float, float, float] | None:
    """Rough centre and radius of the largest dark blob above ``max_row_px``.

    Parameters
    ----------
    norm : ndarray, (rows, cols)
        Background-normalised full frame.
    max_row_px : float
        Only rows above this (the film surface) are searched, px.
    stride : int
        Sub-sampling step; the result is good to about one ``stride``.

    Returns
    -------
    (row, col, radius) or None
        From the blob's bounding box (a bright specular core does not move it), px; None if no
        blob of at least 3 x 3 sub-sampled pixels is found.
    """
    limit = int(max(min(max_row_px, norm.shape[0]), 0))
    small = norm[:limit:stride, ::stride]
    mask = (small < 0.5).astype(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x0, y0, bw, bh, area = stats[best]
    if bw < 3 or bh < 3:
        return None
    radius = 0.5 * stride * bw
    col = stride * (x0 + 0.5 * (bw - 1))
    # A blob cut by the search limit (the surface) is taller than its visible part.
    row = stride * (y0 + 0.5 * (bh - 1)) if bh >= 0.8 * bw else stride * y0 + radius
    return float(row), float(col), float(radius)
