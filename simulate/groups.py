"""Dimensionless groups of an impact (unit-handling check, simulator_anchors.md T11).

All from :class:`simulate.params.ImpactParams` at the impact speed v:

* Stokes number St = m v / (6 π η R^2) = ρ_p d v / (9 η) (Davis et al. 1986 definition)
* Reynolds number Re = ρ_l v d / η and the Kaskas drag coefficient c_D(Re), Eq (5)
* Weber We = ρ_l v^2 d / γ, capillary Ca = η v / γ, Bond Bo = ρ_l g R^2 / γ
* capillary length l_c = sqrt(γ / (ρ_l g)) (m)
* critical Stokes number of the rigid lubrication limit, St_c = (1 + 1/e_dry) ln(h_s / h_r)
"""

from __future__ import annotations

import math

from simulate.forces import drag_coefficient
from simulate.params import ImpactParams


def dimensionless_groups(params: ImpactParams, dry_restitution: float | None = None) -> dict[
        str, float]:
    """The groups above as a dict (capillary length in m).

    Parameters
    ----------
    params : ImpactParams
    dry_restitution : float, optional
        e_dry for St_c; default ``params.contact.dry_restitution``.

    Returns
    -------
    dict
        Keys ``stokes, reynolds, drag_coefficient, weber, capillary, bond,
        capillary_length_m, critical_stokes`` (NaN where undefined, e.g. γ = 0 or dry wall).
    """
    g, liq, gran = params.gravity_m_s2, params.liquid, params.granule
    v, d, r = params.impact_velocity_m_s, gran.diameter_m, gran.radius_m
    gamma = liq.surface_tension_n_m
    reynolds = liq.density_kg_m3 * v * d / liq.viscosity_pa_s
    e_dry = params.contact.dry_restitution if dry_restitution is None else dry_restitution
    h_s, h_r = params.layer.thickness_m, params.layer.lubrication_cutoff_m
    nan = math.nan
    return {
        "stokes": gran.mass_kg * v / (6.0 * math.pi * liq.viscosity_pa_s * r * r),
        "reynolds": reynolds,
        "drag_coefficient": float(drag_coefficient(reynolds)),
        "weber": liq.density_kg_m3 * v * v * d / gamma if gamma > 0 else nan,
        "capillary": liq.viscosity_pa_s * v / gamma if gamma > 0 else nan,
        "bond": liq.density_kg_m3 * g * r * r / gamma if gamma > 0 else nan,
        "capillary_length_m": math.sqrt(gamma / (liq.density_kg_m3 * g)) if g > 0 else nan,
        "critical_stokes": (1.0 + 1.0 / e_dry) * math.log(h_s / h_r) if h_s > h_r else nan,
    }
