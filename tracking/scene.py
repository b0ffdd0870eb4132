"""The static scene of a side-view recording: background, wall line and film-surface line.

Coordinates: ``row_px`` grows downward (the wall is at the bottom of a frame), ``col_px`` to the
right; the centre of pixel (0, 0) is at row 0.0, col 0.0.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

# Illumination may flicker from frame to frame (100 Hz lamps): every frame is scaled by a gain
# measured on its bright pixels. The 75th percentile is background in any sensible scene: the
# granule covers a few per cent of a frame and the wall band sits at the bottom.
_GAIN_PERCENTILE = 75.0


@dataclass(frozen=True)
class Background:
    """Per-pixel image of the empty scene.

    Attributes
    ----------
    image : ndarray, float32, (rows, cols)
        Grey level of the empty scene at unit gain (camera units).
    noise : float
        Temporal noise of one pixel in the bright background, camera units (robust estimate).
    n_samples : int
        Number of frames the model was built from.
    inpainted_px : int
        Pixels no sample showed uncovered, filled from their surroundings (0: none).
    """

    image: np.ndarray
    noise: float
    n_samples: int
    inpainted_px: int = 0

    @cached_property
    def bright_level(self) -> float:
        """Typical grey level of the lit background, camera units (computed once)."""
        return float(np.percentile(self.image[:: 4, :: 4], _GAIN_PERCENTILE))


@dataclass(frozen=True)
class SceneLines:
    """Wall line and film-surface line, each a straight line row = row_px + slope * (col - col_ref).

    Attributes
    ----------
    wall_row_px : float
        Row of the wall's top edge at ``col_ref_px`` (the image's middle column), px.
    surface_row_px : float
        Row of the liquid surface at ``col_ref_px``, px; equal to ``wall_row_px`` for a dry wall.
    tilt_rad : float
        Angle of both lines against the image rows, rad (positive: the line descends to the right).
    col_ref_px : float
        Column at which the rows are given, px.
    dry : bool
        True when no film band was found above the wall.
    wall_scatter_px, surface_scatter_px : float
        RMS distance of the per-column edge points from their fitted line, px.
    """

    wall_row_px: float
    surface_row_px: float
    tilt_rad: float
    col_ref_px: float
    dry: bool
    wall_scatter_px: float
    surface_scatter_px: float

    def surface_row_at(self, col_px: float) -> float:
        """Row of the film surface (the wall if dry) at column ``col_px``, px."""
        return self.surface_row_px + math.tan(self.tilt_rad) * (col_px - self.col_ref_px)

    def wall_row_at(self, col_px: float) -> float:
        """Row of the wall's top edge at column ``col_px``, px."""
        return self.wall_row_px + math.tan(self.tilt_rad) * (col_px - self.col_ref_px)


def estimate_background(frames: np.ndarray | Sequence[np.ndarray]) -> Background:
    """Background of the empty scene from frames spread over the recording.

    A granule is dark on a bright background and moves, so at every pixel the brightest samples
    show the empty scene. The model is, per pixel, the mean of the gain-corrected samples that lie
    within a noise band around that pixel's brightest sample (or its second-brightest, where the
    brightest stands out above it and above the local backlight: the granule's specular core,
    brighter than the backlight, passing). It therefore survives a granule that sticks to the
    wall for most of the recording: one granule-free sample (the granule came from above) is
    enough.

    Parameters
    ----------
    frames : ndarray, (n, rows, cols), or sequence of n (rows, cols) arrays
        Frames sampled evenly over the recording (16-32 are plenty), camera units. A sequence
        is never stacked into one array (fresh memory is the model's largest cost).

    Returns
    -------
    Background

    Raises
    ------
    ValueError
        If fewer than 2 frames are given or they are not a 3-D stack.
    """
    if not isinstance(frames, np.ndarray):
        frames = [np.asarray(f) for f in frames]
    shapes = {f.shape for f in frames}
    if len(frames) < 2 or len(shapes) != 1 or len(next(iter(shapes))) != 2:
        got = frames.shape if isinstance(frames, np.ndarray) else f"{len(frames)} frames of shapes {sorted(shapes)}"
        raise ValueError(f"estimate_background needs n >= 2 frames of one (rows, cols) shape, got {got}")
    levels = _row_percentile(np.stack([f[::4, ::4].ravel() for f in frames]), _GAIN_PERCENTILE)
    gains = (levels / np.median(levels)).astype(np.float32)
    n = len(frames)
    # Frame by frame into reused buffers: the gain-corrected float32 stack is never stored (it
    # was the model's largest cost: fresh memory for 4 bytes x samples x pixels). A sample is
    # the frame converted to float32 and divided by its gain, the same numbers in every pass.
    sample = np.empty(frames[0].shape, np.float32)
    top = np.divide(frames[0], gains[0], dtype=np.float32)
    for k in range(1, n):
        np.maximum(top, np.divide(frames[k], gains[k], out=sample, dtype=np.float32), out=top)
    noise = _temporal_noise(np.divide(np.stack([f[::8, ::8] for f in frames]), gains[:, None, None], dtype=np.float32))
    band = np.maximum(4.0 * noise, 0.02 * top)
    if n >= 3:
        # A granule's specular core is brighter than the backlight: where one sample stands
        # out above both the pixel's next-brightest sample and the local backlight (the
        # median of 32 x 32 px blocks), that sample is core light and the next one is the scene.
        bright = np.nonzero(top > 1.1 * _block_median(top, 32))
        if bright[0].size:
            at_bright = np.divide(np.stack([f[bright] for f in frames]), gains[:, None], dtype=np.float32)
            second = np.partition(at_bright, -2, axis=0)[-2]
            lit = top[bright] - second > band[bright]
            top[bright[0][lit], bright[1][lit]] = second[lit]
    # Samples within 4 sigma (and 2 % of the level, for shot noise at bright pixels) of the
    # reference are empty-scene samples; darker ones are covered by the granule or its shadow,
    # brighter ones lit by its core. Summed in frame order (as a sum over the stack's first axis
    # adds); the counts are exact small integers in float32.
    low, high = (top - band).astype(np.float32), (top + band).astype(np.float32)
    total = np.zeros(top.shape, np.float32)
    count = np.zeros(top.shape, np.float32)
    ones = np.ones(top.shape, np.float32)
    keep = np.empty(top.shape, np.uint8)
    for k in range(n):
        np.divide(frames[k], gains[k], out=sample, dtype=np.float32)
        cv2.inRange(sample, low, high, dst=keep)  # low <= sample <= high
        cv2.accumulate(sample, total, mask=keep)
        cv2.accumulate(ones, count, mask=keep)
    image = total / np.maximum(count, 1.0)

    def varied() -> np.ndarray:
        """Pixels something dark moved over during the samples: a change of a quarter of the
        backlight at least (compression noise around static text changes them by a few levels).
        Needed only where the model has dark islands, so computed only then."""
        lowest = np.divide(frames[0], gains[0], dtype=np.float32)
        for k in range(1, n):
            np.minimum(lowest, np.divide(frames[k], gains[k], out=sample, dtype=np.float32), out=lowest)
        bright_level = float(_row_percentile(top[::4, ::4].reshape(1, -1), _GAIN_PERCENTILE)[0])
        return (top - lowest) > np.maximum(band, 0.25 * bright_level)

    filled, n_filled = _fill_never_uncovered(image.astype(np.float32, copy=False), varied)
    return Background(filled, noise, n, n_filled)


def sorted_median(values: np.ndarray, axis: int | None = -1) -> np.ndarray:
    """:func:`numpy.median` along ``axis`` (the mean of the two middle values for an even
    count), the same numbers, from a full sort: numpy sorts floats with SIMD, several times
    faster than the partition :func:`numpy.median` uses (0.13 ms against 2.7 ms for 512 rows of
    256 float32 values). Of all values (``axis=None``) the two middle ones come from one
    partition instead, faster for one long array (0.6 ms against 1.4 ms for 32768 float32
    values); the same numbers.

    Parameters
    ----------
    values : ndarray
        Values (no NaN).
    axis : int or None
        Axis along which the median is taken; None: of all values.

    Returns
    -------
    ndarray
        The medians, ``values``'s shape without ``axis``, ``values``'s dtype for floats.
    """
    if axis is None:
        n = values.size
        ordered = np.partition(values.ravel(), [max(n // 2 - 1, 0), n // 2])
        axis = 0
    else:
        ordered = np.sort(values, axis=axis)
        n = ordered.shape[axis]
    upper = np.take(ordered, n // 2, axis=axis)
    if n % 2:
        return upper
    return (np.take(ordered, n // 2 - 1, axis=axis) + upper) / 2


def _row_percentile(values: np.ndarray, q: float) -> np.ndarray:
    """Percentile ``q`` of every row of a 2-D array with linear interpolation (numpy's default
    method), from one sort (a partial one for integers): a fraction of :func:`numpy.percentile`'s
    cost."""
    n = values.shape[1]
    pos = q / 100.0 * (n - 1)
    lo = int(math.floor(pos))
    hi = min(lo + 1, n - 1)
    # numpy sorts floats with SIMD, faster than it partitions them; integers the other way round.
    part = np.sort(values, axis=1) if values.dtype.kind == "f" else np.partition(values, [lo, hi], axis=1)
    a, b = part[:, lo].astype(float), part[:, hi].astype(float)
    return a + (b - a) * (pos - lo)


def _fill_never_uncovered(image: np.ndarray, varied: Callable[[], np.ndarray], *, min_area_px: int = 50,
                          min_varied: float = 0.1) -> tuple[np.ndarray, int]:
    """Fill dark islands of the background that no sample showed uncovered.

    When the granule covers some pixels in every sampled frame (a short clip, or a slow granule),
    those pixels stay dark in the model. Such an island is dark (below half the bright level),
    larger than a dust speck (``min_area_px``), unlike the wall does not reach the bottom row,
    and, unlike a static dark object of the scene (text, a scale bar, a holder, a ruler mark),
    changed under a moving edge during the samples (at least ``min_varied`` of its pixels are in
    ``varied()``, called only when there is an island); it is filled from its surroundings (Telea inpainting). A static object stays in
    the background, so that it can never be taken for the granule. Returns the image and the
    number of pixels filled.
    """
    dark = (image < 0.5 * float(_row_percentile(image[::4, ::4].reshape(1, -1), _GAIN_PERCENTILE)[0])).astype(np.uint8)
    # The labels alone and their areas by counting: a fraction of connectedComponentsWithStats.
    n, labels = cv2.connectedComponents(dark, connectivity=8)
    area = np.bincount(labels.ravel(), minlength=n)
    bottom = set(np.unique(labels[-1]).tolist())
    islands = [k for k in range(1, n) if k not in bottom and area[k] >= min_area_px]
    if islands:
        moved = np.bincount(labels[varied()], minlength=n)
        islands = [k for k in islands if moved[k] >= min_varied * area[k]]
    if not islands:
        return image, 0
    mask = np.isin(labels, islands).astype(np.uint8)
    mask = cv2.dilate(mask, np.ones((5, 5), np.uint8))
    return cv2.inpaint(image, mask, 5, cv2.INPAINT_TELEA), int(mask.sum())


def _block_median(image: np.ndarray, block: int) -> np.ndarray:
    """Median of each ``block`` x ``block`` tile, interpolated back to the image's size."""
    rows, cols = image.shape
    nr, nc = max(rows // block, 1), max(cols // block, 1)
    tiles = image[: nr * block, : nc * block].reshape(nr, block, nc, block)
    medians = sorted_median(tiles.transpose(0, 2, 1, 3).reshape(nr, nc, -1), axis=2).astype(np.float32, copy=False)
    return cv2.resize(medians, (cols, rows), interpolation=cv2.INTER_LINEAR)


def _temporal_noise(sub: np.ndarray) -> float:
    """Robust per-pixel temporal noise in the bright part of a gain-corrected stack sampled on a
    sparse grid (every 8th pixel), camera units."""
    diffs = np.abs(np.diff(sub, axis=0))
    bright = sub[:-1] > 0.5 * float(_row_percentile(sub.reshape(1, -1), _GAIN_PERCENTILE)[0])
    steady = diffs[bright]
    if steady.size == 0:
        return 1.0
    # The median absolute difference of two independent samples is 0.954 sigma (Gaussian).
    return max(float(np.median(steady)) / 0.954, 1e-3)


def find_scene_lines(background: Background, *, min_step: float = 0.08, film_min_step: float = 0.025,
                     wall_hint_px: float | None = None) -> SceneLines:
    """Wall line and film-surface line from the background, with sub-pixel rows and tilt.

    Seen from the side against a backlight, the scene is bright above the liquid, grey in the
    film band and dark in the wall. The column-median profile of the normalised background gives
    the steps (where the intensity falls by more than ``min_step`` of the bright level within a
    few rows); the lowest is the wall's top edge, the next one above it the film surface. Each is
    then located per column at the level halfway between the plateaus on either side and fitted
    with a straight line (outliers rejected), which gives the sub-pixel row and the tilt.

    Parameters
    ----------
    background : Background
        Empty-scene model from :func:`estimate_background`.
    min_step : float
        Smallest fall of the normalised intensity that counts as the wall's edge (fraction of the
        bright level).
    film_min_step : float
        Smallest fall that counts as the film surface above the wall (a thin film of a clear
        liquid may darken the backlight by only a few per cent; the column median has next to
        no noise); a film band whose contrast to the air is smaller is not seen and the wall is
        dry.
    wall_hint_px : float, optional
        The user's row of the wall: only a step within ``_HINT_PX`` rows of it is the wall (a
        holder or a shadow elsewhere is not); where the background shows none there, the wall is
        the level line at the hint.

    Returns
    -------
    SceneLines

    Raises
    ------
    tracking.errors.TrackFailure
        If no dark wall band is found in the lower three quarters of the frame.
    """
    from tracking.errors import TrackFailure

    img = background.image / max(background.bright_level, 1e-6)
    rows, cols = img.shape
    col_ref = (cols - 1) / 2.0
    profile = sorted_median(img, axis=1)
    steps = _profile_steps(profile, min_step)
    if wall_hint_px is not None:
        steps = [i for i in steps if i <= wall_hint_px + _HINT_PX]
        if not steps or abs(steps[-1] - wall_hint_px) > _HINT_PX:
            hint = float(wall_hint_px)
            return SceneLines(hint, hint, 0.0, col_ref, True, math.nan, math.nan)
    if not steps:
        raise TrackFailure(
            "no wall found: no row in the lower three quarters of the background is darker than the "
            f"rows above it by {min_step:.0%} of the bright level; is the wall at the bottom of the frame?"
        )
    wall_step = steps[-1]
    # The wall's own level just below its edge (a thin plate may have bright rows, a holder, below it).
    wall_level = float(np.median(profile[min(wall_step + 3, rows - 1): wall_step + 9]))
    # The film surface: the lowest step above the wall that is not part of the wall's own
    # blurred edge; a faint one (film_min_step) only where no clear one (min_step) is seen, so
    # that the grain of a textured substrate just above the wall is not taken for it.
    film_step = None
    for step in (min_step, film_min_step):
        above = _profile_steps(profile, step)
        film_step = next((i for i in reversed(above) if wall_step - i >= _MIN_FILM_ROWS), None)
        if film_step is not None:
            break
    top_of_band = film_step + 1 if film_step is not None else 0
    band = profile[max(top_of_band, wall_step - 40): max(wall_step - 2, top_of_band + 1)]
    above_level = float(np.median(band)) if band.size else float(profile[max(wall_step - 3, 0)])
    wall = _fit_line(*_step_rows(img, wall_level, above_level, wall_step), col_ref)
    if wall is None:
        raise TrackFailure("no wall found: the wall's top edge could not be located in enough columns")
    wall_row, slope, wall_scatter = wall
    tilt = float(np.arctan(slope))
    if film_step is None:
        return SceneLines(wall_row, wall_row, tilt, col_ref, True, wall_scatter, wall_scatter)
    air_level = float(np.median(profile[max(film_step - 12, 0): max(film_step - 3, 1)]))
    surface = _fit_line(*_step_rows(img, above_level, air_level, film_step), col_ref)
    if surface is None:
        return SceneLines(wall_row, wall_row, tilt, col_ref, True, wall_scatter, wall_scatter)
    if _textured(img[int(surface[0]) + 2: int(wall_row) - 1], background.noise / max(background.bright_level, 1e-6)):
        # A grey band with texture along the wall is the substrate's own surface seen at a
        # grazing angle, not a liquid film: the granule lands on its top line.
        return SceneLines(surface[0], surface[0], float(np.arctan(surface[1])), col_ref, True,
                          surface[2], surface[2])
    return SceneLines(wall_row, surface[0], tilt, col_ref, False, wall_scatter, surface[2])


#: A wall step is taken within this many rows of the user's wall_row_px hint.
_HINT_PX = 10

#: A step closer than this to the wall's edge is that edge's own blur or grain, not a film
#: surface, rows (a thinner film is found from the metadata's layer_thickness_mm, see
#: :func:`tracking.track.track_recording`).
_MIN_FILM_ROWS = 4

#: Texture (RMS along the rows after a 9-px running mean, fraction of the bright level) above
#: which a grey band over the wall is a solid surface, not a liquid film: a film seen edge-on
#: is smooth along the wall (0.001 in the synthetic camera), the real Photron substrate's grain
#: 0.09.
_SUBSTRATE_TEXTURE = 0.03


def _textured(band: np.ndarray, noise_norm: float) -> bool:
    """Whether the band between the surface and the wall lines varies along the rows more than
    a liquid film does (and more than six noise sigmas)."""
    from scipy.ndimage import uniform_filter1d

    if band.shape[0] < 3:
        return False
    texture = float(np.std(band - uniform_filter1d(band, 9, axis=1, mode="nearest")))
    return texture > max(_SUBSTRATE_TEXTURE, 6.0 * noise_norm)


def _profile_steps(profile: np.ndarray, min_step: float) -> list[int]:
    """Rows (top-down order) just above each downward intensity step of at least ``min_step``
    in the lower three quarters of a row profile; steps closer than 3 rows merge."""
    from scipy.ndimage import gaussian_filter1d, minimum_filter1d, uniform_filter1d

    d = np.diff(gaussian_filter1d(profile.astype(float), 1.0))
    # A step: d is at its minimum within +-3 rows and sums to less than -min_step there.
    local_min = d == minimum_filter1d(d, 7, mode="nearest")
    fall = uniform_filter1d(d, 7, mode="nearest") * 7
    rows = np.nonzero(local_min & (d < 0) & (fall < -min_step))[0]
    steps: list[int] = []
    for i in rows[rows >= profile.size // 4].tolist():
        if not steps or i - steps[-1] >= 3:
            steps.append(i)
    return steps


def _step_rows(img: np.ndarray, low: float, high: float, near_row: int) -> tuple[np.ndarray, np.ndarray]:
    """Per column, the sub-pixel row near ``near_row`` where the image, walking up, rises through
    the level halfway between ``low`` (below the edge) and ``high`` (above it).

    Returns the columns and the rows of the crossings, px.
    """
    level = 0.5 * (low + high)
    lo = max(near_row - 6, 0)
    window = img[lo: near_row + 8]
    rows = window.shape[0]
    flipped = (window >= level)[::-1]
    first = np.argmax(flipped, axis=0)  # first bright row counted from the window's bottom
    found = flipped[first, np.arange(img.shape[1])]
    r_bright = rows - 1 - first  # window row of the first bright pixel above the dark run
    r_dark = r_bright + 1
    ok = found & (first > 0) & (r_dark < rows)
    c = np.nonzero(ok)[0]
    r_bright, r_dark = r_bright + lo, r_dark + lo
    v_bright = img[r_bright[c], c]
    v_dark = img[r_dark[c], c]
    frac = (v_bright - level) / np.maximum(v_bright - v_dark, 1e-6)
    return c.astype(float), r_bright[c] + np.clip(frac, 0.0, 1.0)


def _fit_line(cols: np.ndarray, rows: np.ndarray, mid: float) -> tuple[float, float, float] | None:
    """Robust straight line row = a + b (col - mid); returns (a, b, rms) or None if too few points."""
    if cols.size < 8:
        return None
    keep = np.ones(cols.size, bool)
    for _ in range(4):
        b, a = np.polyfit(cols[keep] - mid, rows[keep], 1)
        resid = rows - (a + b * (cols - mid))
        scale = 1.4826 * np.median(np.abs(resid[keep])) + 0.05
        new_keep = np.abs(resid) < 3.0 * scale
        if new_keep.sum() < 8 or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    rms = float(np.sqrt(np.mean(resid[keep] ** 2)))
    return float(a), float(b), rms


def find_mirror_line(frames: Sequence[np.ndarray], background: Background) -> SceneLines | None:
    """The wall of a transparent (or polished) substrate from the granule's mirror image.

    A wall seen from the side without a dark band of its own shows the granule twice near the
    impact: the body above and its mirror image below, one upside down over the other. The wall
    is their symmetry line, halfway between the body's lowest and the image's highest edge.
    Every frame in which a dark blob has another one right below it (centres within a fifth of
    the upper one's width; the image is fainter: a blob is darker than ``_MIRROR_LEVEL``) gives
    one such line; the median of the lines is the wall (level: the mirror gives no tilt) when at
    least two agree with it within 2 px while the body moved by 3 px or more between them (two
    objects at rest one above the other, drops hanging on a fibre, have no mirror line).

    Parameters
    ----------
    frames : sequence of ndarray, (rows, cols)
        Frames spread over the recording (those near the impact show the pair).
    background : Background
        Empty-scene model (the frames are normalised by it).

    Returns
    -------
    SceneLines or None
        A dry wall at the symmetry line, or None when no pair was seen.
    """
    image = np.maximum(background.image, 1e-3 * background.bright_level)
    lines: list[float] = []
    bottoms: list[float] = []
    for frame in frames:
        dark = (np.asarray(frame, np.float32) / image < _MIRROR_LEVEL).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
        blobs = [stats[k] for k in range(1, n) if stats[k, cv2.CC_STAT_AREA] >= _MIRROR_MIN_AREA_PX]
        for upper in blobs:
            for lower in blobs:
                x0, y0, w, h = upper[:4]
                x1, y1 = lower[:2]
                gap = y1 - (y0 + h)
                centre_offset = abs((x0 + 0.5 * w) - (x1 + 0.5 * lower[2]))
                if 0 <= gap <= h and centre_offset < 0.2 * w and lower[2] > 0.5 * w:
                    lines.append(0.5 * (y0 + h + y1) - 0.5)
                    bottoms.append(float(y0 + h))
    if len(lines) < 2:
        return None
    line = float(np.median(lines))
    agree = np.abs(np.asarray(lines) - line) <= 2.0
    moved = np.ptp(np.asarray(bottoms)[agree]) if agree.any() else 0.0
    if agree.sum() < 2 or moved < 3.0:
        return None
    scatter = float(np.std(np.asarray(lines)[agree]))
    cols = background.image.shape[1]
    return SceneLines(line, line, 0.0, (cols - 1) / 2.0, True, scatter, scatter)


#: A pixel darker than this fraction of the background belongs to the granule or its fainter
#: mirror image.
_MIRROR_LEVEL = 0.7

#: Smallest dark blob that can be a granule or its mirror image, px.
_MIRROR_MIN_AREA_PX = 30

