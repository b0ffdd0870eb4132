"""Compose and render one drop from its motion: timeline -> instants -> frames + truth.

The simulator gives x(t), v(t) and the bridge neck from the first contact with the film
surface (simulator t = 0) to rupture or rest; :class:`~simulate.camera.timeline.DropTimeline`
adds the free fall before and the flight after; here every frame is turned into the
instants of its exposure (granule centre, bridge neck, remnants, satellite droplet, in
pixels) for :class:`~simulate.camera.render.SceneRenderer`, and the truth table is built.

Coordinates: pixel (0, 0)'s centre is at row 0.0, col 0.0; rows grow downward; the wall top
is at ``camera.wall_row_px`` and the flat film surface ``layer_thickness / scale`` above it.
The granule centre row is ``surface_row_px - radius_px + x / scale``.
Frame i is exposed symmetrically about its time stamp ``t_s = i / fps``; the truth gives the
state at that instant (mid-exposure).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from simulate.camera.render import Instants, SceneGeometry, SceneRenderer
from simulate.camera.settings import CameraSettings
from simulate.camera.timeline import DropTimeline, ImpactMotion
from simulate.params import STANDARD_GRAVITY_M_S2

#: per-frame ground-truth columns (docs/CONTRACTS.md section 3), then the centre in mm, the
#: centre averaged over the exposure, the length of its path during the exposure and the
#: simulator's own neck width (``neck_px`` is the drawn one; they differ with pinch_off)
TRUTH_COLUMNS = ("frame", "t_s", "row_px", "col_px", "radius_px", "x_m", "v_m_s", "phase",
                 "bridge", "neck_px", "neck_row_px", "row_mm", "col_mm", "row_mean_px",
                 "col_mean_px", "blur_px", "neck_model_px")


@dataclass(frozen=True)
class DropSpec:
    """The physical facts of one drop that the camera needs besides its motion.

    Parameters
    ----------
    radius_m : float
        Granule radius (m).
    layer_thickness_m : float
        True film thickness (m); 0 for a dry wall.
    v_impact_m_s : float
        Downward speed at the film surface (m/s).
    col_offset_m : float
        Horizontal offset of the granule centre from ``camera.col_centre_px`` (m).
    horizontal_velocity_m_s : float
        Horizontal velocity (m/s, toward larger columns), constant over the record.
    gravity_m_s2 : float
        Gravitational acceleration (m/s^2) before and after the simulated span.
    surface_tension_n_m, liquid_density_kg_m3, viscosity_pa_s : float
        The liquid, for the drawn pinch-off of the bridge (``CameraSettings.pinch_off``).
    """

    radius_m: float
    layer_thickness_m: float
    v_impact_m_s: float
    col_offset_m: float = 0.0
    horizontal_velocity_m_s: float = 0.0
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    surface_tension_n_m: float = 43.6e-3
    liquid_density_kg_m3: float = 1000.0
    viscosity_pa_s: float = 4.5e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise ValueError(f"DropSpec.radius_m = {self.radius_m!r}: must be > 0")
        if not (math.isfinite(self.layer_thickness_m) and self.layer_thickness_m >= 0):
            raise ValueError(
                f"DropSpec.layer_thickness_m = {self.layer_thickness_m!r}: must be >= 0")
        if not (math.isfinite(self.v_impact_m_s) and self.v_impact_m_s > 0):
            raise ValueError(f"DropSpec.v_impact_m_s = {self.v_impact_m_s!r}: must be > 0")
        for name in ("liquid_density_kg_m3", "viscosity_pa_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"DropSpec.{name} = {value!r}: must be > 0")
        # zero surface tension is a valid model (ImpactParams allows it): no capillary bridge
        # force, and no pinch-off law for the drawn neck
        if not (math.isfinite(self.surface_tension_n_m) and self.surface_tension_n_m >= 0):
            raise ValueError(f"DropSpec.surface_tension_n_m = {self.surface_tension_n_m!r}: must be >= 0")


@dataclass(frozen=True)
class RenderedDrop:
    """A rendered recording with its ground truth.

    Attributes
    ----------
    frames : ndarray
        (n, rows, cols) uint8, or uint16 holding 12- or 16-bit values.
    truth : pandas.DataFrame
        One row per frame, columns :data:`TRUTH_COLUMNS`: ``t_s`` (s), centre ``row_px``,
        ``col_px`` at mid-exposure, ``radius_px``, ``x_m`` (paper displacement, m, down),
        ``v_m_s`` (downward velocity), ``phase``, ``bridge`` (bool), ``neck_px`` (full neck
        width, NaN without bridge), ``neck_row_px``, centre ``row_mm``, ``col_mm``;
        ``row_mean_px``, ``col_mean_px``: the centre averaged over the exposure (what the
        motion-blurred silhouette is centred on; it differs from the mid-exposure centre when
        the motion is not uniform, e.g. in a frame whose exposure spans the wall contact),
        ``blur_px``: length of the centre's path during the exposure, ``neck_model_px``: the
        simulator's neck width (``neck_px`` is the drawn neck, thinner near rupture when
        ``camera.pinch_off``).
    summary : dict
        Scalars of the drop (times from frame 0, NaN if n/a): ``fps, mm_per_px, radius_px,
        surface_row_px, wall_row_px, t_surface_s, t_wall_s, t_rupture_s, v_impact_m_s,
        v_rebound_m_s, e_n, stuck, rupture_height_m, layer_thickness_m, viscosity_pa_s, seed,
        tilt_rad``; the surface and wall rows are those of the (tilted) lines at the centre
        column. :func:`render_motion` fills the geometric ones, ``render_drop`` the rest.
    sidecar : dict
        Metadata keys of docs/CONTRACTS.md section 2 as a lab would write them.
    camera : CameraSettings
        The camera that took it.
    """

    frames: np.ndarray
    truth: pd.DataFrame
    summary: dict[str, Any]
    sidecar: dict[str, Any] = field(default_factory=dict)
    camera: CameraSettings = field(default_factory=CameraSettings)


def _first_frame_time(spec: DropSpec, camera: CameraSettings, geometry: SceneGeometry,
                      rng: np.random.Generator) -> float:
    """Simulator time of frame 0: ``approach_frames`` frames before the surface contact.

    The contact falls a random fraction of a frame interval after frame
    ``approach_frames - 1``, as a free-running camera would catch it. With
    ``camera.start_row_px``, frame 0 is that fraction of a frame interval before the centre
    passes the start row (:func:`_time_at_start_row`).
    """
    phase = rng.uniform(0.0, 1.0)
    if camera.start_row_px is not None:
        return _time_at_start_row(spec, camera, geometry, phase)
    t_surface = (camera.approach_frames - 1 + phase) / camera.fps
    t0 = -t_surface
    x0 = spec.v_impact_m_s * t0 + 0.5 * spec.gravity_m_s2 * t0**2
    top_row = geometry.surface_row_px - 2 * geometry.radius_px + x0 / camera.m_per_px
    if top_row < 0:
        need = geometry.surface_row_px - top_row
        raise ValueError(
            f"camera: {camera.approach_frames} approach frames at {spec.v_impact_m_s:.3g} m/s "
            f"need {need:.0f} px above the film surface, the view has "
            f"{geometry.surface_row_px:.0f}: lower approach_frames or raise fps or rows")
    return t0


def _time_at_start_row(spec: DropSpec, camera: CameraSettings, geometry: SceneGeometry,
                       phase: float) -> float:
    """Simulator time (s) ``phase`` frame intervals before the centre passes the start row.

    Free fall x(t) = v t + g t^2 / 2 (t < 0) solved for the start row's displacement.

    Raises
    ------
    ValueError
        When the start row is below the centre's row at the film contact, or above the
        height the granule can have fallen from (v^2 / 2 g), or within the last frame
        interval before that height (frame 0 would show it rising).
    """
    start = camera.start_row_px
    contact_row = geometry.surface_row_px - geometry.radius_px
    x = (start - contact_row) * camera.m_per_px
    if x > 0:
        raise ValueError(f"camera: start_row_px = {start:g} is below the granule centre's row "
                         f"at the film contact ({contact_row:.1f}): the granule must start above it")
    v, g = spec.v_impact_m_s, spec.gravity_m_s2
    if g <= 0:
        return x / v - phase / camera.fps
    discriminant = v * v + 2.0 * g * x
    release = -v / g  # when the granule was at rest, at the top of its fall
    if discriminant < 0:
        highest = contact_row - v * v / (2.0 * g) / camera.m_per_px
        raise ValueError(f"camera: start_row_px = {start:g} is above the highest row a granule "
                         f"reaching the film at {v:.3g} m/s fell from ({highest:.0f})")
    t0 = (-v + math.sqrt(discriminant)) / g - phase / camera.fps
    if t0 < release:
        raise ValueError(f"camera: start_row_px = {start:g} lies within one frame's fall of the "
                         "height the granule fell from: frame 0 would show it rising; start lower")
    return t0


class _Composer:
    """Turns the timeline of one drop into sub-sample instants and truth rows (pixel units)."""

    def __init__(self, timeline: DropTimeline, spec: DropSpec, camera: CameraSettings,
                 renderer: SceneRenderer) -> None:
        self.timeline, self.spec, self.camera, self.renderer = timeline, spec, camera, renderer
        self.g = renderer.geometry
        motion = timeline.motion
        self.t_rupture = motion.t_rupture_s if math.isfinite(motion.t_rupture_s) else math.nan
        if math.isfinite(self.t_rupture):
            x_r, v_r = timeline.state(np.array([self.t_rupture]))
            self.row_rupture = self.row_of(x_r)[0]
            neck = self.drawn_neck_radius_px(np.array([self.t_rupture - 1e-9]))[0]
            neck = neck if math.isfinite(neck) else 0.0
            self.attach_rupture = renderer.attach_height_px(self.row_rupture, neck)
            self.neck_height_rupture = self.neck_height(np.array([neck]),
                                                        np.array([self.attach_rupture]))[0]
            self.v_rupture_px_s = float(v_r[0]) / camera.m_per_px

    def pinch_radius_m(self, before_s: np.ndarray) -> np.ndarray:
        """Largest neck radius (m) a liquid thread can have ``before_s`` ahead of pinch-off.

        The smaller of the inviscid law r = 0.7 (γ/ρ)^(1/3) τ^(2/3) (Day, Hinch & Lister,
        PRL 80, 1998) and the visco-capillary law r = 0.0709 γ τ / η (Papageorgiou, Phys.
        Fluids 7, 1995), τ the time left to pinch-off.
        """
        s = self.spec
        tau = np.clip(before_s, 0.0, None)
        capillary_speed = (s.surface_tension_n_m / s.liquid_density_kg_m3) ** (1 / 3)
        inviscid = 0.7 * capillary_speed * tau ** (2 / 3)
        viscous = 0.0709 * s.surface_tension_n_m * tau / s.viscosity_pa_s
        return np.minimum(inviscid, viscous)

    def drawn_neck_radius_px(self, t_sim: np.ndarray) -> np.ndarray:
        """Radius (px) of the neck as drawn: the simulator's, bounded by the pinch-off laws
        (not without surface tension: they describe a capillary thread)."""
        neck = self.timeline.neck_radius_m(t_sim) / self.camera.m_per_px
        if self.camera.pinch_off and math.isfinite(self.t_rupture) and self.spec.surface_tension_n_m > 0:
            neck = np.minimum(neck, self.pinch_radius_m(self.t_rupture - t_sim)
                              / self.camera.m_per_px)
        return neck

    def row_of(self, x_m: np.ndarray) -> np.ndarray:
        return self.g.surface_row_px - self.g.radius_px + x_m / self.camera.m_per_px

    def col_of(self, t_sim: np.ndarray) -> np.ndarray:
        s = self.spec
        shift = s.col_offset_m + s.horizontal_velocity_m_s * t_sim
        return self.camera.col_centre_px + shift / self.camera.m_per_px

    def neck_height(self, neck_radius_px: np.ndarray, attach_px: np.ndarray) -> np.ndarray:
        """Neck height above the surface: mid-bridge at first, sinking as the neck thins."""
        c = self.camera
        thinness = np.clip(neck_radius_px / (c.bridge_top_radius * self.g.radius_px), 0.0, 1.0)
        return (0.3 + 0.2 * thinness) * attach_px

    def instants(self, t_sim: np.ndarray) -> Instants:
        c, g = self.camera, self.g
        x, _ = self.timeline.state(t_sim)
        row, col = self.row_of(x), self.col_of(t_sim)
        neck = self.drawn_neck_radius_px(t_sim)
        attach = np.array([self.renderer.attach_height_px(r, n) for r, n in zip(row, neck)])
        neck_h = np.where(np.isfinite(neck), self.neck_height(neck, attach), np.nan)
        upper = np.zeros_like(t_sim)
        lower = np.zeros_like(t_sim)
        sat_row = np.full_like(t_sim, np.nan)
        sat_col = np.full_like(t_sim, np.nan)
        cap = np.zeros_like(t_sim)
        if math.isfinite(self.t_rupture):
            dt = t_sim - self.t_rupture
            after = dt >= 0
            decay = np.exp(-np.clip(dt, 0, None) / c.retraction_s)
            lower = np.where(after, self.neck_height_rupture * decay, 0.0)
            upper = np.where(after, (self.attach_rupture - self.neck_height_rupture) * decay, 0.0)
            lower[lower < 0.3] = 0.0
            upper[upper < 0.3] = 0.0
            cap = np.where(after, c.liquid_cap * g.radius_px * (1.0 - decay), 0.0)
            neck_h = np.where(after, self.neck_height_rupture, neck_h)
            if c.satellite_fraction > 0:
                v_sat = 0.1 * self.v_rupture_px_s  # px/s, downward positive: the neck moves slowly
                g_px = self.spec.gravity_m_s2 / c.m_per_px
                height = (self.neck_height_rupture - v_sat * dt - 0.5 * g_px * dt**2)
                alive = after & (height > c.satellite_fraction * g.radius_px)
                sat_row = np.where(alive, g.surface_row_px - height, np.nan)
                sat_col = np.where(alive, self.col_of(np.full_like(t_sim, self.t_rupture)), np.nan)
        return Instants(row_px=row, col_px=col, neck_radius_px=neck, neck_height_px=neck_h,
                        upper_remnant_px=upper, lower_remnant_px=lower,
                        satellite_row_px=sat_row, satellite_col_px=sat_col,
                        angle_rad=self.spin_angle_rad(t_sim), cap_px=cap)

    def spin_angle_rad(self, t_sim: np.ndarray) -> np.ndarray:
        """Rotation of the granule (rad, clockwise in the image) at simulator times t_sim.

        2 pi ``spin_hz`` t, frozen once a stuck granule has come to rest.
        """
        motion = self.timeline.motion
        t = np.minimum(t_sim, motion.t_end_s) if motion.stuck else t_sim
        return 2.0 * math.pi * self.camera.spin_hz * t


def _frame_count(timeline: DropTimeline, composer: _Composer, t0: float,
                 camera: CameraSettings) -> int:
    """Frames until the granule has left the view upward, fallen back, or ``max_frames``."""
    t = t0 + np.arange(camera.max_frames) / camera.fps
    x, v = timeline.state(t)
    rows = composer.row_of(x)
    after = t > timeline.motion.t_end_s
    gone = after & (rows + composer.g.radius_px < -0.5)
    fallen_back = after & (x >= 0) & (v > 0) & (not timeline.motion.stuck)
    stop = np.flatnonzero(gone | fallen_back)
    return int(stop[0]) if stop.size else camera.max_frames


#: most instants per exposure (a granule crossing 128 px within one exposure: 5 m/s for 1 ms
#: at 0.04 mm/px, a 1000 fps camera with the shutter open the whole frame)
MAX_EXPOSURE_INSTANTS = 256


def _path_px(composer: _Composer, t_mid: float, camera: CameraSettings) -> float:
    """Length (px) of the granule centre's path during the exposure, probed at 9 instants."""
    probes = t_mid + np.linspace(-0.5, 0.5, 9) * camera.exposure_s
    x, _ = composer.timeline.state(probes)
    return float(np.sum(np.hypot(np.diff(composer.row_of(x)), np.diff(composer.col_of(probes)))))


def _offsets_for_path(path_px: float, camera: CameraSettings) -> np.ndarray:
    """Instants (s, relative to mid-exposure) spread evenly over the exposure.

    Their number keeps the granule's path between two instants below ``blur_step_px``
    (``path_px`` from :func:`_path_px`, probed at 9 instants, so a bounce inside the
    exposure counts); a granule at rest is exposed at one instant.
    """
    n = min(max(math.ceil(path_px / camera.blur_step_px), 1), MAX_EXPOSURE_INSTANTS)
    return ((np.arange(n) + 0.5) / n - 0.5) * camera.exposure_s


def _exposure_offsets(composer: _Composer, t_mid: float, camera: CameraSettings) -> np.ndarray:
    """:func:`_offsets_for_path` of the exposure centred on simulator time ``t_mid`` (s)."""
    return _offsets_for_path(_path_px(composer, t_mid, camera), camera)


def render_motion(motion: ImpactMotion, spec: DropSpec, camera: CameraSettings = CameraSettings(),
                  seed: int = 0, rig_seed: int = 0,
                  progress: Callable[[], Any] | None = None) -> RenderedDrop:
    """Render a drop whose motion is given (normally a :class:`SimulationResult`).

    Parameters
    ----------
    motion : ImpactMotion
        x(t), v(t) (m, m/s) and the neck radius from surface contact to rupture or rest.
    spec : DropSpec
        Granule radius, true film thickness, impact speed and horizontal motion (SI).
    camera : CameraSettings
        The camera.
    seed : int
        Seed of this drop's random draws (trigger phase, flicker phase, sensor noise).
    rig_seed : int
        Seed of the rig's fixed features (dust, wall texture), shared by a batch.
    progress : callable, optional
        Called with no argument after each frame (e.g. a tqdm ``update``).

    Returns
    -------
    RenderedDrop
        Frames and truth; ``summary`` holds the geometry and the motion's event times
        converted to recording time. The caller adds the physical fields and the sidecar.
    """
    rng = np.random.default_rng(seed)
    radius_px = spec.radius_m / camera.m_per_px
    wall_row = camera.wall_row_px
    # the core speckle has its own stream, so a seed's other draws do not depend on it
    speckle_seed = int(np.random.SeedSequence([seed, 1]).generate_state(1)[0])
    geometry = SceneGeometry(radius_px=radius_px, wall_row_px=wall_row,
                             surface_row_px=wall_row - spec.layer_thickness_m / camera.m_per_px,
                             shape_phase_rad=tuple(rng.uniform(0.0, 2 * math.pi, 2)),
                             granule_seed=speckle_seed)
    timeline = DropTimeline(motion=motion, v_impact_m_s=spec.v_impact_m_s,
                            gravity_m_s2=spec.gravity_m_s2)
    renderer = SceneRenderer(camera, geometry, rig_seed)
    composer = _Composer(timeline, spec, camera, renderer)
    t0 = _first_frame_time(spec, camera, geometry, rng)
    n_frames = _frame_count(timeline, composer, t0, camera)
    flicker_phase = rng.uniform(0.0, 2 * math.pi)
    dtype = np.uint8 if camera.bit_depth == 8 else np.uint16
    frames = np.empty((n_frames, camera.rows, camera.cols), dtype=dtype)
    previous: tuple[Instants, np.ndarray] | None = None
    blur_px = np.empty(n_frames)
    exposures = []  # the instants of every frame's exposure, simulator time (s)
    for i in range(n_frames):
        t_mid = t0 + i / camera.fps
        blur_px[i] = _path_px(composer, t_mid, camera)
        exposures.append(t_mid + _offsets_for_path(blur_px[i], camera))
        instants = composer.instants(exposures[i])
        if previous is not None and _same_instants(previous[0], instants):
            transmission = previous[1]  # a granule at rest: only the sensor noise changes
        else:
            transmission = renderer.transmission(instants)
            previous = (instants, transmission)
        frames[i] = renderer.expose(transmission, i / camera.fps, flicker_phase, rng)
        if progress is not None:
            progress()
    truth = _truth_table(timeline, composer, t0, exposures, blur_px, camera)
    summary = _summary(motion, geometry, camera, t0, seed)
    return RenderedDrop(frames=frames, truth=truth, summary=summary, camera=camera)


def _same_instants(a: Instants, b: Instants) -> bool:
    """True when two exposures see exactly the same scene."""
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
               for f in dataclasses.fields(Instants))


def scene_to_image(camera: CameraSettings, row: np.ndarray, col: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Scene (wall horizontal) to image pixel coordinates: rotation by the camera's tilt.

    The rotation is about the frame centre; a line of constant scene row appears with
    slope d row / d col = tan(tilt).
    """
    if camera.tilt_rad == 0:
        return np.asarray(row, dtype=float), np.asarray(col, dtype=float)
    r0, c0 = (camera.rows - 1) / 2.0, (camera.cols - 1) / 2.0
    cos, sin = math.cos(camera.tilt_rad), math.sin(camera.tilt_rad)
    d_row, d_col = np.asarray(row) - r0, np.asarray(col) - c0
    return r0 + d_row * cos + d_col * sin, c0 - d_row * sin + d_col * cos


def line_row_at_centre(camera: CameraSettings, scene_row: float) -> float:
    """Image row, at the centre column, of the line that is the scene row ``scene_row``."""
    r0 = (camera.rows - 1) / 2.0
    return r0 + (scene_row - r0) / math.cos(camera.tilt_rad)


def _truth_table(timeline: DropTimeline, composer: _Composer, t0: float,
                 exposures: list[np.ndarray], blur_px: np.ndarray,
                 camera: CameraSettings) -> pd.DataFrame:
    """Per-frame truth; ``exposures`` and ``blur_px`` are each frame's exposure instants and
    centre path length, as the frames were rendered with them."""
    n_frames = len(exposures)
    t_sim = t0 + np.arange(n_frames) / camera.fps
    x, v = timeline.state(t_sim)
    s = composer.instants(t_sim)
    row, col = scene_to_image(camera, composer.row_of(x), composer.col_of(t_sim))
    bridge = np.isfinite(s.neck_radius_px)
    neck_row, _ = scene_to_image(camera, composer.g.surface_row_px - s.neck_height_px, s.col_px)
    mean_row, mean_col = np.empty(n_frames), np.empty(n_frames)
    for i, t_exposure in enumerate(exposures):
        x_exposure, _ = timeline.state(t_exposure)
        rows_i, cols_i = scene_to_image(camera, composer.row_of(x_exposure),
                                        composer.col_of(t_exposure))
        mean_row[i], mean_col[i] = rows_i.mean(), cols_i.mean()
    return pd.DataFrame({
        "frame": np.arange(n_frames),
        "t_s": np.arange(n_frames) / camera.fps,
        "row_px": row,
        "col_px": col,
        "radius_px": composer.g.radius_px,
        "x_m": x,
        "v_m_s": v,
        "phase": timeline.phase(t_sim).astype(str),
        "bridge": bridge,
        "neck_px": np.where(bridge, 2.0 * s.neck_radius_px, np.nan),
        "neck_row_px": np.where(bridge, neck_row, np.nan),
        "row_mm": row * camera.mm_per_px,
        "col_mm": col * camera.mm_per_px,
        "row_mean_px": mean_row,
        "col_mean_px": mean_col,
        "blur_px": blur_px,
        "neck_model_px": np.where(bridge, 2.0 * timeline.neck_radius_m(t_sim) / camera.m_per_px,
                                  np.nan),
    }, columns=list(TRUTH_COLUMNS))


def _summary(motion: ImpactMotion, geometry: SceneGeometry, camera: CameraSettings, t0: float,
             seed: int) -> dict[str, Any]:
    def recorded(t: float) -> float:
        return float(t - t0) if math.isfinite(t) else math.nan

    t_wall = motion.t_wall_contact_s
    return {
        "fps": camera.fps,
        "mm_per_px": camera.mm_per_px,
        "radius_px": geometry.radius_px,
        "surface_row_px": line_row_at_centre(camera, geometry.surface_row_px),
        "wall_row_px": line_row_at_centre(camera, geometry.wall_row_px),
        "t_surface_s": recorded(0.0),
        "t_wall_s": recorded(t_wall),
        "t_rupture_s": recorded(motion.t_rupture_s),
        "seed": seed,
        "tilt_rad": camera.tilt_rad,
    }
