"""Settings of the synthetic high-speed camera and of the drop-to-drop scatter of a batch.

Both are small frozen dataclasses in SI units (metres, seconds, pascal seconds); pixel-valued
fields carry a ``_px`` suffix. Every field is validated on construction, so a bad value fails
with a message naming the field instead of producing a strange recording.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


def _require(condition: bool, owner: str, field: str, value: object, rule: str) -> None:
    if not condition:
        raise ValueError(f"{owner}.{field} = {value!r}: {rule}")


@dataclass(frozen=True)
class CameraSettings:
    """A backlit side-view high-speed camera looking at a granule hitting a (wet) wall.

    Geometry and timing
    -------------------
    fps : float
        Recording rate in frames per second (the true rate; the AVI writer puts a wrong 30 fps
        playback rate in the container, as camera exports do).
    rows, cols : int
        Frame size in pixels. The wall is at the bottom.
    mm_per_px : float
        Image scale in millimetres per pixel (the only lab unit here, as in sidecars).
    wall_band_px : float
        Height of the dark wall band at the bottom of the frame; the wall top is at row
        ``rows - wall_band_px`` (a fractional value puts the edge between pixel centres).
    col_centre_px : float
        Column of the granule centre at the surface contact (before horizontal scatter).
    tilt_rad : float
        Roll of the camera: the wall appears as a line whose row grows by tan(tilt) per
        column (the scene is rotated about the frame centre; truth is in image axes).
    approach_frames : int
        Frames recorded before the granule reaches the film surface (free fall, for the
        approach fit); the contact falls at a random instant after the last of them. The
        granule must be wholly in view in the first one.
    max_frames : int
        Longest record; a stuck granule or a slow rebound is cut here.
    exposure_s : float
        Shutter time; the frame is the mean over instants spread evenly over it (motion
        blur). The frame's time stamp ``frame / fps`` is the middle of the exposure.
    blur_step_px : float
        Largest move of the granule between two instants of one exposure; sets the number of
        instants per frame (2.4 m/s x 50 us = 4.7 px at 0.025 mm/px: 10 instants at 0.5 px).

    Optics and sensor
    -----------------
    bit_depth : int
        8 (uint8 frames) or 12 (uint16 frames holding 0..4095).
    background_level : float
        Backlight level at the frame centre as a fraction of full scale; above 1 the
        background saturates, as in many real recordings (shared/realdata's MRAW).
    gradient : float
        Relative fall of the illumination from the top to the bottom of the frame (linear).
    vignetting : float
        Relative fall of the illumination at the frame corners (quadratic in radius).
    blur_sigma_px : float
        Standard deviation of the Gaussian optics point-spread function in pixels.
    full_well_e : float
        Electrons at full scale (sets the shot noise: sigma = sqrt(signal electrons)).
    read_noise_e : float
        Read noise in electrons (Gaussian); 0 disables it.
    flicker_amplitude : float
        Relative amplitude of the lamp flicker (sinusoidal at ``flicker_hz``, random phase).
    flicker_hz : float
        Flicker frequency; a lamp on 50 Hz mains flickers at 100 Hz.
    pixel_gain_sd : float
        Relative standard deviation of the pixels' fixed gain pattern (PRNU).
    dust_specks : int
        Number of dark, slightly blurred specks fixed on the optics.
    noise : bool
        False renders the exact expected image (no shot or read noise, no flicker): for
        tests of the geometry.

    Look of the scene (transmissions are fractions of the local backlight)
    ----------------------------------------------------------------------
    granule_transmission : float
        Brightness of the darkest part of the granule (opaque, dark).
    limb_glow : float
        Relative brightening of the granule towards its edge (as u^6, u = distance / radius):
        the real backlit sphere in shared/realdata is darkest at half radius and about 2.5
        times brighter just inside its edge.
    specular_core : float
        Peak extra brightness of the bright central core of a backlit sphere (0: none); the
        real sphere's core saturates the sensor.
    specular_core_radius : float
        Gaussian radius of the core as a fraction of the granule radius.
    specular_core_offset : tuple of float
        Offset (rows, cols) of the core from the centre, as fractions of the radius (the
        core images the lamp through the sphere, rarely exactly on axis).
    core_speckle : float
        Relative amplitude of a fine speckle fixed on the core (the real core is grainy).
    asphericity : float
        Relative amplitude of the granule's 2-lobed deviation from a circle (a 3-lobed one
        of half this amplitude comes with it), random orientation per drop: real granules
        are not perfectly round.
    film_transmission : float
        Brightness of the liquid layer band seen edge-on.
    wall_transmission : float
        Brightness of the wall band (with a fixed texture of relative depth ``wall_texture``).
    wall_texture : float
        Relative amplitude of the wall's surface texture.
    liquid_transmission : float
        Brightness of the liquid bridge column at its edges.
    liquid_lens_core : float
        Extra brightness on the axis of a thick bridge (the column acts as a cylindrical lens).
    meniscus_height : float
        Height of the meniscus on the granule or bridge foot, as a fraction of the granule
        radius; it decays over ``meniscus_length`` (same unit) away from the contact line.
    meniscus_length : float
        Decay length of the meniscus, as a fraction of the granule radius.
    bridge_top_radius : float
        Radius of the wetted circle on the granule, as a fraction of the granule radius.
    bridge_foot_radius : float
        Radius of the bridge foot on the film, as a fraction of the granule radius.
    pinch_off : bool
        Draw the bridge's neck thinning to zero before rupture: the drawn neck is the
        smaller of the simulator's and the largest a liquid thread can have that long
        before pinch-off (inviscid and visco-capillary similarity laws, see
        :meth:`simulate.camera_compose._Composer.pinch_radius_m`); the truth ``neck_px`` is
        the drawn neck. The simulator's toroidal neck is still ~0.5 R at its rupture
        height, so without this the bridge snaps while thick. Off by default so that
        closed-form test motions are drawn exactly as given; ``wetimpact render`` turns it on.
    retraction_s : float
        Time constant of the retraction of the two bridge remnants after rupture.
    satellite_fraction : float
        Radius of the satellite droplet left at the neck after rupture, as a fraction of the
        granule radius (0: no satellite).
    mirror_strength : float
        Contrast of the granule's mirror image in the film surface (0: no mirror image).
    """

    fps: float = 4000.0
    rows: int = 512
    cols: int = 256
    mm_per_px: float = 0.025
    wall_band_px: float = 32.0
    col_centre_px: float = 127.3
    tilt_rad: float = 0.0
    approach_frames: int = 15
    max_frames: int = 150
    exposure_s: float = 50e-6
    blur_step_px: float = 0.5
    bit_depth: int = 8
    background_level: float = 0.82
    gradient: float = 0.08
    vignetting: float = 0.12
    blur_sigma_px: float = 0.9
    full_well_e: float = 16000.0
    read_noise_e: float = 25.0
    flicker_amplitude: float = 0.01
    flicker_hz: float = 100.0
    pixel_gain_sd: float = 0.004
    dust_specks: int = 6
    noise: bool = True
    granule_transmission: float = 0.09
    limb_glow: float = 1.5
    asphericity: float = 0.01
    specular_core: float = 1.2
    specular_core_radius: float = 0.2
    specular_core_offset: tuple[float, float] = (0.06, 0.04)
    core_speckle: float = 0.3
    film_transmission: float = 0.55
    wall_transmission: float = 0.16
    wall_texture: float = 0.25
    liquid_transmission: float = 0.12
    liquid_lens_core: float = 0.3
    meniscus_height: float = 0.12
    meniscus_length: float = 0.35
    bridge_top_radius: float = 0.42
    bridge_foot_radius: float = 0.75
    pinch_off: bool = False
    retraction_s: float = 0.4e-3
    satellite_fraction: float = 0.08
    mirror_strength: float = 0.3

    def __post_init__(self) -> None:
        name = "CameraSettings"
        for field in ("fps", "mm_per_px", "exposure_s", "full_well_e", "flicker_hz",
                      "retraction_s", "blur_step_px"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value > 0, name, field, value, "must be > 0")
        for field in ("rows", "cols", "approach_frames", "max_frames"):
            value = getattr(self, field)
            _require(isinstance(value, int) and value >= 1, name, field, value,
                     "must be a positive integer")
        _require(self.bit_depth in (8, 12), name, "bit_depth", self.bit_depth, "must be 8 or 12")
        _require(self.dust_specks >= 0, name, "dust_specks", self.dust_specks, "must be >= 0")
        _require(self.exposure_s <= 1.0 / self.fps, name, "exposure_s", self.exposure_s,
                 f"must not exceed the frame interval 1/fps = {1.0 / self.fps:.3g} s")
        _require(0 <= self.wall_band_px < self.rows / 2, name, "wall_band_px",
                 self.wall_band_px, "must be in [0, rows / 2)")
        _require(0 <= self.col_centre_px <= self.cols - 1, name, "col_centre_px",
                 self.col_centre_px, "must lie inside the frame")
        _require(0 < self.background_level <= 2, name, "background_level",
                 self.background_level, "must be in (0, 2] (above 1 the background saturates)")
        for field in ("granule_transmission", "film_transmission",
                      "wall_transmission", "liquid_transmission", "gradient", "vignetting",
                      "flicker_amplitude", "mirror_strength", "wall_texture"):
            value = getattr(self, field)
            _require(0 <= value <= 1, name, field, value, "must be in [0, 1]")
        _require(abs(self.tilt_rad) <= 0.1, name, "tilt_rad", self.tilt_rad,
                 "must be within +-0.1 rad (a camera roll of a few degrees at most)")
        _require(0 <= self.asphericity <= 0.05, name, "asphericity", self.asphericity,
                 "must be in [0, 0.05]")
        _require(len(self.specular_core_offset) == 2
                 and all(abs(v) <= 0.5 for v in self.specular_core_offset), name,
                 "specular_core_offset", self.specular_core_offset,
                 "must be two fractions of the radius within +-0.5")
        for field in ("blur_sigma_px", "read_noise_e", "specular_core", "limb_glow",
                      "core_speckle", "pixel_gain_sd", "liquid_lens_core", "meniscus_height",
                      "satellite_fraction"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value >= 0, name, field, value, "must be >= 0")
        for field in ("specular_core_radius", "meniscus_length", "bridge_top_radius",
                      "bridge_foot_radius"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value > 0, name, field, value, "must be > 0")

    @property
    def m_per_px(self) -> float:
        """Image scale in metres per pixel."""
        return self.mm_per_px * 1e-3

    @property
    def wall_row_px(self) -> float:
        """Row of the wall's top edge (pixel-centre convention: row 0.0 is the first centre)."""
        return self.rows - 0.5 - self.wall_band_px

    @property
    def full_scale(self) -> int:
        """Largest pixel value: 255 for 8-bit, 4095 for 12-bit."""
        return 2**self.bit_depth - 1

    def replace(self, **changes: object) -> CameraSettings:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class DropScatter:
    """Drop-to-drop scatter of a batch: each drop draws its own deviations from the nominal.

    All draws are Gaussian with the given standard deviations and independent; a zero switches
    a scatter off.

    Parameters
    ----------
    impact_velocity_m_s : float
        Standard deviation of the impact velocity in m/s (release height, air drag).
    col_offset_m : float
        Standard deviation of the horizontal position at impact in metres.
    horizontal_velocity_m_s : float
        Standard deviation of the horizontal velocity in m/s (release from the nozzle).
    layer_thickness_m : float
        Standard deviation of the true film thickness around the nominal value in metres
        (the paper's balance: 5 um). The sidecar keeps the nominal value, as in the lab.
    alpha_d : float
        Relative standard deviation of the contact damping coefficient alpha_d, the model
        parameter whose scatter gives the scatter of the dry e_n (paper: 0.735 +- 0.018).
    granule_diameter_m : float
        Standard deviation of the granule diameter in metres (Table 1: 1.75 +- 0.05 mm);
        the sidecar keeps the nominal diameter.
    rupture_height : float
        Relative standard deviation of the bridge's rupture height (rupture rule "given")
        or of the withdrawal constant (rule "film_withdrawal"); for the fixed-volume rules
        the rupture height scatters through the film thickness only.
    """

    impact_velocity_m_s: float = 0.03
    col_offset_m: float = 0.1e-3
    horizontal_velocity_m_s: float = 0.01
    layer_thickness_m: float = 5e-6
    alpha_d: float = 0.08
    rupture_height: float = 0.1
    granule_diameter_m: float = 0.03e-3

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            _require(math.isfinite(value) and value >= 0, "DropScatter", field.name, value,
                     "must be a finite standard deviation >= 0")

    @classmethod
    def none(cls) -> DropScatter:
        """No scatter at all: every drop of a batch has the nominal physics."""
        return cls(**{field.name: 0.0 for field in dataclasses.fields(cls)})
