"""Liquid-bridge neck between the granule and the film, and the time the bridge ruptures.

Everything works on the background-normalised image (1 = empty scene, 0 = opaque) in the gap
between the granule's lowest point and the film surface. Per row the bridge is the dark span
under the granule:

* its width is the distance between the outermost crossings of the half-deficit level (the
  level halfway between the background and the row's darkest value), interpolated to a
  fraction of a pixel. A liquid column acts as a cylindrical lens and may show a bright axis;
  the outermost crossings are not moved by it.
* its *deficit area* is the sum of (1 - normalised intensity) across the span, px. Blur spreads
  a thin filament but keeps its deficit area, so the area, not a binary mask, decides whether
  the bridge is still connected, and it measures necks too thin for two edges.

Coordinates: ``row_px`` grows downward, ``col_px`` to the right, pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tracking.scene import sorted_median

# Below this width the two edges of a neck blur into one dip and the half-deficit width stops
# following the true width (optics blur sigma ~1 px spreads an edge over ~2.5 px); narrower
# necks are measured from their deficit area.
EDGE_WIDTH_MIN_PX = 3.0
# Systematic part of an edge-based neck width: the optics blur of the hourglass-shaped neck and
# the interpolation of two edges; measured on the synthetic camera (0.03-0.1 px), px.
_EDGE_WIDTH_SYSTEMATIC_PX = 0.08
# Systematic part of a width from the deficit area (the opaque level borrowed from wider rows,
# the neck's shape along the rows): up to 0.2 px measured on the synthetic camera, px.
_AREA_WIDTH_SYSTEMATIC_PX = 0.15
# Connected means: in every row of the gap the deficit area exceeds this many noise sigmas.
CONNECTED_SIGMAS = 5.0
# A gap shorter than this (rows) lies wholly in the menisci at the bridge's top and foot: the
# bridge is seen but its neck width is not measured.
MIN_GAP_ROWS = 10
# A neck wider than FILAMENT_FROM_PX does not shrink below SNAP_FRACTION of its width within
# one frame (the simulator's fastest thinning is ~50 % per frame at the end): what such a jump
# leaves (remnant tips, a satellite droplet, a sub-pixel "filament") is a snapped bridge.
FILAMENT_FROM_PX = 4.0 * 3.0
SNAP_FRACTION = 0.35
# A neck section at least EDGE_WIDTH_MIN_PX wide whose darkest deficit is below this fraction
# of the bridge's opaque deficit was there for only part of the exposure: it broke meanwhile.
FADED_FRACTION = 0.5
# Deficit area of a row is summed over the dark span widened by this margin on each side (the
# blurred tails of the edges), px.
_SPAN_MARGIN_PX = 3


@dataclass(frozen=True)
class NeckMeasurement:
    """The bridge in one frame.

    Attributes
    ----------
    neck_px : float
        Narrowest full width of the bridge, px (NaN when not connected).
    neck_err_px : float
        One-sigma uncertainty of ``neck_px``, px.
    neck_row_px : float
        Row of the narrowest section, px.
    connected : bool
        True while a continuous dark path joins granule and film.
    min_area_px : float
        Smallest per-row deficit area in the gap (the filament's "darkness"), px.
    dark_deficit : float
        Median darkest deficit of the rows at least ``EDGE_WIDTH_MIN_PX`` wide (the bridge's
        opaque level, to convert the deficit area of a later thin neck to a width); NaN if none.
    top_width_px : float
        Widest of the bridge's three top rows (where it meets the granule), px; NaN if none
        has two edges. The granule fit leaves out the arc this wide.
    faded : bool
        The narrowest section is wide but pale: the bridge broke during this frame's exposure
        (a thin real filament is narrow *and* pale; a partly exposed neck keeps its width).
        ``connected`` is then False.
    """

    neck_px: float
    neck_err_px: float
    neck_row_px: float
    connected: bool
    min_area_px: float
    dark_deficit: float
    top_width_px: float = math.nan
    faded: bool = False


def measure_neck(
    norm: np.ndarray,
    origin: tuple[float, float],
    top_row_px: float,
    bottom_row_px: float,
    axis_col_px: float,
    half_window_px: float,
    noise: float,
    opaque_deficit: float,
    granule: tuple[float, float] | None = None,
) -> NeckMeasurement | None:
    """Neck width, neck row and connectedness of the bridge in one frame.

    Parameters
    ----------
    norm : ndarray, float32, (h, w)
        Background-normalised region of interest.
    origin : (float, float)
        Frame row and column of ``norm[0, 0]``, px.
    top_row_px, bottom_row_px : float
        The gap to search: just below the granule's lowest point and just above the film
        surface (meniscus excluded), px.
    axis_col_px : float
        Column of the bridge axis (the granule centre), px.
    half_window_px : float
        Half width of the column window searched around the axis, px.
    noise : float
        Noise of one normalised pixel (background noise / bright level).
    opaque_deficit : float
        Deficit (1 - normalised level) of the bridge's dark part, used to turn a thin neck's
        deficit area into a width.
    granule : (row, radius), optional
        Centre row and radius of the granule, px. A wide bridge wraps the granule's lower cap
        and its neck can lie beside the cap, above the gap: rows from half a radius below the
        centre down to the gap then count for the neck where the dark span is wider than the
        granule's chord by more than 2 px.

    Returns
    -------
    NeckMeasurement or None
        None when the gap is shorter than 2 rows (granule in or on the film).
    """
    r0 = int(math.ceil(top_row_px - origin[0]))
    r1 = int(math.floor(bottom_row_px - origin[0]))
    c0 = max(int(round(axis_col_px - half_window_px - origin[1])), 0)
    c1 = min(int(round(axis_col_px + half_window_px - origin[1])) + 1, norm.shape[1])
    r0, r1 = max(r0, 0), min(r1, norm.shape[0] - 1)
    if r1 - r0 < 1 or c1 - c0 < 5:
        return None
    deficit = 1.0 - norm[r0: r1 + 1, c0:c1].astype(np.float64)
    widths, areas, peaks, sigma_area = _row_widths_and_areas(deficit, noise)
    wide = np.isfinite(widths) & (np.nan_to_num(widths) >= EDGE_WIDTH_MIN_PX)
    dark = float(sorted_median(peaks[wide])) if wide.any() else math.nan
    top = widths[:3][np.isfinite(widths[:3])]
    top_w = float(top.max()) if top.size else math.nan
    # Smooth the area over 3 rows: a row's noise must not break (or make) a connection.
    kernel = np.ones(3) / 3.0
    smooth = np.convolve(np.pad(areas, 1, mode="edge"), kernel, mode="valid")
    i_min = int(np.argmin(smooth))
    min_area = float(smooth[i_min])
    connected = min_area > CONNECTED_SIGMAS * sigma_area / math.sqrt(3.0)
    row = origin[0] + r0 + i_min
    if not connected:
        return NeckMeasurement(math.nan, math.nan, float(row), False, min_area, dark, top_w)
    if widths[i_min] >= EDGE_WIDTH_MIN_PX and peaks[i_min] < FADED_FRACTION * opaque_deficit:
        return NeckMeasurement(math.nan, math.nan, float(row), False, min_area, dark, top_w, faded=True)
    if r1 - r0 + 1 < MIN_GAP_ROWS:
        # Connected, but every row is still in the menisci at the top and the foot.
        return NeckMeasurement(math.nan, math.nan, float(row), True, min_area, dark, top_w)
    first_row = r0
    if granule is not None:
        cap_widths, first_row = _cap_widths(norm, origin, granule, r0, c0, c1, noise)
        widths = np.concatenate([cap_widths, widths])
    valid = np.isfinite(widths)
    if valid.any():
        i_edge = int(np.nanargmin(np.where(valid, widths, np.nan)))
        if widths[i_edge] >= EDGE_WIDTH_MIN_PX:
            # Two independent edge crossings, each good to ~noise / slope (slope ~0.4 / px),
            # plus the systematic part.
            err = math.hypot(math.sqrt(2.0) * noise / 0.4, _EDGE_WIDTH_SYSTEMATIC_PX)
            return NeckMeasurement(float(widths[i_edge]), err,
                                   float(origin[0] + first_row + i_edge), True, min_area, dark, top_w)
    # The width of a thin neck: the smallest single-row area around the smoothed minimum (the
    # 3-row mean would mix in the wider rows of a short filament).
    near = areas[max(i_min - 1, 0): i_min + 2]
    width = float(near.min()) / max(opaque_deficit, 0.05)
    err = math.hypot(sigma_area / max(opaque_deficit, 0.05), _AREA_WIDTH_SYSTEMATIC_PX)
    return NeckMeasurement(width, float(err), float(row), True, min_area, dark, top_w)


def _cap_widths(
    norm: np.ndarray, origin: tuple[float, float], granule: tuple[float, float], r0: int, c0: int, c1: int,
    noise: float,
) -> tuple[np.ndarray, int]:
    """Bridge widths beside the granule's lower cap (NaN where the granule's chord dominates)
    for the ROI rows from half a radius below the centre to ``r0``; and the first such row."""
    row_c, radius = granule
    first = max(int(math.ceil(row_c + 0.5 * radius - origin[0])), 0)
    if first >= r0:
        return np.empty(0), r0
    widths = _row_widths_and_areas(1.0 - norm[first:r0, c0:c1].astype(np.float64), noise)[0]
    height = (np.arange(first, r0) + origin[0]) - row_c
    chord = 2.0 * np.sqrt(np.clip(radius * radius - height * height, 0.0, None))
    return np.where(widths > chord + 2.0, widths, np.nan), first


def _row_widths_and_areas(
    deficit: np.ndarray, noise: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Per row: half-deficit width (NaN if no clear dip), deficit area over the dark span and
    darkest deficit; and the noise sigma of one row's area."""
    n_rows, n_cols = deficit.shape
    peak_col = np.argmax(deficit, axis=1)
    peak = deficit[np.arange(n_rows), peak_col]
    half = 0.5 * peak
    above = deficit >= half[:, None]
    left = np.argmax(above, axis=1)
    right = n_cols - 1 - np.argmax(above[:, ::-1], axis=1)
    idx = np.arange(n_rows)
    # Sub-pixel crossings by linear interpolation with the outside neighbour.
    ok = (left > 0) & (right < n_cols - 1) & (peak > 6.0 * noise)
    lft = np.where(ok, left, 1)
    rgt = np.where(ok, right, n_cols - 2)
    d_in_l, d_out_l = deficit[idx, lft], deficit[idx, lft - 1]
    d_in_r, d_out_r = deficit[idx, rgt], deficit[idx, rgt + 1]
    x_left = lft - (d_in_l - half) / np.maximum(d_in_l - d_out_l, 1e-9)
    x_right = rgt + (d_in_r - half) / np.maximum(d_in_r - d_out_r, 1e-9)
    widths = np.where(ok, x_right - x_left, np.nan)
    # Deficit area over the span widened by the blur margin (or around the peak if no span).
    lo = np.clip(np.where(ok, left, peak_col) - _SPAN_MARGIN_PX, 0, n_cols - 1)
    hi = np.clip(np.where(ok, right, peak_col) + _SPAN_MARGIN_PX, 0, n_cols - 1)
    cums = np.concatenate([np.zeros((n_rows, 1)), np.cumsum(deficit, axis=1)], axis=1)
    areas = cums[idx, hi + 1] - cums[idx, lo]
    n_span = float(sorted_median(hi - lo + 1))
    return widths, areas, peak, noise * math.sqrt(n_span)


def continues_bridge(previous_neck_px: float, neck: NeckMeasurement) -> bool:
    """Whether a connected measurement continues the bridge of the frame before.

    Parameters
    ----------
    previous_neck_px : float
        Neck width in the previous frame, px (NaN if not measured).
    neck : NeckMeasurement
        This frame's measurement.

    Returns
    -------
    bool
        False when the neck is below ``SNAP_FRACTION`` of a previous neck wider than
        ``FILAMENT_FROM_PX``: the bridge snapped in between.
    """
    if not (neck.connected and math.isfinite(neck.neck_px) and math.isfinite(previous_neck_px)):
        return True
    return not (previous_neck_px > FILAMENT_FROM_PX and neck.neck_px < SNAP_FRACTION * previous_neck_px)


@dataclass(frozen=True)
class RuptureEstimate:
    """When the bridge ruptured.

    Attributes
    ----------
    frame : int
        First frame without a connected bridge.
    t_s : float
        Sub-frame rupture time, s.
    t_err_s : float
        One-sigma uncertainty of ``t_s``, s.
    """

    frame: int
    t_s: float
    t_err_s: float


def find_rupture(
    frames: np.ndarray, times_s: np.ndarray, neck_px: np.ndarray, connected: np.ndarray,
    faded: np.ndarray | None = None, *, persist: int = 2,
) -> RuptureEstimate | None:
    """Rupture frame and sub-frame rupture time from the neck-thinning history.

    Parameters
    ----------
    frames : ndarray of int
        Analysed frame numbers (increasing).
    times_s : ndarray
        Their times, s.
    neck_px : ndarray
        Neck width per analysed frame, px (NaN where not connected or not searched).
    connected : ndarray of bool
        Whether a connected bridge was seen in each frame.
    faded : ndarray of bool, optional
        Frames whose bridge broke during the exposure (:attr:`NeckMeasurement.faded`).
    persist : int
        Frames the bridge must stay broken (or to the end of the record) to count as ruptured;
        a single noisy frame is not a rupture.

    Returns
    -------
    RuptureEstimate or None
        None if the bridge was never connected in two consecutive frames or never ruptured.

    Notes
    -----
    If the first broken frame is faded, the rupture happened during its exposure, which is
    centred on its time stamp and at most one frame interval long: the estimate is its time,
    with the standard deviation of a uniform distribution over one interval.
    Otherwise the bridge ruptured between the last connected frame (time t0) and the first
    broken one (t1). A straight line through the last three neck widths measured from two edges
    (at least ``EDGE_WIDTH_MIN_PX``; thinner ones read too wide under blur) is extrapolated to
    zero width; if that instant falls inside (t0, t1) it is the estimate, with the line's
    scatter but at least a fifth of a frame (the neck need not thin linearly to the end). When
    exactly one thin (area-measured) frame came last, it may be the exposure during which the
    neck vanished: then the zero may also lie between the last edge-measured frame and the
    end of that frame's exposure (at most half an interval after its time stamp). A filament
    that lingers for two frames or more is never cut short this way. Otherwise
    (the neck snapped at a finite width) the midpoint is used, with the standard deviation of a
    uniform distribution over the interval, (t1 - t0) / sqrt(12).
    """
    conn = np.asarray(connected, bool)
    for i in range(2, conn.size):
        if not (conn[i - 1] and conn[i - 2]) or conn[i]:
            continue
        after = conn[i: i + persist]
        if after.any():
            continue
        t0, t1 = float(times_s[i - 1]), float(times_s[i])
        t_mid, err_mid = 0.5 * (t0 + t1), (t1 - t0) / math.sqrt(12.0)
        if faded is not None and faded[i]:
            return RuptureEstimate(int(frames[i]), t1, err_mid)
        tt, ww = np.asarray(times_s[:i], float), np.asarray(neck_px[:i], float)
        edge = np.nonzero(np.isfinite(ww) & (ww >= EDGE_WIDTH_MIN_PX))[0][-3:]
        thin_run = i - 1 - edge[-1] if edge.size else 0
        lo, hi = (float(tt[edge[-1]]), t0 + 0.5 * (t1 - t0)) if thin_run == 1 else (t0, t1)
        if edge.size == 3 and edge[0] >= i - 5 and np.ptp(ww[edge]) > 0:
            slope, icpt = np.polyfit(tt[edge], ww[edge], 1)
            if slope < 0:
                t_zero = -icpt / slope
                if lo < t_zero < hi:
                    resid = ww[edge] - (slope * tt[edge] + icpt)
                    err = max(float(np.sqrt(np.sum(resid**2))) / abs(slope), 0.2 * (t1 - t0))
                    return RuptureEstimate(int(frames[i]), float(t_zero), min(err, err_mid))
        return RuptureEstimate(int(frames[i]), t_mid, err_mid)
    return None
