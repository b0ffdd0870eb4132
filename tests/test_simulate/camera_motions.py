"""Analytic stand-ins for a simulated impact, for testing the camera's geometry on its own.

A :class:`KinkedMotion` goes through the film at constant speed, turns at the wall with
restitution e, then decelerates at a constant rate until the bridge ruptures at a given
height: every position, velocity and event time is known in closed form, so the camera's
truth and pixels can be checked without the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class KinkedMotion:
    """x(t) = v t to the wall, then h - e v dt + a dt^2 / 2 up to rupture at x = -h_br.

    With ``ruptures=False`` the bridge holds: the granule sticks at the apex of its rebound
    (as the simulator reports "stuck, apex in bridge").
    """

    v: float = 2.36
    h: float = 200e-6
    e: float = 0.6
    decel: float = 150.0
    h_br: float = 2e-3
    radius: float = 0.875e-3
    stuck: bool = False
    ruptures: bool = True
    t_wall_contact_s: float = field(init=False)
    t_wall_release_s: float = field(init=False)
    t_emerge_s: float = field(init=False)
    t_rupture_s: float = field(init=False)
    t_end_s: float = field(init=False)
    v_impact_m_s: float = field(init=False)
    v_rebound_m_s: float = field(init=False)
    e_n: float = field(init=False)
    rupture_height_m: float = field(init=False)

    def __post_init__(self) -> None:
        self.t_wall_contact_s = self.h / self.v
        self.t_wall_release_s = self.t_wall_contact_s
        self.v_impact_m_s = self.v
        if self.h == 0:
            self.t_emerge_s = self.t_rupture_s = self.rupture_height_m = math.nan
            self.t_end_s = 0.0
            self.v_rebound_m_s = -self.e * self.v
        elif not self.ruptures:
            self.stuck = True
            self.t_emerge_s = self._time_at(0.0)
            self.t_rupture_s = self.rupture_height_m = math.nan
            self.t_end_s = self.t_wall_contact_s + self.e * self.v / self.decel  # apex
            self.v_rebound_m_s = 0.0
        else:
            self.t_emerge_s = self._time_at(0.0)
            self.t_rupture_s = self._time_at(-self.h_br)
            self.t_end_s = self.t_rupture_s
            self.v_rebound_m_s = float(self.sol(np.array([self.t_end_s]))[1, 0])
            self.rupture_height_m = self.h_br
        self.e_n = abs(self.v_rebound_m_s) / self.v

    def _time_at(self, x: float) -> float:
        a, b, c = 0.5 * self.decel, -self.e * self.v, self.h - x
        return self.t_wall_contact_s + (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)

    def sol(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        dt = t - self.t_wall_contact_s
        going_down = dt < 0
        x = np.where(going_down, self.v * t, self.h - self.e * self.v * dt + 0.5 * self.decel * dt**2)
        v = np.where(going_down, self.v, -self.e * self.v + self.decel * dt)
        return np.vstack([x, v])

    def neck_radius_m(self, t: np.ndarray) -> np.ndarray:
        height = -self.sol(t)[0]
        radius = 0.45 * self.radius * np.sqrt(np.clip(1 - height / self.h_br, 0, 1))
        return np.where(height > 0, radius, np.nan)
