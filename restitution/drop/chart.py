"""A small line chart drawn with OpenCV: the renderer of the per-drop figures.

A matplotlib figure costs ~150 ms to lay out and rasterise, more than tracking the drop; this
chart draws the same content (axes with round-number ticks, lines, markers, reference lines,
a legend and a title) straight into a pixel array in about a millisecond. It knows only
data coordinates and pixels; what is plotted is the caller's business. Text is ASCII (OpenCV's
Hershey fonts), so no user text is ever interpreted as markup.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

#: BGR colours (matplotlib's tab10 blue, red, cyan; greys)
BLUE, RED, CYAN = (180, 119, 31), (40, 39, 214), (207, 190, 23)
GREY, LIGHT_GREY, BLACK, WHITE = (140, 140, 140), (210, 210, 210), (0, 0, 0), (255, 255, 255)
FONT = cv2.FONT_HERSHEY_SIMPLEX
#: text heights as OpenCV font scales: tick labels and legend, axis labels and title
SMALL, NORMAL = 0.38, 0.45
#: sub-pixel drawing: coordinates are passed to OpenCV times 2**SHIFT
SHIFT = 4
#: PNG encoding: no row filter, zlib level 3 (the fastest for a mostly white chart: ~2 ms,
#: against ~4 ms for OpenCV's default and ~15 ms for its filtered level 1)
PNG_OPTIONS = [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE, cv2.IMWRITE_PNG_COMPRESSION, 3]
#: fraction of the data span added on each side of an axis
PADDING = 0.05


@dataclass(frozen=True)
class _Entry:
    """One line of the legend: its text and how its series is drawn."""

    label: str
    colour: tuple[int, int, int]
    thickness: int
    dashed: bool
    marker: bool


def nice_ticks(lo: float, hi: float, target: int = 7) -> np.ndarray:
    """Round-number tick positions inside [lo, hi]: steps of 1, 2, 2.5 or 5 times a power of ten.

    Parameters
    ----------
    lo, hi : float
        The axis range (lo < hi).
    target : int
        About how many ticks: the step whose tick count is closest is taken (the smaller
        step on a tie).

    Returns
    -------
    ndarray
    """
    power = 10.0 ** np.floor(np.log10((hi - lo) / target))
    steps = [m * power * scale for scale in (1.0, 10.0) for m in (1.0, 2.0, 2.5, 5.0)]

    def ticks_of(step: float) -> np.ndarray:
        first = np.ceil(lo / step - 1e-9) * step
        ticks = np.arange(first, hi + 1e-9 * step, step)
        return np.where(np.abs(ticks) < 1e-12 * step, 0.0, ticks)

    return min((ticks_of(step) for step in steps), key=lambda ticks: abs(len(ticks) - target))


def _tick_text(value: float, step: float) -> str:
    """A tick label with as many decimals as the step needs (0.25 -> 2, 0.5 -> 1, 25 -> 0)."""
    decimals = next((d for d in range(7) if abs(round(step, d) - step) <= 1e-9 * step), 6)
    return f"{value:.{decimals}f}"


class LineChart:
    """One axes box in a white image; draw series in data coordinates, then :meth:`png`.

    Parameters
    ----------
    x_range, y_range : (float, float)
        Data limits of the axes (a degenerate or non-finite range is widened to one unit).
    size : (int, int)
        Image width and height, px.
    """

    def __init__(self, x_range: tuple[float, float], y_range: tuple[float, float], *,
                 size: tuple[int, int] = (640, 420)) -> None:
        self.width, self.height = size
        self.left, self.right, self.top, self.bottom = 64, size[0] - 14, 28, size[1] - 44
        self.x_lo, self.x_hi = _usable(x_range)
        self.y_lo, self.y_hi = _usable(y_range)
        self.image = np.full((self.height, self.width, 3), 255, np.uint8)
        self._entries: list[_Entry] = []

    @staticmethod
    def padded(values: Sequence[float] | np.ndarray) -> tuple[float, float]:
        """Axis limits holding every finite value, with ``PADDING`` on each side."""
        finite = np.asarray(values, dtype=float)
        finite = finite[np.isfinite(finite)]
        if finite.size == 0:
            return (-1.0, 1.0)
        lo, hi = float(finite.min()), float(finite.max())
        pad = PADDING * (hi - lo) if hi > lo else 0.5
        return (lo - pad, hi + pad)

    def _px(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Data -> sub-pixel image coordinates (times 2**SHIFT), shape (n, 2), int32."""
        col = self.left + (np.asarray(x, float) - self.x_lo) / (self.x_hi - self.x_lo) * (self.right - self.left)
        row = self.bottom - (np.asarray(y, float) - self.y_lo) / (self.y_hi - self.y_lo) * (self.bottom - self.top)
        return np.round(np.column_stack([col, row]) * 2**SHIFT).astype(np.int32)

    def line(self, x: np.ndarray, y: np.ndarray, colour: tuple[int, int, int], *, thickness: int = 1,
             marker: bool = False, label: str | None = None) -> None:
        """A polyline through the finite points (broken where a value is missing); dots at the
        points with ``marker``."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        finite = np.isfinite(x) & np.isfinite(y)
        runs = np.split(np.flatnonzero(finite), np.flatnonzero(np.diff(np.flatnonzero(finite)) > 1) + 1)
        for run in runs:
            if run.size:
                points = self._px(x[run], y[run])
                cv2.polylines(self.image, [points], False, colour, thickness, cv2.LINE_AA, SHIFT)
                if marker:
                    for col, row in points.tolist():
                        cv2.circle(self.image, (col, row), 2 << SHIFT, colour, -1, cv2.LINE_AA, SHIFT)
        if label:
            self._entries.append(_Entry(label, colour, thickness, False, marker))

    def vline(self, x: float, colour: tuple[int, int, int], *, label: str | None = None) -> None:
        """A dashed vertical line across the axes at data ``x`` (nothing when outside them)."""
        if not (np.isfinite(x) and self.x_lo <= x <= self.x_hi):
            return
        (col, _), = self._px(np.array([x]), np.array([self.y_lo])) >> SHIFT
        dashes = [np.array([[col, row], [col, min(row + 4, self.bottom)]], np.int32)
                  for row in range(self.top, self.bottom, 8)]
        cv2.polylines(self.image, dashes, False, colour, 1, cv2.LINE_AA)
        if label:
            self._entries.append(_Entry(label, colour, 1, True, False))

    def hline(self, y: float, colour: tuple[int, int, int]) -> None:
        """A thin solid horizontal line across the axes at data ``y`` (nothing when outside them)."""
        if np.isfinite(y) and self.y_lo <= y <= self.y_hi:
            (_, row), = self._px(np.array([self.x_lo]), np.array([y])) >> SHIFT
            cv2.line(self.image, (self.left, int(row)), (self.right, int(row)), colour, 1)

    def axes(self, xlabel: str, ylabel: str, title: str) -> None:
        """The box, ticks with labels, axis labels and the title; draw it after the series."""
        img = self.image
        x_ticks, y_ticks = nice_ticks(self.x_lo, self.x_hi), nice_ticks(self.y_lo, self.y_hi)
        cols = self._px(x_ticks, np.full(x_ticks.shape, self.y_lo))[:, 0] >> SHIFT
        for value, col in zip(x_ticks, cols):
            cv2.line(img, (int(col), self.bottom), (int(col), self.bottom + 4), BLACK, 1)
            self._text(_tick_text(value, _step(x_ticks)), (int(col), self.bottom + 8), SMALL, "top")
        rows = self._px(np.full(y_ticks.shape, self.x_lo), y_ticks)[:, 1] >> SHIFT
        for value, row in zip(y_ticks, rows):
            cv2.line(img, (self.left - 4, int(row)), (self.left, int(row)), BLACK, 1)
            self._text(_tick_text(value, _step(y_ticks)), (self.left - 7, int(row)), SMALL, "right")
        cv2.rectangle(img, (self.left, self.top), (self.right, self.bottom), BLACK, 1)
        self._text(xlabel, ((self.left + self.right) // 2, self.height - 8), NORMAL, "bottom")
        self._text(title, (self.width // 2, 8), NORMAL, "top")
        self._vertical_text(ylabel, 6, (self.top + self.bottom) // 2)

    def legend(self) -> None:
        """A framed legend of the labelled series where it covers the least of what is drawn
        (a corner of the axes or the middle of a side); draw it last."""
        if not self._entries:
            return
        text_h = cv2.getTextSize("Ag", FONT, SMALL, 1)[0][1]
        line_h = text_h + 8
        width = 34 + max(cv2.getTextSize(e.label, FONT, SMALL, 1)[0][0] for e in self._entries) + 8
        height = line_h * len(self._entries) + 6
        col0, row0 = self._emptiest_corner(width, height)
        cv2.rectangle(self.image, (col0, row0), (col0 + width, row0 + height), WHITE, -1)
        cv2.rectangle(self.image, (col0, row0), (col0 + width, row0 + height), LIGHT_GREY, 1)
        for k, entry in enumerate(self._entries):
            row = row0 + 4 + k * line_h + line_h // 2
            if entry.dashed:
                for col in range(col0 + 6, col0 + 28, 8):
                    cv2.line(self.image, (col, row), (col + 4, row), entry.colour, 1, cv2.LINE_AA)
            else:
                cv2.line(self.image, (col0 + 6, row), (col0 + 28, row), entry.colour, entry.thickness, cv2.LINE_AA)
            if entry.marker:
                cv2.circle(self.image, (col0 + 17, row), 2, entry.colour, -1, cv2.LINE_AA)
            self._text(entry.label, (col0 + 34, row), SMALL, "left")

    def png(self) -> bytes:
        """The image as PNG bytes."""
        ok, data = cv2.imencode(".png", self.image, PNG_OPTIONS)
        if not ok:
            raise OSError("cannot encode the chart as PNG")
        return data.tobytes()

    # -- helpers --------------------------------------------------------------------------
    def _emptiest_corner(self, width: int, height: int) -> tuple[int, int]:
        """Top-left pixel of the legend box: of the four corners and the middles of the left and
        right sides, the place covering the fewest drawn (non-white) pixels."""
        middle = (self.top + self.bottom - height) // 2
        places = [(self.right - width - 6, self.top + 6), (self.left + 6, self.top + 6),
                  (self.left + 6, self.bottom - height - 6), (self.right - width - 6, self.bottom - height - 6),
                  (self.left + 6, middle), (self.right - width - 6, middle)]
        def covered(place: tuple[int, int]) -> int:
            col, row = max(place[0], 0), max(place[1], 0)
            box = self.image[row:row + height + 1, col:col + width + 1]
            return int(np.count_nonzero(np.minimum(np.minimum(box[..., 0], box[..., 1]), box[..., 2]) < 250))

        return min(places, key=covered)

    def _text(self, text: str, at: tuple[int, int], scale: float, anchor: str) -> None:
        """Black text placed by ``anchor``: its top centre ("top"), bottom centre ("bottom"),
        left middle ("left") or right middle ("right") at ``at``."""
        text = text.encode("ascii", "replace").decode("ascii")
        (w, h), _ = cv2.getTextSize(text, FONT, scale, 1)
        col, row = at
        origin = {"top": (col - w // 2, row + h), "bottom": (col - w // 2, row),
                  "left": (col, row + h // 2), "right": (col - w, row + h // 2)}[anchor]
        cv2.putText(self.image, text, origin, FONT, scale, BLACK, 1, cv2.LINE_AA)

    def _vertical_text(self, text: str, col: int, row_centre: int) -> None:
        """Text read bottom to top, its left edge at column ``col``, centred on ``row_centre``."""
        text = text.encode("ascii", "replace").decode("ascii")
        (w, h), base = cv2.getTextSize(text, FONT, NORMAL, 1)
        strip = np.full((h + base + 2, w + 2, 3), 255, np.uint8)
        cv2.putText(strip, text, (1, h + 1), FONT, NORMAL, BLACK, 1, cv2.LINE_AA)
        strip = cv2.rotate(strip, cv2.ROTATE_90_COUNTERCLOCKWISE)
        rows, cols = strip.shape[:2]
        top = max(row_centre - rows // 2, 0)
        rows = min(rows, self.height - top)
        self.image[top:top + rows, col:col + cols] = np.minimum(self.image[top:top + rows, col:col + cols], strip[:rows])


def _usable(limits: tuple[float, float]) -> tuple[float, float]:
    lo, hi = (float(v) for v in limits)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return (-1.0, 1.0)
    if hi <= lo:
        return (lo - 0.5, lo + 0.5)
    return (lo, hi)


def _step(ticks: np.ndarray) -> float:
    """The spacing of ``ticks`` (1 for a single tick: its label then has no decimals)."""
    return float(ticks[1] - ticks[0]) if ticks.size > 1 else 1.0
