"""Checks a user can run on a Track: sub-pixel bias of the centre (pixel locking), and the
overlay of what the tracker found on a frame (with its colour key and a scale bar), the one
drawing of it that the per-drop figures of :mod:`restitution.drop.figures` use too."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from scipy import stats


@dataclass(frozen=True)
class SubpixelBias:
    """Histogram of the fractional part of a coordinate and its flatness test.

    A tracker that pulls positions toward pixel centres (or edges) piles the fractional parts
    up near 0 (or 0.5); an unbiased one gives a flat histogram.

    Attributes
    ----------
    column : str
        The Track column tested (``row_px`` or ``col_px``).
    counts : ndarray of int, (n_bins,)
        Fractional parts per bin; bin k covers [k / n_bins, (k + 1) / n_bins).
    chi2 : float
        Pearson chi-square statistic against a flat histogram.
    p_value : float
        Probability of a chi-square at least this large if the histogram were flat.
    """

    column: str
    counts: np.ndarray
    chi2: float
    p_value: float

    @property
    def flat(self) -> bool:
        """True unless flatness is rejected at the 1 % level."""
        return self.p_value >= 0.01


def subpixel_bias(track: pd.DataFrame, column: str = "row_px", *, n_bins: int = 10) -> SubpixelBias:
    """Test whether the fractional parts of a Track coordinate are uniformly distributed.

    Parameters
    ----------
    track : DataFrame
        Track table from :func:`tracking.track.track_recording`.
    column : str
        Coordinate column, px.
    n_bins : int
        Histogram bins over [0, 1); choose so that every bin expects at least 5 values.

    Returns
    -------
    SubpixelBias

    Raises
    ------
    ValueError
        If the column is missing or fewer than ``5 * n_bins`` finite values exist.
    """
    if column not in track.columns:
        raise ValueError(f"subpixel_bias: the track has no column {column!r} (columns: {list(track.columns)})")
    values = track[column].to_numpy(dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 5 * n_bins:
        raise ValueError(
            f"subpixel_bias: {values.size} finite values in {column!r} are too few for {n_bins} bins "
            f"(need at least {5 * n_bins})"
        )
    frac = values - np.floor(values)
    counts = np.histogram(frac, bins=n_bins, range=(0.0, 1.0))[0]
    chi2, p_value = stats.chisquare(counts)
    return SubpixelBias(column, counts, float(chi2), float(p_value))


#: BGR colours of what :func:`overlay` draws, by what they show (the key of :func:`overlay_key`)
OVERLAY_COLOURS = {
    "wall": (255, 0, 0),
    "film surface": (255, 255, 0),
    "outline, centre": (0, 255, 0),
    "partial outline": (0, 255, 255),
    "bridge neck": (0, 0, 255),
}
_SHIFT = 4  # cv2 draws with 1/16 px resolution: coordinates * 2**4
_SUB = 2**_SHIFT
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def grey8(frame: np.ndarray) -> np.ndarray:
    """A frame as 8-bit grey for display: 8-bit data as it is, more bits scaled to its maximum."""
    if frame.dtype == np.uint8:
        return frame
    grey = np.asarray(frame, dtype=np.float64)
    top = max(float(grey.max()), 1.0)
    return np.clip(grey * (255.0 / top) if top > 255 else grey, 0, 255).astype(np.uint8)


def overlay(frame: np.ndarray, row: pd.Series, meta) -> np.ndarray:
    """The frame with what the tracker found drawn on it, to check a result by eye.

    Parameters
    ----------
    frame : ndarray, (rows, cols)
        The recording's frame ``row["frame"]`` (8-bit, or more bits: scaled to 8).
    row : Series
        That frame's row of the Track table.
    meta : TrackMeta or SceneLines
        The recording's TrackMeta, or the SceneLines the tracker found: the film-surface line
        as the record keeps it (:meth:`~tracking.track.TrackMeta.surface_row_at`) and the
        wall's row at the line's reference column.

    Returns
    -------
    ndarray, uint8, (rows, cols, 3)
        BGR image in the colours of :data:`OVERLAY_COLOURS`: wall line blue, film surface cyan
        (the surface line of ``meta`` across the frame and the wall parallel to it, its tilt
        ``meta.tilt_rad``; no surface line on a dry wall, ``meta.dry``, where it is the wall),
        fitted outline and centre green (yellow if the fit is "partial"), the bridge's neck red
        (its measured width at its row). Lines are drawn anti-aliased at 1/16 px.
    """
    img = cv2.cvtColor(grey8(frame), cv2.COLOR_GRAY2BGR)
    cols = img.shape[1]
    below_surface = {"wall": meta.wall_row_px - meta.surface_row_px, "film surface": 0.0}
    for name in _scene_items(meta):
        ends = [(c, float(meta.surface_row_at(c)) + below_surface[name]) for c in (0.0, cols - 1.0)]
        cv2.line(img, *[(round(c * _SUB), round(r * _SUB)) for c, r in ends], OVERLAY_COLOURS[name], 1,
                 cv2.LINE_AA, _SHIFT)
    if row["quality"] != "lost":
        colour = OVERLAY_COLOURS["outline, centre" if row["quality"] == "ok" else "partial outline"]
        centre = (round(row["col_px"] * _SUB), round(row["row_px"] * _SUB))
        cv2.circle(img, centre, round(row["radius_px"] * _SUB), colour, 1, cv2.LINE_AA, _SHIFT)
        cv2.drawMarker(img, (round(row["col_px"]), round(row["row_px"])), colour, cv2.MARKER_CROSS, 7, 1)
    if bool(row["bridge"]) and math.isfinite(row["neck_px"]) and math.isfinite(row["neck_row_px"]):
        half = 0.5 * row["neck_px"]
        y = round(row["neck_row_px"] * _SUB)
        cv2.line(img, (round((row["col_px"] - half) * _SUB), y), (round((row["col_px"] + half) * _SUB), y),
                 OVERLAY_COLOURS["bridge neck"], 1, cv2.LINE_AA, _SHIFT)
    return img


def _scene_items(meta) -> list[str]:
    """The scene lines :func:`overlay` draws: those with a finite row; a dry wall's surface is
    the wall itself."""
    items = [name for row, name in ((meta.wall_row_px, "wall"), (meta.surface_row_px, "film surface"))
             if math.isfinite(row)]
    return [n for n in items if n != "film surface"] if getattr(meta, "dry", False) else items


def overlay_items(rows: pd.DataFrame, meta) -> list[str]:
    """What :func:`overlay` draws on the frames of these Track rows, as keys of
    :data:`OVERLAY_COLOURS` in its order (the names :func:`overlay_key` should list).

    Parameters
    ----------
    rows : DataFrame
        The Track rows of the frames drawn.
    meta : TrackMeta
        The recording's TrackMeta.

    Returns
    -------
    list of str
    """
    drawn = set(_scene_items(meta))
    quality = rows["quality"].astype(str)
    if (quality == "ok").any():
        drawn.add("outline, centre")
    if (~quality.isin(["ok", "lost"])).any():
        drawn.add("partial outline")
    necks = rows["bridge"].astype(bool) & np.isfinite(rows["neck_px"].astype(float)) \
        & np.isfinite(rows["neck_row_px"].astype(float))
    if necks.any():
        drawn.add("bridge neck")
    return [name for name in OVERLAY_COLOURS if name in drawn]


def label(img: np.ndarray, text: str) -> np.ndarray:
    """Write ``text`` (ASCII) in black on a white box in the top left corner of ``img``, in place."""
    (text_w, text_h), _ = cv2.getTextSize(text, _FONT, 0.4, 1)
    cv2.rectangle(img, (0, 0), (text_w + 6, text_h + 8), (255, 255, 255), -1)
    cv2.putText(img, text, (3, text_h + 4), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return img


#: scale-bar lengths tried, mm: the longest within a quarter of the key's width and
#: ``_BAR_MAX_PX`` is drawn
_BAR_MM = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)
_BAR_MAX_PX = 120


def overlay_key(width: int, mm_per_px: float | None = None, shown: Iterable[str] | None = None) -> np.ndarray:
    """A white band naming the colours of :func:`overlay`, with a scale bar when the scale is known.

    Parameters
    ----------
    width : int
        Width of the band, px (the width of the overlay images it goes under).
    mm_per_px : float, optional
        Image scale; the bar is drawn only when it is finite and positive.
    shown : iterable of str, optional
        The keys of :data:`OVERLAY_COLOURS` to name (:func:`overlay_items`: what was drawn, so
        the key names nothing the images do not show); default all of them.

    Returns
    -------
    ndarray, uint8, (18 * lines + 4, width, 3)
        BGR image; the colour names wrap onto as many lines as ``width`` needs, the scale bar
        (the longest of 0.1, 0.2, 0.5, 1, 2, 5, 10 mm within a quarter of ``width`` and
        120 px) comes last.
    """
    wanted = set(OVERLAY_COLOURS if shown is None else shown)
    names = [n for n in OVERLAY_COLOURS if n in wanted]
    items: list[tuple[str, tuple[int, int, int] | None, int]] = [
        (name, OVERLAY_COLOURS[name], 20 + cv2.getTextSize(name, _FONT, 0.38, 1)[0][0]) for name in names]
    if mm_per_px is not None and math.isfinite(mm_per_px) and mm_per_px > 0:
        fits = [mm for mm in _BAR_MM if mm / mm_per_px <= min(width / 4, _BAR_MAX_PX)]
        if fits:
            text = f"{fits[-1]:g} mm"
            bar_px = round(fits[-1] / mm_per_px)
            items.append((text, None, bar_px + 6 + cv2.getTextSize(text, _FONT, 0.38, 1)[0][0]))
    places, col, line = [], 6, 0
    for name, colour, item_w in items:
        if col > 6 and col + item_w > width - 6:
            col, line = 6, line + 1
        places.append((name, colour, item_w, col, line))
        col += item_w + 14
    key = np.full((18 * (line + 1) + 4, width, 3), 255, np.uint8)
    for name, colour, item_w, col, line in places:
        mid = 11 + 18 * line
        if colour is None:  # the scale bar
            text_w = cv2.getTextSize(name, _FONT, 0.38, 1)[0][0]
            cv2.rectangle(key, (col, mid - 3), (col + item_w - 6 - text_w, mid + 2), (0, 0, 0), -1)
            cv2.putText(key, name, (col + item_w - text_w, mid + 4), _FONT, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
        else:
            cv2.line(key, (col, mid), (col + 16, mid), colour, 2, cv2.LINE_AA)
            cv2.putText(key, name, (col + 20, mid + 4), _FONT, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    return key


@dataclass(frozen=True)
class SceneModel:
    """What the tracker sees of a recording's static scene (for ``wetimpact inspect``).

    Attributes
    ----------
    background : Background
        The background model, built from the same frames as :func:`tracking.track.track_recording`'s.
    lines : SceneLines or None
        Wall and film-surface lines (the mirror line of a transparent wall where the background
        shows no wall band); None when neither is found.
    problem : str
        Why ``lines`` is None (the tracker's message), else "".
    """

    background: object
    lines: object | None
    problem: str = ""


def scene_model(rec, settings=None) -> SceneModel:
    """The background model and the scene lines exactly as the tracker finds them.

    Parameters
    ----------
    rec : Recording
        A recording (seen through its view, if any).
    settings : TrackSettings, optional
        The tracker's settings (the number of background frames, the wall-row hint).

    Returns
    -------
    SceneModel
    """
    from tracking._validate import frame_access
    from tracking.errors import TrackFailure
    from tracking.scene import estimate_background
    from tracking.track import TrackSettings, _background_samples, _granule_left_in, _scene_lines, _stated_wall_row

    settings = settings or TrackSettings()
    access = frame_access(rec)
    samples, _ = _background_samples(access, settings.background_frames)
    background = estimate_background(samples)
    hint = settings.wall_row_px if settings.wall_row_px is not None else _stated_wall_row(rec)
    try:
        lines = _scene_lines(access, background, hint)
    except TrackFailure as exc:
        return SceneModel(background, None, str(exc))
    n = access.n_frames
    if n > len(samples) and _granule_left_in(background, lines):
        samples += [np.asarray(access.frames[i]) for i in range(max(n - 2, 0), n)]
        background = estimate_background(samples)
        try:
            lines = _scene_lines(access, background, hint)
        except TrackFailure as exc:
            return SceneModel(background, None, str(exc))
    return SceneModel(background, lines)


#: BGR colour of the region of interest drawn by :func:`draw_roi`
ROI_COLOUR = (255, 0, 255)


def draw_roi(frame: np.ndarray, roi_px: tuple[int, int, int, int] | None) -> np.ndarray:
    """The camera frame (BGR uint8) with the region of interest ``(row0, row1, col0, col1)``
    drawn as a magenta rectangle (none drawn for None: the whole frame is seen)."""
    img = cv2.cvtColor(grey8(frame), cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame.copy()
    if roi_px is not None:
        r0, r1, c0, c1 = roi_px
        cv2.rectangle(img, (c0, r0), (c1 - 1, r1 - 1), ROI_COLOUR, 2)
    return img
