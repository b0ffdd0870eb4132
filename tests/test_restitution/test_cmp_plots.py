"""compare_plots: the numbers behind the figures (sign conventions, sticking point)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from restitution.condition.compare_plots import bridge_forces, plot_bridge_forces
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams


def test_bridge_forces_dynamic_minus_static_is_the_carried_liquid_weight(tmp_path: Path) -> None:
    """Fig 13 above the film: without the viscous bridge force (Pitois) the simulator's bridge
    interval has only the static bridge force (Eq 2-3) and the weight of the carried liquid, so
    m dv/dt - m g minus the static bridge force must be that weight: constant, downward and below
    the weight of a granule-sized drop. With it (the default) the difference grows by the
    viscous pull, largest where the granule is fastest."""
    params = ImpactParams.paper_default().replace(layer_thickness_m=400e-6, disabled_forces=("bridge_viscous",))
    result = simulate_impact(params)
    forces = bridge_forces(result)
    above = forces[(forces["height_mm"] > 0.05) & (forces["t_s"] < result.t_rupture_s * 0.999)]
    assert len(above) > 100
    assert (above["static_n"] > 0).all()  # the bridge pulls the granule towards the film
    carried = above["dynamic_n"] - above["static_n"]
    granule_volume = math.pi * params.granule.diameter_m**3 / 6
    upper = params.liquid.density_kg_m3 * params.gravity_m_s2 * granule_volume
    assert 0 < carried.mean() < upper, carried.describe()
    # one constant weight all the way up; 1 % allows for np.gradient of the dense v(t) on
    # 400 samples (second order; measured spread ~0.05 %)
    assert carried.std() < 0.01 * carried.mean(), carried.describe()
    inside = forces[forces["height_mm"] < 0]
    assert inside["static_n"].isna().all() and len(inside) > 0
    assert plot_bridge_forces(result, tmp_path / "f13.png").stat().st_size > 10_000
    viscous = simulate_impact(params.replace(disabled_forces=()))
    dragged = bridge_forces(viscous)
    dragged = dragged[(dragged["height_mm"] > 0.05) & (dragged["t_s"] < viscous.t_rupture_s * 0.999)]
    assert (dragged["dynamic_n"] - dragged["static_n"]).max() > 1.5 * carried.mean()


def test_no_bridge_means_an_empty_table() -> None:
    dry = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=0.0))
    assert bridge_forces(dry).empty
    assert np.isnan(dry.t_rupture_s)


def test_energy_parts_of_the_sweep_close_the_balance_of_eq_11() -> None:
    """Fig 12's numbers: E_kin - sum of the energy every force took = E_kin,R, per thickness."""
    import pandas as pd

    from restitution.condition.compare import CompareSettings, layer_sweeps

    table = pd.DataFrame({"layer_thickness_mm": [0.2, 0.5], "viscosity_mPas": [4.5, 4.5],
                          "v_impact_m_s": [2.36, 2.36], "rupture_height_mm": [1.9, 2.1]})
    base = ImpactParams.paper_default()
    sweep = layer_sweeps(table, CompareSettings(base), n_points=4)
    assert len(sweep) == 4 and sweep["curve"].eq(0).all()
    parts = sweep.filter(regex=r"^energy_.*_j$").fillna(0.0).sum(axis=1)
    rebound = 0.5 * base.granule.mass_kg * (sweep["e_n_sim"] * 2.36) ** 2
    # the simulator's ledger closes to 1e-6 of E_kin (issue 2); 1e-5 leaves room for the sum
    assert np.allclose(sweep["e_kin_j"] - parts, rebound, atol=1e-5 * sweep["e_kin_j"].max())
    # the curve reaches past the sticking point, and sticks there
    h_st = sweep["sticking_thickness_mm"].iloc[0]
    assert sweep["layer_thickness_mm"].max() >= h_st and sweep["stuck_sim"].iloc[-1]
