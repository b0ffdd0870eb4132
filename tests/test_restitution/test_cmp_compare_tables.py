"""compare: the measured side of the comparison, built from hand-made drops/stats tables."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from restitution.condition.compare import (
    CompareError,
    condition_columns,
    measured_conditions,
    params_for_condition,
    read_run_tables,
)
from simulate.params import ImpactParams


def _drops() -> pd.DataFrame:
    return pd.DataFrame({
        "video": ["a1", "a2", "a3", "b1", "b2", "bad"],
        "status": ["ok", "ok", "ok", "ok", "ok", "error"],
        "e_n": [0.6, 0.62, 0.0, 0.5, 0.52, np.nan],
        "v_impact_m_s": [2.3, 2.4, 2.5, 2.0, 2.2, np.nan],
        "stuck": ["False", "False", "True", "False", "False", "False"],
        "rupture_height_mm": [1.5, 1.7, np.nan, 2.0, 2.2, np.nan],
        "layer_thickness_mm": [0.2, 0.2, 0.2, 0.5, 0.5, 0.5],
        "viscosity_mPas": [4.5] * 6,
    })


def _stats() -> pd.DataFrame:
    return pd.DataFrame({"layer_thickness_mm": [0.2, 0.5], "viscosity_mPas": [4.5, 4.5],
                         "e_n_mean": [0.407, 0.51], "e_n_ci_low": [0.0, 0.5],
                         "e_n_ci_high": [0.62, 0.52]})


def test_measured_side_averages_good_drops_and_rebound_heights_only() -> None:
    table, columns = measured_conditions(_drops(), _stats())
    assert columns == ["layer_thickness_mm", "viscosity_mPas"]
    thin = table[table["layer_thickness_mm"] == 0.2].iloc[0]
    thick = table[table["layer_thickness_mm"] == 0.5].iloc[0]
    assert thin["n_ok"] == 3 and thick["n_ok"] == 2  # the error row is left out
    assert thin["v_impact_m_s"] == pytest.approx(2.4)
    # the stuck drop has no rupture height: mean over the two that rebounded
    assert thin["rupture_height_mm"] == pytest.approx(1.6)
    assert thin["rupture_height_mm_sem"] == pytest.approx(0.1)
    assert thin["stuck_fraction"] == pytest.approx(1 / 3)
    assert thick["stuck_fraction"] == 0.0
    assert thick["e_n_ci_high"] == 0.52  # stats.csv columns carried over


def test_condition_parameters_are_converted_to_si() -> None:
    base = ImpactParams.paper_default()
    params = params_for_condition(
        {"layer_thickness_mm": 0.5, "viscosity_mPas": 12.0, "surface_tension_mN_m": 60.0,
         "liquid_density_kg_m3": 1100.0, "granule_diameter_mm": float("nan")},
        base, v_impact_m_s=1.0, rupture_height_mm=1.8)
    assert params.layer.thickness_m == pytest.approx(5e-4)
    assert params.liquid.viscosity_pa_s == pytest.approx(12e-3)
    assert params.liquid.surface_tension_n_m == pytest.approx(60e-3)
    assert params.liquid.density_kg_m3 == 1100.0
    assert params.granule.diameter_m == base.granule.diameter_m  # NaN keeps the base value
    assert params.impact_velocity_m_s == 1.0
    assert params.rupture.height_m == pytest.approx(1.8e-3)  # "given" rule takes it


def test_measured_rupture_height_is_ignored_by_a_predicting_rule() -> None:
    base = ImpactParams.paper_default().replace(rupture_rule="film_withdrawal")
    params = params_for_condition({"layer_thickness_mm": 0.3}, base, v_impact_m_s=2.0,
                                  rupture_height_mm=1.8)
    assert params.rupture.height_m == base.rupture.height_m
    kept = params_for_condition({"layer_thickness_mm": 0.3}, ImpactParams.paper_default(),
                                v_impact_m_s=2.0, rupture_height_mm=1.8,
                                use_measured_rupture=False)
    assert kept.rupture.height_m == ImpactParams.paper_default().rupture.height_m


def test_bad_inputs_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(CompareError, match="drops.csv: not found"):
        read_run_tables(tmp_path)
    _drops().drop(columns="v_impact_m_s").to_csv(tmp_path / "drops.csv", index=False)
    _stats().to_csv(tmp_path / "stats.csv", index=False)
    with pytest.raises(CompareError, match="missing column.*v_impact_m_s"):
        read_run_tables(tmp_path)
    with pytest.raises(CompareError, match="layer_thickness_mm"):
        condition_columns(_drops(), _stats().drop(columns="layer_thickness_mm"))
    with pytest.raises(CompareError, match="positive"):
        params_for_condition({"layer_thickness_mm": 0.2}, ImpactParams.paper_default(),
                             v_impact_m_s=math.nan)
    no_match = _stats().assign(viscosity_mPas=[10.0, 10.0])
    with pytest.raises(CompareError, match="no condition"):
        measured_conditions(_drops(), no_match)


def test_ci_summary_does_not_count_conditions_without_a_ci_as_misses() -> None:
    import math

    import pandas as pd

    from restitution.condition.compare import ci_summary

    table = pd.DataFrame({
        "e_n_ci_low": [0.60, 0.50, math.nan, 0.0],   # the third has one good drop: no CI
        "e_n_ci_high": [0.65, 0.52, math.nan, 0.0],  # the fourth: every drop stuck, CI [0, 0]
        "e_n_sim": [0.62, 0.55, 0.70, 0.0],
        "inside_ci": [True, False, False, True],
    })
    # was "2 of 4 conditions": the condition without a CI looked like a miss of the model
    assert ci_summary(table) == "2 of 3 conditions; 1 with fewer than two good drops have no CI"
    assert ci_summary(table.iloc[:2]) == "1 of 2 conditions"


def test_stats_groups_that_mix_liquids_are_refused():
    # `wetimpact stats --by layer_thickness_mm` over two liquids: one stats row holds drops of
    # 4.5 and 20 mPa s; simulating it at one viscosity would compare unlike with unlike.
    drops = _drops()
    drops.loc[drops["video"].isin(["a2", "a3"]), "viscosity_mPas"] = 20.0
    stats = _stats().drop(columns="viscosity_mPas")
    with pytest.raises(CompareError, match=r"different viscosity_mPas \(20.0, 4.5\).*--by"):
        measured_conditions(drops, stats)


def test_a_condition_without_a_film_thickness_is_not_simulated():
    from restitution.condition.compare import CompareSettings, compare_conditions

    drops = _drops()
    drops.loc[drops["layer_thickness_mm"] == 0.5, "layer_thickness_mm"] = np.nan
    stats = _stats()
    stats.loc[1, "layer_thickness_mm"] = np.nan
    simulated = []

    def simulator(params):
        simulated.append(params.flat()["layer_thickness_m"])
        from simulate.integrate import simulate_impact
        return simulate_impact(params)

    table = compare_conditions(drops, stats, CompareSettings(ImpactParams.paper_default()), simulator=simulator)
    unknown = table[table["layer_thickness_mm"].isna()].iloc[0]
    assert unknown["sim_status"] == -1 and "layer_thickness_mm unknown" in unknown["sim_message"]
    assert math.isnan(unknown["e_n_sim"]) and not unknown["inside_ci"]
    assert simulated == [pytest.approx(0.2e-3)]  # only the known condition ran
