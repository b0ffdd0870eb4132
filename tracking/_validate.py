"""Checks at the door of :mod:`tracking.track`: what a recording must offer to be tracked."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class FrameAccess:
    """The parts of a recording the tracker uses, checked once.

    Attributes
    ----------
    frames : object
        Frame source: ``len()``, ``[i]`` -> 2-D array, ``shape`` (rows, cols), ``dtype``.
    n_frames : int
        Number of frames.
    shape : tuple of int
        (rows, cols) of one frame.
    times_s : ndarray
        Time of every frame from frame 0, s (a Recording's ``times_s``; for a bare frame source
        its per-frame timestamps if it has them, else frame / fps).
    name : str
        What to call the recording in error messages.
    """

    frames: Any
    n_frames: int
    shape: tuple[int, int]
    times_s: np.ndarray
    name: str


def frame_access(recording: Any) -> FrameAccess:
    """Check that ``recording`` is a Recording or a frame source the tracker can use.

    Parameters
    ----------
    recording : Recording or FrameSource
        A :class:`tracking.io.Recording` (``.frames`` and ``.fps``), or a frame source that
        carries ``fps`` or ``timestamps_s`` itself.

    Returns
    -------
    FrameAccess

    Raises
    ------
    TypeError
        If the object lacks ``__len__``, ``__getitem__``, ``shape`` or ``dtype``.
    ValueError
        If no frame rate is known, the fps is not a positive finite number, or the frames are
        not 2-D grey images.
    """
    frames = getattr(recording, "frames", recording)
    name = str(getattr(recording, "path", None) or type(recording).__name__)
    for attr in ("__len__", "__getitem__", "shape", "dtype"):
        if not hasattr(frames, attr):
            raise TypeError(
                f"{name}: cannot track a {type(frames).__name__}; expected a Recording or a frame "
                f"source with __len__, __getitem__, shape and dtype (missing {attr!r})"
            )
    n_frames = len(frames)
    if n_frames < 2:
        raise ValueError(f"{name}: a recording needs at least 2 frames to be tracked, got {n_frames}")
    shape = tuple(int(s) for s in frames.shape)
    shape = shape[-2:] if len(shape) == 3 else shape
    if len(shape) != 2 or min(shape) < 16:
        raise ValueError(f"{name}: frames must be 2-D grey images of at least 16 x 16 px, got shape {frames.shape}")
    return FrameAccess(frames, n_frames, (shape[0], shape[1]), _frame_times(recording, frames, n_frames, name), name)


def _frame_times(recording: Any, frames: Any, n_frames: int, name: str) -> np.ndarray:
    """Time of every frame from frame 0, s.

    A Recording knows best (:attr:`tracking.io.Recording.times_s`): the file's timestamps only
    when the fps came from the file, ``frame / fps`` when the user gave it, and the camera's
    frame numbers where an image folder has gaps. A bare frame source: its timestamps, else
    ``frame / fps``.
    """
    if recording is not frames and hasattr(recording, "times_s"):
        times = np.asarray(recording.times_s, dtype=float)
        if times.shape != (n_frames,) or not np.all(np.isfinite(times)) or not np.all(np.diff(times) > 0):
            raise ValueError(
                f"{name}: the recording's frame times must be {n_frames} finite, strictly increasing "
                f"values, got shape {times.shape}"
            )
        return times - times[0]
    stamps = getattr(frames, "timestamps_s", None)
    if stamps is not None:
        stamps = np.asarray(stamps, dtype=float)
        if stamps.shape == (n_frames,) and np.all(np.isfinite(stamps)) and np.all(np.diff(stamps) > 0):
            return stamps - stamps[0]
    fps = getattr(recording, "fps", None)
    if fps is None:
        fps = getattr(frames, "fps", None)
    if fps is None:
        raise ValueError(
            f"{name}: the frame rate is unknown; pass a Recording (tracking.io.open_recording(path, fps=...)) "
            "or a frame source with an fps attribute"
        )
    fps = float(fps)
    if not math.isfinite(fps) or fps <= 0:
        raise ValueError(f"{name}: fps must be a positive finite number, got {fps}")
    return np.arange(n_frames) / fps


def check_positive(value: float, name: str) -> None:
    """Raise ``ValueError`` naming the setting ``name`` unless ``value`` is a positive finite number."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"TrackSettings.{name} must be a positive finite number, got {value!r}")


def check_fraction(value: float, name: str) -> None:
    """Raise ``ValueError`` naming the setting ``name`` unless 0 < ``value`` < 1."""
    if not (isinstance(value, (int, float)) and 0 < value < 1):
        raise ValueError(f"TrackSettings.{name} must lie strictly between 0 and 1, got {value!r}")
