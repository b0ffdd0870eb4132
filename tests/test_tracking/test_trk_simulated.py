"""End to end on the simulator: render_drop (simulate_impact + camera), then track, vs truth.

Unlike trk_scenes' kinematic stand-in, the bridge here is the simulator's: wide (up to ~0.9
granule diameters), it snaps at a finite width, and on a thin film the whole impact can fall
between two frames.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from simulate.camera import render_drop, write_drop
from simulate.params import ImpactParams
from tracking.io import Recording, open_recording
from tracking.track import track_recording

FRAME_S = 1.0 / 4000.0


@lru_cache(maxsize=None)
def _drop(layer_um: int, seed: int):
    return render_drop(ImpactParams.paper_default().replace(layer_thickness_m=layer_um * 1e-6), seed=seed)


@lru_cache(maxsize=None)
def _tracked(layer_um: int, seed: int, fmt: str = "memory", folder: str = ""):
    drop = _drop(layer_um, seed)
    if fmt == "memory":
        rec = Recording.from_array(drop.frames, fps=drop.camera.fps)
    else:
        rec = open_recording(write_drop(drop, f"{folder}/drop_{layer_um}_{seed}", fmt=fmt))
    track, meta = track_recording(rec)
    truth = drop.truth.set_index("frame").loc[track["frame"]]
    return drop, track, truth, meta


def _centre_err(track, truth):
    return np.hypot(track["row_px"].to_numpy() - truth["row_px"].to_numpy(),
                    track["col_px"].to_numpy() - truth["col_px"].to_numpy())


@pytest.mark.parametrize("layer_um", [0, 200, 500])
def test_simulated_drop_accuracy(layer_um):
    drop, track, truth, meta = _tracked(layer_um, 3)
    phase = truth["phase"].to_numpy()
    err = _centre_err(track, truth)
    free = phase == "approach"
    # Targets of issue 4: 0.1 px RMS in free flight, 0.3 px in the film / with the bridge.
    assert np.sqrt(np.nanmean(err[free] ** 2)) <= 0.1
    film = np.isin(phase, ["penetration", "wall_contact", "emergence", "bridge"])
    if film.any():
        assert np.sqrt(np.nanmean(err[film] ** 2)) <= 0.3
    # Calibration from the free-fall radius within 0.3 %.
    assert abs(meta.radius_free_px / drop.summary["radius_px"] - 1.0) <= 0.003
    assert meta.dry == (layer_um == 0)
    if layer_um == 0:
        assert meta.rupture_frame is None and not track["bridge"].any()
        return
    # Rupture within +-0.5 frame; neck width within 1 px wherever the bridge is wider than 3 px
    # and was measured (the first bridge frame may still lack a gap of 2 rows).
    assert abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) <= 0.5 * FRAME_S
    wide = (truth["neck_px"].to_numpy() > 3.0) & track["neck_px"].notna().to_numpy()
    assert wide.sum() >= (truth["neck_px"] > 3.0).sum() - 1
    assert np.max(np.abs(track["neck_px"].to_numpy()[wide] - truth["neck_px"].to_numpy()[wide])) <= 1.0


def test_mjpeg_avi_round_trip(tmp_path_factory):
    # The lab's usual export: an MJPEG AVI (8x8 compression blocks) read back through
    # tracking.io. Same targets as in memory.
    folder = str(tmp_path_factory.mktemp("trk_avi"))
    drop, track, truth, meta = _tracked(200, 5, "avi", folder)
    err = _centre_err(track, truth)
    free = truth["phase"].to_numpy() == "approach"
    assert np.sqrt(np.nanmean(err[free] ** 2)) <= 0.1
    assert abs(meta.radius_free_px / drop.summary["radius_px"] - 1.0) <= 0.003
    assert abs(meta.rupture_t_s - drop.summary["t_rupture_s"]) <= 0.5 * FRAME_S
