"""Settings of the synthetic high-speed camera and of the drop-to-drop scatter of a batch.

Both are small frozen dataclasses in SI units (metres, seconds, pascal seconds); pixel-valued
fields carry a ``_px`` suffix. Every field is validated on construction, so a bad value fails
with a message naming the field instead of producing a strange recording.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

#: corners of the frame where burned-in text or a scale bar can stand
CORNERS = ("top_left", "top_right", "bottom_left", "bottom_right")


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
    wall_thickness_px : float
        Thickness of the wall plate below its top edge; 0 (default): the wall band reaches
        the bottom edge of the frame. A thinner plate shows the backlight below it.
    holder_width_px : float
        Width of a dark holder (mount) below the wall plate, centred on ``col_centre_px``
        and reaching the bottom edge; 0: none. Needs ``0 < wall_thickness_px <
        wall_band_px``.
    holder_transmission : float
        Brightness of the holder.
    col_centre_px : float
        Column of the granule centre at the surface contact (before horizontal scatter).
    tilt_rad : float
        Roll of the camera: the wall appears as a line whose row grows by tan(tilt) per
        column (the scene is rotated about the frame centre; truth is in image axes).
    approach_frames : int
        Frames recorded before the granule reaches the film surface (free fall, for the
        approach fit); the contact falls at a random instant after the last of them. The
        granule must be wholly in view in the first one. Not used with ``start_row_px``.
    start_row_px : float or None
        Row (scene axes) of the granule centre at the start of the record instead of
        ``approach_frames``: frame 0 is the instant the free-falling centre passes this row,
        moved earlier by a random fraction of a frame interval (the camera's phase). Rows
        above the view are allowed: ``0`` shows about half the granule in frame 0, ``-R``
        and less an empty frame 0 and a late entry through the top border, after about
        ``-(start_row_px + R) / (v / fps / scale)`` empty frames. It must lie above the
        centre's row at the film contact and below the height the granule fell from
        (v^2 / 2 g above the film contact). None (default): ``approach_frames`` rules.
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
        8 (uint8 frames), 12 (uint16 frames holding 0..4095) or 16 (uint16, 0..65535).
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
    overlay_text : str
        Text burned into every frame by the camera software (white on a black box, after the
        sensor: no noise, the same pixels in every frame); "" (default): none.
    overlay_corner : str
        Corner of the text, one of :data:`CORNERS`.
    scale_bar_mm : float
        Length of a burned-in scale bar (a white bar with its length written above it on a
        black box); 0 (default): none.
    scale_bar_corner : str
        Corner of the scale bar, one of :data:`CORNERS` (not the text's corner).
    ruler_col_px : float or None
        Centre column of a translucent ruler standing on the wall beside the fall path (a
        vertical strip in the backlit scene, blurred and noisy like it, with dark ticks every
        ``ruler_tick_mm`` counted up from the wall top, longer every 5th and 10th); None
        (default): no ruler.
    ruler_width_px : float
        Width of the ruler strip.
    ruler_tick_mm : float
        Spacing of the ruler's ticks.
    ruler_transmission : float
        Brightness of the ruler strip (its ticks are as dark as the wall).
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
    surface_texture : float
        Relative amplitude of a rough texture fixed on the granule (a smooth random pattern
        of features about 0.1 R across multiplying its transmission); 0 (default): none.
    spin_hz : float
        Spin of the granule about the viewing axis in revolutions per second (positive:
        clockwise in the image); its texture and lobed outline turn with it, the bright
        core (an image of the lamp) does not. The spin stops when the granule comes to rest.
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
        :meth:`simulate.camera.compose._Composer.pinch_radius_m`); the truth ``neck_px`` is
        the drawn neck. The simulator's toroidal neck is still ~0.5 R at its rupture
        height, so without this the bridge snaps while thick. Off by default so that
        closed-form test motions are drawn exactly as given; ``wetimpact render`` turns it on.
    retraction_s : float
        Time constant of the retraction of the two bridge remnants after rupture.
    satellite_fraction : float
        Radius of the satellite droplet left at the neck after rupture, as a fraction of the
        granule radius (0: no satellite).
    liquid_cap : float
        Height of the liquid cap that stays on the granule after rupture, as a fraction of
        the granule radius: a lens hanging under the wetted circle, growing as the upper
        bridge remnant retracts into it and then travelling with the granule; the truth
        centre stays the granule's. 0 (default): none.
    mirror_strength : float
        Contrast of the granule's mirror image in the film surface (0: no mirror image).
    """

    fps: float = 4000.0
    rows: int = 512
    cols: int = 256
    mm_per_px: float = 0.025
    wall_band_px: float = 32.0
    wall_thickness_px: float = 0.0
    holder_width_px: float = 0.0
    holder_transmission: float = 0.05
    col_centre_px: float = 127.3
    tilt_rad: float = 0.0
    approach_frames: int = 15
    start_row_px: float | None = None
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
    overlay_text: str = ""
    overlay_corner: str = "top_left"
    scale_bar_mm: float = 0.0
    scale_bar_corner: str = "top_right"
    ruler_col_px: float | None = None
    ruler_width_px: float = 14.0
    ruler_tick_mm: float = 1.0
    ruler_transmission: float = 0.7
    noise: bool = True
    granule_transmission: float = 0.09
    limb_glow: float = 1.5
    asphericity: float = 0.01
    surface_texture: float = 0.0
    spin_hz: float = 0.0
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
    liquid_cap: float = 0.0
    mirror_strength: float = 0.3

    def __post_init__(self) -> None:
        name = "CameraSettings"
        for field in ("fps", "mm_per_px", "exposure_s", "full_well_e", "flicker_hz",
                      "retraction_s", "blur_step_px", "ruler_width_px", "ruler_tick_mm"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value > 0, name, field, value, "must be > 0")
        for field in ("rows", "cols", "approach_frames", "max_frames"):
            value = getattr(self, field)
            _require(isinstance(value, int) and value >= 1, name, field, value,
                     "must be a positive integer")
        _require(self.bit_depth in (8, 12, 16), name, "bit_depth", self.bit_depth,
                 "must be 8, 12 or 16")
        _require(self.dust_specks >= 0, name, "dust_specks", self.dust_specks, "must be >= 0")
        _require(self.exposure_s <= 1.0 / self.fps, name, "exposure_s", self.exposure_s,
                 f"must not exceed the frame interval 1/fps = {1.0 / self.fps:.3g} s")
        _require(0 <= self.wall_band_px < self.rows / 2, name, "wall_band_px",
                 self.wall_band_px, "must be in [0, rows / 2)")
        _require(0 <= self.col_centre_px <= self.cols - 1, name, "col_centre_px",
                 self.col_centre_px, "must lie inside the frame")
        self._check_wall_and_holder(name)
        self._check_overlays(name)
        _require(self.start_row_px is None or math.isfinite(self.start_row_px), name,
                 "start_row_px", self.start_row_px, "must be None or a finite row")
        _require(0 < self.background_level <= 2, name, "background_level",
                 self.background_level, "must be in (0, 2] (above 1 the background saturates)")
        for field in ("granule_transmission", "film_transmission",
                      "wall_transmission", "liquid_transmission", "gradient", "vignetting",
                      "flicker_amplitude", "mirror_strength", "wall_texture",
                      "holder_transmission", "ruler_transmission"):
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
                      "satellite_fraction", "surface_texture", "liquid_cap"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value >= 0, name, field, value, "must be >= 0")
        for field in ("specular_core_radius", "meniscus_length", "bridge_top_radius",
                      "bridge_foot_radius"):
            value = getattr(self, field)
            _require(math.isfinite(value) and value > 0, name, field, value, "must be > 0")

        _require(math.isfinite(self.spin_hz), name, "spin_hz", self.spin_hz, "must be finite")

    def _check_wall_and_holder(self, name: str) -> None:
        _require(0 <= self.wall_thickness_px <= self.wall_band_px, name, "wall_thickness_px",
                 self.wall_thickness_px, "must be in [0, wall_band_px] (0: down to the bottom edge)")
        _require(math.isfinite(self.holder_width_px) and self.holder_width_px >= 0, name,
                 "holder_width_px", self.holder_width_px, "must be >= 0")
        _require(self.holder_width_px == 0
                 or 0 < self.wall_thickness_px < self.wall_band_px, name, "holder_width_px",
                 self.holder_width_px, "a holder needs a wall plate thinner than the wall band "
                 "(0 < wall_thickness_px < wall_band_px)")

    def _check_overlays(self, name: str) -> None:
        for field in ("overlay_corner", "scale_bar_corner"):
            value = getattr(self, field)
            _require(value in CORNERS, name, field, value, f"must be one of {CORNERS}")
        _require(self.overlay_text.isprintable() and self.overlay_text.isascii(), name,
                 "overlay_text", self.overlay_text, "must be printable ASCII on one line")
        _require(math.isfinite(self.scale_bar_mm) and self.scale_bar_mm >= 0, name,
                 "scale_bar_mm", self.scale_bar_mm, "must be >= 0")
        _require(not (self.overlay_text and self.scale_bar_mm > 0
                      and self.overlay_corner == self.scale_bar_corner), name,
                 "scale_bar_corner", self.scale_bar_corner, "must differ from overlay_corner")
        _require(self.ruler_col_px is None or 0 <= self.ruler_col_px <= self.cols - 1, name,
                 "ruler_col_px", self.ruler_col_px, "must be None or lie inside the frame")

    def with_granule_contrast(self, contrast: float) -> CameraSettings:
        """A copy whose granule's darkest part is ``contrast`` below the local backlight.

        ``granule_transmission`` becomes ``1 - contrast``; the limb glow (relative to the
        granule's transmission) and the specular core are scaled with the granule's darkness:
        the light the limb adds at the edge and the core's peak are multiplied by
        ``contrast / (1 - granule_transmission)``, so the look keeps its proportions and a
        faint granule stays a faint dark disc (from the defaults at contrast 0.1: darkest
        0.90, limb edge 0.91, core peak 1.03 of the backlight over 0.2 R) instead of turning
        into a ring brighter than the background (0.9 x (1 + 1.5) = 2.25 at the limb).

        Parameters
        ----------
        contrast : float
            Darkness of the granule's darkest part as a fraction of the backlight, in (0, 1]
            (0.1: 10 % darker than the background).

        Returns
        -------
        CameraSettings
            The copy (validated again).
        """
        _require(0 < contrast <= 1, "CameraSettings.with_granule_contrast", "contrast",
                 contrast, "must be in (0, 1]")
        old_t, new_t = self.granule_transmission, 1.0 - contrast
        shrink = contrast / (1.0 - old_t) if old_t < 1 else 0.0
        glow_excess = old_t * self.limb_glow * shrink  # light the limb adds at its edge
        return self.replace(granule_transmission=new_t,
                            limb_glow=glow_excess / new_t if new_t > 0 else 0.0,
                            specular_core=self.specular_core * shrink)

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
        """Largest pixel value: 255 for 8-bit, 4095 for 12-bit, 65535 for 16-bit."""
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
