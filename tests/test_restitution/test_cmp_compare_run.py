"""restitution.condition.compare_run: the whole comparison from Python, without click.

The 'measurements' are the simulator's own output (cmp_helpers.make_simulated_results), so the
simulated column must agree with them; what is checked here is which files one run writes,
removes and leaves alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cmp_helpers import make_simulated_results
from restitution.condition.compare_run import CompareOptions, run_compare
from simulate.param_file import params_document
from simulate.params import ImpactParams

LAYERS_MM = (0.0, 0.2)


@pytest.fixture()
def results(tmp_path: Path) -> Path:
    return make_simulated_results(tmp_path / "run", ImpactParams.paper_default(), LAYERS_MM)


def test_one_call_writes_the_tables_and_figures_and_removes_stale_ones(results: Path) -> None:
    stale = [results / "figures" / "compare_fig12_energy_vs_layer_7.png",
             results / "figures" / "compare_drops" / "gone_sim.png"]
    kept = results / "figures" / "stats" / "en_vs_layer.png"  # not compare's: left alone
    for path in (*stale, kept):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"old")
    run = run_compare(results, CompareOptions(curve_points=3, drop_figures=1), progress=False)
    assert run.csv_path == results / "compare.csv"
    assert np.allclose(run.table["e_n_sim"], run.table["e_n_mean"], atol=1e-9)
    pd.testing.assert_frame_equal(pd.read_csv(run.csv_path), run.table, check_dtype=False)
    curves = pd.read_csv(results / "compare_curves.csv")
    assert len(curves) == 3  # one liquid, three thicknesses
    assert not any(path.exists() for path in stale) and kept.read_bytes() == b"old"
    names = sorted(p.relative_to(results / "figures").as_posix() for p in run.figures)
    assert names == ["compare_drops/h0000_00_sim.png", "compare_drops/h0200_00_sim.png",
                     "compare_fig11_e_n_vs_layer.png", "compare_fig12_energy_vs_layer_0.png",
                     "compare_fig13_bridge_forces.png"]
    assert all(p.stat().st_size > 10_000 for p in run.figures)
    assert run.fit is None and run.ranking is None


def test_without_figures_only_the_tables(results: Path) -> None:
    run = run_compare(results, CompareOptions(figures=False), progress=False)
    assert run.figures == [] and not (results / "compare_curves.csv").exists()
    assert not (results / "figures" / "compare_drops").exists()
    assert (results / "compare.json").is_file()


def test_a_parameter_file_sets_the_base_and_is_recorded(results: Path, tmp_path: Path) -> None:
    params = ImpactParams.paper_default().replace(damping_alpha=0.4)  # not in the metadata
    path = tmp_path / "p.json"
    path.write_text(json.dumps(params_document(params)))
    run = run_compare(results, CompareOptions(params_file=path, figures=False), progress=False)
    assert run.settings.base_params == params
    assert (run.table["e_n_sim"] < run.table["e_n_mean"] - 0.01).all()  # more damping: less rebound
    assert json.loads((results / "compare.json").read_text())["params_file"] == str(path)


@pytest.mark.parametrize("options, words", [
    ({"fit_names": ("roughness",)}, "cannot fit roughness"),
    ({"models": ("paper", "paper")}, "models repeated"),
    ({"models": ("nonsense",)}, "unknown model nonsense"),
    ({"curve_points": 1}, "curve_points must be >= 2"),
])
def test_bad_options_are_refused_when_made(options: dict, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        CompareOptions(**options)
