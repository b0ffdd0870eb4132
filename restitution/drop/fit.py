"""Approach and rebound fits of one drop, and e_n = |v_R| / v (paper section 4, Eq 10).

The method is that of the paper's Fig 7: the velocity before the impact and after the
bridge rupture are each approximated on a short free-flight part of the trajectory and
evaluated at the instant that defines them:

* impact speed ``v``: a gravity-aware parabola ``x(t)`` fitted to the free-fall approach
  (frames near the surface excluded) and evaluated where it reaches ``x = 0`` (granule's
  lowest point on the film surface; dry: on the wall);
* rebound speed ``v_R``: the same model fitted to the free flight right after the bridge
  rupture and evaluated at the rupture instant (dry: where the rebound parabola leaves
  ``x = 0``, the loss of contact);
* a drop whose bridge never ruptures is stuck: ``e_n = 0``, ``stuck = True``.

"Gravity-aware": the acceleration is a fit parameter with a Gaussian prior centred on g
(width :attr:`FitSettings.gravity_sigma_m_s2`, which leaves room for air drag), so short
windows stay well-posed. "Robust": points farther than ``clip_sigma`` robust standard
deviations from the fit are dropped and the fit is repeated (an outlier frame cannot pull
the result).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import t as student_t

from restitution.errors import FitError
from restitution.drop.kinematics import Kinematics
from restitution.drop.uncertainty import propagate, ratio_error, window_spread
from simulate.params import STANDARD_GRAVITY_M_S2

#: a rise of this many surface margins above the deepest point so far marks the rebound
_REVERSAL_DEPTH = 10.0

#: Probability below one sigma of a normal distribution (its Student-t quantile widens short fits)
_ONE_SIGMA = 0.8413447460685429


@dataclass(frozen=True)
class FitSettings:
    """Window choices and priors of the free-flight fits (SI).

    Attributes
    ----------
    approach_window_s : float
        Duration of the approach window, ending at the last frame before the surface margin.
    rebound_window_s : float
        Duration of the rebound window, starting at the first free frame after rupture
        (dry: after the loss of contact).
    rebound_skip_s : float
        Wet drops: the rebound window starts this long after the rupture (when enough
        frames remain), because the bridge remnant and satellite drop below the granule
        bias its tracked bottom edge for the first few frames (about 0.08 px at 4000 fps,
        which would add ~2 mm/s to v_R). The fit is still evaluated at the rupture.
    surface_margin_m : float
        Frames whose granule bottom is closer than this to the surface (``x > -margin``) are
        excluded from both fits (meniscus, reflections, partial edges).
    min_frames : int
        Fewest frames a window may hold (at least 3: with the gravity prior a parabola
        through 3 frames still has one degree of freedom to judge its noise; the uncertainty of
        a short window is widened by the Student-t factor, see :func:`fit_flight`).
    gravity_m_s2, gravity_sigma_m_s2 : float
        Prior on the free-flight acceleration (positive downward) and its one-sigma width.
    clip_sigma : float
        Outlier threshold in robust standard deviations of the residuals.
    window_factors : tuple of float
        Factors on the window durations and on the rebound skip tried for the
        window-sensitivity part of ``e_n_err`` (its largest change of e_n).
    margin_factor : float
        The surface margin is also tried multiplied and divided by this factor.
    rest_window_s, rest_speed_m_s : float
        A drop whose bridge never ruptures counts as stuck only when its speed (a straight
        line through the last ``rest_window_s`` of the track, at least 3 frames) is below
        ``rest_speed_m_s``; so does
        a wet drop whose rebound speed at rupture is below ``rest_speed_m_s`` (the bridge
        let go of a granule at rest).
    rupture_lag_frames : float
        How many frame intervals the detected rupture instant may be off (a bridge remnant
        seen in the first frame after rupture); the rupture-time error is at least
        this span as a uniform distribution, ``rupture_lag_frames / sqrt(3)`` frames.
    """

    approach_window_s: float = 6.0e-3
    rebound_window_s: float = 3.0e-3
    rebound_skip_s: float = 0.75e-3
    surface_margin_m: float = 0.15e-3
    min_frames: int = 3
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    gravity_sigma_m_s2: float = 2.0
    clip_sigma: float = 4.0
    window_factors: tuple[float, ...] = (0.6, 1.5)
    margin_factor: float = 2.0
    rest_window_s: float = 2.0e-3
    rest_speed_m_s: float = 0.02
    rupture_lag_frames: float = 1.0

    def __post_init__(self) -> None:
        for name in ("approach_window_s", "rebound_window_s", "surface_margin_m", "gravity_sigma_m_s2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FitSettings.{name} must be positive, got {getattr(self, name)!r}")
        if self.min_frames < 3:
            raise ValueError(f"FitSettings.min_frames must be at least 3, got {self.min_frames}")

    @property
    def rebound_span_s(self) -> float:
        """The longest time after the rupture that a wet drop's rebound windows reach (the
        nominal one and the window-sensitivity variants), s, less one frame interval (a
        window starts at the first frame after the rupture plus its skip): frames later than
        that are never fitted. The tracker's stop counts from its third frame without the
        bridge (:mod:`tracking.track`), at least two intervals after the rupture."""
        return max(v.rebound_skip_s + v.rebound_window_s for v in (self, *_variants(self)))


@dataclass(frozen=True)
class FlightFit:
    """A parabola ``x(t) = x0 + v0 (t - t_ref) + a (t - t_ref)^2 / 2`` fitted to free flight.

    Attributes
    ----------
    params : ndarray, shape (3,)
        ``x0`` (m), ``v0`` (m/s), ``a`` (m/s^2), positive downward.
    cov : ndarray, shape (3, 3)
        Their covariance.
    t_ref_s : float
        Reference time of the parameters, s from frame 0.
    t_s : ndarray
        Times of the window's frames, s.
    used : ndarray of bool
        Which of them survived the outlier rejection.
    rms_m : float
        RMS residual of the used frames, m.
    """

    params: np.ndarray
    cov: np.ndarray
    t_ref_s: float
    t_s: np.ndarray
    used: np.ndarray
    rms_m: float

    def position(self, t_s: np.ndarray | float) -> np.ndarray:
        """Fitted ``x`` at ``t_s`` (m)."""
        x0, v0, a = self.params
        tau = np.asarray(t_s, dtype=float) - self.t_ref_s
        return x0 + v0 * tau + 0.5 * a * tau**2

    def velocity(self, t_s: np.ndarray | float) -> np.ndarray:
        """Fitted ``dx/dt`` at ``t_s`` (m/s)."""
        _, v0, a = self.params
        return v0 + a * (np.asarray(t_s, dtype=float) - self.t_ref_s)

    def crossing_time(self, x_m: float, near_s: float) -> float:
        """Time when the parabola passes ``x_m``, the root nearest ``near_s`` (s); NaN if none."""
        return _crossing_time(self.params, self.t_ref_s, x_m, near_s)


def _crossing_time(params: np.ndarray, t_ref: float, x_m: float, near_s: float) -> float:
    x0, v0, a = params.tolist()
    c = x0 - x_m
    if abs(a) < 1e-12:
        return t_ref - c / v0 if v0 != 0 else float("nan")
    disc = v0 * v0 - 2.0 * a * c
    if disc < 0:
        return float("nan")
    root = math.sqrt(disc)
    first, second = t_ref + (-v0 + root) / a, t_ref + (-v0 - root) / a
    return float(first if abs(first - near_s) <= abs(second - near_s) else second)


@lru_cache(maxsize=256)
def _one_sigma_quantile(dof: int) -> float:
    """Student-t quantile of one sigma (0.8413) for ``dof`` degrees of freedom (scipy's ppf
    costs ~0.3 ms a call; a drop's fits ask for the same few values over and over)."""
    return float(student_t.ppf(_ONE_SIGMA, dof))


def fit_flight(
    t_s: np.ndarray, x_m: np.ndarray, x_err_m: np.ndarray, *, t_ref_s: float, settings: FitSettings,
    what: str = "free-flight",
) -> FlightFit:
    """Robust, gravity-aware least-squares parabola through one free-flight window.

    Parameters
    ----------
    t_s, x_m : ndarray, shape (n,)
        Times (s) and displacements (m) of the window's frames.
    x_err_m : ndarray, shape (n,)
        Tracker's one-sigma position errors (m; NaN when unknown): the floor of the noise scale.
    t_ref_s : float
        Time at which the parameters are expressed (choose it near the evaluation instant).
    settings : FitSettings
        Prior and outlier threshold.
    what : str
        What the window is, for the error message (e.g. "free-flight frames before the impact").

    Returns
    -------
    FlightFit
        Its covariance is that of the weighted least squares with the noise scale ``sigma``
        (the residuals' RMS, at least the tracker's median error) widened by
        ``t_{dof}(0.8413)``, the Student-t quantile of one sigma for ``dof = n_used - 2``
        degrees of freedom (the prior pins the acceleration): a noise scale judged from few
        frames is itself uncertain (x1.84 at 3 frames, x1.20 at 5, x1.03 at 20).

    Raises
    ------
    FitError
        When fewer than ``settings.min_frames`` frames remain.

    Notes
    -----
    Each least-squares step solves the 3 x 3 normal equations in a scaled time
    ``u = (t - t_ref) / T`` (``T`` the window's largest ``|t - t_ref|``), where they are well
    conditioned: the same solution as a general least-squares solver to rounding (~1e-14
    relative), at a tenth of its cost on a window of a few dozen frames.
    """
    n = len(t_s)
    if n < settings.min_frames:
        raise FitError(f"{n} {what}: fewer than the {settings.min_frames} needed")
    tau = t_s - t_ref_s
    design = np.column_stack([np.ones(n), tau, 0.5 * tau**2])
    span = float(np.max(np.abs(tau)))
    span = span if span > 0 else 1.0
    unscale = np.array([1.0, 1.0 / span, 1.0 / span**2])
    scaled = design * unscale  # columns 1, u, u^2 / 2
    finite_err = x_err_m[np.isfinite(x_err_m) & (x_err_m > 0)]
    noise_floor = _median(finite_err) if finite_err.size else 1e-9
    # the prior row [0, 0, 1 / gravity_sigma] on (x0, v0, a) is [0, 0, prior] on the scaled parameters
    prior = 1.0 / (settings.gravity_sigma_m_s2 * span**2)
    prior_target = settings.gravity_m_s2 / settings.gravity_sigma_m_s2

    def solve(used: np.ndarray, sigma: float) -> np.ndarray:
        rows = scaled[used]
        normal = rows.T @ rows
        normal[2, 2] += (sigma * prior) ** 2
        rhs = rows.T @ x_m[used]
        rhs[2] += sigma**2 * prior * prior_target
        return np.linalg.solve(normal, rhs) * unscale

    used = np.ones(n, dtype=bool)
    sigma = noise_floor
    for _ in range(6):
        params = solve(used, sigma)
        resid = x_m - design @ params
        dof = max(int(used.sum()) - 2, 1)  # the prior pins the third parameter
        rms = float(np.sqrt(np.sum(resid[used] ** 2) / dof))
        robust = 1.4826 * _median(np.abs(resid[used]))
        sigma = max(rms, noise_floor)
        new_used = np.abs(resid) <= settings.clip_sigma * max(robust, noise_floor)
        if new_used.sum() < settings.min_frames or np.array_equal(new_used, used):
            break
        used = new_used
    else:  # six rounds without settling: the fit returned is the one of the final mask
        params = solve(used, sigma)
        resid = x_m - design @ params
    if used.sum() < settings.min_frames:
        raise FitError(f"{int(used.sum())} {what} left after outlier rejection: fewer than the "
                       f"{settings.min_frames} needed")
    widen = sigma * _one_sigma_quantile(max(int(used.sum()) - 2, 1))
    rows = scaled[used] / widen
    normal = rows.T @ rows
    normal[2, 2] += prior**2
    cov = np.linalg.inv(normal) * np.outer(unscale, unscale)
    return FlightFit(
        params=params, cov=cov, t_ref_s=t_ref_s, t_s=t_s, used=used,
        rms_m=float(np.sqrt(np.mean(resid[used] ** 2))),
    )


def _median(values: np.ndarray) -> float:
    """Median of a 1-D array without NaN, as :func:`numpy.median` gives it (the mean of the two
    middle values for an even count) at a fraction of its call overhead on a short array."""
    ordered = np.sort(values)
    middle = ordered.size // 2
    return float(ordered[middle]) if ordered.size % 2 else float((ordered[middle - 1] + ordered[middle]) / 2)


@dataclass(frozen=True)
class _Windows:
    approach: np.ndarray  # row indices into the kinematics table
    rebound: np.ndarray
    rupture_t_s: float
    rupture_t_err_s: float
    rupture_source: str


@dataclass(frozen=True)
class ImpactFit:
    """Result of :func:`fit_impact` for one drop (SI; failures are values, not exceptions).

    Attributes
    ----------
    success : bool
        False when the drop could not be fitted; ``message`` says why, numbers are NaN.
    status : str
        ``"ok"`` or ``"error"``.
    message : str
        Empty on success, else the reason.
    e_n, e_n_err : float
        Normal restitution coefficient ``|v_R| / v`` and its one-sigma uncertainty.
    e_n_err_fit, e_n_err_window : float
        The statistical and the window-sensitivity parts of ``e_n_err``.
    v_m_s, v_err_m_s : float
        Impact speed at surface contact (dry: wall contact), m/s, positive. Its error includes
        the image scale's (when calibrated from the granule diameter); ``e_n_err`` does not
        need it: the scale cancels in the ratio.
    v_r_m_s, v_r_err_m_s : float
        Rebound speed at rupture (dry: loss of contact), m/s, positive; 0 when stuck. Its
        error includes the scale's, as ``v_err_m_s``.
    t_contact_s : float
        Instant of surface contact (dry: wall contact), s from frame 0.
    t_rupture_s : float
        Instant of bridge rupture (dry: loss of wall contact), s from frame 0; NaN when stuck.
    rupture_height_m : float
        Height of the granule's lowest point above the film surface at rupture, m.
    rupture_source : str
        Where the rupture instant came from: ``"tracker"`` (TrackMeta), ``"bridge_flags"``
        (last bridge frame), ``"kinematics"`` (start of free flight, no bridge seen),
        ``"wall_release"`` (dry), ``""`` (stuck / failed).
    stuck, dry : bool
        Whether the granule stuck, and whether the wall was dry.
    n_approach, n_rebound : int
        Frames used by each fit.
    approach, rebound : FlightFit or None
        The fits themselves (for plots).
    a_approach_m_s2, a_approach_err_m_s2, a_rebound_m_s2, a_rebound_err_m_s2 : float
        Acceleration of each free-flight window fitted without the gravity prior (positive
        downward) and its one-sigma error, m/s^2; NaN with fewer than 4 frames. A free flight
        falls at g: far from it, the fps or the scale is wrong (see :func:`gravity_warning`).
    warning : str
        Empty, or what looks wrong although the fit succeeded (an acceleration far from g).
    """

    success: bool
    status: str
    message: str
    e_n: float = np.nan
    e_n_err: float = np.nan
    e_n_err_fit: float = np.nan
    e_n_err_window: float = np.nan
    v_m_s: float = np.nan
    v_err_m_s: float = np.nan
    v_r_m_s: float = np.nan
    v_r_err_m_s: float = np.nan
    t_contact_s: float = np.nan
    t_rupture_s: float = np.nan
    rupture_height_m: float = np.nan
    rupture_source: str = ""
    stuck: bool = False
    dry: bool = False
    n_approach: int = 0
    n_rebound: int = 0
    approach: FlightFit | None = field(default=None, repr=False)
    rebound: FlightFit | None = field(default=None, repr=False)
    a_approach_m_s2: float = np.nan
    a_approach_err_m_s2: float = np.nan
    a_rebound_m_s2: float = np.nan
    a_rebound_err_m_s2: float = np.nan
    warning: str = ""

    @classmethod
    def failed(cls, message: str) -> ImpactFit:
        """A failed fit carrying ``message``."""
        return cls(success=False, status="error", message=message)

    def as_row(self) -> dict[str, Any]:
        """The drops.csv fields of this fit, in lab units (ms, mm); see docs/restitution.md."""
        return {
            "status": self.status,
            "error": self.message,
            "e_n": self.e_n,
            "e_n_err": self.e_n_err,
            "e_n_err_fit": self.e_n_err_fit,
            "e_n_err_window": self.e_n_err_window,
            "v_impact_m_s": self.v_m_s,
            "v_impact_err_m_s": self.v_err_m_s,
            "v_rebound_m_s": self.v_r_m_s,
            "v_rebound_err_m_s": self.v_r_err_m_s,
            "stuck": self.stuck,
            "dry": self.dry,
            "t_impact_ms": self.t_contact_s * 1e3,
            "t_rupture_ms": self.t_rupture_s * 1e3,
            "rupture_height_mm": self.rupture_height_m * 1e3,
            "rupture_source": self.rupture_source,
            "n_approach": self.n_approach,
            "n_rebound": self.n_rebound,
            "a_approach_m_s2": self.a_approach_m_s2,
            "a_approach_err_m_s2": self.a_approach_err_m_s2,
            "a_rebound_m_s2": self.a_rebound_m_s2,
            "a_rebound_err_m_s2": self.a_rebound_err_m_s2,
            "warning": self.warning,
        }


@dataclass(frozen=True)
class _Columns:
    """The kinematics table's columns the fits read, as NumPy arrays: read once per drop
    (:func:`fit_impact` repeats the fit over the window variants)."""

    t: np.ndarray  # s
    x: np.ndarray  # m
    err: np.ndarray  # m
    frame: np.ndarray
    clean: np.ndarray  # quality "ok"
    moving_freely: np.ndarray  # no bridge, not in the film, not touching the wall
    bridge: np.ndarray
    _reach: dict[float, int] = field(default_factory=dict, repr=False, compare=False)

    @cached_property
    def frame_s(self) -> float:
        """The median frame interval, s (0 with one frame)."""
        return _median(np.diff(self.t)) if len(self.t) > 1 else 0.0

    def impact_index(self, margin_m: float) -> int:
        """:func:`_impact_index` of ``x`` at the surface margin ``margin_m`` (kept per margin:
        the window variants try three)."""
        if margin_m not in self._reach:
            self._reach[margin_m] = _impact_index(self.x, margin_m)
        return self._reach[margin_m]

    @classmethod
    def of(cls, table: pd.DataFrame) -> _Columns:
        bridge = table["bridge"].to_numpy(bool)
        return cls(
            t=table["t_s"].to_numpy(), x=table["x_m"].to_numpy(), err=table["x_err_m"].to_numpy(),
            frame=table["frame"].to_numpy(), clean=table["quality"].to_numpy() == "ok",
            moving_freely=~bridge & ~table["in_film"].to_numpy(bool) & ~table["touching_wall"].to_numpy(bool),
            bridge=bridge,
        )

    def __len__(self) -> int:
        return len(self.t)


def _flying(cols: _Columns, margin_m: float) -> np.ndarray:
    """Mask of frames in free flight above the surface margin (no bridge, film or wall contact)."""
    return cols.moving_freely & (cols.x < -margin_m)


def _free(cols: _Columns, margin_m: float) -> np.ndarray:
    """Mask of frames in free flight above the surface margin with a clean edge."""
    return cols.clean & _flying(cols, margin_m)


def _leading_run(free: np.ndarray, start: int, flying: np.ndarray | None = None) -> np.ndarray:
    """Indices of the frames of ``free`` in the flight beginning at ``start``: the contiguous run
    of ``flying`` frames from there (of ``free`` when not given), less those not ``free`` (a
    frame of partial outline inside the flight does not end it)."""
    mask = free if flying is None else flying | free
    stop = start
    while stop < len(mask) and mask[stop]:
        stop += 1
    run = np.arange(start, stop)
    return run[free[run]]


def _rupture_from_bridge(cols: _Columns, free: np.ndarray, after: int) -> tuple[float, float]:
    """Rupture instant from the bridge flags when the tracker gave none: NaN when none is seen."""
    bridge, t = cols.bridge, cols.t
    bridged = np.flatnonzero(bridge[after:]) + after
    if bridged.size == 0:
        return np.nan, np.nan
    last = int(bridged[-1])
    if last + 1 >= len(t) or not free[last + 1]:
        return np.nan, np.nan
    gap = t[last + 1] - t[last]
    return 0.5 * (t[last] + t[last + 1]), gap / np.sqrt(12.0)


def _impact_index(x: np.ndarray, margin_m: float) -> int:
    """Index of the first frame at the surface (``x >= -margin``) or, if the impact fell
    between frames, of the deepest frame before the first clear reversal."""
    reached = np.flatnonzero(x >= -margin_m)
    running_max = np.maximum.accumulate(x)
    reversed_ = np.flatnonzero(x < running_max - _REVERSAL_DEPTH * margin_m)
    if reversed_.size:
        turn = int(np.argmax(x[: reversed_[0]]))
        return int(min(turn, reached[0])) if reached.size else turn
    if reached.size:
        return int(reached[0])
    raise FitError("the granule never reaches the film surface / wall in this recording")


def _select_windows(kin: Kinematics, cols: _Columns, s: FitSettings) -> _Windows:
    t = cols.t
    free = _free(cols, s.surface_margin_m)
    flying = _flying(cols, s.surface_margin_m)
    first_reach = cols.impact_index(s.surface_margin_m)
    approach = np.flatnonzero(free[:first_reach])
    if approach.size == 0:
        raise FitError("no free-fall frames before the impact")
    approach = approach[t[approach] >= t[approach[-1]] - s.approach_window_s]
    if kin.dry:
        # the deepest frame may lie on either side of the instant of contact: use neither
        after = np.flatnonzero(free[first_reach + 1:]) + first_reach + 1
        if after.size == 0:
            raise FitError("no free rebound frames after the wall contact")
        rebound = _leading_run(free, int(after[0]), flying)
        return _Windows(approach, _limit(rebound, t, s.rebound_window_s), np.nan, np.nan, "wall_release")
    rupture_t, rupture_err, source = kin.rupture_t_s, kin.rupture_t_err_s, "tracker"
    if not np.isfinite(rupture_t):
        (rupture_t, rupture_err), source = _rupture_from_bridge(cols, free, first_reach), "bridge_flags"
    if not np.isfinite(rupture_t):
        (rupture_t, rupture_err), source = _rupture_from_kinematics(cols, free, first_reach, s), "kinematics"
    if not np.isfinite(rupture_t):
        _require_rest(cols, s)
        return _Windows(approach, np.array([], dtype=int), np.nan, np.nan, "")
    after = np.flatnonzero(free & (t > rupture_t))
    if after.size == 0:
        if _at_rest(cols, s):  # a "rupture" of a granule resting in the film: it stuck
            return _Windows(approach, np.array([], dtype=int), np.nan, np.nan, "")
        raise FitError(f"no free-flight frames after the rupture at {rupture_t * 1e3:.3f} ms")
    rebound = _leading_run(free, int(after[0]), flying)
    settled = rebound[t[rebound] > rupture_t + s.rebound_skip_s]
    if settled.size and _limit(settled, t, s.rebound_window_s).size >= s.min_frames:
        rebound = settled
    err = max(rupture_err if np.isfinite(rupture_err) else 0.0, s.rupture_lag_frames * cols.frame_s / np.sqrt(3.0))
    return _Windows(approach, _limit(rebound, t, s.rebound_window_s), rupture_t, err, source)


def _rupture_from_kinematics(cols: _Columns, free: np.ndarray, first_reach: int,
                             s: FitSettings) -> tuple[float, float]:
    """Rupture instant from the kinematics when no bridge was seen: the start of free flight.

    While the bridge pulls, the granule decelerates much faster than g. A parabola is fitted
    to the last ``rebound_window_s`` of the free rebound run (surely after rupture); going
    backwards, each earlier frame joins the fit while it lies within ``clip_sigma`` noise
    sigmas of the fit's prediction (one outlier frame is stepped over). The first frame that
    does not is still pulled by the bridge; the rupture is put halfway between it and the
    next frame.
    """
    t, x, err = cols.t, cols.x, cols.err
    after = np.flatnonzero(free[first_reach + 1:]) + first_reach + 1
    if after.size == 0:
        return np.nan, np.nan
    run = _leading_run(free, int(after[0]))
    tail = run[t[run] >= t[run[-1]] - s.rebound_window_s]
    if run.size < s.min_frames + 2 or tail.size < s.min_frames:
        return np.nan, np.nan
    k = int(np.searchsorted(run, tail[0]))
    while k > 0:
        idx = _limit(run[k:], t, s.rebound_window_s)
        fit = fit_flight(t[idx], x[idx], err[idx], t_ref_s=float(t[idx[0]]), settings=s)
        if fit.params[1] >= 0:
            return np.nan, np.nan  # not flying upward: no rebound
        noise = max(fit.rms_m, float(np.nanmedian(err[idx])) if np.isfinite(err[idx]).any() else 0.0)

        def fits(j: int) -> bool:
            return abs(x[run[j]] - float(fit.position(t[run[j]]))) <= s.clip_sigma * noise

        if fits(k - 1):
            k -= 1
        elif k >= 2 and fits(k - 2):
            k -= 2  # a single outlier frame; fit_flight rejects it from now on
        else:
            break
    before = t[run[k] - 1] if run[k] > 0 else t[run[k]]
    return 0.5 * (before + t[run[k]]), (t[run[k]] - before) / np.sqrt(12.0)


def _rest_speed(cols: _Columns, s: FitSettings) -> tuple[float, int]:
    """Speed of the granule over the end of the track (the slope of a straight line through
    ``x(t)`` over the last ``rest_window_s``, at least the last 3 frames: a rule in time that
    holds from 1000 to 50000 fps), m/s, and the number of frames it used."""
    t, x = cols.t, cols.x
    tail = np.flatnonzero(t >= t[-1] - s.rest_window_s)
    if tail.size < 3:
        tail = np.arange(max(len(t) - 3, 0), len(t))
    if tail.size < 3:
        return np.inf, int(tail.size)
    slope = np.polyfit(t[tail] - t[tail[0]], x[tail], 1)[0]
    return float(abs(slope)), int(tail.size)


def _at_rest(cols: _Columns, s: FitSettings) -> bool:
    """Whether the track ends with the granule at rest (speed below ``rest_speed_m_s``)."""
    speed, _ = _rest_speed(cols, s)
    return speed < s.rest_speed_m_s


def _require_rest(cols: _Columns, s: FitSettings) -> None:
    """A drop without rupture is stuck only if the track ends with the granule at rest."""
    if not _at_rest(cols, s):
        speed, n = _rest_speed(cols, s)
        raise FitError(
            f"no bridge rupture seen, but the granule is not at rest where the track ends "
            f"(frame {int(cols.frame[-1])}, |v| = {speed:.3f} m/s over its last {n} frames): "
            "the recording or the track ends too early to tell a rebound from sticking"
        )


def _limit(rebound: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    return rebound[t[rebound] <= t[rebound[0]] + window_s]


def _columns(cols: _Columns, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return cols.t[idx], cols.x[idx], cols.err[idx]


#: Impact speeds a granule dropped in a lab can have, m/s: outside, the scale or the fps is in
#: other units.
PHYSICAL_SPEED_M_S = (1e-3, 50.0)


def _require_physical_speed(v_m_s: float, kin: Kinematics) -> None:
    """Refuse an impact speed no dropped granule has, naming the likely wrong unit."""
    low, high = PHYSICAL_SPEED_M_S
    if low <= v_m_s <= high:
        return
    scale_mm = kin.scale.m_per_px * 1e3
    factor = "1000x too large (um/px given as mm/px?)" if v_m_s > high else "1000x too small (m/px or mm/px given as um?)"
    raise FitError(
        f"impact speed {v_m_s:.4g} m/s is not physical for a dropped granule (expected {low:g} to "
        f"{high:g} m/s): the scale ({scale_mm:.4g} mm/px, {kin.scale.source}) or the fps is probably in "
        f"other units, e.g. a scale {factor} or an fps in kHz / a playback rate"
    )


def _contact(fit: FlightFit) -> tuple[float, float, float]:
    """Surface-contact instant (s), speed there (m/s) and its one-sigma error."""
    t_last = float(fit.t_s[-1])

    def speed(p: np.ndarray) -> float:
        tc = _crossing_time(p, fit.t_ref_s, 0.0, t_last)
        return float(p[1] + p[2] * (tc - fit.t_ref_s))

    tc = fit.crossing_time(0.0, t_last)
    return tc, speed(fit.params), propagate(speed, fit.params, fit.cov)


@dataclass
class _DropFits:
    """A drop's flight fits so far, by window (which end is the reference, the window's row
    indices), and the contact of each approach fit (:func:`_contact`): most window variants of
    :func:`fit_impact` change one of the two windows only, the other is the nominal one."""

    flights: dict[tuple[int, bytes], FlightFit] = field(default_factory=dict)
    contacts: dict[bytes, tuple[float, float, float]] = field(default_factory=dict)

    def fit(self, cols: _Columns, idx: np.ndarray, ref: int, s: FitSettings, what: str) -> FlightFit:
        """:func:`fit_flight` of the rows ``idx``, its reference time that of row ``idx[ref]``."""
        key = (ref, idx.tobytes())
        fit = self.flights.get(key)
        if fit is None:
            t, x, err = _columns(cols, idx)
            fit = self.flights[key] = fit_flight(t, x, err, t_ref_s=float(t[ref]), settings=s, what=what)
        return fit

    def contact(self, idx: np.ndarray, approach: FlightFit) -> tuple[float, float, float]:
        """:func:`_contact` of ``approach``, the fit of the approach window ``idx``."""
        key = idx.tobytes()
        if key not in self.contacts:
            self.contacts[key] = _contact(approach)
        return self.contacts[key]


def _fit_once(kin: Kinematics, cols: _Columns, s: FitSettings, fits: _DropFits,
              accelerations: bool = True) -> ImpactFit:
    """One fit of the drop with one set of windows (fit_impact repeats it over the variants,
    which need only e_n: ``accelerations`` False skips the prior-free fits). ``fits`` holds
    the drop's flight fits so far (the variants share the gravity prior and outlier rule)."""
    win = _select_windows(kin, cols, s)
    t, x, err = _columns(cols, win.approach)
    approach = fits.fit(cols, win.approach, -1, s, "frames of free flight before the impact")
    a_app, a_app_err = (free_acceleration(t, x, err, approach.used, approach.t_ref_s)
                        if accelerations else (np.nan, np.nan))
    t_contact, v, v_err = fits.contact(win.approach, approach)
    if not (np.isfinite(v) and v > 0):
        raise FitError("the approach fit never reaches the surface moving downward")
    _require_physical_speed(v, kin)
    stuck = ImpactFit(
        success=True, status="ok", message="", e_n=0.0, e_n_err=0.0, e_n_err_fit=0.0,
        e_n_err_window=0.0, v_m_s=v, v_err_m_s=v_err, v_r_m_s=0.0, v_r_err_m_s=0.0,
        t_contact_s=t_contact, stuck=True, dry=kin.dry, n_approach=int(approach.used.sum()),
        approach=approach, a_approach_m_s2=a_app, a_approach_err_m_s2=a_app_err,
    )
    if win.rebound.size == 0:
        return stuck
    t, x, err = _columns(cols, win.rebound)
    rebound = fits.fit(cols, win.rebound, 0, s, "frames of free flight after the rupture / release")
    a_reb, a_reb_err = (free_acceleration(t, x, err, rebound.used, rebound.t_ref_s)
                        if accelerations else (np.nan, np.nan))
    if kin.dry:
        t_release = rebound.crossing_time(0.0, float(t[0]))

        def rebound_speed(p: np.ndarray) -> float:
            tr = _crossing_time(p, rebound.t_ref_s, 0.0, float(t[0]))
            return float(-(p[1] + p[2] * (tr - rebound.t_ref_s)))

        v_r = rebound_speed(rebound.params)
        v_r_err = propagate(rebound_speed, rebound.params, rebound.cov)
        height = 0.0
    else:
        t_release = win.rupture_t_s
        v_r = float(-rebound.velocity(t_release))
        v_r_err = float(np.hypot(
            propagate(lambda p: p[1] + p[2] * (t_release - rebound.t_ref_s), rebound.params, rebound.cov),
            rebound.params[2] * win.rupture_t_err_s,
        ))
        height = float(-rebound.position(t_release))
    if not kin.dry and np.isfinite(v_r) and v_r < s.rest_speed_m_s and _at_rest(cols, s):
        return stuck  # the bridge let go of a granule at rest: it falls back and sticks
    if not (np.isfinite(v_r) and v_r > 0):
        raise FitError("the rebound fit does not move upward at the rupture / loss of contact")
    e_n = v_r / v
    e_err = ratio_error(v_r, v_r_err, v, v_err)
    return ImpactFit(
        success=True, status="ok", message="", e_n=e_n, e_n_err=e_err, e_n_err_fit=e_err,
        e_n_err_window=0.0, v_m_s=v, v_err_m_s=v_err, v_r_m_s=v_r, v_r_err_m_s=v_r_err,
        t_contact_s=t_contact, t_rupture_s=t_release, rupture_height_m=height,
        rupture_source=win.rupture_source, stuck=False,
        dry=kin.dry, n_approach=int(approach.used.sum()), n_rebound=int(rebound.used.sum()),
        approach=approach, rebound=rebound, a_approach_m_s2=a_app, a_approach_err_m_s2=a_app_err,
        a_rebound_m_s2=a_reb, a_rebound_err_m_s2=a_reb_err,
    )


def free_acceleration(t_s: np.ndarray, x_m: np.ndarray, x_err_m: np.ndarray, used: np.ndarray,
                      t_ref_s: float) -> tuple[float, float]:
    """Acceleration of a window's frames fitted by a parabola without the gravity prior.

    Parameters
    ----------
    t_s, x_m, x_err_m : ndarray
        The window's times (s), displacements (m) and tracker errors (m).
    used : ndarray of bool
        The frames the prior-constrained fit kept (its outliers stay out).
    t_ref_s : float
        Reference time of the parabola, s.

    Returns
    -------
    (float, float)
        Acceleration (positive downward) and its one-sigma error (the residuals' RMS, at least
        the tracker's median error), m/s^2; NaN with fewer than 4 frames (no degree of freedom
        left to judge the noise).
    """
    if int(used.sum()) < 4:
        return np.nan, np.nan
    tau = t_s[used] - t_ref_s
    design = np.column_stack([np.ones(tau.size), tau, 0.5 * tau**2])
    params, *_ = np.linalg.lstsq(design, x_m[used], rcond=None)
    resid = x_m[used] - design @ params
    finite = x_err_m[used][np.isfinite(x_err_m[used])]
    noise = max(float(np.sqrt(np.sum(resid**2) / (tau.size - 3))), float(np.median(finite)) if finite.size else 0.0)
    cov = np.linalg.inv(design.T @ design) * noise**2
    return float(params[2]), float(np.sqrt(cov[2, 2]))


#: An acceleration this many sigmas (and this fraction of g) away from g is not a free fall.
_GRAVITY_SIGMAS = 4.0
_GRAVITY_FRACTION = 0.25


def gravity_warning(which: str, a_m_s2: float, a_err_m_s2: float, g_m_s2: float) -> str:
    """A warning when a free flight's fitted acceleration disagrees with g, naming the likely
    cause (the acceleration scales with fps^2 and linearly with the scale); empty otherwise.

    Parameters
    ----------
    which : str
        The window ("approach", "rebound").
    a_m_s2, a_err_m_s2 : float
        Its acceleration without the prior and one-sigma error, m/s^2 (NaN: no check).
    g_m_s2 : float
        Gravity, m/s^2.

    Returns
    -------
    str
    """
    if not (np.isfinite(a_m_s2) and np.isfinite(a_err_m_s2)):
        return ""
    off = abs(a_m_s2 - g_m_s2)
    if off <= max(_GRAVITY_SIGMAS * a_err_m_s2, _GRAVITY_FRACTION * g_m_s2):
        return ""
    # x(t) in pixels is fixed: the fitted acceleration scales as the fps used squared.
    ratio = a_m_s2 / g_m_s2
    hint = (f"if the scale is right the true fps is {np.sqrt(1.0 / ratio):.3g}x the one used"
            if ratio > 0 else "the granule does not fall freely")
    return (f"the {which}'s free flight accelerates at {a_m_s2:.3g} +- {a_err_m_s2:.2g} m/s^2, not "
            f"g = {g_m_s2:.3g}: check the fps and the scale ({hint})")


def _variants(s: FitSettings) -> list[FitSettings]:
    out = [replace(s, surface_margin_m=s.surface_margin_m * s.margin_factor),
           replace(s, surface_margin_m=s.surface_margin_m / s.margin_factor)]
    for f in s.window_factors:
        out.append(replace(s, approach_window_s=s.approach_window_s * f))
        out.append(replace(s, rebound_window_s=s.rebound_window_s * f))
        out.append(replace(s, rebound_skip_s=s.rebound_skip_s * f))
    return out


def fit_impact(kin: Kinematics, settings: FitSettings = FitSettings()) -> ImpactFit:
    """Fit one drop: impact speed, rebound speed, ``e_n`` and its uncertainty.

    Parameters
    ----------
    kin : Kinematics
        The drop in SI, from :func:`restitution.drop.kinematics.to_physical`.
    settings : FitSettings
        Windows and priors.

    Returns
    -------
    ImpactFit
        ``success`` False (with a message) when the drop cannot be fitted. ``e_n_err`` is
        the quadrature sum of the fit-covariance part and the largest change of ``e_n`` over
        the window variants of :attr:`FitSettings.window_factors` and
        :attr:`FitSettings.margin_factor`; a change of more than 3x the fit's error (and 0.01)
        is also reported in ``warning``.
    """
    cols = _Columns.of(kin.table)
    fits = _DropFits()
    try:
        nominal = _with_gravity_check(_with_scale_error(_fit_once(kin, cols, settings, fits), kin), settings)
    except FitError as exc:
        return ImpactFit.failed("; ".join(m for m in (str(exc), _approach_gravity_hint(cols, settings)) if m))
    if nominal.stuck:
        return nominal
    values = []
    for variant in _variants(settings):
        try:
            values.append(_fit_once(kin, cols, variant, fits, accelerations=False).e_n)
        except FitError:
            continue
    spread = window_spread(nominal.e_n, values)
    fitted = replace(nominal, e_n_err_window=spread, e_n_err=float(np.hypot(nominal.e_n_err_fit, spread)))
    if spread > max(_WINDOW_WARNING_FACTOR * nominal.e_n_err_fit, _WINDOW_WARNING_MIN):
        span = [nominal.e_n, *[v for v in values if np.isfinite(v)]]
        note = (f"e_n depends on the fit windows and the surface margin ({min(span):.3g} to {max(span):.3g}, "
                f"{_WINDOW_WARNING_FACTOR:g}x its fit error): a deforming body or a rebound that barely "
                "clears the margin; e_n_err includes the spread")
        fitted = replace(fitted, warning="; ".join(w for w in (fitted.warning, note) if w))
    return fitted


#: A window spread this many times the fit's own error, and at least this large, is reported in
#: the warning column.
_WINDOW_WARNING_FACTOR = 3.0
_WINDOW_WARNING_MIN = 0.01


def _approach_gravity_hint(cols: _Columns, s: FitSettings) -> str:
    """For a drop that could not be fitted: the gravity warning of its approach, if the frames
    before the impact fall at something else than g (a wrong fps makes both the free flight and
    the rules in time fail; the warning names the likely fps)."""
    x = cols.x
    try:
        first_reach = _impact_index(x, s.surface_margin_m)
    except FitError:
        first_reach = len(x)
    frames = np.flatnonzero(_free(cols, s.surface_margin_m)[:first_reach])
    if frames.size < 4:
        return ""
    t, xs, err = _columns(cols, frames)
    a, a_err = free_acceleration(t, xs, err, np.ones(frames.size, bool), float(t[-1]))
    return gravity_warning("approach", a, a_err, s.gravity_m_s2)


def _with_gravity_check(fit: ImpactFit, s: FitSettings) -> ImpactFit:
    """The fit with a warning for each free flight whose acceleration is not g."""
    warnings = [gravity_warning(which, a, a_err, s.gravity_m_s2) for which, a, a_err in (
        ("approach", fit.a_approach_m_s2, fit.a_approach_err_m_s2),
        ("rebound", fit.a_rebound_m_s2, fit.a_rebound_err_m_s2))]
    return replace(fit, warning="; ".join(w for w in warnings if w))


def _with_scale_error(fit: ImpactFit, kin: Kinematics) -> ImpactFit:
    """The speeds' errors with the image scale's relative error added in quadrature (a scale
    calibrated from the granule diameter; a given scale counts as exact). ``e_n`` and its error
    are untouched: both speeds scale alike, so the scale cancels in the ratio."""
    rel = kin.scale.m_per_px_err / kin.scale.m_per_px
    return replace(fit, v_err_m_s=float(np.hypot(fit.v_err_m_s, fit.v_m_s * rel)),
                   v_r_err_m_s=float(np.hypot(fit.v_r_err_m_s, fit.v_r_m_s * rel)))
