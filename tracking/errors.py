"""Errors raised by :mod:`tracking`."""

from __future__ import annotations

from pathlib import Path


class TrackingError(Exception):
    """Base class of every error :mod:`tracking` raises on purpose."""


class RecordingError(TrackingError, ValueError):
    """A recording (or its metadata) cannot be read; the message names the file and the problem.

    Parameters
    ----------
    path : str or Path
        The offending file (recording, sidecar or header).
    problem : str
        What is wrong and, where possible, how to fix it.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class TrackFailure(TrackingError, RuntimeError):
    """The frames were readable but the granule or the scene could not be found in them."""
