"""Slow accuracy sweep on the simulator: several films and seeds (pytest -m slow)."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.camera import render_drop
from simulate.params import ImpactParams
from tracking.io import Recording
from tracking.track import track_recording

FRAME_S = 1.0 / 4000.0
FILM_PHASES = ["penetration", "wall_contact", "emergence", "bridge"]


@pytest.mark.slow
@pytest.mark.parametrize("layer_um", [0, 100, 200, 350, 500, 1000])
def test_sweep_over_films_and_seeds(layer_um):
    params = ImpactParams.paper_default().replace(layer_thickness_m=layer_um * 1e-6)
    free, film, rupture, neck, radius = [], [], [], [], []
    for seed in range(10, 16):
        drop = render_drop(params, seed=seed)
        track, meta = track_recording(Recording.from_array(drop.frames, fps=drop.camera.fps))
        truth = drop.truth.set_index("frame").loc[track["frame"]]
        err = np.hypot(track["row_px"].to_numpy() - truth["row_px"].to_numpy(),
                       track["col_px"].to_numpy() - truth["col_px"].to_numpy())
        phase = truth["phase"].to_numpy()
        free.extend(err[phase == "approach"])
        film.extend(err[np.isin(phase, FILM_PHASES)])
        radius.append(meta.radius_free_px / drop.summary["radius_px"] - 1.0)
        if np.isfinite(drop.summary["t_rupture_s"]):
            rupture.append((meta.rupture_t_s - drop.summary["t_rupture_s"]) / FRAME_S)
            wide = (truth["neck_px"].to_numpy() > 3.0) & track["neck_px"].notna().to_numpy()
            neck.extend(np.abs(track["neck_px"].to_numpy()[wide] - truth["neck_px"].to_numpy()[wide]))
    print(f"\n{layer_um} um: free RMS {np.sqrt(np.nanmean(np.square(free))):.4f} px, film RMS "
          f"{np.sqrt(np.nanmean(np.square(film))) if film else float('nan'):.4f} px, radius "
          f"{100 * np.max(np.abs(radius)):.3f} % max, rupture {np.round(rupture, 2).tolist()} frames, "
          f"neck max err {np.max(neck) if neck else float('nan'):.3f} px")
    # The targets, over 6 drops per film (see test_trk_accuracy.py for the reasons).
    assert np.sqrt(np.nanmean(np.square(free))) <= 0.1
    if film:
        assert np.sqrt(np.nanmean(np.square(film))) <= 0.3
    assert np.max(np.abs(radius)) <= 0.003
    if layer_um > 0:
        assert len(rupture) == 6 and np.all(np.abs(rupture) <= 0.5)
        assert np.max(neck) <= 1.0
