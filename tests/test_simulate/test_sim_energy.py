"""Energy ledger of Eq (11): it closes per interval and overall, and its parts add up."""

from __future__ import annotations

import pytest

from simulate.integrate import simulate_impact
from simulate.params import ImpactParams

CASES = {
    "dry": dict(layer_thickness_m=0.0),
    "thin_50um": dict(layer_thickness_m=50e-6),
    "default_200um": dict(),
    "thick_1mm": dict(layer_thickness_m=1e-3),
    "viscous_stuck": dict(layer_thickness_m=1e-3, viscosity_pa_s=0.3),
    "slow_stuck_in_bridge": dict(impact_velocity_m_s=0.5),
    "film_thinner_than_cutoff": dict(layer_thickness_m=1e-6),
    "lian_rupture": dict(layer_thickness_m=250e-6, rupture_rule="lian"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_ledger_closes_per_interval_and_overall(case: str) -> None:
    r = simulate_impact(ImpactParams.paper_default().replace(**CASES[case]))
    assert r.success
    balance = r.energy_balance
    assert list(balance["phase"])[-1] == "total"
    # the requirement: 1e-6 of the impact kinetic energy at default tolerances
    limit = 1e-6 * r.kinetic_impact_j
    for _, row in balance.iterrows():
        assert abs(row["residual_j"]) <= limit, row["phase"]
    assert abs(r.energy_residual_j) <= limit


def test_eq11_terms_add_up_and_phase_work_matches_force_table() -> None:
    r = simulate_impact(ImpactParams.paper_default())
    # Eq (11): E_kin = E_kin,R + E_diss,tot + ΔE_mgh (identity of the reported terms, rounding)
    assert r.kinetic_impact_j == pytest.approx(
        r.kinetic_rebound_j + r.dissipated_total_j + r.potential_gain_j, rel=1e-12)
    # ΔE_mgh,br = m g h_br: the granule rises from x = 0 to -h_br (rounding only)
    p = r.params
    assert r.potential_gain_j == pytest.approx(
        p.granule.mass_kg * p.gravity_m_s2 * r.rupture_height_m, rel=1e-9)
    by_phase = r.energy.groupby("phase")["work_j"].sum()
    for _, row in r.energy_balance.iloc[:-1].iterrows():
        assert by_phase[row["phase"]] == pytest.approx(row["work_j"], rel=1e-12)
    # dissipative forces only take energy: lubrication, drag, contact damping
    for force in ("lubrication", "drag", "contact_damping"):
        assert (r.energy.loc[r.energy["force"] == force, "work_j"] <= 0.0).all(), force


def test_dry_impact_runs_only_gravity_and_contact() -> None:
    r = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=0.0))
    assert set(r.energy["force"]) == {"gravity", "contact_elastic", "contact_damping"}
    assert [s.phase for s in r.phases] == ["contact", "emergence"]


def test_forces_that_cannot_act_are_not_in_an_interval() -> None:
    r = simulate_impact(ImpactParams.paper_default())
    forces = r.energy.groupby("phase")["force"].apply(set)
    assert "lubrication" not in forces["contact"] and "lubrication" not in forces["bridge"]
    assert {"contact_elastic", "contact_damping"} <= forces["contact"]
    assert not ({"contact_elastic", "capillary_pressure"} & forces["penetration"])
    assert {"capillary_pressure", "liquid_gravity"} <= forces["bridge"]
