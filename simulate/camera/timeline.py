"""The whole recorded motion of one drop: free fall, the simulated impact, then flight or rest.

The simulator (:func:`simulate.integrate.simulate_impact`) covers only the span from the first
contact with the film surface (its t = 0) to bridge rupture, loss of contact or rest. A
recording also shows the approach and the rebound, so :class:`DropTimeline` joins

* free fall under gravity before the film surface (t < 0): x = v t + g t^2 / 2,
* the simulated x(t), v(t) and neck radius on [0, t_end],
* ballistic flight from the end state (x_e, v_e) after t_end, or rest at x_e when stuck.

Times here are simulator times (s, 0 at surface contact); the camera shifts them by the
recording time of the surface contact. x is the paper's downward displacement of the centre
(0 when the lowest point reaches the film surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np

#: phase labels of the per-frame truth, in the order they occur
PHASES = ("approach", "penetration", "wall_contact", "emergence", "bridge", "flight", "rest")


class ImpactMotion(Protocol):
    """What the camera needs of a simulated impact (a :class:`SimulationResult` provides it)."""

    t_end_s: float
    stuck: bool
    t_wall_contact_s: float
    t_wall_release_s: float
    t_emerge_s: float
    t_rupture_s: float

    def sol(self, t: np.ndarray) -> np.ndarray: ...

    def neck_radius_m(self, t: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class DropTimeline:
    """Position, velocity, phase and bridge neck of the granule at any simulator time.

    Parameters
    ----------
    motion : ImpactMotion
        The simulated impact (valid on [0, motion.t_end_s]).
    v_impact_m_s : float
        Downward speed at the film surface (m/s), continued backwards by free fall.
    gravity_m_s2 : float
        Gravitational acceleration (m/s^2) of the free fall before and the flight after.
    """

    motion: ImpactMotion
    v_impact_m_s: float
    gravity_m_s2: float

    @cached_property
    def end_state(self) -> tuple[float, float]:
        """x (m) and v (m/s) at the end of the simulated span (evaluated once per timeline)."""
        x_end, v_end = np.asarray(self.motion.sol(np.array([self.motion.t_end_s])))[:, 0]
        return float(x_end), float(v_end)

    def state(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement x (m, downward) and velocity v (m/s, downward) at simulator times t_s."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        x = np.empty_like(t)
        v = np.empty_like(t)
        t_end = self.motion.t_end_s
        before = t < 0
        x[before] = self.v_impact_m_s * t[before] + 0.5 * self.gravity_m_s2 * t[before] ** 2
        v[before] = self.v_impact_m_s + self.gravity_m_s2 * t[before]
        during = ~before & (t <= t_end)
        if during.any():
            x[during], v[during] = np.asarray(self.motion.sol(t[during]))
        after = t > t_end
        if after.any():
            x_end, v_end = self.end_state
            if self.motion.stuck:
                x[after], v[after] = x_end, 0.0
            else:
                dt = t[after] - t_end
                x[after] = x_end + v_end * dt + 0.5 * self.gravity_m_s2 * dt**2
                v[after] = v_end + self.gravity_m_s2 * dt
        return x, v

    def neck_radius_m(self, t_s: np.ndarray) -> np.ndarray:
        """Neck radius of the liquid bridge (m) at simulator times t_s; NaN where no bridge.

        A granule that sticks while hanging in its bridge (the simulator stops at the apex)
        keeps the bridge it had at the end of the simulated span.
        """
        m = self.motion
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        radius = np.full_like(t, np.nan)
        inside = (t >= 0) & (t <= m.t_end_s)
        if math.isfinite(m.t_rupture_s):
            inside &= t < m.t_rupture_s
        if inside.any():
            radius[inside] = np.asarray(m.neck_radius_m(t[inside]), dtype=float)
        after = t > m.t_end_s
        if m.stuck and after.any() and not math.isfinite(m.t_rupture_s):
            radius[after] = float(np.asarray(m.neck_radius_m(np.array([m.t_end_s])))[0])
        return radius

    def phase(self, t_s: np.ndarray) -> np.ndarray:
        """Phase label (one of :data:`PHASES`) at simulator times t_s."""
        m = self.motion
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        labels = np.full(t.shape, "emergence", dtype=object)
        contact, release = m.t_wall_contact_s, m.t_wall_release_s
        if math.isfinite(contact):
            end_contact = release if math.isfinite(release) else m.t_end_s
            labels[t < contact] = "penetration"
            labels[(t >= contact) & (t <= end_contact)] = "wall_contact"
        else:
            labels[:] = "penetration"
        if math.isfinite(m.t_emerge_s):
            labels[t >= m.t_emerge_s] = "bridge"  # lowest point above the film: bridge stretching
        labels[t > m.t_end_s] = "rest" if m.stuck else "flight"
        labels[t < 0] = "approach"
        return labels
