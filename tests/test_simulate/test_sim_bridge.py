"""The dynamic bridge (issue 13): Pitois et al. 2000's viscous force, the wetted angle's
limit, and the monotonic trend of e_n with the layer thickness."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from restitution.condition.compare_plots import bridge_forces
from simulate.bridge import edge_gap_from_volume, pinned_wetted_angle, pitois_viscous_force
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams

B = ImpactParams.paper_default()
DATA = Path(__file__).resolve().parents[1] / "data" / "pitois2000_fig5_bridge_force.csv"
#: Pitois et al. 2000, Fig 5: two ruby spheres R = 4 mm, V = 1.1 mm^3, γ = 21 mN/m, θ ~ 0,
#: separated at 5 µm/s
R_SPHERE, VOLUME, GAMMA, SPEED = 4e-3, 1.1e-9, 21e-3, 5e-6


def _capillary_two_spheres(gap: np.ndarray) -> np.ndarray:
    """Static bridge force between two equal spheres, Rabinovich et al. 2005 (θ = 0), N:
    2πRγ / (1 + D/(2d)) + 2πRγ sin²α, d = (D/2)(-1 + sqrt(1 + 2V/(πRD²))),
    α² = (D/R)(-1 + sqrt(1 + 2V/(πRD²)))."""
    root = np.sqrt(1.0 + 2.0 * VOLUME / (math.pi * R_SPHERE * gap**2))
    immersion = 0.5 * gap * (root - 1.0)
    alpha = np.sqrt(gap / R_SPHERE * (root - 1.0))
    ring = 2.0 * math.pi * R_SPHERE * GAMMA
    return ring / (1.0 + gap / (2.0 * immersion)) + ring * np.sin(alpha) ** 2


def _viscous_per_viscosity(gap: np.ndarray) -> np.ndarray:
    """Pitois' viscous force per unit viscosity for the two spheres (N / (Pa s))."""
    reduced = 0.5 * R_SPHERE
    edge = edge_gap_from_volume(gap, VOLUME, reduced)
    return -pitois_viscous_force(gap, SPEED, reduced, 1.0, edge)  # separating: attraction


def _fit_viscosity(gap: np.ndarray, force: np.ndarray) -> float:
    """η of Pitois' liquid by least squares on the relative error (the only free parameter)."""
    static, per_eta = _capillary_two_spheres(gap), _viscous_per_viscosity(gap)
    w = 1.0 / force**2
    return float(np.sum(w * per_eta * (force - static)) / np.sum(w * per_eta**2))


def test_pitois_viscous_bridge_force_against_the_measured_curve() -> None:
    data = pd.read_csv(DATA, comment="#")
    # up to D/R = 0.1: beyond it the bridge nears rupture and the static Rabinovich force
    # itself overestimates the measurement (by 20-70 % at D/R 0.15-0.2, viscous part < 2 %)
    near = data[data["D_over_R"] <= 0.1]
    gap, force = near["D_over_R"].to_numpy() * R_SPHERE, near["F_mN"].to_numpy() * 1e-3
    eta = _fit_viscosity(gap, force)
    # Pitois used silicone oils; this one is ~200 Pa s (the paper's value not read here)
    assert 100.0 < eta < 400.0
    model = _capillary_two_spheres(gap) + eta * _viscous_per_viscosity(gap)
    rel = (model - force) / force
    # measured: rms 4.0 %, worst 7.6 % over the 18 points (digitising error ~2-3 %)
    assert np.sqrt(np.mean(rel**2)) < 0.06 and np.max(np.abs(rel)) < 0.10
    # without the viscous force the static bridge misses by 35 % rms: the force is dynamic
    static_rel = (_capillary_two_spheres(gap) - force) / force
    assert np.sqrt(np.mean(static_rel**2)) > 0.25
    # fitted on the closest half, it predicts the other half within 12 %
    half = gap <= np.median(gap)
    eta_half = _fit_viscosity(gap[half], force[half])
    far = _capillary_two_spheres(gap[~half]) + eta_half * _viscous_per_viscosity(gap[~half])
    assert np.max(np.abs(far / force[~half] - 1.0)) < 0.12


def test_pitois_force_without_truncation_is_the_lubrication_law() -> None:
    gap = np.geomspace(1e-7, 1e-3, 9)
    full = pitois_viscous_force(gap, 0.3, 0.875e-3, 4.5e-3, np.full(9, np.inf))
    np.testing.assert_allclose(full, -6.0 * math.pi * 4.5e-3 * 0.875e-3**2 * 0.3 / gap,
                               rtol=1e-14)


def test_viscous_bridge_force_is_its_own_ledger_term_and_in_the_dynamic_curve() -> None:
    p = B.replace(viscosity_pa_s=30e-3, layer_thickness_m=100e-6)
    r = simulate_impact(p)
    assert not r.stuck
    work = r.work_j[("bridge", "bridge_viscous")]
    assert work < 0.0  # it takes energy from the rising granule
    off = simulate_impact(p.replace(disabled_forces={"bridge_viscous"}))
    assert ("bridge", "bridge_viscous") not in off.work_j and off.e_n > r.e_n
    # Fig 13's dynamic curve (m dv/dt - m g) holds the viscous force: dynamic - static -
    # carried liquid = Pitois' force, on the bridge samples before the attraction limit
    curves = bridge_forces(r)
    geo = r.bridge_geometry
    assert geo is not None
    s = curves["height_mm"].to_numpy() * 1e-3
    inside = (s > 0.05e-3) & (s < min(r.attraction_limit_m, r.rupture_height_m) - 0.05e-3)
    carried = p.liquid.density_kg_m3 * p.gravity_m_s2 * r.setup.carried_volume_m3
    extra = curves["dynamic_n"].to_numpy()[inside] - curves["static_n"].to_numpy()[inside] - carried
    gap = p.layer.thickness_m + s[inside]
    expected = pitois_viscous_force(gap, curves["v_m_s"].to_numpy()[inside],
                                    geo.radius_m, p.liquid.viscosity_pa_s, gap + geo.edge_rise_m)
    # np.gradient of the dense velocity on 400 samples: ~1e-3 of the forces
    scale = float(np.max(np.abs(curves["static_n"].to_numpy()[inside])))
    assert np.max(np.abs(extra - expected)) < 1e-2 * scale
    assert np.max(np.abs(expected)) > 0.05 * scale  # and it is not negligible here


def test_wetted_angle_stops_where_the_meniscus_leaves_the_granule_vertically() -> None:
    r = 0.875e-3
    for theta_deg in (0.0, 30.0, 60.0):
        theta = math.radians(theta_deg)
        angles = [pinned_wetted_angle(h, r, theta) for h in np.linspace(1e-6, 2e-3, 200)]
        assert np.all(np.diff(angles) >= 0.0)
        assert max(angles) == pytest.approx(min(0.5 * math.pi - theta, 0.5 * math.pi))


COMBINATIONS = list(itertools.product((1e-3, 4.5e-3, 10e-3), (1.0, 2.36), (43.6e-3, 72e-3),
                                      ("given", "film_withdrawal")))


@pytest.mark.parametrize(("viscosity", "speed", "gamma", "rule"), COMBINATIONS)
def test_e_n_never_rises_with_layer_thickness(viscosity: float, speed: float, gamma: float,
                                              rule: str) -> None:
    # 13 of these 24 rose between 0.7 and 0.9 mm (h_s -> R) with the wetted angle pinned up
    # to 90°; e.g. 1 mPa s, 1 m/s: 0.1415 / 0.2068 / 0.2960 at 680 / 780 / 880 µm
    p = B.replace(viscosity_pa_s=viscosity, impact_velocity_m_s=speed,
                  surface_tension_n_m=gamma, rupture_rule=rule)
    e = np.array([simulate_impact(p.replace(layer_thickness_m=float(h))).e_n
                  for h in np.arange(25e-6, 1.0001e-3, 25e-6)])
    assert np.all(np.diff(e) <= 0.0), np.diff(e).max()
