"""Recordings in, per-frame geometry out (pixels and seconds only; no physics).

The names a notebook needs are importable from here, each loading its module on first use
(scikit-image's lazy loader)::

    import tracking
    rec = tracking.open_recording("drop_000.avi")          # any format, or a folder of images
    track, meta = tracking.track_recording(rec)             # one row per analysed frame

See docs/api.md.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submodules=["io"],
    submod_attrs={
        "io": ["Recording", "RecordingError", "View", "discover_recordings", "open_recording"],
        "track": ["TrackMeta", "TrackSettings", "track_recording"],
        "errors": ["TrackFailure"],
    },
)
__all__ += ["NATIVE"]

try:  # the granule fit's compiled inner loops (setup.py builds them where a C compiler is found)
    from tracking import _edgefit
except ImportError:
    _edgefit = None

#: Whether the granule fit runs its compiled inner loops (tracking/_edgefit.c). False where the
#: extension was not built (no C compiler at install): tracking/granule.py then runs its NumPy
#: twins, the same results to rounding and ~3x slower per frame, and says so once on import.
NATIVE: bool = _edgefit is not None
