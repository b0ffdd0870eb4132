"""Errors raised by :mod:`simulate`.

Invalid parameters raise :class:`ValueError` (naming the parameter and its allowed range);
an integration that does not succeed is reported as a status value on the result, not raised.
"""

from __future__ import annotations


class SimulationError(RuntimeError):
    """Misuse of the simulator that is not a bad parameter value (e.g. an inconsistent setup)."""


class ParamFileError(ValueError):
    """A parameter file that cannot be read: its message names the file and the problem."""
