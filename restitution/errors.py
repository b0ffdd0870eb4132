"""Errors raised by :mod:`restitution`; the CLI turns each into a one-line message."""

from __future__ import annotations


class RestitutionError(Exception):
    """Base class of every error :mod:`restitution` raises on purpose."""


class FitError(RestitutionError, ValueError):
    """The kinematics of a drop do not allow a fit (too few free-flight frames, no impact, ...)."""


class KinematicsError(RestitutionError, ValueError):
    """A track cannot be turned into physical kinematics (no scale, no surface line, columns missing)."""


class ProcessError(RestitutionError):
    """A batch run cannot start or finish (bad output folder, unknown scheduler, no recordings)."""


class StatsError(RestitutionError, ValueError):
    """A drops table cannot be summarised (missing, unreadable, lacking columns, bad grouping)."""


class CompareError(RestitutionError):
    """The results folder cannot be compared (missing table, missing column, no condition)."""


class ReportError(RestitutionError):
    """The results folder holds nothing a report could be made of."""
