"""Error propagation for the drop fits: covariance -> derived quantities, window sensitivity.

The per-drop uncertainty of ``e_n`` has two parts, added in quadrature:

* the statistical part, from the covariance of each free-flight fit (with the residual
  scale of that fit, never smaller than the tracker's per-frame error) propagated through
  the evaluation instant (contact, rupture) including the tracker's rupture-time error;
* the systematic part, the RMS change of ``e_n`` when the fit windows are varied
  (shorter, longer, a wider exclusion margin near the surface), which catches model
  errors such as air drag or a bridge still pulling in the first rebound frames.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def propagate(func: Callable[[np.ndarray], float], params: np.ndarray, cov: np.ndarray) -> float:
    """One-sigma error of ``func(params)`` by first-order propagation of ``cov``.

    Parameters
    ----------
    func : callable
        Scalar function of the parameter vector.
    params : ndarray, shape (p,)
        Best-fit parameters.
    cov : ndarray, shape (p, p)
        Their covariance.

    Returns
    -------
    float
        ``sqrt(J cov J^T)`` with a central-difference Jacobian ``J``; NaN if ``func`` is NaN.
    """
    params = np.asarray(params, dtype=float)
    base = func(params)
    if not np.isfinite(base):
        return float("nan")
    jac = np.zeros(len(params))
    for i in range(len(params)):
        step = 1e-6 * max(abs(params[i]), np.sqrt(abs(cov[i, i])), 1e-12)
        hi, lo = params.copy(), params.copy()
        hi[i] += step
        lo[i] -= step
        jac[i] = (func(hi) - func(lo)) / (2.0 * step)
    return float(np.sqrt(max(jac @ cov @ jac, 0.0)))


def ratio_error(num: float, num_err: float, den: float, den_err: float) -> float:
    """One-sigma error of ``num / den`` for independent errors.

    Parameters
    ----------
    num, num_err : float
        Numerator and its one-sigma error.
    den, den_err : float
        Denominator (non-zero) and its one-sigma error.

    Returns
    -------
    float
        ``|num/den| * sqrt((num_err/num)^2 + (den_err/den)^2)``, written so that ``num = 0``
        is allowed.
    """
    return float(np.hypot(num_err / den, num * den_err / den**2))


def window_spread(nominal: float, variants: Sequence[float]) -> float:
    """Largest deviation of re-fitted values from the nominal one (the window-choice sensitivity).

    The largest, not the RMS: a body that deforms or oscillates (a drop, not a granule) or a
    rebound that barely clears the surface margin can change its result a lot under one
    variant only, and the RMS over all variants would hide that (Harris Movie 6: e_n 0.19
    against 0.01 with the margin doubled).

    Parameters
    ----------
    nominal : float
        Value from the default windows.
    variants : sequence of float
        Values from the varied windows; non-finite ones (a variant that could not be fitted)
        are ignored.

    Returns
    -------
    float
        ``max(|variant - nominal|)``, 0 when no variant could be fitted.
    """
    values = np.asarray([v for v in variants if np.isfinite(v)], dtype=float)
    if values.size == 0:
        return 0.0
    return float(np.max(np.abs(values - nominal)))
