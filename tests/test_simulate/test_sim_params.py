"""Parameter validation: a bad value raises a ValueError naming the parameter and range."""

from __future__ import annotations

import math

import pytest

from simulate.params import Contact, Granule, ImpactParams, Layer, Liquid, Numerics, Rupture


@pytest.mark.parametrize(("factory", "kwargs", "name"), [
    (Granule, {"diameter_m": 0.0}, "granule.diameter_m"),
    (Granule, {"density_kg_m3": -1.0}, "granule.density_kg_m3"),
    (Liquid, {"viscosity_pa_s": -1e-3}, "liquid.viscosity_pa_s"),
    (Liquid, {"viscosity_pa_s": math.nan}, "liquid.viscosity_pa_s"),
    (Liquid, {"advancing_angle_rad": 1.0}, "liquid.advancing_angle_rad"),
    (Liquid, {"receding_angle_rad": 2.0}, "liquid.receding_angle_rad"),
    (Layer, {"thickness_m": -1e-6}, "layer.thickness_m"),
    (Layer, {"lubrication_cutoff_m": 0.0}, "layer.lubrication_cutoff_m"),
    (Contact, {"stiffness_n_m1_5": math.inf}, "contact.stiffness_n_m1_5"),
    (Contact, {"dry_restitution": 1.5}, "contact.dry_restitution"),
    (Contact, {"end_rule": "sometimes"}, "contact.end_rule"),
    (Rupture, {"rule": "magic"}, "rupture.rule"),
    (Rupture, {"height_m": 0.0}, "rupture.height_m"),
    (Numerics, {"rtol": 1.0}, "numerics.rtol"),
    (Numerics, {"max_steps": 2.5}, "numerics.max_steps"),
    (ImpactParams, {"impact_velocity_m_s": 0.0}, "impact_velocity_m_s"),
    (ImpactParams, {"disabled_forces": frozenset({"magnetism"})}, "disabled_forces"),
    (ImpactParams, {"disabled_forces": "drag"}, "disabled_forces"),  # not read as its letters
])
def test_invalid_value_names_parameter(factory: type, kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=f"`{name}`"):
        factory(**kwargs)


def test_out_of_range_message_gives_the_range() -> None:
    with pytest.raises(ValueError, match=r"outside the allowed range \(0, 1e\+06\)"):
        Liquid(viscosity_pa_s=-1.0)


def test_replace_validates_too() -> None:
    with pytest.raises(ValueError, match="`liquid.viscosity_pa_s`"):
        ImpactParams.paper_default().replace(viscosity_pa_s=0.0)


def test_paper_defaults_are_the_papers() -> None:
    p = ImpactParams.paper_default()
    # Table 1 and section 6 values, exact
    assert (p.granule.diameter_m, p.granule.density_kg_m3) == (1.75e-3, 1040.0)
    assert (p.contact.stiffness_n_m1_5, p.contact.youngs_modulus_pa) == (592e6, 14.62e9)
    assert (p.contact.damping_alpha, p.contact.dry_restitution) == (0.23, 0.735)
    assert (p.liquid.viscosity_pa_s, p.liquid.surface_tension_n_m) == (4.5e-3, 43.6e-3)
    assert p.impact_velocity_m_s == 2.36
    # E and the chosen Poisson ratio reproduce k'_el through Eq (7)-(8) to the 592 +- 40 of
    # Table 1 (to 0.1 %, the rounding of 0.161)
    from simulate.forces import hertz_stiffness

    assert hertz_stiffness(14.62e9, p.contact.poisson_ratio, 0.875e-3) == pytest.approx(
        592e6, rel=1e-3)
