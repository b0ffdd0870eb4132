"""model_fit: least squares recovers known open parameters, with honest uncertainties.

The simulator is replaced by the closed-form rigid-limit lubrication model of
cmp_helpers.lubrication_model (simulator_anchors.md T5), whose e_n depends on the cut-off gap
h_r as e_dry - (1 + e_dry) ln(h_s/h_r)/St: the truth and the expected uncertainty are then
known exactly, and a fit costs milliseconds.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cmp_helpers import E_DRY, lubrication_model
from restitution.condition.model_fit import (
    FITTABLE,
    Z_95,
    fit_model,
    validate_fit_names,
    write_fitted_params,
)
from simulate.param_file import load_params_file
from simulate.params import ImpactParams

LAYERS_MM = (0.1, 0.2, 0.4, 0.8)
TRUE_CUTOFF_M = 5e-6
CI_HALF_WIDTH = 0.01  # measured 95 % CI half width of each condition's mean e_n
COLUMNS = ["layer_thickness_mm", "viscosity_mPas"]


def _stokes(base: ImpactParams) -> float:
    g = base.granule
    return g.mass_kg * base.impact_velocity_m_s / (6 * math.pi * base.liquid.viscosity_pa_s
                                                   * g.radius_m**2)


def _measured(truth: ImpactParams, rng: np.random.Generator | None = None) -> pd.DataFrame:
    """Per-condition 'measurements' from the closed form at the true parameters."""
    rows = []
    sigma = CI_HALF_WIDTH / Z_95
    for layer_mm in LAYERS_MM:
        result = lubrication_model(truth.replace(layer_thickness_m=layer_mm * 1e-3))
        mean = result.e_n + (rng.normal(0, sigma) if rng is not None else 0.0)
        rows.append({"layer_thickness_mm": layer_mm, "viscosity_mPas": 4.5,
                     "v_impact_m_s": truth.impact_velocity_m_s, "e_n_mean": mean,
                     "e_n_ci_low": mean - CI_HALF_WIDTH, "e_n_ci_high": mean + CI_HALF_WIDTH,
                     "rupture_height_mm": result.rupture_height_m * 1e3,
                     "rupture_height_mm_sem": 0.05})
    return pd.DataFrame(rows)


def test_cutoff_gap_is_recovered_with_the_analytic_uncertainty() -> None:
    base = ImpactParams.paper_default()
    truth = base.replace(lubrication_cutoff_m=TRUE_CUTOFF_M)
    fit = fit_model(_measured(truth), base, ["cutoff_gap"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    assert fit.success
    # noise-free data: the optimum is the truth up to the solver's tolerance
    assert fit.values["cutoff_gap"] == pytest.approx(TRUE_CUTOFF_M, rel=1e-3)
    # e_n is linear in ln h_r with slope k = (1 + e_dry)/St, so the least-squares
    # uncertainty of ln h_r over N conditions of standard error s is s / (k sqrt(N))
    k = (1 + E_DRY) / _stokes(base)
    expected = TRUE_CUTOFF_M * (CI_HALF_WIDTH / Z_95) / (k * math.sqrt(len(LAYERS_MM)))
    assert fit.stderr["cutoff_gap"] == pytest.approx(expected, rel=0.02)  # finite differences
    assert fit.chi2_after < 1e-6 < fit.chi2_before
    assert fit.rms_e_n_after < 1e-4 < fit.rms_e_n_before


def test_reported_uncertainty_matches_the_scatter_of_repeated_fits() -> None:
    """Honest uncertainty: over 40 noisy 'experiments' the z-scores have unit spread."""
    base = ImpactParams.paper_default()
    truth = base.replace(lubrication_cutoff_m=TRUE_CUTOFF_M)
    rng = np.random.default_rng(7)
    z = []
    for _ in range(40):
        fit = fit_model(_measured(truth, rng), base, ["cutoff_gap"], condition_columns=COLUMNS,
                        simulator=lubrication_model)
        value, sigma = fit.values["cutoff_gap"], fit.stderr["cutoff_gap"]
        z.append(math.log(value / TRUE_CUTOFF_M) / (sigma / value))  # in ln h_r, where linear
    rms_z = float(np.sqrt(np.mean(np.square(z))))
    # 40 draws: the rms of unit normals lies in [0.75, 1.25] with > 99 % probability; the
    # chi2 inflation can only widen sigma, so a value far below 1 would also be a failure
    assert 0.75 <= rms_z <= 1.25, rms_z


def test_rupture_constant_is_fitted_to_measured_rupture_heights() -> None:
    base = ImpactParams.paper_default().replace(rupture_rule="film_withdrawal")
    truth = base.replace(withdrawal_constant=2.2)
    fit = fit_model(_measured(truth), base, ["rupture_constant"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    assert fit.n_residuals == 2 * len(LAYERS_MM)  # e_n and rupture height per condition
    assert fit.values["rupture_constant"] == pytest.approx(2.2, rel=1e-3)
    assert 0 < fit.stderr["rupture_constant"] < 0.1


def test_parameter_file_round_trips_into_the_simulator_parameters(tmp_path: Path) -> None:
    base = ImpactParams.paper_default()
    truth = base.replace(lubrication_cutoff_m=TRUE_CUTOFF_M)
    fit = fit_model(_measured(truth), base, ["cutoff_gap"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    path = write_fitted_params(tmp_path / "fitted.json", fit)
    assert load_params_file(path) == fit.params
    content = json.loads(path.read_text())
    assert content["fit"]["fitted"]["cutoff_gap"]["unit"] == "um"
    assert content["fit"]["fitted"]["cutoff_gap"]["value"] == pytest.approx(5.0, rel=1e-3)


def test_bad_fit_requests_and_parameter_files_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="choose from cutoff_gap"):
        validate_fit_names(["roughness"])
    with pytest.raises(ValueError, match="repeated"):
        validate_fit_names(["cutoff_gap", "cutoff_gap"])
    outside = ImpactParams.paper_default().replace(lubrication_cutoff_m=1e-3)
    with pytest.raises(ValueError, match="outside the fit bounds"):
        fit_model(_measured(outside), outside, ["cutoff_gap"], condition_columns=COLUMNS,
                  simulator=lubrication_model)
    with pytest.raises(ValueError, match="film_withdrawal"):
        fit_model(_measured(ImpactParams.paper_default()), ImpactParams.paper_default(),
                  ["rupture_constant"], condition_columns=COLUMNS, simulator=lubrication_model)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="bad.json: not a readable JSON"):
        load_params_file(bad)
    bad.write_text(json.dumps({"format": "wetimpact-params-1", "params": {"viscosity_pa_s": -1}}))
    with pytest.raises(ValueError, match="bad.json: .*viscosity"):
        load_params_file(bad)
    assert set(FITTABLE) == {"cutoff_gap", "contact_angle_advancing", "contact_angle_receding",
                             "rupture_constant"}


def test_a_parameter_the_data_cannot_see_is_reported_unidentifiable() -> None:
    """The closed form ignores contact angles: no finite uncertainty may be claimed."""
    base = ImpactParams.paper_default()
    fit = fit_model(_measured(base), base, ["contact_angle_advancing"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    assert math.isnan(fit.stderr["contact_angle_advancing"])
    assert "not all parameters are identifiable" in fit.message


def test_a_fit_stopped_by_a_bound_says_so() -> None:
    base = ImpactParams.paper_default()
    beyond = base.replace(lubrication_cutoff_m=150e-6)  # outside the 0.01-100 um range
    fit = fit_model(_measured(beyond), base, ["cutoff_gap"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    assert fit.values["cutoff_gap"] == pytest.approx(FITTABLE["cutoff_gap"].upper, rel=1e-5)
    assert "at a bound of its range" in fit.message


def test_a_condition_without_a_confidence_interval_still_fits() -> None:
    """A one-drop condition has no CI (NaN): it gets the floor sigma, not a NaN residual."""
    base = ImpactParams.paper_default()
    measured = _measured(base.replace(lubrication_cutoff_m=TRUE_CUTOFF_M))
    measured.loc[0, ["e_n_ci_low", "e_n_ci_high"]] = np.nan
    fit = fit_model(measured, base, ["cutoff_gap"], condition_columns=COLUMNS,
                    simulator=lubrication_model)
    assert fit.success and fit.values["cutoff_gap"] == pytest.approx(TRUE_CUTOFF_M, rel=1e-3)


def test_a_condition_without_a_film_thickness_is_left_out_of_the_fit() -> None:
    # it cannot be simulated: with it the fit would run it at the base parameters' thickness
    base = ImpactParams.paper_default()
    truth = base.replace(lubrication_cutoff_m=TRUE_CUTOFF_M)
    measured = _measured(truth)
    unknown = measured.iloc[[0]].assign(layer_thickness_mm=np.nan, e_n_mean=0.99)
    fit = fit_model(pd.concat([measured, unknown], ignore_index=True), base, ["cutoff_gap"],
                    condition_columns=COLUMNS, simulator=lubrication_model)
    assert fit.values["cutoff_gap"] == pytest.approx(TRUE_CUTOFF_M, rel=1e-3)
