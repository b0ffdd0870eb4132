"""Recordings in, per-frame geometry out (pixels and seconds only; no physics)."""

try:  # the granule fit's compiled inner loops (setup.py builds them where a C compiler is found)
    from tracking import _edgefit
except ImportError:
    _edgefit = None

#: Whether the granule fit runs its compiled inner loops (tracking/_edgefit.c). False where the
#: extension was not built (no C compiler at install): tracking/granule.py then runs its NumPy
#: twins, the same results to rounding and ~3x slower per frame, and says so once on import.
NATIVE: bool = _edgefit is not None
