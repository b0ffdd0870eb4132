"""Checks a user can run on a Track: sub-pixel bias of the centre (pixel locking)."""

from __future__ import annotations

from dataclasses import dataclass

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
