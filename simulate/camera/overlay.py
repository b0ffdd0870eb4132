"""Burned-in overlays of camera software: a line of text and a scale bar at chosen corners.

Camera software writes them into the exported frames after the read-out, so they are drawn
into the quantised frame (no optics blur, no noise, no flicker): white anti-aliased text
(OpenCV's Hershey simplex font) on a black box, and a white bar of the stated length with
its length written above it, on a black box. Their pixels are the same in every frame,
static dark and bright objects that a tracker has to ignore.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from simulate.camera.settings import CameraSettings

_FONT = cv2.FONT_HERSHEY_SIMPLEX
#: gap (px) between a box and the frame edges, and between a box's edge and its content
_MARGIN, _PAD = 2, 3


@dataclass(frozen=True)
class BurnIn:
    """The overlay pixels of one camera: where they are and the values they get.

    Attributes
    ----------
    mask : ndarray
        (rows, cols) bool, True on the overlay boxes.
    values : ndarray
        The frame dtype's values on ``mask`` (1-D, in ``mask`` order).
    """

    mask: np.ndarray
    values: np.ndarray

    @classmethod
    def for_camera(cls, camera: CameraSettings) -> BurnIn | None:
        """The camera's burned-in text and scale bar, or None when it has neither.

        Raises
        ------
        ValueError
            When the text or the bar does not fit into the frame.
        """
        if not camera.overlay_text and camera.scale_bar_mm == 0:
            return None
        level = np.zeros((camera.rows, camera.cols), dtype=np.float64)
        mask = np.zeros(level.shape, dtype=bool)
        scale = _font_scale(camera)
        if camera.overlay_text:
            _text_box(level, mask, camera.overlay_text, camera.overlay_corner, scale)
        if camera.scale_bar_mm > 0:
            _scale_bar_box(level, mask, camera, scale)
        dtype = np.uint8 if camera.bit_depth == 8 else np.uint16
        values = np.rint(level[mask] * camera.full_scale).astype(dtype)
        return cls(mask=mask, values=values)

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """Burn the overlay into a read-out frame (in place); returns the frame."""
        frame[self.mask] = self.values
        return frame


def _font_scale(camera: CameraSettings) -> float:
    """Font scale of the overlays: text about 1/40 of the frame height, 8 px at least."""
    (_, height), _ = cv2.getTextSize("0", _FONT, 1.0, 1)
    return max(8.0, camera.rows / 40.0) / height


def _place(shape: tuple[int, int], corner: str, box_rows: int, box_cols: int,
           what: str) -> tuple[int, int]:
    """Top-left pixel of a box of the given size in a corner of the frame."""
    rows, cols = shape
    if box_rows + 2 * _MARGIN > rows or box_cols + 2 * _MARGIN > cols:
        raise ValueError(f"camera: the {what} ({box_cols} x {box_rows} px with its box) does "
                         f"not fit into the {cols} x {rows} px frame")
    top = _MARGIN if corner.startswith("top") else rows - _MARGIN - box_rows
    left = _MARGIN if corner.endswith("left") else cols - _MARGIN - box_cols
    return top, left


def _draw_text(level: np.ndarray, text: str, left: int, baseline_row: int,
               scale: float) -> None:
    """White anti-aliased text whose baseline starts at (baseline_row, left), onto ``level``."""
    canvas = np.zeros(level.shape, dtype=np.uint8)
    cv2.putText(canvas, text, (left, baseline_row), _FONT, scale, 255, 1, cv2.LINE_AA)
    np.maximum(level, canvas / 255.0, out=level)


def _text_box(level: np.ndarray, mask: np.ndarray, text: str, corner: str,
              scale: float) -> None:
    (width, height), baseline = cv2.getTextSize(text, _FONT, scale, 1)
    box_rows, box_cols = height + baseline + 2 * _PAD, width + 2 * _PAD
    top, left = _place(level.shape, corner, box_rows, box_cols, f"overlay text {text!r}")
    mask[top:top + box_rows, left:left + box_cols] = True
    _draw_text(level, text, left + _PAD, top + _PAD + height, scale)


def _scale_bar_box(level: np.ndarray, mask: np.ndarray, camera: CameraSettings,
                   scale: float) -> None:
    label = f"{camera.scale_bar_mm:g} mm"
    (width, height), baseline = cv2.getTextSize(label, _FONT, scale, 1)
    bar_cols = int(round(camera.scale_bar_mm / camera.mm_per_px))
    bar_rows = max(2, int(round(height / 3)))
    box_cols = max(width, bar_cols) + 2 * _PAD
    box_rows = height + baseline + bar_rows + 2 * _PAD
    top, left = _place(level.shape, camera.scale_bar_corner, box_rows, box_cols,
                       f"scale bar of {label}")
    mask[top:top + box_rows, left:left + box_cols] = True
    _draw_text(level, label, left + _PAD, top + _PAD + height, scale)
    bar_top = top + _PAD + height + baseline
    level[bar_top:bar_top + bar_rows, left + _PAD:left + _PAD + bar_cols] = 1.0
