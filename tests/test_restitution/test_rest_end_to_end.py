"""Synthetic camera -> recording files -> tracker -> fits -> drops.csv, against the truth.

Fast subset (default): 8 drops over dry, thin, thick and sticking conditions, rendered by
:func:`simulate.camera.compose.render_motion` from motions with exactly known v, v_R
(rest_synthetic.HermiteMotion), written as AVI with sidecars and run through
:func:`restitution.batch.runner.process_recordings` (the code path of `wetimpact process`).
Through the real simulator (:func:`simulate.camera.render_batch`): 2 drops each of dry,
thin (200 um), thick (500 um), sticking (1 mm, 100 mPa s) and the sticking border
(200 um, 30 mPa s: a mix of stuck and bouncing drops) by default; slow: 20 drops each,
and a 50-drop condition of the paper's case.

Tolerances are the issue's: median |e_n - e_true| <= 0.005, 95th percentile <= 0.015
(over 8 drops the maximum is used, which is stricter), |v - v_true| / v_true <= 0.5 %,
stuck classification exact, and the batch mean within its 95 % CI of the true mean.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rest_synthetic import HermiteMotion

from restitution.batch.runner import ProcessSettings, process_recordings

R_M = 0.875e-3
#: (name, layer m, v m/s, e_n, rupture height m, stuck)
DROPS = [
    ("dry_a", 0.0, 2.36, 0.735, 0.0, False),
    ("dry_b", 0.0, 1.00, 0.720, 0.0, False),
    ("thin_a", 100e-6, 2.36, 0.62, 1.4e-3, False),
    ("thin_b", 200e-6, 2.40, 0.48, 1.8e-3, False),
    ("thick_a", 500e-6, 2.36, 0.22, 2.5e-3, False),
    ("thick_b", 700e-6, 2.30, 0.12, 2.2e-3, False),
    ("stuck_a", 800e-6, 2.36, 0.0, 0.0, True),
    ("stuck_b", 1000e-6, 1.00, 0.0, 0.0, True),
]


def _render(folder: Path) -> dict[str, dict]:
    from simulate.camera import write_drop
    from simulate.camera.compose import DropSpec, render_motion
    from simulate.camera.settings import CameraSettings

    camera = CameraSettings()
    truth = {}
    for k, (name, layer, v, e_n, height, stuck) in enumerate(DROPS):
        motion = HermiteMotion(v_m_s=v, v_r_m_s=e_n * v, layer_m=layer, rupture_height_m=height,
                               radius_m=R_M, stuck=stuck)
        spec = DropSpec(radius_m=R_M, layer_thickness_m=layer, v_impact_m_s=v,
                        col_offset_m=(k - 4) * 2e-5, horizontal_velocity_m_s=0.01 * (-1) ** k)
        drop = render_motion(motion, spec, camera, seed=k)
        sidecar = {"fps": camera.fps, "mm_per_px": camera.mm_per_px, "granule_diameter_mm": 1.75,
                   "layer_thickness_mm": layer * 1e3, "condition": name.split("_")[0]}
        write_drop(dataclasses.replace(drop, sidecar=sidecar), folder / name, fmt="avi")
        truth[name] = {"e_n": e_n, "v": v, "stuck": stuck, "t_rupture_s": drop.summary["t_rupture_s"],
                       "rupture_height_m": height}
    return truth


def test_process_recovers_the_truth_across_conditions(tmp_path: Path) -> None:
    (tmp_path / "recs").mkdir()
    truth = _render(tmp_path / "recs")
    result = process_recordings([tmp_path / "recs"], tmp_path / "out", ProcessSettings(figures=False))
    drops = result.drops.set_index("video")
    assert result.failures == []
    err, pulls = [], []
    for name, t in truth.items():
        row = drops.loc[name]
        assert bool(row["stuck"]) == t["stuck"], name
        assert abs(row["v_impact_m_s"] / t["v"] - 1) <= 0.005, name
        err.append(abs(row["e_n"] - t["e_n"]))
        if not t["stuck"]:
            pulls.append((row["e_n"] - t["e_n"]) / row["e_n_err"])
        if not t["stuck"] and t["rupture_height_m"] > 0:
            # the tracker's rupture frame is within one frame: height within v_R / fps
            assert row["rupture_height_mm"] == pytest.approx(t["rupture_height_m"] * 1e3, abs=t["e_n"] * t["v"] / 4000 * 1e3 + 0.01)
    assert np.median(err) <= 0.005
    assert np.max(err) <= 0.015
    # honest sigma: no drop off by more than 3 reported sigmas
    assert np.max(np.abs(pulls)) <= 3.0


#: simulator conditions (layer m, viscosity Pa s) of the paper's range
SIMULATED = {
    "dry": (0.0, 4.5e-3),
    "thin": (200e-6, 4.5e-3),
    "thick": (500e-6, 4.5e-3),
    "sticking": (1e-3, 0.1),
    "border": (200e-6, 0.03),  # near the sticking viscosity: some drops stick, some bounce
}


def _simulated_batch(tmp_path: Path, condition: str, n_drops: int, jobs: int = 1) -> tuple[pd.DataFrame, pd.DataFrame]:
    from simulate.camera import render_batch
    from simulate.params import ImpactParams

    layer, viscosity = SIMULATED[condition]
    params = ImpactParams.paper_default().replace(layer_thickness_m=layer, viscosity_pa_s=viscosity)
    paths = render_batch(params, n_drops, tmp_path / "recs", fmt="avi", seed=11)
    result = process_recordings(paths, tmp_path / "out", ProcessSettings(figures=False), jobs=jobs)
    assert result.failures == []
    truth = pd.DataFrame([json.loads(p.with_name(p.name.split(".")[0] + ".truth.json").read_text())
                          for p in paths])
    return result.drops, truth


def _check_against_truth(drops: pd.DataFrame, truth: pd.DataFrame) -> None:
    assert drops["stuck"].astype(bool).tolist() == truth["stuck"].astype(bool).tolist()
    err = np.abs(drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float))
    assert np.median(err) <= 0.005
    assert np.percentile(err, 95) <= 0.015
    v_rel = np.abs(drops["v_impact_m_s"].to_numpy(float) / truth["v_impact_m_s"].to_numpy(float) - 1)
    assert np.max(v_rel) <= 0.005
    bouncing = ~truth["stuck"].astype(bool).to_numpy()
    if bouncing.sum() >= 2:
        pulls = (drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float))[bouncing] / drops["e_n_err"].to_numpy(float)[bouncing]
        # reported sigma not smaller than the real spread (small samples: no drop beyond 3 sigma)
        assert np.max(np.abs(pulls)) <= 3.0


@pytest.mark.parametrize("condition", list(SIMULATED))
def test_simulated_drops_fast_subset(tmp_path: Path, condition: str) -> None:
    # two local worker processes here: the --jobs path with the real tracker
    drops, truth = _simulated_batch(tmp_path, condition, n_drops=2, jobs=2 if condition == "thin" else 1)
    _check_against_truth(drops, truth)


@pytest.mark.slow
@pytest.mark.parametrize("condition", list(SIMULATED))
def test_simulated_conditions_twenty_drops(tmp_path: Path, condition: str) -> None:
    drops, truth = _simulated_batch(tmp_path, condition, n_drops=20, jobs=2)
    _check_against_truth(drops, truth)


@pytest.mark.slow
def test_fifty_drop_condition_through_the_simulator(tmp_path: Path) -> None:
    drops, truth = _simulated_batch(tmp_path, "thin", n_drops=50, jobs=2)
    _check_against_truth(drops, truth)
    pulls = (drops["e_n"].to_numpy(float) - truth["e_n"].to_numpy(float)) / drops["e_n_err"].to_numpy(float)
    # reported sigma not smaller than the real error, bias included: RMS of the pulls (50 drops)
    assert np.sqrt(np.mean(pulls**2)) <= 1.2

    from restitution.condition.stats import per_condition

    stats = per_condition(drops, ["layer_thickness_mm", "viscosity_mPas"])
    assert len(stats) == 1
    assert stats.loc[0, "e_n_ci_low"] <= truth["e_n"].mean() <= stats.loc[0, "e_n_ci_high"]
