"""Rupture rules for the liquid bridge of interval IV: at which height does it break?

All rules return the rupture height h_br,max: the height of the granule's lowest point above
the film surface at rupture (m), i.e. -x at rupture.

* ``given`` (default, as in the paper): a measured or chosen h_br,max.
* ``film_withdrawal``: h_br = c V_cap(h_s)^(1/3), the Lian scaling with a calibration
  constant c for a bridge fed by the film (c ≈ 2.6 at 250 µm, 3.0 at 500 µm reproduces the
  measured 1.4-2.5 mm; default 2.8, giving 1.51 and 2.30 mm). No contact-angle factor: the
  constant was calibrated on the measured heights directly.
* ``lian``: Lian, Thornton & Adams 1993, S_c = (1 + Θ/2) V^(1/3).
* ``willett``: Willett et al. 2000 eq 15, S_c = R (1 + Θ/2) (V*^(1/3) + 0.1 V*^(2/3)),
  V* = V/R^3.

Entrained-volume assumption of the fixed-volume rules: the bridge holds the volume of the
cap immersed at full penetration, V = V_cap(min(h_s, 2R)). With it Lian and Willett give
0.5-0.9 mm for 250-500 µm films, 2.5-3x below the measured 1.4-2.5 mm (the bridge is fed by
the film, not a fixed volume): they are offered for comparison, not as defaults.

The bridge force itself comes from the toroidal meniscus (:mod:`simulate.bridge`); past its
attraction limit the bridge stretches on without force until the rule's height.
"""

from __future__ import annotations

from simulate.forces import immersed_cap_volume
from simulate.params import ImpactParams


def entrained_volume_m3(params: ImpactParams) -> float:
    """Liquid volume carried into the bridge: the cap immersed at full penetration (m^3)."""
    radius = params.granule.radius_m
    return float(immersed_cap_volume(min(params.layer.thickness_m, 2.0 * radius), radius))


def lian_rupture_distance(volume_m3: float, contact_angle_rad: float) -> float:
    """Lian et al. 1993 rupture distance (1 + Θ/2) V^(1/3) (m), Θ in rad."""
    return (1.0 + 0.5 * contact_angle_rad) * volume_m3 ** (1.0 / 3.0)


def willett_rupture_distance(volume_m3: float, radius_m: float, contact_angle_rad: float) -> float:
    """Willett et al. 2000 eq 15 rupture distance R (1 + Θ/2)(V*^(1/3) + 0.1 V*^(2/3)) (m)."""
    v_star = volume_m3 / radius_m**3
    return radius_m * (1.0 + 0.5 * contact_angle_rad) * (v_star ** (1.0 / 3.0)
                                                         + 0.1 * v_star ** (2.0 / 3.0))


def rule_rupture_height(params: ImpactParams) -> float:
    """Rupture height h_br,max (m) from the rule in ``params.rupture``, before the toroidal limit."""
    rule = params.rupture.rule
    theta = params.liquid.receding_angle_rad
    if rule == "given":
        return params.rupture.height_m
    volume = entrained_volume_m3(params)
    if rule == "film_withdrawal":
        return params.rupture.withdrawal_constant * volume ** (1.0 / 3.0)
    if rule == "lian":
        return lian_rupture_distance(volume, theta)
    if rule == "willett":
        return willett_rupture_distance(volume, params.granule.radius_m, theta)
    raise ValueError(f"parameter `rupture.rule` = {rule!r} is not a known rule")  # pragma: no cover
