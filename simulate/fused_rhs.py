"""Fused float-only accelerations of the segments: the integrator's hot loop.

:func:`simulate.phases.force_terms` gives every force as its own function of
:mod:`simulate.forces` (the energy ledger needs them one by one, on arrays). Calling five
of them per right-hand side evaluation costs 3-6 µs in Python; the closures here evaluate
the same sums in one function with the constants bound (0.5-1.5 µs). They are the same
formulas, rearranged for floats; ``tests/test_simulate/test_sim_fused.py`` checks that they
agree with the sum of the per-force functions to rounding on every segment.

Where the compiled part was built (:data:`simulate.NATIVE`), each closure is handed
out as its compiled twin, ``simulate._dopri.Acceleration``, built from the same constants:
the same operations in C, bit-identical results (``tests/test_simulate/test_sim_native.py``),
evaluated by the compiled step loop without a Python call. The closures stay the reference and
the fallback.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from simulate import _dopri

if TYPE_CHECKING:
    from simulate.phases import ImpactSetup, SegmentSpec

Acceleration = Callable[[float, float], float]


def fused_acceleration(setup: ImpactSetup, segment: SegmentSpec, *,
                       compiled: bool = _dopri is not None) -> Acceleration:
    """a(y, v) of the segment in one closure (m/s^2); y is the segment's local position.

    ``compiled``: hand out the closure's compiled twin (where it was built; the default).
    """
    active = _active(setup.active_forces, segment.forces)  # (as setup.enabled, at once)
    m, g = setup.mass_kg, setup.params.gravity_m_s2
    inv_m = 1.0 / m
    weight = m * g if "gravity" in active else 0.0
    if segment.phase == "contact":
        kind, constants, closure = _contact(setup, segment, active, weight, inv_m)
    elif segment.phase == "bridge":
        kind, constants, closure = _bridge(setup, active, weight, inv_m)
    else:
        kind, constants, closure = _film(setup, segment, active, weight, inv_m)
    if compiled and _dopri is not None:
        return _dopri.Acceleration(kind, constants)
    return closure


#: a closure's kind, the constants it binds (in the order of simulate/_dopri.c's kinds) and
#: the closure
Fused = tuple[str, tuple[float, ...], Acceleration]


@functools.lru_cache(maxsize=256)
def _active(enabled: frozenset[str], forces: tuple[str, ...]) -> frozenset[str]:
    """The forces of a segment that the parameters switch on (a few distinct pairs)."""
    return enabled.intersection(forces)


def _contact(setup: ImpactSetup, segment: SegmentSpec, active: frozenset[str], weight: float,
             inv_m: float) -> Fused:
    k = setup.stiffness_n_m1_5 * inv_m if "contact_elastic" in active else 0.0
    c = setup.damping_n_s_m1_25 * inv_m if "contact_damping" in active else 0.0
    liquid = active & {"buoyancy", "drag"}
    if liquid:  # wet contact: the film's buoyancy and drag act on as well
        _, film_constants, film = _film(setup, segment, liquid | (active & {"gravity"}), weight,
                                        inv_m)
        buoy, drag = _film_constants(setup, liquid)
        r = setup.radius_m
        two_r, three_r, x0 = 2.0 * r, 3.0 * r, setup.origin_m(segment)
        drag_k, drag_a, drag_b = drag
        weight_m, buoy_m, drag_m = weight * inv_m, buoy * inv_m, drag_k * inv_m
        drag_equator = drag_m * r * (two_r - r)  # the wetted cross-section past x = R
        sqrt = math.sqrt

        def wet(y: float, v: float) -> float:
            if y <= 0.0:
                return film(y, v)
            # film(y, v) inlined (buoyancy and drag of the immersed granule, x > 0)
            x = x0 + y
            speed = v if v >= 0.0 else -v
            drag = (drag_a + drag_b * sqrt(speed) + 0.4 * speed) * v
            if x < r:  # below the equator: the cap's and the wetted height are x
                liquid = x * (buoy_m * x * (three_r - x) + drag_m * (two_r - x) * drag)
            else:
                hc = x if x < two_r else two_r
                liquid = buoy_m * hc * hc * (three_r - hc) + drag_equator * drag
            q = y**0.25
            return weight_m - liquid - (k * y * q + c * v) * q

        return "wet", film_constants + (x0, r, two_r, three_r, drag_a, drag_b, buoy_m, drag_m,
                                        drag_equator, weight_m, k, c), wet
    gravity_accel = weight * inv_m

    def dry(y: float, v: float) -> float:
        if y <= 0.0:
            return gravity_accel
        q = y**0.25
        return gravity_accel - (k * y * q + c * v) * q

    return "contact", (gravity_accel, k, c), dry


def _bridge(setup: ImpactSetup, active: frozenset[str], weight: float, inv_m: float) -> Fused:
    geo = setup.bridge
    assert geo is not None
    liq = setup.params.liquid
    const = weight
    if "surface_tension" in active:
        const += geo.surface_tension_force()
    if "liquid_gravity" in active:
        const += liq.density_kg_m3 * setup.params.gravity_m_s2 * setup.carried_volume_m3
    viscous = 6.0 * math.pi * liq.viscosity_pa_s * geo.radius_m**2 \
        if "bridge_viscous" in active else 0.0
    h_s, edge = setup.layer_m, geo.edge_rise_m
    if "capillary_pressure" not in active:
        if not viscous:
            return "constant", (const, inv_m), lambda y, v: const * inv_m

        def stretched(y: float, v: float) -> float:
            gap = h_s - y  # the granule-wall gap D = h_s + s, s = -y
            shape = edge / (gap + edge)  # 1 - D/H
            return (const - viscous * v / gap * shape * shape) * inv_m

        return "stretched", (h_s, edge, const, viscous, inv_m), stretched
    a, th, r = geo.wetted_angle_rad, geo.contact_angle_rad, geo.radius_m
    offset = r * (1.0 - math.cos(a))
    inv_den = 1.0 / (math.cos(th + a) + math.cos(geo.film_angle_rad))
    wetted, shrink = r * math.sin(a), 1.0 - math.sin(th + a)
    pressure = geo.surface_tension_n_m * math.pi * wetted * wetted

    def acc(y: float, v: float) -> float:
        r1 = (offset - y) * inv_den  # s = -y
        r2 = wetted - r1 * shrink
        gap = h_s - y
        shape = edge / (gap + edge)
        return (const + pressure * (1.0 / r1 - 1.0 / r2)
                - viscous * v / gap * shape * shape) * inv_m

    return "capillary", (offset, inv_den, wetted, shrink, h_s, edge, const, pressure, viscous,
                         inv_m), acc


def _film_constants(setup: ImpactSetup,
                    active: frozenset[str]) -> tuple[float, tuple[float, float, float]]:
    """Buoyancy constant ρ_l g π/3 (N/m^3) and the drag constants (k, a, b) of the film.

    Buoyancy = buoy h^2 (3R - h) for the immersed cap of height h; drag =
    k h_a (2R - h_a) (a + b sqrt|v| + 0.4 |v|) v, h_a the wetted height up to R
    (Kaskas c_D on the wetted cross-section; 0 when the force is not active).
    """
    p = setup.params
    liq, r = p.liquid, setup.radius_m
    d = 2.0 * r
    buoy = liq.density_kg_m3 * p.gravity_m_s2 * math.pi / 3.0 if "buoyancy" in active else 0.0
    drag_k = (math.pi / 8.0) * liq.density_kg_m3 * d * d / (r * r) if "drag" in active else 0.0
    drag_a = 24.0 * liq.viscosity_pa_s / (liq.density_kg_m3 * d)
    drag_b = 4.0 * math.sqrt(liq.viscosity_pa_s / (liq.density_kg_m3 * d))
    return buoy, (drag_k, drag_a, drag_b)


def _film(setup: ImpactSetup, segment: SegmentSpec, active: frozenset[str], weight: float,
          inv_m: float) -> Fused:
    p = setup.params
    liq = p.liquid
    r = setup.radius_m
    origin = setup.origin_m(segment)
    two_r = 2.0 * r
    theta = liq.advancing_angle_rad if segment.phase == "penetration" else liq.receding_angle_rad
    if segment.phase == "contact":
        active = active - {"surface_tension", "lubrication"}
    buoy, (drag_k, drag_a, drag_b) = _film_constants(setup, active)
    tension = 2.0 * math.pi * r * liq.surface_tension_n_m if "surface_tension" in active else 0.0
    if segment.phase == "penetration":
        tension = -tension  # against the motion (simulate.forces.surface_tension)
    sin_t, cos_t = math.sin(theta), math.cos(theta)
    lub = 6.0 * math.pi * liq.viscosity_pa_s * r * r if "lubrication" in active else 0.0
    inv_r, three_r = 1.0 / r, 3.0 * r
    # the constants divided by m once: the closure returns the sum as it is
    weight_m, buoy_m, tension_m, drag_m, lub_m = (weight * inv_m, buoy * inv_m,
                                                 tension * inv_m, drag_k * inv_m, lub * inv_m)
    buoy_full = buoy_m * two_r * two_r * (three_r - two_r)  # the granule immersed, x >= 2R
    drag_equator = drag_m * r * (two_r - r)  # the wetted cross-section past x = R
    sqrt = math.sqrt  # a closure variable: no module attribute look-up per evaluation

    def acc(y: float, v: float) -> float:
        total = weight_m + lub_m * v / y if lub_m else weight_m  # lubrication: y = -gap
        x = origin + y
        if not x > 0.0:
            return total
        speed = v if v >= 0.0 else -v
        drag = (drag_a + drag_b * sqrt(speed) + 0.4 * speed) * v
        if x < two_r:  # the cap's height hc = x: buoyancy and Eq 2 at the contact line
            cos_a = 1.0 - x * inv_r
            sin_a = sqrt(1.0 - cos_a * cos_a)
            st = sin_t * cos_a + cos_t * sin_a
            total += tension_m * sin_a * (st if st >= 0.0 else -st) \
                - buoy_m * x * x * (three_r - x)
            if x < r:  # the wetted height ha = x
                return total - drag_m * x * (two_r - x) * drag
        else:
            total -= buoy_full
        return total - drag_equator * drag

    return "film", (origin, weight_m, lub_m, tension_m, buoy_m, drag_m, drag_a, drag_b, inv_r,
                    two_r, three_r, r, sin_t, cos_t, buoy_full, drag_equator), acc
