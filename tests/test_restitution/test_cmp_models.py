"""`compare --models`: the models of simulate.models fitted to measured conditions and ranked.

On tables whose 'measurements' come from one of the models, that model must be found back
(its parameters, a zero residual) and ranked first.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from cmp_helpers import make_simulated_results
from restitution import tables
from restitution.cli import main
from restitution.condition.model_fit import MODEL_RANK_COLUMNS, model_conditions, rank_models
from simulate.models import get_model
from simulate.params import ImpactParams

BASE = ImpactParams.paper_default()
COLUMNS = ["layer_thickness_mm", "viscosity_mPas"]


def synthetic_measured(model, half_width: float = 0.02) -> pd.DataFrame:
    rows = [{"layer_thickness_mm": h, "viscosity_mPas": eta, "v_impact_m_s": 2.36,
             "n_ok": 5} for eta in (4.5, 20.0) for h in (0.0, 0.1, 0.2, 0.5)]
    table = pd.DataFrame(rows)
    e = model.predict(model_conditions(table, BASE, COLUMNS))
    return table.assign(e_n_mean=e, e_n_ci_low=e - half_width, e_n_ci_high=e + half_width)


def test_the_generating_model_is_found_back_and_ranked_first():
    truth = get_model("stokes", e_dry=0.70, cutoff_m=5e-6)
    measured = synthetic_measured(truth)
    start = [get_model("stokes"), get_model("master")]
    ranking, predictions, fitted = rank_models(measured, start, BASE, condition_columns=COLUMNS)
    assert list(ranking.columns) == list(MODEL_RANK_COLUMNS)
    assert list(ranking["model"]) == ["stokes", "master"]
    best = ranking.iloc[0]
    assert best["chi2"] < 1e-8 and best["loco_rms_e_n"] < 1e-5
    assert fitted["stokes"].values["e_dry"] == pytest.approx(0.70, rel=1e-5)
    assert fitted["stokes"].values["cutoff_m"] == pytest.approx(5e-6, rel=1e-4)
    master = ranking.iloc[1]
    # the master curve has no film thickness: it cannot follow the layer trend
    assert master["chi2"] > 10 and master["loco_rms_e_n"] > master["rms_e_n"]
    sigma = 0.04 / (2 * 1.959964)
    assert ranking["aic"].tolist() == pytest.approx((ranking["chi2"] + 2 * 2).tolist())
    assert master["weighted_rms"] == pytest.approx(np.sqrt(master["chi2"] / 8))
    assert master["rms_e_n"] == pytest.approx(master["weighted_rms"] * sigma, rel=1e-9)
    assert len(predictions) == 16
    # laid out as restitution.tables declares them: the conditions first
    assert list(MODEL_RANK_COLUMNS) == list(tables.COMPARE_MODELS.names())
    assert list(predictions.columns) == [*COLUMNS, *tables.COMPARE_MODEL_PREDICTIONS.names()]


def test_noisy_measurements_give_leave_one_out_errors_near_the_noise():
    truth = get_model("master", e_dry=0.74, beta=20.0)
    measured = synthetic_measured(truth, half_width=0.01)
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.01 / 1.959964, len(measured))
    measured = measured.assign(e_n_mean=measured["e_n_mean"] + noise)
    ranking, _, fitted = rank_models(measured, [get_model("master")], BASE,
                                     condition_columns=COLUMNS)
    row = ranking.iloc[0]
    assert fitted["master"].values["beta"] == pytest.approx(20.0, rel=0.2)
    # chi2 of 8 residuals with 2 fitted: expectation 6; a wide bound that still fails a bad fit
    assert 0.5 < row["chi2"] < 25
    assert row["loco_weighted_rms"] > row["weighted_rms"]


def test_cli_models_on_the_papers_own_output(tmp_path: Path) -> None:
    run_dir = make_simulated_results(tmp_path / "r", BASE, (0.0, 0.1, 0.25))
    outcome = CliRunner().invoke(main, ["compare", str(run_dir), "--no-progress",
                                        "--curve-points", "3", "--drop-figures", "0",
                                        "--models", "paper,stokes,master,dem"])
    assert outcome.exit_code == 0, outcome.output
    ranking = tables.COMPARE_MODELS.read_csv(run_dir / "compare_models.csv")
    assert list(ranking.columns) == list(tables.COMPARE_MODELS.names())
    assert {c: str(ranking[c].dtype) for c in ("rank", "success")} == {"rank": "Int64", "success": "boolean"}
    predictions = tables.COMPARE_MODEL_PREDICTIONS.read_csv(run_dir / "compare_models_predictions.csv")
    assert tables.group_columns(predictions.columns, tables.COMPARE_MODEL_PREDICTIONS) == [
        "layer_thickness_mm", "viscosity_mPas"]
    assert set(ranking["model"]) == {"paper", "stokes", "master", "dem"}
    paper = ranking.set_index("model").loc["paper"]
    assert paper["chi2"] < 1e-3 and paper["rank"] == 1
    assert (run_dir / "figures" / "compare_models_fig11_e_n_vs_layer.png").stat().st_size > 1000
    assert "compare_models.csv" in outcome.output
    bad = CliRunner().invoke(main, ["compare", str(run_dir), "--models", "paper,nope"])
    assert bad.exit_code == 2 and "nope" in bad.output
