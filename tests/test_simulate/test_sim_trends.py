"""Trends of the paper's experiments and simulation (Fig 8-11), and sticking (Fig 9)."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.sweep import sticking_curve, sticking_thickness, sweep

BASE = ImpactParams.paper_default()


def _e(**changes: float) -> float:
    return simulate_impact(BASE.replace(**changes)).e_n


def test_e_n_falls_with_viscosity_fig8_fig9() -> None:
    e = [_e(viscosity_pa_s=eta) for eta in (1e-3, 4.5e-3, 10e-3, 30e-3, 100e-3)]
    assert all(a > b for a, b in zip(e, e[1:]))
    assert e[-1] == 0.0  # 100 mPa s on 200 µm: sticks (paper Fig 9, h_st < 200 µm there)


def test_e_n_falls_with_layer_thickness_fig8_fig11() -> None:
    table = sweep(BASE, {"layer_thickness_m": np.linspace(0.0, 1e-3, 11)}, processes=1)
    e = table["e_n"].to_numpy()
    assert np.all(np.diff(e) < 0.0)
    # dry end of the curve is the dry restitution (Table 1 pair α_d = 0.23 -> 0.738)
    assert e[0] == pytest.approx(0.73819, abs=1e-4)


def test_e_n_falls_with_lower_impact_velocity_fig10() -> None:
    e = [_e(impact_velocity_m_s=v) for v in (4.0, 2.36, 1.0)]
    assert e[0] > e[1] > e[2]


def test_dry_e_n_is_velocity_independent_but_wet_is_not() -> None:
    dry = [_e(layer_thickness_m=0.0, impact_velocity_m_s=v) for v in (1.0, 2.36)]
    wet = [_e(impact_velocity_m_s=v) for v in (1.0, 2.36)]
    # dry: gravity alone makes them differ, by < 1e-5 (g times the contact time / v)
    assert abs(dry[0] - dry[1]) < 1e-5
    assert wet[1] - wet[0] > 0.1


def test_sticking_thickness_falls_with_viscosity_fig9() -> None:
    curve = sticking_curve(BASE, {"viscosity_pa_s": [4.5e-3, 10e-3, 30e-3]}, xtol_m=1e-6,
                           processes=2)
    h_st = curve["sticking_thickness_m"].to_numpy()
    assert np.all(np.isfinite(h_st)) and np.all(np.diff(h_st) < 0.0)


def test_sticking_thickness_brackets_the_stuck_flag() -> None:
    p = BASE.replace(viscosity_pa_s=30e-3)
    h_st = sticking_thickness(p, xtol_m=0.2e-6)
    # bisection bracket is 0.2 µm wide; 0.5 µm either side must be on its side
    assert not simulate_impact(p.replace(layer_thickness_m=h_st - 0.5e-6)).stuck
    assert simulate_impact(p.replace(layer_thickness_m=h_st + 0.5e-6)).stuck
