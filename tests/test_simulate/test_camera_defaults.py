"""The camera's defaults render exactly what they rendered before the scene-variation fields.

Every field added for the nuisance matrix (entry through the border, 16-bit, overlays, ruler,
holder, texture and spin, liquid cap, faint granules) defaults to the earlier behaviour, and
the accuracy tests of the tracker depend on that. The digests below were taken from the code
at commit f74b030, before those fields existed, on this project's pinned numpy / OpenCV: a
default camera filming a closed-form wet and dry motion, and a tilted 12-bit camera with
pinch-off, must give the same frames and the same truth table, bit for bit. Closed-form
motions keep the digests independent of the simulator, which changes on its own. (A different
numpy or OpenCV build may round differently; then re-take the digests from that commit.)
"""

from __future__ import annotations

import hashlib

import numpy as np

from simulate.camera.compose import DropSpec, RenderedDrop, render_motion
from simulate.camera.settings import CameraSettings

from camera_motions import KinkedMotion


def _digest(drop: RenderedDrop) -> str:
    """First 16 hex digits of the SHA-256 of the frames' bytes and the truth table's text."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(drop.frames).tobytes())
    h.update(drop.truth.to_csv(index=False, float_format="%.10g").encode())
    return h.hexdigest()[:16]


def _wet_spec(motion: KinkedMotion) -> DropSpec:
    return DropSpec(radius_m=0.875e-3, layer_thickness_m=200e-6, v_impact_m_s=motion.v)


def test_default_camera_render_is_bit_identical_to_before() -> None:
    motion = KinkedMotion()
    drop = render_motion(motion, _wet_spec(motion), CameraSettings(), seed=0)
    assert drop.frames.shape == (57, 512, 256) and drop.frames.dtype == np.uint8
    assert _digest(drop) == "e30b4b3797175659"


def test_default_camera_dry_render_is_bit_identical_to_before() -> None:
    motion = KinkedMotion(h=0.0)
    spec = DropSpec(radius_m=0.875e-3, layer_thickness_m=0.0, v_impact_m_s=motion.v)
    drop = render_motion(motion, spec, CameraSettings(max_frames=40), seed=2)
    assert _digest(drop) == "d5e11db843c16f77"


def test_tilted_12bit_pinch_off_render_is_bit_identical_to_before() -> None:
    camera = CameraSettings(cols=128, col_centre_px=63.6, max_frames=40, bit_depth=12,
                            tilt_rad=0.01, pinch_off=True)
    motion = KinkedMotion()
    drop = render_motion(motion, _wet_spec(motion), camera, seed=5)
    assert drop.frames.shape[0] == 40 and drop.frames.max() <= 4095
    assert _digest(drop) == "19936c8b9a53c029"
