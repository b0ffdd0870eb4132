"""Recordings in, per-frame geometry out (pixels and seconds only; no physics)."""
