"""The four impact intervals as data: active forces, exit events and the state map.

An impact is a chain of *segments*. Each belongs to one of the paper's intervals (phase
``penetration`` I, ``contact`` II, ``emergence`` III, ``bridge`` IV), integrates a smooth
right-hand side with only the forces that can act there, and ends at the first of its exit
events, which names the next segment or the outcome (``rebound``, ``stuck``). Below the
lubrication cut-off gap the film is not a continuous lubricating layer, so intervals I and
III are split there into a lubricated and a below-cut-off segment (Eq 9 is switched off; it
would otherwise be a jump inside a step).

State map: a segment integrates y = x - origin. Intervals I-III use origin h_s, so y is
minus the gap in the film and the overlap x_c in contact (small near the wall, where the
relative tolerance must bite); interval IV uses origin 0, so y = -s (s: height above the film).

A dry impact (h_s = 0) runs only gravity + contact and a free flight back to x = 0.

The bridge (interval IV) attracts the granule while the toroidal boundary-method force does;
past that height (:func:`simulate.bridge.attraction_limit_height`) the stretched bridge is
taken to carry no force (a pendular bridge never pushes) until the rupture rule's height.

A film thicker than the granule closes over its top at x = 2R, where the surface tension
of Eq (2) vanishes like sqrt(2R - x): the ``immersed`` event restarts the segment there.

Sticking: in the film the granule is at rest once slower than ``numerics.rest_fraction``
of its impact speed (``rest``), or when its motion reverses (``reversal`` on the way down,
``apex`` on the way up; a reversal can fall between two steps without the speed ever being
sampled below the rest speed). In the bridge it sticks when it falls back (``apex``).
``no_escape`` ends a film segment as soon as sticking is certain: lubrication alone takes
m Δv = 6πηR² ln(h_s / gap) on the way out (rigid limit of Davis et al. 1986), the contact
cannot add energy and, when the buoyancy never exceeds the weight (ρ_l V_cap(h_s) <= m,
always for ρ_p >= ρ_l), the other forces only add losses on the way up; so
the granule sticks once its momentum (on the way down: bounded by max(m v, m F gap / c),
F = m g + 2πRγ the largest pull into the film, c = 6πηR²) is below c ln(h_s/max(gap, h_r)).
On the way down it fires only once the motion also creeps (v < 2 F gap / c), so the
inertial part of the penetration stays in the trajectory. This stops the overdamped creep
into very viscous films, where an explicit integrator would otherwise crawl.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

from simulate import forces as F
from simulate.bridge import (BridgeGeometry, attraction_limit_height, pinned_wetted_angle,
                             pitois_viscous_force)
from simulate.fused_rhs import fused_acceleration
from simulate.params import ImpactParams
from simulate.rupture import entrained_volume_m3, rule_rupture_height
from simulate.stepper import Event
from simulate.tsuji import damping_from_restitution

PHASES = ("penetration", "contact", "emergence", "bridge")
OUTCOMES = ("rebound", "stuck")

#: a force as a function f(y, v) of the local state (N), or a float when it is constant
ForceTerm = Callable[..., object] | float


@dataclass(frozen=True)
class SegmentSpec:
    """One smooth piece of an interval.

    Parameters
    ----------
    name : str
        Segment name (unique).
    phase : str
        The paper's interval it belongs to (one of :data:`PHASES`).
    forces : tuple of str
        Ledger names of the forces that act (see :data:`FORCE_LEDGER`).
    exits : tuple of (event, next) pairs
        Exit events in the order they are checked and the next segment or outcome.
    """

    name: str
    phase: str
    forces: tuple[str, ...]
    exits: tuple[tuple[str, str], ...]


#: ledger force name -> the parameter name in :data:`simulate.params.FORCE_NAMES` switching it
FORCE_LEDGER = {
    "gravity": "gravity",
    "buoyancy": "buoyancy",
    "surface_tension": "surface_tension",
    "drag": "drag",
    "contact_elastic": "contact",
    "contact_damping": "contact",
    "lubrication": "lubrication",
    "capillary_pressure": "capillary_pressure",
    "liquid_gravity": "liquid_gravity",
    "bridge_viscous": "bridge_viscous",
}

_FILM = ("gravity", "buoyancy", "surface_tension", "drag")
SEGMENTS: dict[str, SegmentSpec] = {s.name: s for s in (
    SegmentSpec("penetration_lubricated", "penetration", _FILM + ("lubrication",),
                (("cutoff", "penetration_below_cutoff"), ("rest", "stuck"),
                 ("reversal", "stuck"), ("no_escape", "stuck"),
                 ("immersed", "penetration_lubricated"), ("turn", "penetration_lubricated"),
                 ("equator", "penetration_lubricated"))),
    SegmentSpec("penetration_below_cutoff", "penetration", _FILM,
                (("wall_contact", "contact"), ("rest", "stuck"), ("reversal", "stuck"),
                 ("no_escape", "stuck"), ("immersed", "penetration_below_cutoff"),
                 ("turn", "penetration_below_cutoff"),
                 ("equator", "penetration_below_cutoff"))),
    SegmentSpec("contact", "contact",
                ("gravity", "buoyancy", "drag", "contact_elastic", "contact_damping"),
                (("release", "emergence_below_cutoff"), ("settled", "stuck"))),
    SegmentSpec("emergence_below_cutoff", "emergence", _FILM,
                (("surface", "bridge"), ("cutoff", "emergence_lubricated"), ("rest", "stuck"),
                 ("apex", "stuck"), ("no_escape", "stuck"),
                 ("immersed", "emergence_below_cutoff"), ("turn", "emergence_below_cutoff"),
                 ("equator", "emergence_below_cutoff"))),
    SegmentSpec("emergence_lubricated", "emergence", _FILM + ("lubrication",),
                (("surface", "bridge"), ("rest", "stuck"), ("apex", "stuck"),
                 ("no_escape", "stuck"), ("immersed", "emergence_lubricated"),
                 ("turn", "emergence_lubricated"),
                 ("equator", "emergence_lubricated"))),
    SegmentSpec("bridge", "bridge",
                ("gravity", "surface_tension", "capillary_pressure", "liquid_gravity",
                 "bridge_viscous"),
                (("rupture", "rebound"), ("attraction_lost", "bridge_stretched"),
                 ("apex", "stuck"))),
    # past the toroidal attraction limit: the bridge stretches on without force
    SegmentSpec("bridge_stretched", "bridge", ("gravity", "liquid_gravity", "bridge_viscous"),
                (("rupture", "rebound"), ("apex", "stuck"))),
    # dry wall: contact and the free flight back to x = 0
    SegmentSpec("dry_contact", "contact", ("gravity", "contact_elastic", "contact_damping"),
                (("release", "dry_flight"), ("settled", "stuck"))),
    SegmentSpec("dry_flight", "emergence", ("gravity",),
                (("surface", "rebound"), ("apex", "stuck"))),
)}
#: segment name -> {exit event: next segment or outcome}
EXITS: dict[str, dict[str, str]] = {name: dict(s.exits) for name, s in SEGMENTS.items()}


@dataclass(frozen=True)
class ImpactSetup:
    """Constants of one impact derived once from :class:`ImpactParams` (SI).

    Attributes
    ----------
    mass_kg, radius_m : float
        Granule mass (kg) and radius (m).
    stiffness_n_m1_5, damping_alpha, damping_n_s_m1_25 : float
        k'_el (N/m^1.5), α_d, and α_d sqrt(m k'_el) (N s/m^1.25) after resolving the options.
    layer_m, cutoff_m : float
        Film thickness h_s and lubrication cut-off gap h_r (m).
    rest_speed_m_s : float
        Speed below which the granule is at rest in the film (m/s).
    bridge : BridgeGeometry or None
        The toroidal bridge of interval IV (None on a dry wall).
    rupture_height_m, attraction_limit_m : float
        Rupture height from the rule and the height up to which the bridge attracts (m).
    carried_volume_m3 : float
        Liquid lifted with the granule in interval IV (m^3).
    hertz_overlap_m : float
        Undamped Hertz peak overlap (5 m v^2 / (4 k'_el))^(2/5), the contact's length scale (m).
    """

    params: ImpactParams
    mass_kg: float
    radius_m: float
    stiffness_n_m1_5: float
    damping_alpha: float
    damping_n_s_m1_25: float
    layer_m: float
    cutoff_m: float
    rest_speed_m_s: float
    bridge: BridgeGeometry | None
    rupture_height_m: float
    attraction_limit_m: float
    carried_volume_m3: float
    hertz_overlap_m: float
    #: the ledger forces switched on by the parameters (:meth:`enabled`), derived once
    active_forces: frozenset[str] = frozenset(FORCE_LEDGER)

    @property
    def dry(self) -> bool:
        """True for a dry wall."""
        return self.layer_m == 0.0

    def enabled(self, ledger_name: str) -> bool:
        """Whether a ledger force is switched on by the parameters."""
        if ledger_name in self.active_forces:
            return True
        if ledger_name not in FORCE_LEDGER:
            raise KeyError(ledger_name)
        return False

    @functools.cached_property
    def rise_speed_m_s(self) -> float | None:
        """:func:`rise_speed_bound`, derived once per impact."""
        return rise_speed_bound(self)

    @functools.cached_property
    def lubrication_bound_holds(self) -> bool:
        """Whether the no-escape event's lubrication bound applies (:func:`_lubrication_bound`):
        lubrication above the cut-off, and the buoyancy of the part that can be immersed, at
        most V_cap(h_s), never above the weight (always for ρ_p >= ρ_l) or switched off, so
        that the other forces only take energy on the way up. Derived once per impact."""
        lift = self.params.liquid.density_kg_m3 * F.immersed_cap_volume(self.layer_m,
                                                                         self.radius_m)
        return self.enabled("lubrication") and self.layer_m > self.cutoff_m and (
            lift <= self.mass_kg or not self.enabled("buoyancy"))

    def first_segment(self) -> str:
        """Name of the segment the impact starts in (t = 0, x = 0)."""
        if self.dry:
            return "dry_contact"
        if self.layer_m > self.cutoff_m and self.enabled("lubrication"):
            return "penetration_lubricated"
        return "penetration_below_cutoff"

    def origin_m(self, segment: SegmentSpec) -> float:
        """x of the segment's local y = 0 (m)."""
        return 0.0 if segment.phase == "bridge" else self.layer_m

    def length_scale_m(self, segment: SegmentSpec) -> float:
        """Length resolved by the absolute position tolerance of a segment (m)."""
        if segment.phase == "contact":
            return self.hertz_overlap_m
        if segment.phase == "bridge":
            # the meniscus radius R1 starts at about h_s / (1 + cos Θ): the bridge force
            # changes over that length first
            return min(self.radius_m, self.rupture_height_m, self.layer_m)
        return min(self.cutoff_m, self.radius_m)


def build_setup(params: ImpactParams) -> ImpactSetup:
    """Derive the per-impact constants (mass, k'_el, α_d, bridge geometry, rupture height)."""
    granule, contact = params.granule, params.contact
    mass, radius = granule.mass_kg, granule.radius_m
    k = contact.stiffness_n_m1_5
    if k is None:
        k = F.hertz_stiffness(contact.youngs_modulus_pa, contact.poisson_ratio, radius)
    alpha = contact.damping_alpha
    if alpha is None:
        alpha = damping_from_restitution(contact.dry_restitution, contact.end_rule)
    h_s = params.layer.thickness_m
    v0 = params.impact_velocity_m_s
    bridge = None
    rupture_m, limit = math.nan, math.nan
    if h_s > 0.0:
        bridge = BridgeGeometry(radius, pinned_wetted_angle(h_s, radius,
                                                            params.liquid.receding_angle_rad),
                                params.liquid.receding_angle_rad,
                                params.liquid.surface_tension_n_m)
        limit = attraction_limit_height(bridge) if params.liquid.surface_tension_n_m > 0.0 \
            and "capillary_pressure" not in params.disabled_forces else math.inf
        rupture_m = rule_rupture_height(params)
    # every field at once, without the frozen __init__'s object.__setattr__ per field (a
    # third of this function's work; tests/test_simulate/test_sim_stepper.py checks that
    # every field is set)
    setup = object.__new__(ImpactSetup)
    setup.__dict__.update(
        active_forces=enabled_forces(params),
        params=params, mass_kg=mass, radius_m=radius, stiffness_n_m1_5=k,
        damping_alpha=alpha, damping_n_s_m1_25=F.damping_constant(alpha, mass, k),
        layer_m=h_s, cutoff_m=params.layer.lubrication_cutoff_m,
        rest_speed_m_s=params.numerics.rest_fraction * v0,
        bridge=bridge, rupture_height_m=rupture_m, attraction_limit_m=limit,
        carried_volume_m3=entrained_volume_m3(params) if h_s > 0.0 else 0.0,
        hertz_overlap_m=(5.0 * mass * v0 * v0 / (4.0 * k)) ** 0.4)
    return setup


def enabled_forces(params: ImpactParams) -> frozenset[str]:
    """The ledger forces switched on by the parameters (no gravity: no gravity, buoyancy or
    carried liquid weight; no surface tension: no Eq 2 or Eq 3; and ``disabled_forces``)."""
    return _enabled_forces(params.gravity_m_s2 == 0.0, params.liquid.surface_tension_n_m == 0.0,
                           params.disabled_forces)


@functools.lru_cache(maxsize=64)
def _enabled_forces(no_gravity: bool, no_tension: bool,
                    disabled: frozenset[str]) -> frozenset[str]:
    out = set()
    for name, switch in FORCE_LEDGER.items():
        if no_gravity and name in ("gravity", "buoyancy", "liquid_gravity"):
            continue
        if no_tension and name in ("surface_tension", "capillary_pressure"):
            continue
        if switch not in disabled:
            out.add(name)
    return frozenset(out)


def force_terms(setup: ImpactSetup, segment: SegmentSpec) -> dict[str, ForceTerm]:
    """The segment's active forces as functions f(y, v) of the local state (N).

    They accept floats or arrays; a constant force is given as its value (a float).
    """
    p = setup.params
    liq = p.liquid
    g, R, m = p.gravity_m_s2, setup.radius_m, setup.mass_kg
    k, c = setup.stiffness_n_m1_5, setup.damping_n_s_m1_25
    theta = liq.advancing_angle_rad if segment.phase == "penetration" else liq.receding_angle_rad
    direction = 1.0 if segment.phase == "penetration" else -1.0
    origin = setup.origin_m(segment)
    terms: dict[str, ForceTerm] = {}
    for name in segment.forces:
        if not setup.enabled(name):
            continue
        if name == "gravity":
            terms[name] = F.particle_gravity(m, g)
        elif name == "buoyancy":
            terms[name] = lambda y, v: F.buoyancy(origin + y, R, liq.density_kg_m3, g)
        elif name == "surface_tension" and segment.phase == "bridge":
            assert setup.bridge is not None
            terms[name] = setup.bridge.surface_tension_force()
        elif name == "surface_tension":
            terms[name] = lambda y, v: F.surface_tension(origin + y, R, liq.surface_tension_n_m,
                                                         theta, direction)
        elif name == "drag":
            terms[name] = lambda y, v: F.drag(origin + y, v, R, liq.density_kg_m3,
                                              liq.viscosity_pa_s)
        elif name == "contact_elastic":
            terms[name] = lambda y, v: F.contact_elastic(y, k)
        elif name == "contact_damping":
            terms[name] = lambda y, v: F.contact_damping(y, v, c)
        elif name == "lubrication":
            terms[name] = lambda y, v: F.lubrication(-y, v, R, liq.viscosity_pa_s)
        elif name == "capillary_pressure":
            assert setup.bridge is not None
            terms[name] = lambda y, v, b=setup.bridge: b.capillary_pressure_force(-y)
        elif name == "liquid_gravity":
            terms[name] = F.liquid_gravity(setup.carried_volume_m3, liq.density_kg_m3, g)
        elif name == "bridge_viscous":
            assert setup.bridge is not None
            h_s, edge = setup.layer_m, setup.bridge.edge_rise_m
            terms[name] = lambda y, v: pitois_viscous_force(h_s - y, v, R, liq.viscosity_pa_s,
                                                            h_s - y + edge)
    return terms


def acceleration(setup: ImpactSetup, segment: SegmentSpec) -> Callable[[float, float], float]:
    """a(y, v) = (sum of the segment's forces) / m_p (m/s^2), as one fused float closure.

    See :mod:`simulate.fused_rhs`; it evaluates the same forces as :func:`force_terms`.
    """
    return fused_acceleration(setup, segment)


def restitution_lower_bound(damping_alpha: float) -> float:
    """A lower bound of the dry restitution coefficient of Hertz + Tsuji contact.

    The zero-overlap end's closed form e = exp(-π β / sqrt(1 - β²)), β = α_d / sqrt(5)
    (Antypov & Elliott 2011), 0 for β >= 1: the force-zero end stops the contact earlier,
    before the tensile tail takes more energy, so it returns at least this. Without gravity
    and drag the contact returns e v; the settled event is needed whenever that may be slow.
    """
    beta = damping_alpha / math.sqrt(5.0)
    if beta >= 1.0:
        return 0.0
    return math.exp(-math.pi * beta / math.sqrt(1.0 - beta * beta))


def _no_escape_event(setup: ImpactSetup, phase: str) -> Event:
    """Certain sticking (see the module docstring): whichever bound fires first.

    The event function is the smallest margin of the bounds that apply: the lubrication
    bound (momentum, N s), m (|v| - v_rise) of the rise bound (:func:`rise_speed_bound`) and,
    on the way down, the buoyancy barrier (:func:`_barrier_bound`, J). Each is negative
    exactly when its bound says the granule is stuck; the units differ, the sign is all
    that counts.
    """
    v_rise = setup.rise_speed_m_s
    # the rise bound folded into the lubrication bound's function (one call per step)
    bounds = [_lubrication_bound(setup, phase, v_rise)]
    if bounds[0] is None and v_rise is not None:
        m = setup.mass_kg
        bounds[0] = lambda y, v: m * ((v if v >= 0.0 else -v) - v_rise)
    if phase == "penetration":
        bounds.append(_barrier_bound(setup))
    active = [b for b in bounds if b is not None]
    if not active:
        return _new(Event, ("no_escape", lambda y, v: 1.0, -1, False, None, None, False, None))
    if len(active) == 1:
        return _new(Event, ("no_escape", active[0], -1, False, None, None, False, None))
    # the smallest margin, without builtin calls or a generator: this runs every step
    if len(active) == 2:
        first, second = active

        def smallest(y: float, v: float) -> float:
            a, b = first(y, v), second(y, v)
            return a if a < b else b

        return _new(Event, ("no_escape", smallest, -1, False, None, None, False, None))
    first, second, third = active

    def smallest3(y: float, v: float) -> float:
        a, b, c = first(y, v), second(y, v), third(y, v)
        a = a if a < b else b
        return a if a < c else c

    return _new(Event, ("no_escape", smallest3, -1, False, None, None, False, None))


def _barrier_bound(setup: ImpactSetup) -> Callable[[float, float], float] | None:
    """On the way down, a granule lighter than the liquid that cannot reach the wall (J).

    Every force but gravity and buoyancy resists the motion, so the granule reaches the
    wall only if ½ m v² + m g (h_s - x) >= U(h_s) - U(x), U the buoyancy's potential,
    U(h) = ρ_l g π (R h³/3 - h⁴/12) up to h = 2R and growing by ρ_l g (4/3) π R³ per metre
    beyond. Failing that it turns back in the film: stuck. The margin is combined with the
    creep condition ½ m (v² - v_t²) < 0, v_t = (F_b,max - m g) / c the buoyant terminal speed
    under the lubrication's least damping c = 6πηR²/h_s, so that the inertial part of the
    penetration stays in the trajectory. It ends the floats of light granules down to their
    buoyant equilibrium, which the explicit stepper crawls through. None for granules
    at least as dense as the liquid (no barrier) or without gravity or buoyancy.
    """
    p = setup.params
    g = p.gravity_m_s2
    if not (g > 0.0 and setup.enabled("gravity") and setup.enabled("buoyancy")) \
            or p.granule.density_kg_m3 >= p.liquid.density_kg_m3:
        return None
    m, r, h_s = setup.mass_kg, setup.radius_m, setup.layer_m
    rho_g = p.liquid.density_kg_m3 * g
    full = rho_g * 4.0 / 3.0 * math.pi * r**3
    top = rho_g * 4.0 / 3.0 * math.pi * r**4  # U(2R)

    def potential(h: float) -> float:
        if h >= 2.0 * r:
            return top + full * (h - 2.0 * r)
        return rho_g * math.pi * (r * h**3 / 3.0 - h**4 / 12.0)

    weight = m * g
    u_wall = potential(h_s)
    if setup.enabled("lubrication") and h_s > setup.cutoff_m:
        damping = 6.0 * math.pi * p.liquid.viscosity_pa_s * r * r / h_s
        creep2 = ((full - weight) / damping) ** 2
    else:
        creep2 = math.inf

    def barrier(y: float, v: float) -> float:
        x = h_s + y
        kinetic = 0.5 * m * v * v
        margin = kinetic + weight * (-y) - (u_wall - potential(x if x > 0.0 else 0.0))
        creeping = kinetic - 0.5 * m * creep2
        return margin if margin > creeping else creeping

    return barrier


def rise_speed_bound(setup: ImpactSetup) -> float | None:
    """Speed (m/s) below which a granule in the film can no longer reach the rupture height.

    For any density ratio. In the film the linear damping is at least the lubrication's
    c = 6πηR²/h_s (the gap is at most h_s) and the force driving the motion at most
    F = max(m g, F_b,max - m g) (gravity down, the buoyancy of the immersed granule less its
    weight up; surface tension, drag and lubrication resist), so the speed never exceeds
    max(|v|, F/c) again, apart from the energy F (h_r + δ_Hertz) gained twice below the
    cut-off and in contact, which returns no more than it receives. Above the film every
    force pulls down (gravity, the bridge, its liquid, its viscous stretching): reaching the
    rupture height s_rup takes the kinetic energy m g s_rup at the film surface. So once
    ½ m max(|v|, F/c)² + 2 F (h_r + δ_Hertz) < m g s_rup the granule is stuck. This ends the
    overdamped creeps (a light granule floating down to its buoyant equilibrium in a
    viscous film took 10^6 explicit steps). None when the bound cannot fire (no gravity, no
    lubrication, or F/c already enough to rise).
    """
    p = setup.params
    g = p.gravity_m_s2 if setup.enabled("gravity") else 0.0
    h_s, h_r = setup.layer_m, setup.cutoff_m
    if not g > 0.0 or not setup.enabled("lubrication") or not h_s > h_r \
            or not math.isfinite(setup.rupture_height_m):
        return None
    m, r = setup.mass_kg, setup.radius_m
    c = 6.0 * math.pi * p.liquid.viscosity_pa_s * r * r / h_s
    weight = m * g
    lift = p.liquid.density_kg_m3 * g * 4.0 / 3.0 * math.pi * r**3 if setup.enabled(
        "buoyancy") else 0.0
    drive = max(weight, lift - weight)
    need = weight * setup.rupture_height_m - 2.0 * drive * (h_r + setup.hertz_overlap_m)
    if not need > 0.0:
        return None
    v_rise = math.sqrt(2.0 * need / m)
    return v_rise if drive / c < v_rise else None


def sticking_certain_at_touch(setup: ImpactSetup) -> str:
    """Which bound proves, at first touch of the film (x = 0, v = the impact speed), that the
    granule sticks: ``"lubrication"``, ``"rise"``, ``"barrier"``, or ``""`` for none.

    The same bounds as the ``no_escape`` event (module docstring), without the creep
    condition that the event adds on the way down only to keep the inertial part of the
    penetration in the trajectory: each alone proves sticking. On the way down from x = 0
    (y = -h_s, gap h_s) the momentum never exceeds max(m v, h_s F m / c) (F = m g + 2πRγ,
    c = 6πηR²) and lubrication takes c ln(h_s / h_r) of it on the way out
    (:func:`_lubrication_bound`); the speed in the film never exceeds max(v, F/c) and
    rising to the rupture height needs more (:func:`rise_speed_bound`); or the buoyancy's
    potential cannot be climbed to the wall (:func:`_barrier_bound`, its margin at x = 0).
    :func:`simulate.integrate.simulate_impact` then returns e_n = 0 before integrating and
    integrates on first access to anything else (``tests/test_simulate/test_sim_verdict.py``
    checks on the stress draws that the integration always agrees).
    """
    if setup.dry or setup.first_segment() != "penetration_lubricated":
        return ""
    p = setup.params
    v0, h_s, h_r = p.impact_velocity_m_s, setup.layer_m, setup.cutoff_m
    m, r = setup.mass_kg, setup.radius_m
    if setup.lubrication_bound_holds:  # (:func:`_lubrication_bound`)
        c = 6.0 * math.pi * p.liquid.viscosity_pa_s * r * r
        pull = (m * p.gravity_m_s2 + 2.0 * math.pi * r * p.liquid.surface_tension_n_m) * m / c
        if max(m * v0, h_s * pull) < c * math.log(h_s / h_r):
            return "lubrication"
    v_rise = setup.rise_speed_m_s
    if v_rise is not None and v0 < v_rise:
        return "rise"
    barrier = _barrier_bound(setup)
    if barrier is not None and barrier_margin_at_touch(setup) < 0.0:
        return "barrier"
    return ""


def barrier_margin_at_touch(setup: ImpactSetup) -> float:
    """The buoyancy barrier's margin (J) at x = 0: ½ m v² + m g h_s - U(h_s) (see
    :func:`_barrier_bound`; U(0) = 0); < 0: the granule cannot reach the wall."""
    p = setup.params
    g, r, h_s = p.gravity_m_s2, setup.radius_m, setup.layer_m
    rho_g = p.liquid.density_kg_m3 * g
    if h_s >= 2.0 * r:
        u_wall = rho_g * 4.0 / 3.0 * math.pi * r**4 + rho_g * 4.0 / 3.0 * math.pi * r**3 * (
            h_s - 2.0 * r)
    else:
        u_wall = rho_g * math.pi * (r * h_s**3 / 3.0 - h_s**4 / 12.0)
    v0 = p.impact_velocity_m_s
    return 0.5 * setup.mass_kg * v0 * v0 + setup.mass_kg * g * h_s - u_wall


def _lubrication_bound(setup: ImpactSetup, phase: str, v_rise: float | None = None
                       ) -> Callable[[float, float], float] | None:
    """The lubrication bound (< 0: stuck for certain), or None where it does not hold.

    With ``v_rise`` (:func:`rise_speed_bound`) the function is the smaller of the two
    margins, the lubrication bound's and the rise bound's m (|v| - v_rise) (N s both).
    """
    if not setup.lubrication_bound_holds:
        return None
    p = setup.params
    m, r, h_s, h_r = setup.mass_kg, setup.radius_m, setup.layer_m, setup.cutoff_m
    c = 6.0 * math.pi * p.liquid.viscosity_pa_s * r * r
    rise = -math.inf if v_rise is None else v_rise  # -inf: a rise margin of +inf
    if phase == "penetration":
        loss = c * math.log(h_s / h_r)
        pull = (m * p.gravity_m_s2 + 2.0 * math.pi * r * p.liquid.surface_tension_n_m) * m / c

        def on_the_way_down(y: float, v: float) -> float:
            # < 0 when sticking is certain AND the motion is creeping (v < 2 F gap / c):
            # the inertial part of the penetration is kept for the record
            # (max(m v - 2 bound, max(m v, bound) - loss), without builtin calls)
            bound = -y * pull
            mv = m * v
            creep = mv - 2.0 * bound
            certain = (mv if mv > bound else bound) - loss
            margin = creep if creep > certain else certain
            risen = m * ((v if v >= 0.0 else -v) - rise)
            return margin if margin < risen else risen

        return on_the_way_down

    log = math.log

    def on_the_way_up(y: float, v: float) -> float:
        gap = -y if -y > h_r else h_r
        speed = v if v >= 0.0 else -v
        margin = m * speed - c * log(h_s / gap) if gap < h_s else 1.0
        risen = m * (speed - rise)
        return margin if margin < risen else risen

    return on_the_way_up


def exit_events(setup: ImpactSetup, segment: SegmentSpec, speed_m_s: float = math.inf,
                shared: dict[tuple[str, str], Event | None] | None = None) -> list[Event]:
    """The segment's exit events as :class:`simulate.stepper.Event` in local coordinates.

    ``speed_m_s``, the speed the segment starts with, leaves out the contact's ``settled``
    event where the granule is certain to leave the wall (it would cost every step).

    ``shared``, a dict kept for one impact, holds the events that depend only on the
    segment's phase (all but ``surface`` and ``settled``): the lubricated and the
    below-cut-off segment of an interval then build them once.

    ``smooth`` events (cut-off gap, wall contact, bridge attraction limit, rupture, the
    return to x = 0 of a dry impact) lie where the segment's own right-hand side is
    smooth: the step that crosses them is kept and the end state read from its dense
    output. The others (film surface, end of contact, film closing over the top) are
    reached by re-taking the step up to them.
    """
    if shared is None:
        shared = {}
    phase = segment.phase
    events: list[Event] = []
    for name, _ in segment.exits:
        if name in _PER_SEGMENT:
            event = _PER_SEGMENT[name](setup, segment, speed_m_s)
        else:
            key = (name, phase)
            if key in shared:
                event = shared[key]
            else:
                event = shared[key] = _PER_PHASE[name](setup, phase)
        if event is not None:
            events.append(event)
    return events


#: the events are built as tuple.__new__(Event, (name, func, direction, smooth, smooth_if,
#: y_level, graze, slope)), every field in order: a third of what Event(...)'s keyword
#: binding costs (an impact builds ~20; tests/test_simulate/test_sim_stepper.py checks the
#: order against Event's fields)
_new = tuple.__new__


def _direction(phase: str) -> int:
    """+1 for a level crossed going into the film (penetration), -1 coming out."""
    return 1 if phase == "penetration" else -1


def _cutoff_event(setup: ImpactSetup, phase: str) -> Event:
    h_r = setup.cutoff_m
    return _new(Event, ("cutoff", lambda y, v: y + h_r, _direction(phase), True, None, -h_r, False,
                        None))


def _wall_contact_event(setup: ImpactSetup, phase: str) -> Event:
    return _new(Event, ("wall_contact", lambda y, v: y, 1, True, None, 0.0, False, None))


def _release_event(setup: ImpactSetup, phase: str) -> Event:
    if setup.params.contact.end_rule != "force_zero":
        return _new(Event, ("release", lambda y, v: y, -1, False, None, 0.0, True, None))
    # F_c = -x_c^0.25 (k x_c^1.25 + c v): zero when k x_c^1.25 + c v = 0
    # the contact force is smooth beyond that while the overlap is positive: the step that
    # crosses it and still ends in contact is re-taken once, aimed just past it (not twice
    # from below)
    ratio = setup.damping_n_s_m1_25 / setup.stiffness_n_m1_5
    return _new(Event, ("release", lambda y, v: y * abs(y) ** 0.25 + ratio * v, -1, False,
                        lambda y, v: y > 0.0, None, True,
                        lambda y, v, dy, dv: 1.25 * abs(y) ** 0.25 * dy + ratio * dv))


def _surface_event(setup: ImpactSetup, segment: SegmentSpec, speed_m_s: float) -> Event:
    # a kink of the film forces (they vanish above the film); none in the dry flight
    h_s = setup.layer_m
    smooth = not set(segment.forces) & {"buoyancy", "surface_tension", "drag"}
    return _new(Event, ("surface", lambda y, v: y + h_s, -1, smooth, None, -h_s, False, None))


def _rest_event(setup: ImpactSetup, phase: str) -> Event:
    v_rest = setup.rest_speed_m_s
    return _new(Event, ("rest", lambda y, v: (v if v >= 0.0 else -v) - v_rest, -1, False, None,
                        None, False, None))


def _settled_event(setup: ImpactSetup, segment: SegmentSpec, speed_m_s: float) -> Event | None:
    # at rest pressed on the wall: slow, and the overlap within twice the static one under
    # gravity, (m g / k)^(2/3); at the turning point of a real bounce the overlap is far
    # larger (micrometres against nanometres), and without gravity nothing holds a granule
    # on the wall
    weight = setup.mass_kg * setup.params.gravity_m_s2 if setup.enabled("gravity") else 0.0
    two_static = 2.0 * (max(weight, 0.0) / setup.stiffness_n_m1_5) ** (2.0 / 3.0)
    e_low = restitution_lower_bound(setup.damping_alpha) \
        if setup.enabled("contact_damping") else 1.0
    leaving = e_low * speed_m_s
    if leaving * leaving > 100.0 * setup.params.gravity_m_s2 * two_static:
        # a contact that returns at least this speed leaves the wall with a kinetic energy
        # > 50 m g x the static overlap: it cannot settle there
        return None
    v_rest = setup.rest_speed_m_s

    def settled(y: float, v: float) -> float:
        # max(|v| - v_rest, y - two_static) without builtin calls: this runs every step
        slow = (v if v >= 0.0 else -v) - v_rest
        pressed = y - two_static
        return slow if slow > pressed else pressed

    return _new(Event, ("settled", settled, -1, False, None, None, False, None))


def _rupture_event(setup: ImpactSetup, phase: str) -> Event:
    s_rup = setup.rupture_height_m
    return _new(Event, ("rupture", lambda y, v: y + s_rup, -1, True, None, -s_rup, False, None))


def _immersed_event(setup: ImpactSetup, phase: str) -> Event | None:
    # the film closes over the granule's top (x = 2R): F_t's sqrt(2R - x) kink; the segment
    # restarts there so that no step straddles it
    direction = _direction(phase)
    top = 2.0 * setup.radius_m - (0.0 if phase == "bridge" else setup.layer_m)
    if direction > 0 and top > 0.0:
        return None  # going in, the wall (y = 0) comes first
    return _new(Event, ("immersed", lambda y, v: y - top, direction, False, None, top, False, None))


def _turn_event(setup: ImpactSetup, phase: str) -> Event | None:
    # Eq 2 against the motion has a kink where sin(Θ + α) changes sign, at
    # x = R (1 + cos Θ): the segment restarts there so that no step straddles it
    liquid = setup.params.liquid
    theta = liquid.advancing_angle_rad if phase == "penetration" else liquid.receding_angle_rad
    x_turn = setup.radius_m * (1.0 + math.cos(theta))
    if not setup.enabled("surface_tension") \
            or not 0.0 < x_turn < min(2.0 * setup.radius_m, setup.layer_m):
        return None  # (a film segment never goes deeper than the film)
    turn = x_turn - setup.layer_m
    return _new(Event, ("turn", lambda y, v: y - turn, _direction(phase), False, None, turn, False,
                        None))


def _equator_event(setup: ImpactSetup, phase: str) -> Event | None:
    # the drag's wetted cross-section (Eq 4) stops growing at x = R: a kink that a step
    # across it integrates with an error its estimate does not see (1.4e-6 of the work in a
    # fast impact of a small granule); the segment restarts there
    if not setup.enabled("drag") or not setup.layer_m > setup.radius_m:
        return None
    equator = setup.radius_m - setup.layer_m
    return _new(Event, ("equator", lambda y, v: y - equator, _direction(phase), False, None,
                        equator, False, None))


def _attraction_lost_event(setup: ImpactSetup, phase: str) -> Event:
    s_lim = setup.attraction_limit_m
    return _new(Event, ("attraction_lost", lambda y, v: y + s_lim, -1, True, None, -s_lim, False,
                        None))


def _apex_event(setup: ImpactSetup, phase: str) -> Event:
    # the upward motion ends (v: - -> +)
    return _new(Event, ("apex", lambda y, v: v, 1, False, None, None, False, None))


def _reversal_event(setup: ImpactSetup, phase: str) -> Event:
    # the downward motion ends (v: + -> -)
    return _new(Event, ("reversal", lambda y, v: v, -1, False, None, None, False, None))


#: exit event name -> its builder (setup, phase): the event depends on the phase alone
_PER_PHASE: dict[str, Callable[[ImpactSetup, str], Event | None]] = {
    "cutoff": _cutoff_event, "wall_contact": _wall_contact_event, "release": _release_event,
    "rest": _rest_event, "rupture": _rupture_event, "immersed": _immersed_event,
    "turn": _turn_event, "equator": _equator_event, "attraction_lost": _attraction_lost_event,
    "apex": _apex_event, "reversal": _reversal_event,
    "no_escape": _no_escape_event}
#: ... and those that depend on the segment's forces or its starting speed
_PER_SEGMENT: dict[str, Callable[[ImpactSetup, SegmentSpec, float], Event | None]] = {
    "surface": _surface_event, "settled": _settled_event}
