"""The contract of docs/CONTRACTS.md section 1: fields, shapes and units of SimulationResult."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.results import SimulationResult

CASES = {
    "dry": dict(layer_thickness_m=0.0),
    "thin": dict(layer_thickness_m=100e-6),
    "default": dict(),
    "thick": dict(layer_thickness_m=1e-3, viscosity_pa_s=0.3),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def result(request: pytest.FixtureRequest) -> SimulationResult:
    return simulate_impact(ImpactParams.paper_default().replace(**CASES[request.param]))


def test_result_fields_are_finite_and_consistent(result: SimulationResult) -> None:
    assert result.success
    assert 0.0 <= result.e_n <= 1.0
    assert result.v_impact_m_s == pytest.approx(2.36)
    # e_n is defined as |v_R| / v (Eq 10): exact by construction, up to rounding
    assert result.e_n == pytest.approx(result.v_rebound_m_s / result.v_impact_m_s, rel=1e-15)
    assert result.stuck == (result.e_n == 0.0)
    assert result.nfev > 0 and result.nsteps > 0 and result.nrejected >= 0
    assert math.isfinite(result.t_end_s) and result.t_end_s > 0.0


def test_dense_solution_starts_at_impact_and_matches_trajectory(result: SimulationResult) -> None:
    x0, v0 = result.sol(0.0)[:, 0]
    assert x0 == 0.0 and v0 == pytest.approx(2.36, rel=1e-15)
    traj = result.trajectory
    assert isinstance(traj, pd.DataFrame)
    assert list(traj.columns) == ["t_s", "x_m", "v_m_s", "phase"]
    assert np.all(np.diff(traj["t_s"].to_numpy()) > 0.0)
    assert set(traj["phase"]) <= {"penetration", "contact", "emergence", "bridge"}
    # outside [0, t_end] the dense solution is NaN, never an extrapolation
    assert np.all(np.isnan(result.sol([-1.0, result.t_end_s + 1.0])))


@pytest.mark.parametrize("case", ["thin", "default"])
def test_rebound_ends_at_rupture_height(case: str) -> None:
    result = simulate_impact(ImpactParams.paper_default().replace(**CASES[case]))
    assert not result.stuck
    x_end = result.sol(result.t_rupture_s)[0, 0]
    # rupture height is -x at rupture; the event is located on the dense output to ~1e-14 s
    assert -x_end == pytest.approx(result.rupture_height_m, rel=1e-9)
    t_bridge = np.linspace(result.t_emerge_s, result.t_rupture_s, 7)[1:-1]
    neck = result.neck_radius_m(t_bridge)
    assert np.all(np.isfinite(neck)) and np.all(neck > 0.0)
    assert np.all(np.isnan(result.neck_radius_m([0.0, result.t_wall_contact_s])))


def test_stuck_case_is_detected() -> None:
    r = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=1e-3,
                                                             viscosity_pa_s=0.3))
    assert r.stuck and r.e_n == 0.0 and r.status == 1 and r.success
    assert math.isnan(r.t_rupture_s) and math.isnan(r.rupture_height_m)


def test_replace_by_flat_names() -> None:
    p = ImpactParams.paper_default().replace(layer_thickness_m=3e-4, viscosity_pa_s=1e-2,
                                             impact_velocity_m_s=1.0, granule_density_kg_m3=2e3,
                                             liquid_density_kg_m3=1.1e3, rtol=1e-9)
    assert (p.layer.thickness_m, p.liquid.viscosity_pa_s, p.impact_velocity_m_s) == (3e-4, 1e-2,
                                                                                        1.0)
    assert (p.granule.density_kg_m3, p.liquid.density_kg_m3, p.numerics.rtol) == (2e3, 1.1e3,
                                                                                  1e-9)
    with pytest.raises(ValueError, match="unknown parameter `density_kg_m3`"):
        p.replace(density_kg_m3=1.0)  # ambiguous between granule and liquid
