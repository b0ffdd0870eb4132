"""The frame loop: one recording in, one per-frame Track table and a TrackMeta record out.

Only what the scene needs is done: a background model from a few of the first frames (and the
last two only when those leave the granule in it), one coarse search for the granule, then per
frame only a region of interest around the predicted position; the bridge is searched only once
the granule has left the film of a wet wall; the loop stops when the granule leaves the view,
comes to rest, or long enough after the bridge ruptured (or, on a dry wall, after it left the
wall), and then tells the reader (``prefetch(n_frames)``) so that a video stops decoding ahead.
Frames are read by index, so a reader with random access never decodes the frames that are
skipped.

Coordinates: ``row_px`` grows downward (the wall is at the bottom), ``col_px`` to the right; the
centre of pixel (0, 0) is at row 0.0, col 0.0. Times: ``t_s`` is the Recording's ``times_s``
(frame / fps when the fps was given; the file's timestamps when the fps came from the file; the
camera's frame numbers / fps for an image folder with gaps), 0 at frame 0.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
import pandas as pd
from tqdm import tqdm

from tracking._validate import FrameAccess, check_fraction, check_positive, frame_access
from tracking.bridge import NeckMeasurement, continues_bridge, find_rupture, measure_neck
from tracking.errors import TrackFailure
from tracking.granule import (SYSTEMATIC_PX, CircleFit, FrameROI, RayGrid, coarse_find, fast_median, fit_granule,
                              ring_contrast, seed_level)
from tracking.scene import (Background, SceneLines, estimate_background, find_mirror_line, find_scene_lines,
                            sorted_median)

#: Columns of the Track table, in order (units in the names; see :func:`track_recording`).
TRACK_COLUMNS = (
    "frame", "t_s", "row_px", "col_px", "radius_px", "row_err_px", "col_err_px", "radius_err_px",
    "n_edge_points", "neck_px", "neck_err_px", "neck_row_px", "bridge", "in_film", "touching_wall",
    "quality",
)


#: After the impact, the liquid climbs the granule above the film surface and above the bridge's
#: contact line: edge points within this fraction of the radius above the surface, and within
#: this angle above the contact line, are not used (a meniscus rising ~0.1 R and decaying over
#: ~0.35 R, as in the synthetic camera).
MENISCUS_FRACTION = 0.35
MENISCUS_RAD = 0.35

#: Time analysed after the bridge ruptured when neither the settings nor the caller say, s
AFTER_RUPTURE_S = 10e-3


@dataclass(frozen=True)
class TrackSettings:
    """Knobs of the tracker; the defaults suit the lab's 4000 fps, ~70 px granule recordings.

    Attributes
    ----------
    n_rays : int
        Rays cast from the predicted centre to find edge points.
    edge_search_px : float
        Half length of the radial search window around the predicted radius, px; must exceed the
        prediction error plus the edge's blur.
    background_frames : int
        Frames that build the background model: every fourth of the first
        4 * ``background_frames``; the last two as well when these leave the granule in the
        model.
    min_partial_arc : float
        A fit from less than this fraction of the rays is flagged "partial".
    bridge_exclusion_rad : float
        After the impact, edge points within this angle of straight down (the bridge attachment
        and its meniscus) are not used, rad (at most pi/2); wider where the measured bridge is wider.
    film_margin_px : float
        Edge points closer than this to the film surface are not used (meniscus, mirror image),
        px; after the impact the margin grows by ``MENISCUS_FRACTION`` of the radius.
    after_rupture_s : float or None
        Time still analysed after the bridge ruptured (for the rebound fit), s. None: what
        the caller needs (``wetimpact process``: the span its rebound fit reads,
        :attr:`restitution.drop.fit.FitSettings.rebound_span_s`), here
        :data:`AFTER_RUPTURE_S`.
    after_release_s : float
        On a dry wall, time still analysed after the granule left the wall, s.
    rest_s : float
        The loop stops once the granule, after reaching the film or wall, has stayed within
        ``rest_span_px`` along the rows for this long (it sticks), s.
    rest_span_px : float
        Largest movement along the rows over ``rest_s`` that still counts as at rest, px.
    lost_s : float
        After the impact, the loop stops after the granule has been missing this long (it left
        the view), s. Before the impact a lost granule is searched for in every frame (it may
        enter the view late, or be hidden for a while).
    min_rule_frames : int
        Every rule in time above spans at least this many frames (a 1000 fps recording still
        gets enough frames; at 50000 fps the rules hold in time).
    wall_row_px : float or None
        Row of the wall's top edge, a hint (the metadata key ``wall_row_px`` gives one too):
        only an edge within 10 rows of it is the wall; where the background shows none, the
        wall is the level line at this row. None: found in the background.
    """

    n_rays: int = 96
    edge_search_px: float = 7.0
    background_frames: int = 8
    min_partial_arc: float = 0.5
    bridge_exclusion_rad: float = 0.8
    film_margin_px: float = 3.0
    after_rupture_s: float | None = None
    after_release_s: float = 10e-3
    rest_s: float = 5e-3
    rest_span_px: float = 1.0
    lost_s: float = 0.75e-3
    min_rule_frames: int = 3
    wall_row_px: float | None = None

    def __post_init__(self) -> None:
        for name in ("edge_search_px", "bridge_exclusion_rad", "film_margin_px", "rest_span_px",
                     "after_release_s", "rest_s", "lost_s"):
            check_positive(getattr(self, name), name)
        if self.after_rupture_s is not None:
            check_positive(self.after_rupture_s, "after_rupture_s")
        check_fraction(self.min_partial_arc, "min_partial_arc")
        for name in ("n_rays", "background_frames", "min_rule_frames"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"TrackSettings.{name} must be a positive integer, got {value!r}")
        if self.wall_row_px is not None and not (isinstance(self.wall_row_px, (int, float))
                                                 and math.isfinite(self.wall_row_px)):
            raise ValueError(f"TrackSettings.wall_row_px must be a finite row or None, got {self.wall_row_px!r}")
        if self.n_rays < 16:
            raise ValueError(f"TrackSettings.n_rays must be at least 16, got {self.n_rays}")
        if not self.bridge_exclusion_rad <= 0.5 * math.pi:
            raise ValueError("TrackSettings.bridge_exclusion_rad must be at most pi/2 (the lower half of "
                             f"the outline), got {self.bridge_exclusion_rad!r}")


@dataclass(frozen=True)
class TrackMeta:
    """What the tracker found about the recording as a whole (pixels and seconds).

    Attributes
    ----------
    wall_row_px : float
        Row of the wall's top edge at the column ``col_ref_px``, px.
    surface_row_px : float
        Row of the film surface at the column ``col_ref_px``, px (``== wall_row_px`` for a dry
        wall).
    tilt_rad : float
        Tilt of the wall and surface lines against the image rows, rad (positive: the lines
        descend to the right).
    col_ref_px : float
        Column at which the two rows are given: the view's middle column ``(cols - 1) / 2``, px.
        With the rows and the tilt it is the whole of each line (:meth:`surface_row_at`).
    dry : bool
        No film band was found (or none was expected).
    rupture_frame : int or None
        First frame without a connected bridge; None if no rupture was seen.
    rupture_t_s, rupture_t_err_s : float
        Sub-frame rupture time and its one-sigma uncertainty, s (NaN if no rupture).
    radius_free_px, radius_free_err_px : float
        Granule radius over the free-fall frames (before the impact, whole outline seen) and its
        one-sigma
        uncertainty (standard error of the mean and the fit's systematic floor
        :data:`tracking.granule.SYSTEMATIC_PX` in quadrature), px;
        ``granule diameter / (2 * radius_free_px)`` calibrates the scale.
    n_frames : int
        Frames in the recording.
    n_decoded : int
        Frames the tracker read (background samples included).
    elapsed_s : float
        Wall-clock time of :func:`track_recording`, s.
    moved_px : float
        How far the tracked centre moved over the track (diagonal of its bounding box), px.
    static : bool
        It moved less than 2 px (or 0.1 radius): a static dark object of the scene or a granule
        at rest in every analysed frame, never a falling granule; the fit refuses such a track.
    """

    wall_row_px: float
    surface_row_px: float
    tilt_rad: float
    col_ref_px: float
    dry: bool
    rupture_frame: int | None
    rupture_t_s: float
    rupture_t_err_s: float
    radius_free_px: float
    radius_free_err_px: float
    n_frames: int
    n_decoded: int
    elapsed_s: float
    moved_px: float = math.nan
    static: bool = False

    def surface_row_at(self, col_px: float | np.ndarray) -> float | np.ndarray:
        """Row of the film surface (the wall if dry) at column ``col_px`` (a number or an array), px."""
        return self.surface_row_px + np.tan(self.tilt_rad) * (np.asarray(col_px, dtype=float) - self.col_ref_px)


#: Sub-sampling step of the coarse search for the granule, px.
_COARSE_STRIDE = 4

#: A fit from at least this fraction of the rays saw the whole outline: it teaches the shape
#: template (before the impact) and needs none, and its radius is the plausibility reference.
_WHOLE_ARC = 0.9

#: A fit's radius grows by up to this fraction of the motion blur (at most the movement per
#: frame): 0.12 measured on a 20 px granule blurred over 19 px.
_BLUR_RADIUS_FRACTION = 0.15

#: The outline's blur reaches this far past the radius: closer to the frame's border the
#: granule is cut by it, px.
_BORDER_BLUR_PX = 3.0

#: Radii of dark_inside's rings, fractions of the fitted radius: three inside, one outside.
_RING_RADII = np.array([0.35, 0.55, 0.75, 1.3])

#: Least contrast between the inside of a fitted circle and its surroundings for it to be a
#: granule (a granule only 10 % darker than the backlight still has 0.1), fraction of the
#: backlight.
_MIN_INSIDE_CONTRAST = 0.04

#: The bridge's remnants have retracted this long after the rupture was confirmed (the
#: synthetic camera's remnants retract with a 0.4 ms time constant), s.
_REMNANT_S = 0.5e-3


class _ShapeTemplate:
    """The granule's deviation from a circle per ray, learnt from the whole outlines seen in
    free fall. A real granule is not a perfect sphere: a circle fitted to part of its outline
    (in the film, beside the bridge) would move the centre by a large fraction of that
    deviation; with the template the fit places the granule's own outline. Assumes the granule
    does not turn much between free fall and rupture.

    A template deviating by more than ``MAX_DEVIATION`` of the radius is not the granule's
    shape (real granules are round to 1-2 %) but the motion blur of a fast fall, which stretches
    the outline along the motion by an amount that differs between the approach and the rebound:
    then none is used (a plain circle)."""

    MIN_FRAMES = 3
    MAX_DEVIATION = 0.05

    def __init__(self, n_rays: int) -> None:
        self.sum = np.zeros(n_rays)
        self.count = np.zeros(n_rays)
        self.radius_sum = 0.0
        self.n_added = 0
        self._template: np.ndarray | None = None
        self._known = False

    def add(self, residuals: np.ndarray, radius_px: float) -> None:
        ok = np.isfinite(residuals)
        self.sum[ok] += residuals[ok]
        self.count[ok] += 1
        self.radius_sum += radius_px
        self.n_added += 1
        self._known = False

    def template(self) -> np.ndarray | None:
        """Mean deviation per ray (zero mean, px), or None before MIN_FRAMES whole outlines
        or when it is larger than a granule's asphericity."""
        if not self._known and self.count.max() >= self.MIN_FRAMES:
            mean = np.where(self.count > 0, self.sum / np.maximum(self.count, 1), 0.0)
            template = mean - mean[self.count > 0].mean()
            radius = self.radius_sum / self.n_added
            self._template = template if np.abs(template).max() <= self.MAX_DEVIATION * radius else None
            self._known = True
        return self._template


class _Loop:
    """Mutable state of one pass over the frames (prediction, phase, stop conditions)."""

    def __init__(self, access: FrameAccess, settings: TrackSettings, lines: SceneLines,
                 inv_background: np.ndarray, noise_norm: float, bridge_wanted: bool) -> None:
        self.access, self.settings, self.lines = access, settings, lines
        self.inv_bg = inv_background
        self.noise_norm = noise_norm
        self.bridge_wanted = bridge_wanted
        self.grid = RayGrid.make(settings.n_rays, settings.edge_search_px)
        self.ring_d_row = np.ascontiguousarray(self.grid.d_row[::6])  # 16 rays for dark_inside
        self.ring_d_col = np.ascontiguousarray(self.grid.d_col[::6])
        rows, cols = access.shape
        step = 16
        self.ref_rows, self.ref_cols = np.mgrid[step // 2: rows: step, step // 2: cols: step].reshape(2, -1)
        # Bright: lit at least half as much as the typical pixel (median of a 2-px grid).
        typical = float(sorted_median(inv_background[::2, ::2], axis=None))
        bright = inv_background[self.ref_rows, self.ref_cols] < 2.0 * typical
        self.ref_rows, self.ref_cols = self.ref_rows[bright], self.ref_cols[bright]
        self.inv_ref = inv_background[self.ref_rows, self.ref_cols]
        self.ref_flat = self.ref_rows * cols + self.ref_cols  # flat indices: a cheaper gather
        self.history: list[tuple[int, float, float, float]] = []  # (frame, row, col, radius)
        self.whole_radii: list[tuple[float, float]] = []  # (radius, px moved since the last fit) of whole outlines
        times = access.times_s
        frame_s = float(np.median(np.diff(times))) if times.size > 1 else 0.0
        self.rest_n = _rule_frames(settings.rest_s, frame_s, settings.min_rule_frames)
        after_rupture_s = AFTER_RUPTURE_S if settings.after_rupture_s is None else settings.after_rupture_s
        self.after_rupture_n = _rule_frames(after_rupture_s, frame_s, settings.min_rule_frames)
        self.after_release_n = _rule_frames(settings.after_release_s, frame_s, settings.min_rule_frames)
        self.lost_n = _rule_frames(settings.lost_s, frame_s, settings.min_rule_frames)
        self.remnant_n = _rule_frames(_REMNANT_S, frame_s, 2)
        self.impacted = False
        self.impact_frame = math.inf
        self.left_wall_frame: int | None = None
        self.touched_wall = False
        self.rupture_seen_frame: int | None = None
        self.bridge_seen = 0
        self.broken_run = 0
        self.lost_run = 0
        self.dark_deficit = 0.8
        self.attach_width_px = math.nan
        self.frame_index = 0
        self.gain_frame = -1  # the frame whose lamp gain inv_gain holds
        self.inv_gain = np.float32(1.0)
        self.last_neck_px = math.nan
        self.shape = _ShapeTemplate(settings.n_rays)
        self.faded_frames: set[int] = set()
        self.n_decoded = 0

    # -- per frame ------------------------------------------------------------------------
    def frame_inv_gain(self, frame: np.ndarray) -> np.float32:
        """1 / lamp gain of the current frame (median over the sparse grid of bright pixels),
        measured once per frame."""
        if self.gain_frame != self.frame_index:
            ref = frame.ravel()[self.ref_flat] if frame.flags.c_contiguous else frame[self.ref_rows, self.ref_cols]
            self.inv_gain = np.float32(1.0 / max(fast_median(ref * self.inv_ref, overwrite=True), 1e-6))
            self.gain_frame = self.frame_index
        return self.inv_gain

    def predict(self) -> tuple[float, float, float] | None:
        if not self.history:
            return None
        f1, r1, c1, rad = self.history[-1]
        if len(self.history) == 1:
            return None  # no velocity yet: find the granule afresh
        f0, r0, c0, _ = self.history[-2]
        if f1 - f0 == 0:
            return r1, c1, rad
        k = 1.0 / (f1 - f0)
        return r1 + (r1 - r0) * k, c1 + (c1 - c0) * k, rad

    def fit(self, frame: np.ndarray, guess: tuple[float, float, float] | None,
            retry: bool = True) -> tuple[CircleFit | None, FrameROI | None]:
        """The granule in this frame from a guess (the prediction), or from the coarse search
        when there is none; None where no plausible granule (:meth:`plausible`,
        :meth:`dark_inside`) is found."""
        rows, cols = self.access.shape
        s = self.settings
        if guess is None:
            guess = self.coarse(frame)
            if guess is None:
                return None, None
        row, col, rad = guess
        surface = self.lines.surface_row_at(col)
        margin = s.film_margin_px + (MENISCUS_FRACTION * rad if self.impacted else 0.0)
        reach = rad + s.edge_search_px + 2.0
        bottom = surface + 3.0 if self.bridge_active() else row + reach
        r0, r1 = max(int(row - reach), 0), min(int(math.ceil(max(bottom, row + reach))) + 1, rows)
        side = max(reach, 1.5 * rad + 4.0) if self.bridge_active() else reach
        c0, c1 = max(int(col - side), 0), min(int(math.ceil(col + side)) + 1, cols)
        if r1 - r0 < 8 or c1 - c0 < 8:
            return None, None
        # Background-normalised and flicker-corrected (the gain from a sparse grid of bright
        # pixels, measured once per frame) only where read.
        roi = FrameROI(frame, self.inv_bg, self.frame_inv_gain(frame), r0, r1, c0, c1)
        excl = self.exclusion_rad(rad)
        # On a part of the outline only, the fit places the granule's own shape, not a circle.
        fit = fit_granule(roi, roi.origin, (row, col), rad, self.grid,
                          max_row_px=surface - margin, excluded_half_angle_rad=excl,
                          shape_px=self.shape.template(), shape_below_arc=_WHOLE_ARC)
        moved = fit is not None and (math.hypot(fit.row_px - row, fit.col_px - col) > 0.5 * s.edge_search_px
                                     or abs(fit.radius_px - rad) > 0.5 * s.edge_search_px)
        if retry and moved:
            # The prediction was poor: a new region of interest and rays from the first fit.
            return self.fit(frame, (fit.row_px, fit.col_px, fit.radius_px), retry=False)
        return self.accepted(fit, frame), roi

    def accepted(self, fit: CircleFit | None, frame: np.ndarray) -> CircleFit | None:
        """The fit if it is the granule (:meth:`plausible` and :meth:`dark_inside`), else None."""
        if fit is None or not (self.plausible(fit) and self.dark_inside(fit, frame)):
            return None
        return fit

    def dark_inside(self, fit: CircleFit, frame: np.ndarray) -> bool:
        """The fitted circle encloses a dark body: the median of the normalised frame on three
        rings inside it (0.35, 0.55, 0.75 R) is darker than on a ring just outside it (1.3 R)
        by at least ``_MIN_INSIDE_CONTRAST`` (and three noise sigmas). Edge points found on text,
        a scale bar, the film or noise lie on no such disc. Points outside the frame are not
        used; with too few left (a granule mostly outside the view) the fit is taken."""
        darker = ring_contrast(frame, self.inv_bg, self.frame_inv_gain(frame), (fit.row_px, fit.col_px),
                               _RING_RADII * fit.radius_px, self.ring_d_row, self.ring_d_col, min_inner=8,
                               min_outer=4)
        if math.isnan(darker):
            return True
        return darker >= max(_MIN_INSIDE_CONTRAST, 3.0 * self.noise_norm)

    def fit_in_film(self, frame: np.ndarray) -> tuple[CircleFit | None, FrameROI | None]:
        """The granule sunk into the film (too little of it above the surface for
        :meth:`fit`): the outline seen through a see-through film band, from the last position,
        without the band around the surface (meniscus) and the wall's edge."""
        if not (self.impacted and self.history) or self.lines.dry:
            return None, None
        _, row, col, rad = self.history[-1]
        surface = self.lines.surface_row_at(col)
        if row + rad <= surface:
            return None, None
        rows, cols = self.access.shape
        s = self.settings
        reach = rad + s.edge_search_px + 2.0
        r0, r1 = max(int(row - reach), 0), min(int(math.ceil(row + reach)) + 1, rows)
        c0, c1 = max(int(col - reach), 0), min(int(math.ceil(col + reach)) + 1, cols)
        if r1 - r0 < 8 or c1 - c0 < 8:
            return None, None
        roi = FrameROI(frame, self.inv_bg, self.frame_inv_gain(frame), r0, r1, c0, c1)
        margin = s.film_margin_px + MENISCUS_FRACTION * rad
        fit = fit_granule(roi, roi.origin, (row, col), rad, self.grid,
                          max_row_px=self.lines.wall_row_at(col) - s.film_margin_px,
                          excluded_half_angle_rad=self.exclusion_rad(rad),
                          shape_px=self.shape.template(), shape_below_arc=_WHOLE_ARC,
                          excluded_rows_px=(surface - margin, surface + s.film_margin_px))
        return self.accepted(fit, frame), roi

    def exclusion_rad(self, radius_px: float) -> float:
        """Half angle around straight down whose edge points are not used: the bridge
        attachment (measured width of the bridge's top) plus ``MENISCUS_RAD``, at least
        ``bridge_exclusion_rad``, from the impact on a wet wall until the bridge's remnants have
        retracted (``_REMNANT_S`` after the rupture was confirmed, at least 2 frames); otherwise
        none."""
        done = self.rupture_seen_frame is not None and self.frame_index - self.rupture_seen_frame >= self.remnant_n
        if not (self.impacted and self.bridge_wanted) or done:
            return 0.0
        if not math.isfinite(self.attach_width_px):
            return self.settings.bridge_exclusion_rad
        sine = min(0.5 * self.attach_width_px / radius_px, 1.0)
        return max(self.settings.bridge_exclusion_rad, math.asin(sine) + MENISCUS_RAD)

    def plausible(self, fit: CircleFit) -> bool:
        """A fit is the granule if its radius matches the median of the last ten fits that saw
        the whole outline (within 6 %, at least 2 px); otherwise it locked on something else
        (the film, a remnant, the wall after a bounce the prediction did not foresee) and the
        frame is searched afresh. Before any whole outline was seen (a granule entering
        through the border shows part of it) every fit is taken: a partial arc's radius is no
        reference. Below the reference the band widens by ``_BLUR_RADIUS_FRACTION`` of the
        reference frames' movement per frame, at most by 10 % of the radius: the motion blur of
        a fast fall (at most that movement) widens the outline the fit sees, less so after a
        slower rebound."""
        if not self.whole_radii:
            return True
        recent = self.whole_radii[-10:]
        ref = sorted(r for r, _ in recent)[len(recent) // 2]
        moved = sorted(m for _, m in recent)[len(recent) // 2]
        blur = min(_BLUR_RADIUS_FRACTION * moved, 0.1 * ref)
        return -max(2.0, 0.06 * ref + blur) <= fit.radius_px - ref <= max(2.0, 0.06 * ref)

    def coarse(self, frame: np.ndarray) -> tuple[float, float, float] | None:
        """Rough granule position from the whole frame: the largest dark blob of the normalised
        frame averaged over ``_COARSE_STRIDE``-px blocks (the average keeps a granule of low
        contrast above the pixel noise, see :func:`coarse_find`)."""
        k = _COARSE_STRIDE
        rows, cols = (frame.shape[0] // k) * k, (frame.shape[1] // k) * k
        norm = np.multiply(frame[:rows, :cols], self.inv_bg[:rows, :cols], dtype=np.float32)
        norm *= self.frame_inv_gain(frame)
        small = cv2.resize(norm, (cols // k, rows // k), interpolation=cv2.INTER_AREA)
        limit = self.lines.surface_row_px - self.settings.film_margin_px
        found = coarse_find(small, max_row_px=limit, stride=k, subsampled=True,
                            seed_level=seed_level(self.noise_norm / k))
        if found is None or found[2] < 4.0:
            return None
        # A block's centre lies (k - 1) / 2 px past its first pixel.
        half = 0.5 * (k - 1)
        return found[0] + half, found[1] + half, found[2]

    def bridge_active(self) -> bool:
        return self.bridge_wanted and self.impacted and self.rupture_seen_frame is None

    def neck(self, fit: CircleFit, roi: FrameROI) -> NeckMeasurement | None:
        surface = self.lines.surface_row_at(fit.col_px)
        # Skip the bridge's top (granule meniscus) and foot (film meniscus): a couple of px each.
        top = fit.row_px + fit.radius_px + 2.0
        bottom = surface - 2.0
        # The neck may be nearly as wide as the granule and the foot wider: search +-1.5 R.
        m = measure_neck(roi.image, roi.origin, top, bottom, fit.col_px, 1.5 * fit.radius_px,
                         self.noise_norm, self.dark_deficit, granule=(fit.row_px, fit.radius_px))
        if m is not None and math.isfinite(m.dark_deficit):
            self.dark_deficit = m.dark_deficit
        if m is not None and math.isfinite(m.top_width_px):
            self.attach_width_px = m.top_width_px
        return m


def track_recording(
    rec: Any,
    *,
    settings: TrackSettings = TrackSettings(),
    expect_bridge: bool | None = None,
    progress: bool = False,
) -> tuple[pd.DataFrame, TrackMeta]:
    """Track the granule (and the liquid bridge) through a recording.

    Parameters
    ----------
    rec : Recording or FrameSource
        A :class:`tracking.io.Recording`, or any frame source with ``len``, ``[i]``, ``shape``,
        ``dtype`` and an ``fps`` attribute (or ``timestamps_s``).
    settings : TrackSettings
        Tracker knobs.
    expect_bridge : bool or None
        None: from the recording's ``layer_thickness_mm`` condition when it has one (0: dry,
        more: wet), else search for a bridge only when a film band is seen above the wall.
        False: never (dry recordings). True: always once the granule has reached the surface
        (a film too thin or too clear to be seen still leaves a bridge).
    progress : bool
        Show a tqdm progress bar over the frames.

    Returns
    -------
    track : DataFrame
        One row per analysed frame, columns :data:`TRACK_COLUMNS`:

        ``frame`` (int), ``t_s`` (s), ``row_px``, ``col_px`` (granule centre, px),
        ``radius_px`` (px), ``row_err_px``, ``col_err_px``, ``radius_err_px`` (one-sigma, px),
        ``n_edge_points`` (edge points used), ``neck_px`` (narrowest bridge width, px; NaN
        without a bridge), ``neck_err_px`` (px), ``neck_row_px`` (row of the neck, px),
        ``bridge`` (a connected bridge is seen), ``in_film`` (the granule's lowest point is
        below the film surface), ``touching_wall`` (its lowest point is within 1 px of the
        wall), ``quality`` ("ok", "partial": less than ``min_partial_arc`` of the outline was
        usable, "lost": no granule found; its geometry is NaN).
    meta : TrackMeta

    Raises
    ------
    TypeError, ValueError
        The object is not a recording, or its fps is unknown or invalid.
    tracking.errors.TrackFailure
        No wall is visible, or the granule is never found.
    """
    t_start = time.perf_counter()
    access = frame_access(rec)
    if not isinstance(settings, TrackSettings):
        raise TypeError(f"settings must be a TrackSettings, got {type(settings).__name__}")
    n = access.n_frames
    samples, cached = _background_samples(access, settings.background_frames)
    prefetch = getattr(access.frames, "prefetch", None)
    first_unread = next((i for i in range(n) if i not in cached), None)
    if prefetch is not None and first_unread is not None:
        prefetch(first_unread)  # a video decodes the loop's next frames during the model
    background = estimate_background(samples)
    hint = settings.wall_row_px if settings.wall_row_px is not None else _stated_wall_row(rec)
    lines = _scene_lines(access, background, hint)
    tail = [i for i in range(n - 2, n) if i not in cached]
    if tail and _granule_left_in(background, lines):
        # Some pixels were covered in every sample of the first frames: the last frames (the
        # granule has moved or left by then) show them.
        for i in tail:
            cached[i] = np.asarray(access.frames[i])
        samples += [cached[i] for i in tail]
        background = estimate_background(samples)
        lines = _scene_lines(access, background, hint)
    if expect_bridge is None:
        expect_bridge = _film_stated(rec)
    dry = lines.dry if expect_bridge is None else (lines.dry and not expect_bridge)
    bright = background.bright_level
    inv_bg = (1.0 / np.maximum(background.image, 1e-3 * bright)).astype(np.float32)
    loop = _Loop(access, settings, lines, inv_bg, background.noise / bright,
                 bridge_wanted=(expect_bridge is not False) and not dry)
    loop.n_decoded = len(cached)

    rows_out: list[tuple] = []
    bar = tqdm(total=n, desc=f"tracking {access.name}", unit="frame", disable=not progress, leave=False)
    for i in range(n):
        frame = cached.pop(i, None)
        if frame is None:
            frame = np.asarray(access.frames[i])
            loop.n_decoded += 1
        bar.update(1)
        record, stop = _analyse_frame(loop, i, frame)
        rows_out.append(record)
        if stop:
            break
    if prefetch is not None:
        prefetch(n)  # no frame is asked for any more: a video stops decoding ahead
    bar.close()
    columns = _columns(rows_out, access.times_s)
    if not columns["seen"].any():
        raise TrackFailure(f"{access.name}: no granule found in any analysed frame")
    meta = _meta(columns, lines, dry, n, loop, t_start)
    return pd.DataFrame({name: columns[name] for name in TRACK_COLUMNS}), meta


#: NumPy dtype of every Track column (those of ``pandas.DataFrame.from_records`` on the rows).
_COLUMN_DTYPES = {"frame": np.int64, "n_edge_points": np.int64, "bridge": bool, "in_film": bool,
                  "touching_wall": bool, "quality": object}


def _columns(rows: list[tuple], times_s: np.ndarray) -> dict[str, np.ndarray]:
    """The Track table's columns from the loop's rows (``TRACK_COLUMNS`` in order), ``t_s``
    from the frames' times, and ``seen``: the rows whose granule was found (not "lost")."""
    columns = {name: np.array(values, dtype=_COLUMN_DTYPES.get(name, np.float64))
               for name, values in zip(TRACK_COLUMNS, zip(*rows))}
    columns["t_s"] = times_s[columns["frame"]]
    columns["seen"] = columns["quality"] != "lost"
    return columns


#: A granule falls: a tracked object whose centre stays within this many pixels (or this
#: fraction of its radius, whichever is larger) over the whole track is static.
_STATIC_PX = 2.0
_STATIC_FRACTION = 0.1


def _motion(columns: dict[str, np.ndarray]) -> tuple[float, bool]:
    """How far the tracked centre moved over the track (the diagonal of its bounding box, px),
    and whether that is too little for a falling granule: a static dark object (dust, text, a
    holder, a ruler mark) or a granule at rest in every analysed frame. ``columns``: see
    :func:`_columns`."""
    seen = columns["seen"]
    rows, cols = columns["row_px"][seen], columns["col_px"][seen]
    radius = float(np.nanmedian(columns["radius_px"][seen]))
    moved = math.hypot(float(np.nanmax(rows) - np.nanmin(rows)), float(np.nanmax(cols) - np.nanmin(cols)))
    return moved, moved < max(_STATIC_PX, _STATIC_FRACTION * radius)


#: Frames read ahead for the background are kept for the loop up to this many bytes.
_CACHE_BYTES = 64 * 2**20


#: Frames spread over the recording in which a transparent wall's mirror image is looked for.
_MIRROR_FRAMES = 64


def _stated_wall_row(rec: Any) -> float | None:
    """The metadata's ``wall_row_px`` hint, if the recording has one."""
    meta = getattr(rec, "metadata", {}).get("wall_row_px")
    return None if meta is None else float(meta.value)


def _scene_lines(access: FrameAccess, background: Background, wall_hint_px: float | None) -> SceneLines:
    """Wall and surface lines from the background (near the user's hint when given); where it
    shows no wall band, the symmetry line of the granule and its mirror image in frames spread
    over the recording (a transparent wall)."""
    try:
        return find_scene_lines(background, wall_hint_px=wall_hint_px)
    except TrackFailure as no_band:
        picks = np.unique(np.linspace(0, access.n_frames - 1, _MIRROR_FRAMES).astype(int))
        mirror = find_mirror_line([np.asarray(access.frames[int(i)]) for i in picks], background)
        if mirror is None:
            raise TrackFailure(f"{no_band}; nor does a mirror image of the granule show a transparent wall") from None
        return mirror


def _film_stated(rec: Any) -> bool | None:
    """Whether the recording's metadata states a film (``layer_thickness_mm`` > 0) or a dry
    wall (0); None when it says nothing."""
    layer = (getattr(rec, "conditions", None) or {}).get("layer_thickness_mm")
    if isinstance(layer, (int, float)) and math.isfinite(layer):
        return layer > 0
    return None


def _background_samples(access: FrameAccess, n_samples: int) -> tuple[list[np.ndarray], dict[int, np.ndarray]]:
    """Frames for the background model, read in order (no reader has to seek back and forth).

    ``n_samples`` frames evenly among the first ``4 * n_samples``, read in order as the loop
    will read them anyway; all of them are kept for the loop when they fit in
    ``_CACHE_BYTES``. The granule falls through the view during these frames, so every pixel is
    uncovered in some sample (where not, :func:`_granule_left_in` asks for the last frames too).

    Returns
    -------
    samples : list of ndarray, (rows, cols)
    cached : dict
        Frame index -> frame of every frame read (the loop does not read them again).
    """
    n = access.n_frames
    head = min(n, 4 * n_samples)
    stride = max(head // n_samples, 1)
    first = np.asarray(access.frames[0])
    keep_all = head * first.nbytes <= _CACHE_BYTES
    cached: dict[int, np.ndarray] = {0: first}
    samples = [first]
    for i in range(1, head):
        frame = np.asarray(access.frames[i])
        if keep_all or i % stride == 0:
            cached[i] = frame
        if i % stride == 0:
            samples.append(frame)
    return samples, cached


#: More dark pixels than this in the background above the film surface are the granule that
#: covered them in every sample (a dust speck is smaller), px.
_LEFT_IN_MIN_PX = 50


def _granule_left_in(background: Background, lines: SceneLines) -> bool:
    """The background still holds the granule: pixels no sample showed uncovered were inpainted,
    or a region above the film surface (where the scene is lit backlight) is dark, e.g. a
    granule that rested on the wall in every sample and merged with the wall's dark band."""
    if background.inpainted_px > 0:
        return True
    rows, cols = background.image.shape
    top_of_film = min(lines.surface_row_at(0.0), lines.surface_row_at(cols - 1.0)) - 3.0
    air = background.image[: max(int(top_of_film), 0)]
    return int(np.count_nonzero(air < 0.5 * background.bright_level)) > _LEFT_IN_MIN_PX


def _analyse_frame(loop: _Loop, i: int, frame: np.ndarray) -> tuple[tuple, bool]:
    """Fit one frame, update the loop state; returns the Track row and whether to stop."""
    s = loop.settings
    loop.frame_index = i
    fit, roi = loop.fit(frame, loop.predict())
    if fit is None and loop.history:
        fit, roi = loop.fit(frame, None)  # lost the prediction: search the whole frame
    if fit is None:
        fit, roi = loop.fit_in_film(frame)  # sunk below its visible cap: seen through the film
    if fit is None:
        loop.lost_run += 1
        # Before the impact a missing granule may yet enter or reappear; after it, it left.
        stop = loop.impacted and loop.lost_run >= loop.lost_n
        nan = math.nan
        return (i, nan, nan, nan, nan, nan, nan, nan, 0, nan, nan, nan, False, False, False, "lost"), stop
    loop.lost_run = 0
    if loop.history:
        f0, r0, c0, _ = loop.history[-1]
        moved = math.hypot(fit.row_px - r0, fit.col_px - c0) / max(i - f0, 1)
    else:
        moved = 0.0
    loop.history.append((i, fit.row_px, fit.col_px, fit.radius_px))
    if fit.arc_fraction >= _WHOLE_ARC:
        loop.whole_radii.append((fit.radius_px, moved))
        if not loop.impacted:
            loop.shape.add(fit.ray_residuals_px, fit.radius_px)
    lines = loop.lines
    lowest = fit.row_px + fit.radius_px
    in_film = lowest > lines.surface_row_at(fit.col_px) + 0.5 and not lines.dry
    touching = lowest >= lines.wall_row_at(fit.col_px) - 1.0
    if not loop.impacted and (in_film or touching or _bounced(loop.history, lowest - lines.surface_row_at(fit.col_px), fit.radius_px)):
        loop.impacted, loop.impact_frame = True, i
    neck = None
    if loop.bridge_active() and not in_film and roi is not None:
        neck = loop.neck(fit, roi)
    if neck is not None and not continues_bridge(loop.last_neck_px, neck):
        neck = replace(neck, connected=False, neck_px=math.nan, neck_err_px=math.nan)
    connected = bool(neck is not None and neck.connected)
    if connected:
        loop.last_neck_px = neck.neck_px
    if neck is not None and neck.faded:
        loop.faded_frames.add(i)
    stop = _update_phase(loop, i, fit, in_film, touching, neck, connected)
    rows, cols = loop.access.shape
    reach = fit.radius_px + _BORDER_BLUR_PX
    cut = not (reach <= fit.row_px <= rows - 1 - reach and reach <= fit.col_px <= cols - 1 - reach)
    # Cut by the frame's border, the outline's blur profile is cut too: partial, never "ok".
    quality = "ok" if fit.arc_fraction >= s.min_partial_arc and not cut else "partial"
    neck_px = neck.neck_px if connected else math.nan
    neck_err = neck.neck_err_px if connected else math.nan
    neck_row = neck.neck_row_px if connected else math.nan
    record = (i, math.nan, fit.row_px, fit.col_px, fit.radius_px, fit.row_err_px, fit.col_err_px,
              fit.radius_err_px, fit.n_edge_points, neck_px, neck_err, neck_row, connected, in_film,
              touching, quality)
    return record, stop


def _rule_frames(duration_s: float, frame_s: float, at_least: int) -> int:
    """Frames a rule given in time spans at this frame interval, at least ``at_least``."""
    if not frame_s > 0:
        return at_least
    return max(at_least, math.ceil(duration_s / frame_s - 1e-9))


def _at_rest(history: list[tuple[int, float, float, float]], impact_frame: float, n: int, span_px: float) -> bool:
    """The last ``n`` frames (in sequence, all after the impact) stayed within ``span_px``
    along the rows (the wall normal): the granule rests."""
    if len(history) < n:
        return False
    recent = history[-n:]
    if recent[0][0] < impact_frame or recent[-1][0] - recent[0][0] != n - 1:
        return False
    rows = [h[1] for h in recent]
    return max(rows) - min(rows) < span_px


def _bounced(history: list[tuple[int, float, float, float]], gap_px: float, radius_px: float) -> bool:
    """The granule turned from falling to rising near the surface: it hit the film (or the wall)
    between two frames, which a fast granule on a thin film does."""
    if len(history) < 3:
        return False
    (_, r0, _, _), (_, r1, _, _), (_, r2, _, _) = history[-3:]
    return r1 > r0 and r2 < r1 and gap_px > -radius_px and abs(gap_px) < radius_px


def _update_phase(loop: _Loop, i: int, fit: CircleFit, in_film: bool, touching: bool,
                  neck: NeckMeasurement | None, connected: bool) -> bool:
    """Advance the drop's phase (wall contact, bridge, rupture, rest) and decide whether to stop."""
    s = loop.settings
    rows, cols = loop.access.shape
    if connected:
        loop.bridge_seen += 1
        loop.broken_run = 0
    elif neck is not None and loop.bridge_seen >= 2:
        loop.broken_run += 1
        if loop.broken_run >= 3 and loop.rupture_seen_frame is None:
            loop.rupture_seen_frame = i
    if touching:
        loop.touched_wall = True
    elif loop.touched_wall and loop.left_wall_frame is None:
        loop.left_wall_frame = i
    if loop.impacted and _at_rest(loop.history, loop.impact_frame, loop.rest_n, s.rest_span_px):
        return True
    if loop.rupture_seen_frame is not None and i - loop.rupture_seen_frame >= loop.after_rupture_n:
        return True
    if not loop.bridge_wanted and loop.left_wall_frame is not None and i - loop.left_wall_frame >= loop.after_release_n:
        return True
    # Leaving the view: the centre is outside the frame.
    return not (-fit.radius_px < fit.row_px < rows + fit.radius_px and 0 <= fit.col_px <= cols - 1)


def _meta(columns: dict[str, np.ndarray], lines: SceneLines, dry: bool, n: int, loop: _Loop,
          t_start: float) -> TrackMeta:
    """Whole-recording results: rupture time from the neck history, free-fall radius.
    ``columns``: the Track table's (see :func:`_columns`)."""
    rupture = None
    frames = columns["frame"]
    if columns["bridge"].any():
        first = int(np.argmax(columns["bridge"]))
        sub = np.flatnonzero(columns["seen"][first:]) + first
        faded = np.isin(frames[sub], sorted(loop.faded_frames))
        rupture = find_rupture(frames[sub], columns["t_s"][sub], columns["neck_px"][sub],
                               columns["bridge"][sub], faded)
    moved, static = _motion(columns)
    # Free fall: before the impact, the whole outline seen (the radius is refined only then).
    whole = columns["n_edge_points"] >= _WHOLE_ARC * loop.settings.n_rays
    ok = columns["quality"] == "ok"
    free = columns["radius_px"][ok & whole & (frames < loop.impact_frame)]
    if free.size >= 2:
        radius = float(free.mean())
        sem = float(free.std(ddof=1)) / math.sqrt(free.size)
        radius_err = math.hypot(sem, SYSTEMATIC_PX)
    else:
        radius, radius_err = math.nan, math.nan
    return TrackMeta(
        wall_row_px=lines.wall_row_px, surface_row_px=lines.surface_row_px, tilt_rad=lines.tilt_rad,
        col_ref_px=lines.col_ref_px, dry=dry, rupture_frame=None if rupture is None else rupture.frame,
        rupture_t_s=math.nan if rupture is None else rupture.t_s,
        rupture_t_err_s=math.nan if rupture is None else rupture.t_err_s,
        radius_free_px=radius, radius_free_err_px=radius_err, n_frames=n, n_decoded=loop.n_decoded,
        elapsed_s=time.perf_counter() - t_start, moved_px=moved, static=static,
    )
