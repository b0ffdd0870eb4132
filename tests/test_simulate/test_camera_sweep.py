"""render_drop over the paper's ranges: every condition renders and its truth is consistent.

The full grid (50 µm - 1 mm films, 1 - 300 mPa s, 1.0 and 2.4 m/s, as in the paper) is slow
(about a minute); two conditions run by default.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("simulate.integrate")

from simulate.camera import CameraSettings, render_drop  # noqa: E402
from simulate.camera.timeline import PHASES  # noqa: E402
from simulate.params import ImpactParams  # noqa: E402

CAMERA = CameraSettings(pinch_off=True)
GRID = [(0.0, 1e-3, v) for v in (1.0, 2.4)] + list(itertools.product(
    (50e-6, 100e-6, 250e-6, 500e-6, 1000e-6), (1e-3, 4.5e-3, 20e-3, 100e-3, 300e-3), (1.0, 2.4)))
FAST = [(200e-6, 4.5e-3, 2.36), (500e-6, 4.5e-3, 1.0)]


def _check(layer_m: float, viscosity: float, velocity: float) -> None:
    params = ImpactParams.paper_default().replace(
        layer_thickness_m=layer_m, viscosity_pa_s=viscosity, impact_velocity_m_s=velocity)
    drop = render_drop(params, CAMERA, seed=1)
    truth, s = drop.truth, drop.summary
    assert len(drop.frames) == len(truth) <= CAMERA.max_frames
    assert drop.frames.dtype == np.uint8
    order = [PHASES.index(p) for p in truth.phase]
    assert order[0] == 0 and order == sorted(order)  # phases in their physical order
    assert (truth.phase == "approach").sum() == CAMERA.approach_frames
    # free fall from the last approach frame reaches x = 0 at the recorded surface time
    last = truth[truth.phase == "approach"].iloc[-1]
    dt = s["t_surface_s"] - last.t_s
    assert 0 < dt < 1 / CAMERA.fps
    assert last.x_m + last.v_m_s * dt + 0.5 * params.gravity_m_s2 * dt**2 == pytest.approx(
        0.0, abs=1e-12)
    if layer_m == 0:
        assert not truth.bridge.any()
    if s["stuck"]:
        assert len(truth) == CAMERA.max_frames and truth.phase.iloc[-1] == "rest"
    else:
        assert truth.phase.iloc[-1] == "flight"
        assert 0 < s["e_n"] < 1
    if np.isfinite(s["t_rupture_s"]):
        # with pinch-off the last drawn neck before rupture is a sub-frame-time thread
        last = truth[truth.bridge].iloc[-1]
        assert last.neck_px <= last.neck_model_px
        assert s["t_rupture_s"] - last.t_s < 1 / CAMERA.fps


@pytest.mark.parametrize("layer_m, viscosity, velocity", FAST)
def test_paper_conditions_render_consistently(layer_m: float, viscosity: float,
                                              velocity: float) -> None:
    _check(layer_m, viscosity, velocity)


@pytest.mark.slow
@pytest.mark.parametrize("layer_m, viscosity, velocity", GRID)
def test_the_paper_grid_renders_consistently(layer_m: float, viscosity: float,
                                             velocity: float) -> None:
    _check(layer_m, viscosity, velocity)
