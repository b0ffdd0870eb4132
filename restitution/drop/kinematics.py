"""Pixels -> SI: the one unit boundary between a Track and the physics of a drop.

Everything downstream of :func:`to_physical` is SI (m, s, m/s). The paper's
convention for the displacement is used throughout: ``x`` is the granule
centre's *downward* displacement, ``x = 0`` when the granule's lowest point
reaches the liquid surface, ``x = h_s`` at wall contact, ``x < 0`` above the
surface. For a dry wall the surface is the wall, so ``x = 0`` at wall contact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from restitution.errors import KinematicsError

if TYPE_CHECKING:
    from tracking.track import TrackMeta

#: Track columns the kinematics need (CONTRACTS.md section 4)
REQUIRED_TRACK_COLUMNS = ("frame", "t_s", "row_px", "radius_px", "quality")

#: half-width (samples) of the local quadratic used for the smoothed derivative v(x)
VELOCITY_HALF_WIDTH = 2


@dataclass(frozen=True)
class ScaleCalibration:
    """The image scale of one recording.

    Attributes
    ----------
    m_per_px : float
        Scale, m per pixel.
    m_per_px_err : float
        One-sigma uncertainty of the scale, m per pixel (0 when given by the user or metadata).
    source : str
        ``"given"`` (CLI/sidecar ``mm_per_px``) or ``"diameter"`` (calibrated from the known
        granule diameter and the measured free-flight radius).
    """

    m_per_px: float
    m_per_px_err: float
    source: str


@dataclass(frozen=True)
class Kinematics:
    """The physical view of one tracked drop.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per usable frame: ``frame``, ``t_s``, ``x_m`` (paper's displacement),
        ``x_err_m`` (one-sigma), ``v_m_s`` (smoothed derivative, positive downward),
        ``neck_m`` (full neck width, NaN without a bridge), ``bridge``, ``in_film``,
        ``touching_wall`` (bool), ``quality`` (str).
    scale : ScaleCalibration
        Image scale used.
    radius_m : float
        Granule radius measured in free flight, m.
    layer_thickness_m : float
        Film thickness seen in the image (wall row minus surface row), m; 0 for a dry wall.
    dry : bool
        True when the tracker saw no liquid film.
    rupture_t_s, rupture_t_err_s : float
        Bridge rupture time from frame 0 and its one-sigma error, s (NaN when none was seen).
    """

    table: pd.DataFrame
    scale: ScaleCalibration
    radius_m: float
    layer_thickness_m: float
    dry: bool
    rupture_t_s: float
    rupture_t_err_s: float


def _positive_or_none(value: float | None, name: str) -> float | None:
    if value is None:
        return None
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise KinematicsError(f"{name} must be a positive number, got {value!r}")
    return value


def calibrate_scale(
    meta: TrackMeta, *, mm_per_px: float | None = None, granule_diameter_mm: float | None = None,
    granule_diameter_err_mm: float | None = None,
) -> ScaleCalibration:
    """Return the image scale: the given ``mm_per_px`` or one calibrated from the granule diameter.

    Parameters
    ----------
    meta : tracking.track.TrackMeta
        Tracker summary; ``radius_free_px`` and ``radius_free_err_px`` are used for calibration.
    mm_per_px : float, optional
        Known scale, mm per pixel. Takes precedence.
    granule_diameter_mm : float, optional
        Known granule diameter, mm; used when ``mm_per_px`` is None.
    granule_diameter_err_mm : float, optional
        One-sigma spread of the granules' diameter (a batch's nominal diameter is each granule's
        only within it, e.g. 1.75 +- 0.05 mm), mm: added in quadrature to the scale's error.

    Returns
    -------
    ScaleCalibration
        Scale in m per pixel with its uncertainty and source.

    Raises
    ------
    KinematicsError
        When neither value is given, a value is not positive, or the tracker measured no radius.
    """
    mm_per_px = _positive_or_none(mm_per_px, "mm_per_px")
    granule_diameter_mm = _positive_or_none(granule_diameter_mm, "granule_diameter_mm")
    if mm_per_px is not None:
        return ScaleCalibration(m_per_px=mm_per_px * 1e-3, m_per_px_err=0.0, source="given")
    if granule_diameter_mm is None:
        raise KinematicsError(
            "no image scale: give mm_per_px (CLI --mm-per-px or sidecar) or the granule "
            "diameter (--diameter-mm or sidecar granule_diameter_mm) to calibrate from"
        )
    radius_px = float(meta.radius_free_px)
    if not np.isfinite(radius_px) or radius_px <= 0:
        raise KinematicsError("cannot calibrate the scale: the tracker measured no free-flight radius")
    radius_err_px = float(meta.radius_free_err_px) if np.isfinite(meta.radius_free_err_px) else 0.0
    m_per_px = granule_diameter_mm * 1e-3 / (2.0 * radius_px)
    spread = float(granule_diameter_err_mm) / granule_diameter_mm if granule_diameter_err_mm else 0.0
    return ScaleCalibration(
        m_per_px=m_per_px, m_per_px_err=m_per_px * float(np.hypot(radius_err_px / radius_px, spread)),
        source="diameter",
    )


#: Granule diameters this project measures, mm: outside, the scale is in other units.
PHYSICAL_DIAMETER_MM = (0.01, 100.0)


def _require_physical_size(diameter_mm: float, scale: ScaleCalibration) -> None:
    """Refuse a granule no lab drops (a 1.75 mm granule at 25 mm/px reads 1.75 m), naming the
    likely wrong unit of the scale."""
    low, high = PHYSICAL_DIAMETER_MM
    if not np.isfinite(diameter_mm) or low <= diameter_mm <= high:
        return
    raise KinematicsError(
        f"the granule measures {diameter_mm:.4g} mm across at {scale.m_per_px * 1e3:.4g} mm/px: not physical "
        f"(expected {low:g} to {high:g} mm); the scale is probably in other units (um/px given as mm/px, or "
        "the reverse): give mm_per_px in millimetres per pixel, e.g. 0.025"
    )


def smoothed_velocity(t_s: np.ndarray, x_m: np.ndarray, half_width: int = VELOCITY_HALF_WIDTH) -> np.ndarray:
    """Derivative of ``x(t)`` from a local quadratic over ``2 * half_width + 1`` samples.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times, s, increasing (need not be uniform).
    x_m : ndarray, shape (n,)
        Displacement, m.
    half_width : int
        Neighbours on each side used for each local fit.

    Returns
    -------
    ndarray, shape (n,)
        dx/dt, m/s; NaN when fewer than three samples exist.

    Notes
    -----
    Sample ``i`` takes the ``2 * half_width + 1`` samples around it (shifted inwards at the
    ends). All windows are fitted at once: the normal equations of each in its own centred,
    scaled time ``u = (t - mean) / max|t - mean|`` (well conditioned there), solved as one
    stacked 3 x 3 system; the same derivative as a quadratic :func:`numpy.polyfit` of each
    window to rounding.
    """
    t_s, x_m = np.asarray(t_s, dtype=float), np.asarray(x_m, dtype=float)
    n = len(t_s)
    if n < 3:
        return np.full(n, np.nan)
    width = min(n, 2 * half_width + 1)
    windows = np.clip(np.arange(n) - half_width, 0, n - width)[:, None] + np.arange(width)
    t, x = t_s[windows], x_m[windows]
    centre = t.mean(axis=1, keepdims=True)
    span = np.abs(t - centre).max(axis=1, keepdims=True)
    u = (t - centre) / span
    powers = u[:, :, None] ** np.arange(5)  # (n, width, 5): u^0 .. u^4
    moments = powers.sum(axis=1)
    normal = moments[:, [[0, 1, 2], [1, 2, 3], [2, 3, 4]]]
    rhs = np.einsum("nw,nwk->nk", x - x.mean(axis=1, keepdims=True), powers[:, :, :3])
    coeffs = np.linalg.solve(normal, rhs[:, :, None])[:, :, 0]
    u_at = (t_s - centre[:, 0]) / span[:, 0]
    return (coeffs[:, 1] + 2.0 * coeffs[:, 2] * u_at) / span[:, 0]


def to_physical(
    track: pd.DataFrame,
    meta: TrackMeta,
    *,
    mm_per_px: float | None = None,
    granule_diameter_mm: float | None = None,
    granule_diameter_err_mm: float | None = None,
) -> Kinematics:
    """Convert a Track (pixels, frames) into the paper's kinematics (SI).

    Parameters
    ----------
    track : pandas.DataFrame
        Track table of :func:`tracking.track.track_recording` (CONTRACTS.md section 4). Rows
        whose ``quality`` is ``"lost"`` or whose ``row_px`` is NaN are dropped.
    meta : tracking.track.TrackMeta
        Tracker summary: the surface line (``surface_row_px``, ``tilt_rad``, ``col_ref_px``:
        evaluated at the granule's column, :meth:`~tracking.track.TrackMeta.surface_row_at`),
        ``wall_row_px``, ``radius_free_px``, ``dry``, ``rupture_t_s``, ``rupture_t_err_s``.
    mm_per_px : float, optional
        Known scale, mm per pixel.
    granule_diameter_mm : float, optional
        Known granule diameter, mm, to calibrate the scale when ``mm_per_px`` is None.
    granule_diameter_err_mm : float, optional
        Spread of the granules' diameter, mm (see :func:`calibrate_scale`).

    Returns
    -------
    Kinematics
        The SI table and the drop's constants.

    Notes
    -----
    Units in: pixels (row index growing downward, pixel centres at integer rows) and
    seconds. Units out: metres and seconds. With ``R`` the free-flight radius,
    ``x = (row_px + R - surface_row(col_px)) * m_per_px``, so ``x = 0`` when the granule's
    lowest point is on the surface line.
    """
    missing = [c for c in REQUIRED_TRACK_COLUMNS if c not in track.columns]
    if missing:
        raise KinematicsError(f"track table lacks the columns {missing}")
    if meta.static:
        seen = track[track["quality"] != "lost"]
        raise KinematicsError(
            f"the tracked dark object (row {seen['row_px'].median():.0f}, col {seen['col_px'].median():.0f} px, "
            f"radius {seen['radius_px'].median():.1f} px) moves only {meta.moved_px:.2f} px over frames "
            f"{int(seen['frame'].iloc[0])}-{int(seen['frame'].iloc[-1])}: a static object of the scene (dust, "
            "text, a holder) or a granule at rest throughout, not a falling granule; no drop to analyse"
        )
    scale = calibrate_scale(meta, mm_per_px=mm_per_px, granule_diameter_mm=granule_diameter_mm,
                            granule_diameter_err_mm=granule_diameter_err_mm)
    radius_px = float(meta.radius_free_px)
    if not np.isfinite(radius_px):
        radius_px = float(np.nanmedian(track["radius_px"]))
    _require_physical_size(2.0 * radius_px * scale.m_per_px * 1e3, scale)
    surface_row = float(meta.surface_row_px)
    if not np.isfinite(surface_row):
        raise KinematicsError("the tracker found no film surface / wall line (surface_row_px is NaN)")

    t_all = track["t_s"].to_numpy(dtype=float)
    usable = np.flatnonzero((track["quality"].to_numpy(dtype=object) != "lost")
                            & ~np.isnan(track["row_px"].to_numpy(dtype=float)) & ~np.isnan(t_all))
    rows = usable[np.argsort(t_all[usable])]  # the usable rows in time order (as DataFrame.sort_values)

    def column(name: str, default: Any, dtype: Any) -> np.ndarray:
        """The Track's column ``name`` at ``rows`` (``default`` throughout when it has none)."""
        if name not in track.columns:
            return np.full(len(rows), default, dtype=dtype)
        values = track[name].fillna(False) if dtype is bool else track[name]
        return values.to_numpy(dtype=dtype)[rows]

    s = scale.m_per_px
    surface = np.full(len(rows), surface_row)
    if "col_px" in track.columns:
        tilted = meta.surface_row_at(column("col_px", np.nan, float))
        surface = np.where(np.isfinite(tilted), tilted, surface)  # no column or no tilt: the level line
    x_m = (column("row_px", np.nan, float) + radius_px - surface) * s
    t_s = t_all[rows]
    table = pd.DataFrame(
        {
            "frame": track["frame"].to_numpy()[rows],
            "t_s": t_s,
            "x_m": x_m,
            "x_err_m": column("row_err_px", np.nan, float) * s,
            "v_m_s": smoothed_velocity(t_s, x_m),
            "neck_m": column("neck_px", np.nan, float) * s,
            "bridge": column("bridge", False, bool),
            "in_film": column("in_film", False, bool),
            "touching_wall": column("touching_wall", False, bool),
            "quality": column("quality", "", object),
        }
    )
    layer_px = float(meta.wall_row_px) - surface_row
    rupture_t = float(meta.rupture_t_s) if meta.rupture_t_s is not None else np.nan
    rupture_err = float(meta.rupture_t_err_s) if meta.rupture_t_err_s is not None else np.nan
    return Kinematics(
        table=table,
        scale=scale,
        radius_m=radius_px * s,
        layer_thickness_m=max(layer_px, 0.0) * s if np.isfinite(layer_px) else np.nan,
        dry=bool(meta.dry),
        rupture_t_s=rupture_t,
        rupture_t_err_s=rupture_err,
    )
