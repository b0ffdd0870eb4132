"""The dry restitution coefficient of Hertz + Tsuji contact and its inverse (paper Eq 6).

Scaling x_c by the undamped peak overlap and t by x_c/v removes m, k'_el and v: without
gravity the dry e depends on α_d and on the end-of-contact rule only,

    s'' = -s^1.5 - α s^0.25 s',   s(0) = 0, s'(0) = 1.

* ``zero_overlap``: contact ends at s = 0 (the force may pull at the end). Closed form
  α = sqrt(5) (-ln e) / sqrt(ln^2 e + π^2) (Antypov & Elliott 2011).
* ``force_zero``: contact ends when the force reaches zero (never pulls); no closed form,
  solved numerically here. α = 0.23 gives e = 0.73819, e = 0.735 needs α = 0.23349.
"""

from __future__ import annotations

import math
from functools import lru_cache

from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from simulate.params import CONTACT_END_RULES


def _check_rule(end_rule: str) -> None:
    if end_rule not in CONTACT_END_RULES:
        raise ValueError(f"parameter `end_rule` = {end_rule!r} must be one of {CONTACT_END_RULES}")


@lru_cache(maxsize=256)
def dry_restitution(damping_alpha: float, end_rule: str = "force_zero") -> float:
    """Dry restitution coefficient of Hertz + Tsuji contact without gravity.

    Parameters
    ----------
    damping_alpha : float
        α_d >= 0.
    end_rule : {"force_zero", "zero_overlap"}
        End-of-contact rule.

    Returns
    -------
    float
        e in (0, 1].
    """
    _check_rule(end_rule)
    if damping_alpha < 0.0 or not math.isfinite(damping_alpha):
        raise ValueError(f"parameter `damping_alpha` = {damping_alpha!r} must be >= 0")
    if end_rule == "zero_overlap":
        beta = damping_alpha / math.sqrt(5.0)
        if beta >= 1.0:
            return 0.0
        return math.exp(-math.pi * beta / math.sqrt(1.0 - beta * beta))
    a = damping_alpha

    def rhs(_t: float, y: list[float]) -> list[float]:
        s = max(y[0], 0.0)
        return [y[1], -s**1.5 - a * s**0.25 * y[1]]

    def release(_t: float, y: list[float]) -> float:
        s = y[0]
        return math.copysign(abs(s) ** 1.25, s) + a * y[1]

    release.terminal = True  # type: ignore[attr-defined]
    release.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 100.0), [0.0, 1.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    events=release, first_step=1e-6)
    if sol.t_events[0].size == 0:
        return 0.0
    return float(-sol.y_events[0][0][1])


@lru_cache(maxsize=256)
def damping_from_restitution(restitution: float, end_rule: str = "force_zero") -> float:
    """α_d that gives the dry restitution coefficient ``restitution`` (inverse of the above).

    Parameters
    ----------
    restitution : float
        Dry e in (0, 1].
    end_rule : {"force_zero", "zero_overlap"}

    Returns
    -------
    float
        α_d >= 0.
    """
    _check_rule(end_rule)
    if not (0.0 < restitution <= 1.0):
        raise ValueError(f"parameter `dry_restitution` = {restitution!r} must be in (0, 1]")
    if restitution == 1.0:
        return 0.0
    log_e = math.log(restitution)
    closed = math.sqrt(5.0) * (-log_e) / math.sqrt(log_e * log_e + math.pi * math.pi)
    if end_rule == "zero_overlap":
        return closed
    # force_zero needs more damping than zero_overlap for the same e: bracket above `closed`
    upper = max(2.0 * closed, 0.1)
    while dry_restitution(upper, end_rule) > restitution:
        upper *= 2.0
        if upper > 1e3:
            raise ValueError(f"dry restitution {restitution!r} is out of reach of Tsuji damping")
    return float(brentq(lambda a: dry_restitution(a, end_rule) - restitution, closed, upper,
                        xtol=1e-12, rtol=1e-12))
