"""Checks a user can run on a Track: sub-pixel bias of the centre (pixel locking), and an
overlay of what the tracker found on a frame."""

from __future__ import annotations

from dataclasses import dataclass

import math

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


def overlay(frame: np.ndarray, row: pd.Series, meta) -> np.ndarray:
    """The frame with what the tracker found drawn on it, to check a result by eye.

    Parameters
    ----------
    frame : ndarray, (rows, cols)
        The recording's frame ``row["frame"]`` (8-bit, or more bits: scaled to 8).
    row : Series
        That frame's row of the Track table.
    meta : TrackMeta
        The recording's TrackMeta (wall and surface lines).

    Returns
    -------
    ndarray, uint8, (rows, cols, 3)
        BGR image: wall line blue, film surface cyan, fitted outline and centre green (yellow
        if the fit is "partial"), the bridge's neck red (its measured width at its row).
    """
    grey = np.asarray(frame, dtype=np.float64)
    top = max(float(grey.max()), 1.0)
    img = cv2.cvtColor(np.clip(grey * (255.0 / top) if top > 255 else grey, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    cols = img.shape[1]
    shift = 4  # cv2 draws with 1/16 px resolution: coordinates * 2**4
    for line_row, colour in ((meta.wall_row_px, (255, 0, 0)), (meta.surface_row_px, (255, 255, 0))):
        slope = math.tan(meta.tilt_rad)
        ends = [(0.0, line_row - slope * (cols - 1) / 2), (cols - 1.0, line_row + slope * (cols - 1) / 2)]
        cv2.line(img, *[(round(c * 16), round(r * 16)) for c, r in ends], colour, 1, cv2.LINE_AA, shift)
    if row["quality"] != "lost":
        colour = (0, 255, 0) if row["quality"] == "ok" else (0, 255, 255)
        centre = (round(row["col_px"] * 16), round(row["row_px"] * 16))
        cv2.circle(img, centre, round(row["radius_px"] * 16), colour, 1, cv2.LINE_AA, shift)
        cv2.drawMarker(img, (round(row["col_px"]), round(row["row_px"])), colour, cv2.MARKER_CROSS, 7, 1)
    if bool(row["bridge"]) and math.isfinite(row["neck_px"]) and math.isfinite(row["neck_row_px"]):
        half = 0.5 * row["neck_px"]
        y = round(row["neck_row_px"] * 16)
        cv2.line(img, (round((row["col_px"] - half) * 16), y), (round((row["col_px"] + half) * 16), y),
                 (0, 0, 255), 1, cv2.LINE_AA, shift)
    return img
