"""Synthetic drops for the tracking tests, rendered once per session by the synthetic camera.

The motion is a small kinematic stand-in for a simulated impact (it satisfies the camera's
``ImpactMotion`` protocol): free fall at ``v0`` into the film, a short rest on the wall, a
rebound at ``e * v0`` under gravity and a liquid bridge whose neck thins linearly from the
camera's attachment radius to ``neck_end_frac * R`` at a chosen rupture time. Knowing the
rupture time and the neck exactly, the tests do not depend on the simulator's physics; the
camera (``simulate.camera.compose.render_motion``) supplies the look of a real recording:
illumination gradient and vignetting, blur, motion blur over the exposure, shot and read noise,
flicker, dust, a specular core, a grey film band with menisci, the mirror image, the lens-like
bridge, retracting remnants and a satellite droplet.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from simulate.camera.compose import DropSpec, RenderedDrop, render_motion
from simulate.camera.settings import CameraSettings
from tracking.io import Recording
from tracking.track import TrackSettings, track_recording

GRAVITY_M_S2 = 9.80665
RADIUS_M = 0.875e-3  # the paper's granule, d = 1.75 mm
#: fewer approach frames than the camera's default so that a 2.36 m/s fall fits the 512-row view
CAMERA = CameraSettings(approach_frames=12)


class KinematicImpact:
    """Free fall into the film, rest on the wall, rebound, bridge thinning to rupture.

    Parameters
    ----------
    v0 : float
        Speed at the film surface, m/s.
    layer_m : float
        Film thickness, m (0: dry wall, no bridge).
    e : float
        Rebound speed over impact speed.
    rupture_after_emerge_s : float
        Time from emergence (lowest point back at the surface) to rupture, s.
    neck_end_frac : float
        Neck radius just before rupture as a fraction of the granule radius.
    hold_frac : float
        Fraction of the bridge time at the end during which the neck stays at ``neck_end_frac``
        (a lingering thin filament, as in the CaBER case); 0: it thins linearly to the end.
    stuck : bool
        The granule stays on the wall (no rebound, no rupture).
    """

    def __init__(self, v0: float = 2.36, layer_m: float = 200e-6, e: float = 0.5,
                 rupture_after_emerge_s: float = 1.9e-3, neck_end_frac: float = 0.05,
                 hold_frac: float = 0.0, stuck: bool = False) -> None:
        self.v0, self.h, self.stuck = v0, layer_m, stuck
        self.t_wall_contact_s = layer_m / v0
        self.t_wall_release_s = math.inf if stuck else self.t_wall_contact_s + 20e-6
        self.v_rebound = -e * v0
        wet = layer_m > 0 and not stuck
        self.t_emerge_s = self.t_wall_release_s + layer_m / abs(self.v_rebound) if wet else math.nan
        self.t_rupture_s = self.t_emerge_s + rupture_after_emerge_s if wet else math.nan
        if stuck:
            self.t_end_s = self.t_wall_contact_s + 1e-3
        elif wet:
            self.t_end_s = self.t_rupture_s
        else:
            self.t_end_s = self.t_wall_release_s
        self.neck_end, self.hold = neck_end_frac, hold_frac

    def sol(self, t: np.ndarray) -> np.ndarray:
        """Displacement x (m, down) and velocity (m/s, down), shape (2, n)."""
        t = np.atleast_1d(np.asarray(t, float))
        x, v = np.empty_like(t), np.empty_like(t)
        falling = t < self.t_wall_contact_s
        x[falling], v[falling] = self.v0 * t[falling], self.v0
        resting = (t >= self.t_wall_contact_s) & (t < self.t_wall_release_s)
        x[resting], v[resting] = self.h, 0.0
        up = t >= self.t_wall_release_s
        dt = t[up] - self.t_wall_release_s
        x[up] = self.h + self.v_rebound * dt + 0.5 * GRAVITY_M_S2 * dt**2
        v[up] = self.v_rebound + GRAVITY_M_S2 * dt
        return np.vstack([x, v])

    def neck_radius_m(self, t: np.ndarray) -> np.ndarray:
        """Neck radius, m (NaN outside emergence..rupture)."""
        t = np.atleast_1d(np.asarray(t, float))
        radius = np.full_like(t, np.nan)
        if not math.isfinite(self.t_rupture_s):
            return radius
        on = (t >= self.t_emerge_s) & (t < self.t_rupture_s)
        span = (self.t_rupture_s - self.t_emerge_s) * (1.0 - self.hold)
        frac = np.clip((t[on] - self.t_emerge_s) / span, 0.0, 1.0)
        radius[on] = RADIUS_M * (0.42 * (1.0 - frac) + self.neck_end * frac)
        return radius


#: the drop kinds the tests use: keyword arguments of KinematicImpact
KINDS = {
    "wet": {},
    "wet_late": {"rupture_after_emerge_s": 2.05e-3},
    "snap": {"rupture_after_emerge_s": 1.5e-3, "neck_end_frac": 0.2},   # ruptures at 12 px
    # a neck thinned to 0.6 px that lingers for the last 35 % (~2.7 frames) of the bridge time
    "filament": {"neck_end_frac": 0.009, "hold_frac": 0.35},
    "dry": {"layer_m": 0.0, "e": 0.74},
    "stuck": {"stuck": True},
}


@lru_cache(maxsize=None)
def rendered(kind: str, seed: int = 0, camera: CameraSettings = CAMERA) -> tuple[RenderedDrop, KinematicImpact]:
    """Render (once per session) a drop of one of the :data:`KINDS`."""
    motion = KinematicImpact(**KINDS[kind])
    spec = DropSpec(radius_m=RADIUS_M, layer_thickness_m=motion.h, v_impact_m_s=motion.v0,
                    col_offset_m=0.02e-3 * seed, horizontal_velocity_m_s=0.01)
    return render_motion(motion, spec, camera, seed=seed, rig_seed=seed), motion


def recording(drop: RenderedDrop) -> Recording:
    """The rendered frames as an in-memory recording."""
    return Recording.from_array(drop.frames, fps=drop.camera.fps)


@lru_cache(maxsize=None)
def tracked(kind: str, seed: int = 0, settings: TrackSettings = TrackSettings()):
    """(drop, track joined with the truth, meta) of a rendered drop, computed once per session.

    The track gains truth columns ``true_row_px, true_col_px, true_radius_px, true_neck_px,
    true_phase`` and ``event_in_exposure`` (:func:`exposure_spans_event`) for the frames it
    analysed.
    """
    drop, _ = rendered(kind, seed)
    track, meta = track_recording(recording(drop), settings=settings)
    truth = drop.truth.set_index("frame").loc[track["frame"]]
    joined = track.assign(
        true_row_px=truth["row_px"].to_numpy(), true_col_px=truth["col_px"].to_numpy(),
        true_radius_px=truth["radius_px"].to_numpy(), true_neck_px=truth["neck_px"].to_numpy(),
        true_phase=truth["phase"].to_numpy(),
        event_in_exposure=exposure_spans_event(drop, track["frame"].to_numpy()),
    )
    return drop, joined, meta


def exposure_spans_event(drop: RenderedDrop, frames: np.ndarray) -> np.ndarray:
    """True for the frames whose exposure contains the surface contact, the wall contact or
    the rupture: their image is the mean over a motion that turns or stops within the
    exposure, while the truth is the mid-exposure state, so they measure the camera model,
    not the tracker."""
    s, half = drop.summary, 0.5 * drop.camera.exposure_s
    t = np.asarray(frames) / drop.camera.fps
    events = [s[k] for k in ("t_surface_s", "t_wall_s", "t_rupture_s") if np.isfinite(s[k])]
    return np.any([np.abs(t - e) <= half for e in events], axis=0) if events else np.zeros(t.shape, bool)


def centre_error(track) -> np.ndarray:
    """Euclidean centre error per frame, px."""
    return np.hypot(track["row_px"] - track["true_row_px"], track["col_px"] - track["true_col_px"]).to_numpy()


__all__ = ["CAMERA", "KINDS", "KinematicImpact", "centre_error", "exposure_spans_event", "recording", "rendered", "tracked"]
