"""Track-like tables with known truth for the restitution tests (no camera, no tracker needed).

A drop is built in the paper's convention (x down, x = 0 at surface contact): ballistic
approach, a smooth cubic through the film/bridge phase, rupture at a known height with a
known rebound speed, then ballistic flight. Rows carry Gaussian centre noise and optional
outlier frames, like a tracker's output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from tracking.track import TrackMeta

G = 9.80665


@dataclass(frozen=True)
class DropTruth:
    v_m_s: float
    v_r_m_s: float
    e_n: float
    t_contact_s: float
    t_rupture_s: float
    rupture_height_m: float
    stuck: bool


def _hermite(t, t1, x0, v0, x1, v1):
    s = t / t1
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * x0 + h10 * t1 * v0 + h01 * x1 + h11 * t1 * v1


def make_drop(
    *,
    v: float = 2.36,
    e_n: float = 0.5,
    layer_m: float = 200e-6,
    rupture_height_m: float = 1.8e-3,
    contact_duration_s: float = 3e-3,
    stuck: bool = False,
    rest_x_m: float | None = None,
    fps: float = 4000.0,
    m_per_px: float = 25e-6,
    radius_px: float = 35.0,
    noise_px: float = 0.07,
    outliers: int = 1,
    n_frames: int = 140,
    seed: int = 0,
) -> tuple[pd.DataFrame, TrackMeta, DropTruth]:
    """One synthetic drop: (track table, meta, truth).

    A stuck drop comes to rest at ``rest_x_m`` (default: half the film depth) and shows no
    bridge once at rest.
    """
    rng = np.random.default_rng(seed)
    dry = layer_m == 0
    surface_row = 440.0 + rng.uniform(-0.5, 0.5)
    t_contact = 0.012 + rng.uniform(0, 1 / fps)
    t = np.arange(n_frames) / fps
    tau = t - t_contact
    v_r = 0.0 if stuck else e_n * v
    t_r = 0.0 if dry else contact_duration_s
    h_br = 0.0 if dry else rupture_height_m
    x = np.where(tau < 0, v * tau + 0.5 * G * tau**2, np.nan)
    inside = (tau >= 0) & (tau <= t_r)
    if stuck:
        rest = 0.5 * layer_m if rest_x_m is None else rest_x_m
        x = np.where(inside, _hermite(tau, t_r, 0.0, v, rest, 0.0), x)
        x = np.where(tau > t_r, rest, x)
    else:
        if not dry:
            x = np.where(inside, _hermite(tau, t_r, 0.0, v, -h_br, -v_r), x)
        after = tau - t_r
        x = np.where(tau > t_r, -h_br - v_r * after + 0.5 * G * after**2, x)
    row_true = surface_row - radius_px + x / m_per_px
    row = row_true + rng.normal(0, noise_px, n_frames)
    free_idx = np.flatnonzero(x < -0.5e-3)
    for i in rng.choice(free_idx, size=min(outliers, free_idx.size), replace=False):
        row[i] += rng.choice([-1, 1]) * rng.uniform(2.0, 4.0)
    bridge = (not dry) & (tau > 0) & (x < 0) & (tau <= t_r)
    in_film = (not dry) & (x >= 0)
    quality = np.where(row_true - radius_px < 0, "lost", "ok")
    track = pd.DataFrame({
        "frame": np.arange(n_frames), "t_s": t, "row_px": row, "col_px": 128.0,
        "radius_px": radius_px + rng.normal(0, 0.05, n_frames), "row_err_px": noise_px,
        "col_err_px": noise_px, "radius_err_px": 0.05, "n_edge_points": 200,
        "neck_px": np.where(bridge, 20.0, np.nan), "neck_err_px": np.where(bridge, 0.5, np.nan),
        "neck_row_px": np.where(bridge, surface_row - 5, np.nan), "bridge": bridge,
        "in_film": in_film, "touching_wall": np.zeros(n_frames, bool), "quality": quality,
    })
    track.loc[quality == "lost", ["row_px", "col_px", "radius_px"]] = np.nan
    t_rupture = np.nan if (stuck or dry) else t_contact + t_r
    if np.isfinite(t_rupture):
        k = int(np.floor(t_rupture * fps))
        rupture_t, rupture_err, rupture_frame = (k + 0.5) / fps, 1 / fps / np.sqrt(12), k + 1
    else:
        rupture_t, rupture_err, rupture_frame = np.nan, np.nan, None
    meta = TrackMeta(
        wall_row_px=surface_row + layer_m / m_per_px, surface_row_px=surface_row, tilt_rad=0.0,
        col_ref_px=127.5, dry=dry, rupture_frame=rupture_frame, rupture_t_s=rupture_t, rupture_t_err_s=rupture_err,
        radius_free_px=radius_px, radius_free_err_px=0.02, n_frames=n_frames, n_decoded=n_frames,
        elapsed_s=0.0,
    )
    truth = DropTruth(
        v_m_s=v, v_r_m_s=v_r, e_n=0.0 if stuck else e_n, t_contact_s=t_contact,
        t_rupture_s=t_contact if dry else t_rupture, rupture_height_m=np.nan if stuck else h_br,
        stuck=stuck,
    )
    return track, meta, truth


@dataclass(frozen=True)
class HermiteMotion:
    """An impact motion for :func:`simulate.camera.compose.render_motion` with known truth.

    Simulator time (0 at surface contact). Wet: constant deceleration from (x = 0, v) to
    rest at 90 % of the film depth (never into the wall), then a monotone cubic up to the
    rupture at ``x = -rupture_height_m`` with upward speed ``v_r_m_s``; a stuck drop stays
    at rest in the film. Dry: the speed reverses to ``v_r_m_s`` at x = 0 within 1 us.
    The bridge neck shrinks linearly from 0.8 R to 0.3 R while the granule is above the film.
    """

    v_m_s: float
    v_r_m_s: float
    layer_m: float
    rupture_height_m: float
    radius_m: float
    stuck: bool = False

    @property
    def _depth_m(self) -> float:
        return 0.9 * self.layer_m

    @property
    def _t_stop_s(self) -> float:
        return 2.0 * self._depth_m / self.v_m_s

    @property
    def _rise_s(self) -> float:
        # |v1| T / distance = 2 keeps the cubic monotone (no dip into the wall)
        return 2.0 * (self._depth_m + self.rupture_height_m) / self.v_r_m_s

    @property
    def t_end_s(self) -> float:
        if self.layer_m == 0:
            return 1e-6
        return self._t_stop_s + (2e-3 if self.stuck else self._rise_s)

    @property
    def t_wall_contact_s(self) -> float:
        return 0.0 if self.layer_m == 0 else np.nan

    @property
    def t_wall_release_s(self) -> float:
        return self.t_end_s if self.layer_m == 0 else np.nan

    @property
    def t_emerge_s(self) -> float:
        return np.nan if (self.layer_m == 0 or self.stuck) else self._t_stop_s + 0.3 * self._rise_s

    @property
    def t_rupture_s(self) -> float:
        return np.nan if (self.layer_m == 0 or self.stuck) else self.t_end_s

    def sol(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.layer_m == 0:
            return np.vstack([np.zeros_like(t), np.where(t <= 0, self.v_m_s, -self.v_r_m_s)])
        ts, d = self._t_stop_s, self._depth_m
        decel = self.v_m_s / ts
        tc = np.clip(t, 0, ts)
        x = self.v_m_s * tc - 0.5 * decel * tc**2
        v = np.where(t <= ts, self.v_m_s - decel * tc, 0.0)
        if not self.stuck:
            tau = np.clip(t - ts, 0, self._rise_s)
            T = self._rise_s
            rise = t > ts
            xr = _hermite(tau, T, d, 0.0, -self.rupture_height_m, -self.v_r_m_s)
            s_ = tau / T
            vr = (d * (6 * s_**2 - 6 * s_) - self.rupture_height_m * (-6 * s_**2 + 6 * s_)) / T \
                - self.v_r_m_s * (3 * s_**2 - 2 * s_)
            x, v = np.where(rise, xr, x), np.where(rise, vr, v)
        return np.vstack([x, v])

    def neck_radius_m(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if self.layer_m == 0 or self.stuck:
            return np.full_like(t, np.nan)
        x = self.sol(t)[0]
        frac = np.clip((t - self._t_stop_s) / self._rise_s, 0, 1)
        return np.where((x < 0) & (t > self._t_stop_s), self.radius_m * (0.8 - 0.5 * frac), np.nan)
