"""Raster side of the synthetic camera: backlit scene, objects, optics, sensor.

The image is built as a *transmission* map T (fraction of the local backlight reaching the
sensor, with the specular core of the granule as extra light), then

    signal = illumination(row, col) x flicker(t) x blur(mean over the exposure of T)

and finally shot + read noise and quantisation. Illumination includes the pixels' fixed
gain pattern; a camera tilt rotates the blurred scene about the frame centre (bilinear).
Everything that does not move (film band, wall and its texture, dust on the optics) is
rendered and blurred once per drop; each frame re-renders only boxes around the granule,
the bridge and meniscus, and the satellite, and pastes them in.

Anti-aliasing is analytic: a disc's coverage of a pixel is ``clip(R + 0.5 - distance, 0, 1)``
(a signed-distance edge whose half level lies exactly on the circle), and an axisymmetric
liquid column covers each pixel of a row by the exact overlap of the pixel's unit interval
with the column's width, so even sub-pixel threads keep their true area. Pixel centres are at
integer (row, col); rows grow downward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates

from simulate.camera.overlay import BurnIn
from simulate.camera.settings import CameraSettings


@dataclass(frozen=True)
class Instants:
    """Where everything is at the sub-sample instants of one exposure (arrays of length K).

    Pixel units; heights are measured upward from the flat film surface. NaN marks an object
    that is absent at that instant.

    Attributes
    ----------
    row_px, col_px : ndarray
        Granule centre.
    neck_radius_px : ndarray
        Neck radius of the liquid bridge (NaN: no bridge).
    neck_height_px : ndarray
        Height of the neck above the film surface.
    upper_remnant_px, lower_remnant_px : ndarray
        Lengths of the retracting bridge remnants after rupture (0: none).
    satellite_row_px, satellite_col_px : ndarray
        Centre of the satellite droplet (NaN: none).
    angle_rad : ndarray or None
        Rotation of the granule (its texture and lobed outline) about the viewing axis,
        clockwise in the image; None: not turned.
    cap_px : ndarray or None
        Height of the liquid cap hanging under the granule (0 or None: no cap).
    """

    row_px: np.ndarray
    col_px: np.ndarray
    neck_radius_px: np.ndarray
    neck_height_px: np.ndarray
    upper_remnant_px: np.ndarray
    lower_remnant_px: np.ndarray
    satellite_row_px: np.ndarray
    satellite_col_px: np.ndarray
    angle_rad: np.ndarray | None = None
    cap_px: np.ndarray | None = None


@dataclass(frozen=True)
class SceneGeometry:
    """Fixed geometry of one drop's scene in pixels (scene axes: the wall is horizontal).

    Attributes
    ----------
    radius_px : float
        Mean granule radius.
    surface_row_px, wall_row_px : float
        Rows of the flat film surface and of the wall top.
    shape_phase_rad : tuple of float
        Orientations of the granule's 2- and 3-lobed shape deviations at rotation angle 0.
    granule_seed : int
        Seed of the speckle of the granule's bright core and of its surface texture.
    """

    radius_px: float
    surface_row_px: float
    wall_row_px: float
    shape_phase_rad: tuple[float, float] = (0.0, 0.0)
    granule_seed: int = 0

    @property
    def wet(self) -> bool:
        """True when there is a liquid layer (the surface lies above the wall)."""
        return self.wall_row_px - self.surface_row_px > 1e-9


def interval_coverage(centres: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Fraction of each unit pixel [c - 0.5, c + 0.5] that lies inside [low, high]."""
    return np.clip(np.minimum(centres + 0.5, high) - np.maximum(centres - 0.5, low), 0.0, 1.0)


def disc_coverage(rows: np.ndarray, cols: np.ndarray, row: float, col: float,
                  radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Anti-aliased coverage of a disc and the distance of each pixel centre from its centre."""
    distance = np.hypot(rows - row, cols - col)
    return np.clip(radius + 0.5 - distance, 0.0, 1.0), distance


def lobed_coverage(rows: np.ndarray, cols: np.ndarray, row: float, col: float, radius: float,
                   asphericity: float, phases: tuple[float, float]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Coverage of a slightly non-round granule and the relative radius u = distance / edge.

    The edge is r(θ) = R (1 + a cos 2(θ - φ2) + a/2 cos 3(θ - φ3)) about a point shifted by
    -(R a^2 / 2) (cos ψ, sin ψ), ψ = 3 φ3 - 2 φ2 (θ from the +col axis toward +row): the two
    lobes together move the area centroid by exactly that to second order, so the centroid
    is at (row, col) to third order (< 0.005 px for a <= 0.05 at R = 35 px).
    """
    if asphericity == 0:
        distance = np.hypot(rows - row, cols - col)
        return np.clip(radius + 0.5 - distance, 0.0, 1.0), distance / radius
    psi = 3 * phases[1] - 2 * phases[0]
    shift = 0.5 * radius * asphericity**2
    d_row, d_col = rows - (row - shift * math.sin(psi)), cols - (col - shift * math.cos(psi))
    distance = np.hypot(d_row, d_col)
    cos = d_col / np.maximum(distance, 1e-12)
    sin = d_row / np.maximum(distance, 1e-12)
    cos2, sin2 = cos * cos - sin * sin, 2.0 * sin * cos
    cos3, sin3 = cos * (4.0 * cos * cos - 3.0), sin * (3.0 - 4.0 * sin * sin)
    lobe2 = cos2 * math.cos(2 * phases[0]) + sin2 * math.sin(2 * phases[0])
    lobe3 = cos3 * math.cos(3 * phases[1]) + sin3 * math.sin(3 * phases[1])
    edge = radius * (1.0 + asphericity * (lobe2 + 0.5 * lobe3))
    return np.clip(edge + 0.5 - distance, 0.0, 1.0), distance / edge


def _window(rows: np.ndarray, cols: np.ndarray, row: float, col: float,
            reach: float) -> tuple[slice, slice]:
    """Index slices of a box's (consecutive) rows and cols within ``reach`` of (row, col)."""
    r0, c0 = int(rows[0, 0]), int(cols[0, 0])
    return (slice(min(max(int(math.floor(row - reach)) - r0, 0), rows.shape[0]),
                  min(max(int(math.ceil(row + reach)) + 1 - r0, 0), rows.shape[0])),
            slice(min(max(int(math.floor(col - reach)) - c0, 0), cols.shape[1]),
                  min(max(int(math.ceil(col + reach)) + 1 - c0, 0), cols.shape[1])))


def _row_slice(rows: np.ndarray, low: float, high: float) -> slice:
    """Index slice of a box's (consecutive) rows whose centres lie in [low, high]."""
    r0, n = int(rows[0, 0]), rows.shape[0]
    return slice(min(max(int(math.ceil(low)) - r0, 0), n),
                 min(max(int(math.floor(high)) + 1 - r0, 0), n))


class SceneRenderer:
    """Renders the frames of one drop: a cached static scene plus a moving box per frame.

    Parameters
    ----------
    camera : CameraSettings
        Optics, sensor and look of the scene.
    geometry : SceneGeometry
        Granule radius, film surface and wall rows (px).
    rig_seed : int
        Seed of the fixed parts of the rig (dust on the optics, wall texture): drops of a
        batch share it, as they share the camera.
    """

    def __init__(self, camera: CameraSettings, geometry: SceneGeometry, rig_seed: int) -> None:
        self.camera = camera
        self.geometry = geometry
        rows = np.arange(camera.rows, dtype=np.float64)[:, None]
        cols = np.arange(camera.cols, dtype=np.float64)[None, :]
        self._rows, self._cols = rows, cols
        rng = np.random.default_rng(rig_seed)
        self.illumination = self._illumination(rows, cols)
        if camera.pixel_gain_sd > 0:  # fixed-pattern (PRNU) gain of the sensor's pixels
            gain = 1.0 + camera.pixel_gain_sd * rng.standard_normal((camera.rows, camera.cols))
            self.illumination = (self.illumination * gain).astype(np.float32)
        self._wall_factor = self._wall(rows, rng)
        self._dust = self._dust_specks(rows, cols, rng)
        flat_film = self._film_factor(rows, np.zeros_like(cols))
        static = flat_film * self._wall_factor * self._dust
        for fixture in self._fixtures(rows, cols):
            static = static * fixture
        self.static = static.astype(np.float32)
        self.static_blurred = self._blur(self.static)
        R = geometry.radius_px
        size = 2 * int(math.ceil(1.1 * R)) + 9
        speckle = np.random.default_rng(geometry.granule_seed).standard_normal((size, size))
        speckle = cv2.GaussianBlur(speckle.astype(np.float32), (0, 0), 1.2)
        self._speckle = speckle / max(float(speckle.std()), 1e-12)
        self._texture = (self._surface_texture(size, geometry.granule_seed)
                         if camera.surface_texture > 0 else None)
        self.burn_in = BurnIn.for_camera(camera)
        self._pad = int(math.ceil(4.0 * camera.blur_sigma_px)) + 2
        self._meniscus_reach = R * (1.0 + camera.bridge_foot_radius + 7.0 * camera.meniscus_length)

    # ----------------------------------------------------------------------- static scene
    def _illumination(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        c = self.camera
        r0, c0 = (c.rows - 1) / 2.0, (c.cols - 1) / 2.0
        linear = 1.0 + c.gradient * (0.5 - rows / max(c.rows - 1, 1))
        radial = 1.0 - c.vignetting * ((rows - r0) ** 2 + (cols - c0) ** 2) / (r0**2 + c0**2)
        return (c.background_level * linear * radial).astype(np.float32)

    def _wall(self, rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        c = self.camera
        texture = rng.standard_normal((c.rows, c.cols)).astype(np.float32)
        texture = cv2.GaussianBlur(texture, (0, 0), sigmaX=5.0, sigmaY=1.2)
        texture /= max(float(texture.std()), 1e-12)
        wall_t = np.clip(c.wall_transmission * (1.0 + c.wall_texture * texture), 0.0, 1.0)
        inside = np.clip(rows - self.geometry.wall_row_px + 0.5, 0.0, 1.0)
        if c.wall_thickness_px > 0:  # a plate: backlight again below its underside
            inside = inside - np.clip(rows - self._plate_bottom_px + 0.5, 0.0, 1.0)
        return 1.0 - inside * (1.0 - wall_t)

    @property
    def _plate_bottom_px(self) -> float:
        return self.geometry.wall_row_px + self.camera.wall_thickness_px

    def _fixtures(self, rows: np.ndarray, cols: np.ndarray) -> list[np.ndarray]:
        """Transmissions of the static objects the camera has: holder, ruler (none: [])."""
        c = self.camera
        fixtures = []
        if c.holder_width_px > 0:
            below = np.clip(rows - self._plate_bottom_px + 0.5, 0.0, 1.0)
            half = c.holder_width_px / 2.0
            across = interval_coverage(cols, c.col_centre_px - half, c.col_centre_px + half)
            fixtures.append(1.0 - below * across * (1.0 - c.holder_transmission))
        if c.ruler_col_px is not None:
            fixtures.append(self._ruler(rows, cols))
        return fixtures

    def _ruler(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """A translucent strip standing on the wall with dark ticks counted from the wall top.

        Ticks are 1 px thick lines from the strip's side facing the fall path, 0.35 of its
        width long, 0.6 every 5th and 0.9 every 10th, as dark as the wall.
        """
        c, wall = self.camera, self.geometry.wall_row_px
        half = c.ruler_width_px / 2.0
        left, right = c.ruler_col_px - half, c.ruler_col_px + half
        across = interval_coverage(cols, left, right)
        above_wall = 1.0 - np.clip(rows - wall + 0.5, 0.0, 1.0)
        pitch = c.ruler_tick_mm / c.mm_per_px
        facing_left = c.ruler_col_px >= c.col_centre_px  # ticks start on the granule's side
        local = np.full((rows.shape[0], cols.shape[1]), c.ruler_transmission)
        for k in range(1, int(wall // pitch) + 1):
            length = c.ruler_width_px * (0.9 if k % 10 == 0 else 0.6 if k % 5 == 0 else 0.35)
            span = (left, left + length) if facing_left else (right - length, right)
            tick = interval_coverage(rows, wall - k * pitch - 0.5, wall - k * pitch + 0.5)
            tick = tick * interval_coverage(cols, *span)
            local += tick * (c.wall_transmission - local)
        return 1.0 - across * above_wall * (1.0 - local)

    def _surface_texture(self, size: int, granule_seed: int) -> np.ndarray:
        """A smooth random pattern fixed on the granule, features about 0.1 R across (std 1)."""
        rng = np.random.default_rng([granule_seed, 2])
        pattern = rng.standard_normal((size, size)).astype(np.float32)
        pattern = cv2.GaussianBlur(pattern, (0, 0), max(1.0, 0.05 * self.geometry.radius_px))
        return pattern / max(float(pattern.std()), 1e-12)

    def _dust_specks(self, rows: np.ndarray, cols: np.ndarray,
                     rng: np.random.Generator) -> np.ndarray:
        c = self.camera
        dust = np.ones((c.rows, c.cols), dtype=np.float64)
        for _ in range(c.dust_specks):
            row = rng.uniform(0, self.geometry.surface_row_px)
            col = rng.uniform(0, c.cols - 1)
            sigma = rng.uniform(0.7, 2.5)
            depth = rng.uniform(0.08, 0.35)
            r0, r1 = max(int(row - 5 * sigma), 0), min(int(row + 5 * sigma) + 2, c.rows)
            c0, c1 = max(int(col - 5 * sigma), 0), min(int(col + 5 * sigma) + 2, c.cols)
            d2 = (rows[r0:r1] - row) ** 2 + (cols[:, c0:c1] - col) ** 2
            dust[r0:r1, c0:c1] *= 1.0 - depth * np.exp(-d2 / (2 * sigma**2))
        return dust

    def _film_factor(self, rows: np.ndarray, elevation: np.ndarray) -> np.ndarray:
        """Transmission of the film band whose top edge is raised by ``elevation`` (px)."""
        g, c = self.geometry, self.camera
        if not g.wet:
            return np.ones(np.broadcast_shapes(rows.shape, elevation.shape))
        in_film = np.clip(rows - (g.surface_row_px - elevation) + 0.5, 0.0, 1.0)
        above_wall = 1.0 - np.clip(rows - g.wall_row_px + 0.5, 0.0, 1.0)
        return 1.0 - in_film * above_wall * (1.0 - c.film_transmission)

    def _blur(self, image: np.ndarray) -> np.ndarray:
        if self.camera.blur_sigma_px <= 0:
            return image.astype(np.float32, copy=True)
        return cv2.GaussianBlur(image.astype(np.float32), (0, 0), self.camera.blur_sigma_px,
                                borderType=cv2.BORDER_REFLECT)

    # ----------------------------------------------------------------------- moving parts
    def transmission(self, instants: Instants) -> np.ndarray:
        """The blurred transmission map of one frame (rows, cols), float32."""
        frame = self.static_blurred.copy()
        pad, c = self._pad, self.camera
        n = len(instants.row_px)
        for (b0, b1), (d0, d1) in self._object_boxes(instants):
            r0, r1 = max(b0 - pad, 0), min(b1 + pad, c.rows)
            c0, c1 = max(d0 - pad, 0), min(d1 + pad, c.cols)
            rows, cols = self._rows[r0:r1], self._cols[:, c0:c1]
            static = self.static[r0:r1, c0:c1].astype(np.float64)
            flat_film = self._film_factor(rows, np.zeros_like(cols))
            mean = np.zeros((r1 - r0, c1 - c0))
            for k in range(n):
                mean += self._instant(instants, k, rows, cols, static, flat_film)
            blurred = self._blur(mean / n)
            frame[b0:b1, d0:d1] = blurred[b0 - r0 : b1 - r0, d0 - c0 : d1 - c0]
        if c.tilt_rad != 0:
            frame = cv2.warpAffine(frame, self._tilt_matrix, (c.cols, c.rows),
                                   flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                   borderMode=cv2.BORDER_REPLICATE)
        return frame

    @property
    def _tilt_matrix(self) -> np.ndarray:
        """Affine map from image (x = col, y = row) to scene coordinates (OpenCV order)."""
        c = self.camera
        centre = np.array([(c.cols - 1) / 2.0, (c.rows - 1) / 2.0])
        cos, sin = math.cos(c.tilt_rad), math.sin(c.tilt_rad)
        rotation = np.array([[cos, sin], [-sin, cos]])  # image -> scene: rotate by -tilt
        return np.hstack([rotation, (centre - rotation @ centre)[:, None]])

    def _object_boxes(self, s: Instants) -> list[tuple[tuple[int, int], tuple[int, int]]]:
        """Boxes (rows, cols as [start, stop)) outside which the frame equals the static scene.

        One box around the granule (with its mirror image when that is in view), one over
        the film around the bridge or meniscus, one around the satellite droplet; boxes that
        touch are merged. Every box is rendered with all objects, so overlaps are harmless.
        """
        c, g = self.camera, self.geometry
        R, reach = g.radius_px, g.radius_px + self._pad
        top, bottom = np.nanmin(s.row_px), np.nanmax(s.row_px)
        left, right = np.nanmin(s.col_px) - reach, np.nanmax(s.col_px) + reach
        cap = 0.0 if s.cap_px is None else float(np.max(s.cap_px))
        boxes = [[top - reach, bottom + reach + cap, left, right]]
        if c.mirror_strength > 0 and 2 * g.surface_row_px - bottom - reach < c.rows:
            boxes.append([g.surface_row_px - self._pad, 2 * g.surface_row_px - top + reach,
                          left, right])
        liquid = g.wet and (bottom + R > g.surface_row_px - 2 * c.meniscus_height * R
                            or np.isfinite(s.neck_radius_px).any() or np.any(s.lower_remnant_px > 0)
                            or np.any(s.upper_remnant_px > 0))
        if liquid:
            spread = self._meniscus_reach - reach
            boxes.append([top - reach, g.wall_row_px + self._pad, left - spread, right + spread])
        if np.isfinite(s.satellite_row_px).any():
            drop = c.satellite_fraction * R + self._pad
            boxes.append([np.nanmin(s.satellite_row_px) - drop,
                          np.nanmax(s.satellite_row_px) + drop,
                          np.nanmin(s.satellite_col_px) - drop,
                          np.nanmax(s.satellite_col_px) + drop])
        merged: list[list[float]] = []
        for box in boxes:
            for other in merged:
                if (box[0] <= other[1] and other[0] <= box[1]
                        and box[2] <= other[3] and other[2] <= box[3]):
                    other[:] = [min(box[0], other[0]), max(box[1], other[1]),
                                min(box[2], other[2]), max(box[3], other[3])]
                    break
            else:
                merged.append(list(box))
        result = []
        for top_, bottom_, left_, right_ in merged:
            rows = (max(int(math.floor(top_)), 0), min(int(math.ceil(bottom_)) + 1, c.rows))
            cols = (max(int(math.floor(left_)), 0), min(int(math.ceil(right_)) + 1, c.cols))
            if rows[0] < rows[1] and cols[0] < cols[1]:
                result.append((rows, cols))
        return result

    def _instant(self, s: Instants, k: int, rows: np.ndarray, cols: np.ndarray,
                 static: np.ndarray, flat_film: np.ndarray) -> np.ndarray:
        """Unblurred transmission (with the specular core) of the box at instant k."""
        c, g = self.camera, self.geometry
        R = g.radius_px
        row, col = s.row_px[k], s.col_px[k]
        rest = static
        if g.wet:
            elevation = self._meniscus(s, k, cols)
            if elevation is not None:  # only the rows from the raised edge to the wall change
                band = _row_slice(rows, g.surface_row_px - float(elevation.max()) - 1.0,
                                  g.wall_row_px + 1.0)
                rest = rest.copy()
                rest[band] *= self._film_factor(rows[band], elevation) / flat_film[band]
            rest = rest * self._liquid(s, k, rows, cols)
        reach = R * (1.0 + 1.5 * c.asphericity) + 2.0
        phases = g.shape_phase_rad
        angle = 0.0 if s.angle_rad is None else float(s.angle_rad[k])
        if angle != 0.0:  # a spinning granule: its lobes turn with it
            phases = (phases[0] + angle, phases[1] + angle)
        mirror_row = 2 * g.surface_row_px - row
        mirror_in_box = mirror_row - reach < rows[-1, 0] and rows[-1, 0] > g.surface_row_px
        if c.mirror_strength > 0 and mirror_in_box:
            rest = rest.copy()
            window = _window(rows, cols, mirror_row, col, reach)
            mirror, _ = lobed_coverage(-rows[window[0]], cols[:, window[1]], -mirror_row, col, R,
                                       c.asphericity, phases)
            below = np.clip(rows[window[0]] - g.surface_row_px + 0.5, 0.0, 1.0)
            rest[window] *= 1.0 - c.mirror_strength * mirror * below
        out = np.array(rest, dtype=np.float64, copy=True)
        cap = 0.0 if s.cap_px is None else float(s.cap_px[k])
        window = _window(rows, cols, row, col, reach + cap)
        w_rows, w_cols = rows[window[0]], cols[:, window[1]]
        if cap > 0:
            out[window] = self._with_cap(out[window], w_rows, w_cols, row, col, cap)
        alpha, u = lobed_coverage(w_rows, w_cols, row, col, R, c.asphericity, phases)
        outer = np.minimum(u, 1.0) ** 6  # light refracted round the limb
        granule = c.granule_transmission * (1.0 + c.limb_glow * outer)
        if self._texture is not None:
            granule = granule * self._textured(w_rows, w_cols, row, col, angle)
        if c.specular_core > 0:
            granule = granule + self._core(w_rows, w_cols, row, col)
        out[window] = alpha * granule + (1.0 - alpha) * out[window]
        return out

    def _textured(self, rows: np.ndarray, cols: np.ndarray, row: float, col: float,
                  angle: float) -> np.ndarray:
        """Factor of the surface texture at the pixels, turned by the granule's angle."""
        cos, sin = math.cos(angle), math.sin(angle)
        d_row, d_col = np.broadcast_arrays(rows - row, cols - col)
        half = (self._texture.shape[0] - 1) / 2.0
        body = (half - d_col * sin + d_row * cos, half + d_col * cos + d_row * sin)
        pattern = map_coordinates(self._texture, body, order=1, mode="nearest")
        return np.clip(1.0 + self.camera.surface_texture * pattern, 0.0, None)

    def _with_cap(self, behind: np.ndarray, rows: np.ndarray, cols: np.ndarray, row: float,
                  col: float, cap: float) -> np.ndarray:
        """The liquid cap under the granule drawn over ``behind``.

        The cap is the part below the wetted circle (half-width ``bridge_top_radius`` R) of
        the disc through the circle's edge points and the point ``cap`` below the granule's
        lowest point; that part lies wholly outside the granule, so the granule drawn over it
        afterwards leaves exactly the lens visible.
        """
        R = self.geometry.radius_px
        half_width = min(self.camera.bridge_top_radius * R, 0.95 * R)
        chord_depth = math.sqrt(R**2 - half_width**2)
        lowest = R + cap
        centre_depth = (lowest**2 - R**2) / (2.0 * (lowest - chord_depth))
        lens, _ = disc_coverage(rows, cols, row + centre_depth, col, lowest - centre_depth)
        return lens * self.camera.liquid_transmission + (1.0 - lens) * behind

    def _core(self, rows: np.ndarray, cols: np.ndarray, row: float, col: float) -> np.ndarray:
        """Bright core of the backlit granule: an offset Gaussian with a speckle fixed on it."""
        c, R = self.camera, self.geometry.radius_px
        d_row = rows - (row + c.specular_core_offset[0] * R)
        d_col = cols - (col + c.specular_core_offset[1] * R)
        core = c.specular_core * np.exp(-0.5 * (d_row**2 + d_col**2)
                                        / (c.specular_core_radius * R) ** 2)
        if c.core_speckle == 0:
            return core
        half = (self._speckle.shape[0] - 1) / 2.0
        local = np.broadcast_arrays(rows - row + half, cols - col + half)
        speckle = map_coordinates(self._speckle, local, order=1, mode="nearest")
        return core * np.clip(1.0 + c.core_speckle * speckle, 0.0, None)

    def _meniscus(self, s: Instants, k: int, cols: np.ndarray) -> np.ndarray | None:
        """Raise of the film's top edge (px) along the columns, or None when flat."""
        c, g = self.camera, self.geometry
        R = g.radius_px
        depth = s.row_px[k] + R - g.surface_row_px
        if np.isfinite(s.neck_radius_px[k]):
            half_width, peak = self._foot_radius(s.neck_radius_px[k]), c.meniscus_height * R
        elif s.lower_remnant_px[k] > 0:
            decay = s.lower_remnant_px[k] / max(s.neck_height_px[k], 1e-9)
            half_width, peak = c.bridge_foot_radius * R, c.meniscus_height * R * min(decay, 1.0)
        elif 0 < depth < 2 * R:
            half_width = math.sqrt(max(R**2 - (R - depth) ** 2, 0.0))
            peak = c.meniscus_height * R * min(1.0, depth / (0.2 * R))
        else:
            return None
        outside = np.maximum(np.abs(cols - s.col_px[k]) - half_width, 0.0)
        return peak * np.exp(-outside / (c.meniscus_length * R))

    def _foot_radius(self, neck_radius_px: float) -> float:
        """Radius of the bridge foot on the film: never narrower than 1.3 necks."""
        return max(self.camera.bridge_foot_radius * self.geometry.radius_px, 1.3 * neck_radius_px)

    def _top_radius(self, neck_radius_px: float) -> float:
        """Radius of the wetted circle on the granule: at least 1.15 necks, below R."""
        R = self.geometry.radius_px
        return min(max(self.camera.bridge_top_radius * R, 1.15 * neck_radius_px), 0.95 * R)

    def attach_height_px(self, row_px: float, neck_radius_px: float) -> float:
        """Height above the film surface of the wetted circle where the bridge meets the granule."""
        g = self.geometry
        R = g.radius_px
        bottom_height = g.surface_row_px - (row_px + R)
        top = (self._top_radius(neck_radius_px) if np.isfinite(neck_radius_px)
               else self.camera.bridge_top_radius * R)
        return bottom_height + R - math.sqrt(max(R**2 - top**2, 0.0))

    def _liquid(self, s: Instants, k: int, rows: np.ndarray,
                cols: np.ndarray) -> np.ndarray | float:
        """Transmission of the bridge, its remnants and the satellite droplet at instant k."""
        c, g = self.camera, self.geometry
        R = g.radius_px
        if not (np.isfinite(s.neck_radius_px[k]) or s.lower_remnant_px[k] > 0
                or s.upper_remnant_px[k] > 0 or np.isfinite(s.satellite_row_px[k])):
            return 1.0
        height = g.surface_row_px - rows  # (n_rows, 1), px above the flat surface
        axis = s.col_px[k]
        profile = None  # radius (px) of the axisymmetric liquid per row, 0 where none
        if np.isfinite(s.neck_radius_px[k]):
            neck = s.neck_radius_px[k]
            top_h = self.attach_height_px(s.row_px[k], neck)
            neck_h = min(s.neck_height_px[k], 0.9 * top_h)
            foot, top = self._foot_radius(neck), self._top_radius(neck)
            lower = neck + (foot - neck) * ((neck_h - height) / max(neck_h, 1e-9)) ** 2
            upper = neck + (top - neck) * ((height - neck_h) / max(top_h - neck_h, 1e-9)) ** 2
            profile = np.where(height <= neck_h, lower, upper)
            profile = np.where((height >= -0.5) & (height <= top_h), profile, 0.0)
            profile = profile * np.clip(height + 0.5, 0.0, 1.0)
        else:
            profile = np.zeros_like(height)
            if s.lower_remnant_px[k] > 0:
                length = s.lower_remnant_px[k]
                cone = c.bridge_foot_radius * R * np.clip(1.0 - height / length, 0.0, 1.0) ** 2
                profile = np.maximum(profile, cone * (height >= -0.5) * np.clip(height + 0.5, 0, 1))
            if s.upper_remnant_px[k] > 0:
                length = s.upper_remnant_px[k]
                top_h = self.attach_height_px(s.row_px[k], np.nan)
                fraction = np.clip((height - (top_h - length)) / length, 0.0, None)
                cone = c.bridge_top_radius * R * np.minimum(fraction, 1.0) ** 2
                profile = np.maximum(profile, np.where(height <= top_h, cone, 0.0))
        factor = np.ones((rows.shape[0], cols.shape[1]))
        wet_rows = np.flatnonzero(profile[:, 0] > 0)
        if wet_rows.size:  # the column's own window: its rows, axis +- widest radius
            rs = slice(wet_rows[0], wet_rows[-1] + 1)
            cs = _window(rows, cols, 0.0, axis, float(profile.max()) + 1.0)[1]
            radius, centres = profile[rs], cols[:, cs]
            coverage = interval_coverage(centres, axis - radius, axis + radius)
            lens = np.clip(1.0 - (2.0 * (centres - axis) / np.maximum(radius, 1e-9)) ** 2, 0, 1)
            lens = lens * np.clip((radius - 3.0) / 6.0, 0.0, 1.0)
            liquid_t = c.liquid_transmission + c.liquid_lens_core * lens
            factor[rs, cs] = 1.0 - coverage * (1.0 - liquid_t)
        if np.isfinite(s.satellite_row_px[k]):
            radius = c.satellite_fraction * R
            window = _window(rows, cols, s.satellite_row_px[k], s.satellite_col_px[k], radius + 2)
            drop, _ = disc_coverage(rows[window[0]], cols[:, window[1]], s.satellite_row_px[k],
                                    s.satellite_col_px[k], radius)
            factor[window] *= 1.0 - drop * (1.0 - c.liquid_transmission)
        return factor

    # ----------------------------------------------------------------------- sensor
    def expose(self, transmission: np.ndarray, t_s: float, flicker_phase: float,
               rng: np.random.Generator) -> np.ndarray:
        """Sensor read-out of one frame: light, flicker, shot + read noise, quantisation.

        Parameters
        ----------
        transmission : ndarray
            Blurred transmission map (rows, cols).
        t_s : float
            Recording time of the frame (s), for the lamp flicker.
        flicker_phase : float
            Phase of the lamp flicker (rad).
        rng : numpy.random.Generator
            Source of the sensor noise.

        Returns
        -------
        ndarray
            uint8 (8-bit) or uint16 holding 0..4095 (12-bit) or 0..65535 (16-bit), with the
            burned-in overlays.
        """
        c = self.camera
        signal = self.illumination * transmission
        if c.noise:
            flicker = 1.0 + c.flicker_amplitude * math.sin(2 * math.pi * c.flicker_hz * t_s
                                                          + flicker_phase)
            electrons = np.clip(signal * (flicker * c.full_well_e), 0.0, None)
            sigma = np.sqrt(electrons + c.read_noise_e**2)
            electrons += sigma * rng.standard_normal(electrons.shape, dtype=np.float32)
            signal = electrons / c.full_well_e
        counts = np.clip(np.rint(signal * c.full_scale), 0, c.full_scale)
        frame = counts.astype(np.uint8 if c.bit_depth == 8 else np.uint16)
        return frame if self.burn_in is None else self.burn_in.apply(frame)
