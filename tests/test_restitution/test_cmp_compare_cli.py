"""`wetimpact compare` on results folders whose 'measurements' come from the simulator itself.

With measured = simulated at known parameters, the comparison must report agreement, the
fit must find the parameters back, and the fitted parameter file must reproduce them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from cmp_helpers import make_simulated_results
from restitution.cli import main
from restitution.condition.compare import COMPARE_COLUMNS, params_for_condition
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams

LAYERS_MM = (0.0, 0.1, 0.25, 0.5)
FAST = ["--no-progress", "--curve-points", "4", "--drop-figures", "1"]


@pytest.fixture(scope="module")
def paper_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Measured = simulated with the paper's default parameters."""
    return make_simulated_results(tmp_path_factory.mktemp("paper"), ImpactParams.paper_default(),
                                  LAYERS_MM)


def _invoke(*args: str):
    return CliRunner().invoke(main, ["compare", *args])


def test_compare_of_the_models_own_output_agrees_everywhere(paper_results: Path) -> None:
    outcome = _invoke(str(paper_results), *FAST)
    assert outcome.exit_code == 0, outcome.output
    table = pd.read_csv(paper_results / "compare.csv")
    assert list(table.columns) == ["layer_thickness_mm", "viscosity_mPas", *COMPARE_COLUMNS]
    assert len(table) == len(LAYERS_MM)
    # same parameters, same speed, measured rupture height fed back: identical e_n
    assert np.allclose(table["e_n_sim"], table["e_n_mean"], atol=1e-9)
    assert table["inside_ci"].all()
    assert not table["stuck_sim"].any() and (table["stuck_fraction"] == 0).all()
    wet = table[table["layer_thickness_mm"] > 0]
    assert np.allclose(wet["rupture_height_mm_sim"], wet["rupture_height_mm"], rtol=1e-9)
    settings = json.loads((paper_results / "compare.json").read_text())["settings"]
    assert settings["base_params"]["liquid_viscosity_pa_s"] == pytest.approx(4.5e-3)
    for name in ("compare_fig11_e_n_vs_layer.png", "compare_fig12_energy_vs_layer_0.png",
                 "compare_fig13_bridge_forces.png", "compare_drops/h0100_00_sim.png"):
        assert (paper_results / "figures" / name).stat().st_size > 10_000, name
    curves = pd.read_csv(paper_results / "compare_curves.csv")
    assert len(curves) == 4 and curves["e_n_sim"].is_monotonic_decreasing  # paper Fig 11 trend


def test_simulated_column_is_the_simulator_run_at_the_measured_condition(
        paper_results: Path) -> None:
    """A different model (no rupture feedback, stiffer damping) shows up as residuals."""
    params_file = paper_results / "other.json"
    other = ImpactParams.paper_default().replace(damping_alpha=0.3)
    params_file.write_text(json.dumps({"format": "wetimpact-params-1", "params": other.flat()}))
    outcome = _invoke(str(paper_results), "--params", str(params_file), "--rupture", "model",
                      "--no-figures", "--no-progress")
    assert outcome.exit_code == 0, outcome.output
    table = pd.read_csv(paper_results / "compare.csv")
    for _, row in table.iterrows():
        expected = simulate_impact(params_for_condition(
            row, other, v_impact_m_s=row["v_impact_m_s"], use_measured_rupture=False)).e_n
        assert row["e_n_sim"] == pytest.approx(expected, abs=1e-12)
    assert (table["e_n_residual"] > 0).all()  # more damping: every simulated e_n is lower
    assert not table["inside_ci"].any()


def test_fit_recovers_the_cutoff_gap_and_the_file_reproduces_it(tmp_path: Path) -> None:
    truth = ImpactParams.paper_default().replace(lubrication_cutoff_m=6e-6)
    run_dir = make_simulated_results(tmp_path / "res", truth, LAYERS_MM)
    outcome = _invoke(str(run_dir), "--fit", "cutoff_gap", "--no-figures", "--no-progress")
    assert outcome.exit_code == 0, outcome.output
    content = json.loads((run_dir / "fitted_params.json").read_text())
    fitted = content["fit"]["fitted"]["cutoff_gap"]
    # noise-free 'measurements': the optimum is the truth to the solver's tolerance
    assert fitted["value"] == pytest.approx(6.0, rel=1e-2)
    assert content["fit"]["chi2_after"] < 1e-3 * content["fit"]["chi2_before"]
    assert "chi2" in outcome.output and "rms e_n residual" in outcome.output
    reuse = _invoke(str(run_dir), "--params", str(run_dir / "fitted_params.json"),
                    "--no-figures", "--no-progress")
    assert reuse.exit_code == 0, reuse.output
    table = pd.read_csv(run_dir / "compare.csv")
    # e_n moves by ~0.016 per e-fold of the cut-off (St ~ 106): 1 % in h_r is < 2e-4 in e_n
    assert np.allclose(table["e_n_sim"], table["e_n_mean"], atol=5e-4)


def test_errors_are_messages_not_tracebacks(tmp_path: Path) -> None:
    outcome = _invoke(str(tmp_path), "--no-progress")
    assert outcome.exit_code == 1 and "drops.csv: not found" in outcome.output
    assert not isinstance(outcome.exception, (KeyError, AttributeError, TypeError))
    outcome = _invoke(str(tmp_path), "--fit", "roughness")
    assert outcome.exit_code == 2 and "choose from cutoff_gap" in outcome.output
    bad = tmp_path / "params.json"
    bad.write_text("[]")
    outcome = _invoke(str(tmp_path), "--params", str(bad))
    # refused as a bad option value before any table is read (drops.csv is missing here)
    assert outcome.exit_code == 2 and "not a wetimpact parameter file" in outcome.output
    assert "drops.csv" not in outcome.output
