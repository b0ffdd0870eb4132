"""The driver: integrate one impact segment by segment (:func:`simulate_impact`).

Each segment (:mod:`simulate.phases`) is integrated by the float-only Dormand-Prince 5(4)
stepper (:mod:`simulate.stepper`) until its first exit event; the event names the next
segment or the outcome. Work is bounded: ``numerics.max_steps`` steps over the whole impact
and ``numerics.max_time_s`` of simulated time, so a call never hangs; failure is reported
as ``status = -1`` on the result, not raised.

Examples
--------
>>> from simulate.params import ImpactParams
>>> r = simulate_impact(ImpactParams.paper_default().replace(layer_thickness_m=0.0))
>>> round(r.e_n, 3)
0.738
"""

from __future__ import annotations

import math
from collections.abc import Callable

from simulate.energy import SegmentRecord
from simulate.params import ImpactParams
from simulate.phases import (EXITS, OUTCOMES, SEGMENTS, ImpactSetup, SegmentSpec, acceleration,
                             build_setup, exit_events, sticking_certain_at_touch)
from simulate.results import SimulationResult
from simulate.stepper import C3, C4, C5, Event, SegmentRun, integrate_segment


#: a step approaching the wall through the lubricating film closes at most this part of the gap
LUBRICATED_APPROACH_FRACTION = 0.5
#: ... growing like rtol^(1/6) (the step's local error in the 1/gap force grows like the
#: fraction to the sixth) above rtol 1e-6, up to this part (loose tolerances take fewer
#: steps to the wall; at rtol <= 1e-6 the steps are the same as with 0.5)
LUBRICATED_APPROACH_MAX = 0.6
#: a step leaving the wall in contact covers at most this part of the overlap (at its speed)
RELEASE_APPROACH_FRACTION = 0.9
#: the first step of a smooth segment is at most this many times the time to cross its
#: length scale (the stepper's estimate usually picks less)
FIRST_STEP_CROSSINGS = 2.0


def simulate_impact(params: ImpactParams) -> SimulationResult:
    """Simulate one granule impact on a (wet) wall, paper Eq (1)-(11).

    Parameters
    ----------
    params : ImpactParams
        All inputs (SI); see :meth:`ImpactParams.paper_default`.

    Returns
    -------
    SimulationResult
        e_n, stuck flag, event times, dense solution, energy ledger, solver statistics.
    """
    if not isinstance(params, ImpactParams):
        raise TypeError(f"simulate_impact expects ImpactParams, got {type(params).__name__}")
    setup = build_setup(params)
    if sticking_certain_at_touch(setup):
        return _deferred_stuck(setup)
    records, outcome, failure = _run_segments(setup)
    return _assemble(setup, records, outcome, failure)


#: the fields of a result that need the integration (the rest follows from the verdict)
_DEFERRED_FIELDS = frozenset((
    "t_wall_contact_s", "t_wall_release_s", "t_emerge_s", "t_end_s", "phases", "t_events",
    "message", "nfev", "nsteps", "nrejected", "records"))


class DeferredStuckResult(SimulationResult):
    """A :class:`SimulationResult` of an impact whose sticking is certain at first touch
    (:func:`simulate.phases.sticking_certain_at_touch`): e_n = 0, ``stuck`` and ``status``
    are known without integrating; the first access to anything that needs the trajectory
    (event times, phases, statistics, records, and through them the ledger and the dense
    solution) integrates the impact as usual and fills those fields in."""

    def __getattr__(self, name: str) -> object:
        # only called for attributes not set yet: the deferred fields
        if name not in _DEFERRED_FIELDS or "setup" not in self.__dict__:
            raise AttributeError(name)
        setup = self.__dict__["setup"]
        records, outcome, failure = _run_segments(setup)
        full = _assemble(setup, records, outcome, failure)
        for field_name in _DEFERRED_FIELDS:
            object.__setattr__(self, field_name, getattr(full, field_name))
        if full.status != self.status:  # the bound was wrong, or the integration failed
            object.__setattr__(self, "status", full.status)
        return self.__dict__[name]


def _deferred_stuck(setup: ImpactSetup) -> SimulationResult:
    """The result of a certain sticking, the integration deferred to first access."""
    params = setup.params
    v_impact = params.impact_velocity_m_s
    result = object.__new__(DeferredStuckResult)
    known = dict(
        params=params, e_n=0.0, stuck=True, v_impact_m_s=v_impact, v_rebound_m_s=0.0,
        t_rupture_s=math.nan, rupture_height_m=math.nan, rupture_rule="",
        attraction_limit_m=setup.attraction_limit_m,
        kinetic_impact_j=0.5 * setup.mass_kg * v_impact**2, kinetic_rebound_j=0.0, status=1,
        setup=setup)
    for key, value in known.items():
        object.__setattr__(result, key, value)
    return result


def _run_segments(setup: ImpactSetup) -> tuple[list[SegmentRecord], str, str]:
    """Chain the segments; returns the records, the outcome and a failure text ("" if none)."""
    num = setup.params.numerics
    v_impact = setup.params.impact_velocity_m_s
    name = setup.first_segment()
    t, x, v = 0.0, 0.0, v_impact
    records: list[SegmentRecord] = []
    steps_left = num.max_steps
    rtol, max_time, atol_v = num.rtol, num.max_time_s, num.rtol * v_impact
    # what a segment needs (events, the fused acceleration, the step bound) is built once
    # per impact: a segment restarted at a kink (turn, equator, immersed) reuses it, and the
    # two segments of an interval share the events that depend on the interval alone
    built: dict[str, tuple] = {}
    shared: dict = {}
    while True:
        spec = SEGMENTS[name]
        if name == "bridge" and not setup.attraction_limit_m > 0.0:
            spec = SEGMENTS["bridge_stretched"]  # the toroidal bridge never attracts
        if name == "dry_flight":  # gravity alone: in closed form, nothing to build
            y = x - setup.origin_m(spec)
            if y <= 0.0:
                return records, "rebound", ""  # zero-overlap release: already back at x = 0
            accel = setup.params.gravity_m_s2 if setup.enabled("gravity") else 0.0
            run = free_flight(accel, t, y, v, num.max_time_s)
            records.append(SegmentRecord(spec, setup.origin_m(spec), run))
            return records, ("stuck" if run.event != "surface" else "rebound"), ""
        parts = built.get(spec.name)
        if parts is None:
            # (the contact's events depend on its starting speed; it starts once per impact)
            parts = built[spec.name] = _build(setup, spec, abs(v), shared)
        origin, scale, events, escape, acc, bound = parts
        y = x - origin
        if escape is not None and escape(y, v) < 0.0:
            # sticking is already certain at the start of this segment
            records.append(SegmentRecord(spec, origin, SegmentRun(
                t_origin=t, y_end=y, v_end=v, event="no_escape", status="event")))
            return records, "stuck", ""
        first, estimate = _first_step(setup, spec.phase, y, v, scale)
        run = integrate_segment(
            acc, t, y, v, events=events, t_stop=max_time, rtol=rtol, atol_y=rtol * scale,
            atol_v=atol_v, first_step=first, max_steps=steps_left, step_bound=bound,
            estimate_first_step=estimate)
        records.append(SegmentRecord(spec, origin, run))
        steps_left -= run.nsteps + run.nrejected
        if run.status == "time_limit":
            return records, "stuck", ""
        if run.status != "event":
            return records, "stuck", (f"{run.status} in segment {spec.name} at t = "
                                      f"{run.t_end:.6g} s")
        nxt = EXITS[spec.name][run.event]  # type: ignore[index]
        if nxt in OUTCOMES:
            return records, nxt, ""
        y_end = run.y_end
        if nxt == spec.name:
            # a restart at a kink (the film closing over the top, Eq 2's turn, the
            # equator): start exactly on the level, so that its event cannot fire again
            level = next(ev.y_level for ev in events if ev.name == run.event)
            y_end = y_end if level is None else level
        name, t, x, v = nxt, run.t_end, origin + y_end, run.v_end


#: a function of the local state (y, v)
StateFunction = Callable[[float, float], float]


def _build(setup: ImpactSetup, spec: SegmentSpec, speed: float, shared: dict) -> tuple[
        float, float, list[Event], StateFunction | None, StateFunction, StateFunction | None]:
    """What a segment needs: its origin and length scale (m), exit events, the no-escape
    bound (None if it has none), the fused acceleration and the step bound.

    ``speed``: the speed it starts with (m/s); ``shared``: the impact's events shared
    between the segments of an interval (:func:`simulate.phases.exit_events`).
    """
    events = exit_events(setup, spec, speed, shared)
    escape = None
    for ev in events:
        if ev.name == "no_escape":
            escape = ev.func
            break
    return (setup.origin_m(spec), setup.length_scale_m(spec), events, escape,
            acceleration(setup, spec), _step_bound(setup, spec))


def free_flight(accel: float, t0: float, y: float, v: float, t_stop: float) -> SegmentRun:
    """The dry impact's flight from the release back to x = 0 in closed form.

    Only gravity acts (``accel``, m/s^2, constant): y(τ) = y + v τ + a τ²/2 reaches y = 0 at
    τ = 2y / (-v + sqrt(v² - 2 a y)) with v_R = -sqrt(v² - 2 a y) (event ``surface``), or
    turns at τ = -v / a before (``apex``: it cannot leave, stuck). Stored as one
    Dormand-Prince step with the stages of a constant acceleration: its quartic dense output
    and the ledger's quadrature are exact for the parabola, as the stepper's one step was
    (to rounding); no right-hand side is evaluated.
    """
    run = SegmentRun(t_origin=t0)
    disc = v * v - 2.0 * accel * y
    if v < 0.0 and disc >= 0.0:
        root = math.sqrt(disc)
        h, y_end, v_end, event = 2.0 * y / (root - v), 0.0, -root, "surface"
    elif v < 0.0 and accel > 0.0:
        h = -v / accel
        y_end, v_end, event = y + 0.5 * v * h, 0.0, "apex"
    else:  # not moving up (cannot happen after a release): it stays on the wall
        h, y_end, v_end, event = 0.0, y, v, "apex"
    if t0 + h > t_stop:  # pragma: no cover - a flight beyond the time limit
        run.tau_end, run.y_end, run.v_end, run.status = 0.0, y, v, "time_limit"
        return run
    if h > 0.0:
        v_end_step = v + h * accel  # the stages' velocities v + c_i h a, c = C3, C4, C5, 1, 1
        run.steps.append((0.0, h, y, v, v, v + C3 * h * accel, v + C4 * h * accel,
                          v + C5 * h * accel, v_end_step, v_end_step,
                          accel, accel, accel, accel, accel, accel))
        run.nsteps = 1
    run.tau_end, run.y_end, run.v_end = h, y_end, v_end
    run.event, run.status = event, "event"
    return run


def _step_bound(setup: ImpactSetup, spec: SegmentSpec) -> Callable[[float, float], float] | None:
    """Largest step (s) as a function of the state, or None for no bound.

    Approaching the wall with lubrication (local y = -gap, v > 0), a step may close at
    most LUBRICATED_APPROACH_FRACTION of the gap: no stage gets near the 1/gap singularity,
    and the controller does not grow the step into it and reject (as the shrinking gap
    otherwise makes it do every few steps).

    Leaving the wall in contact (y = overlap, v < 0) with the force-zero end, a step may
    cover at most RELEASE_APPROACH_FRACTION of the overlap at the current speed: the
    contact ends at a positive overlap, and a step that reached zero overlap, where the
    contact's x^0.25 damping switches off, would be rejected (two of the contact's
    rejections at rtol 1e-4 were there). Ending at zero overlap: :func:`_zero_overlap_bound`.

    Penetrating a film thicker than the granule, the steps close in on x = 2R (where the
    film closes over the top) the same way: 0.9 of the distance plus 0.1 rtol^(2/3) R.
    """
    if spec.phase == "contact":
        if setup.params.contact.end_rule != "force_zero" or not setup.damping_alpha > 0.0 \
                or not setup.enabled("contact_damping"):
            return _zero_overlap_bound(setup, setup.length_scale_m(spec))
        frac_out = RELEASE_APPROACH_FRACTION

        def leaving(y: float, v: float) -> float:
            return frac_out * y / -v if v < 0.0 else math.inf

        return leaving
    if spec.phase != "penetration":
        return None
    lubricated = "lubrication" in spec.forces and setup.enabled("lubrication")
    top = 2.0 * setup.radius_m - setup.layer_m  # y where the film closes over the granule
    closing = top < 0.0 and setup.enabled("surface_tension")
    if not lubricated and not closing:
        return None
    frac = min(LUBRICATED_APPROACH_MAX, max(LUBRICATED_APPROACH_FRACTION, (
        LUBRICATED_APPROACH_FRACTION * (setup.params.numerics.rtol / 1e-6) ** (1.0 / 6.0)))) \
        if lubricated else math.inf
    reach = 0.1 * setup.params.numerics.rtol ** (2.0 / 3.0) * setup.radius_m
    if not closing:
        top = math.inf

    def bound(y: float, v: float) -> float:
        if not v > 0.0:
            return math.inf
        gap = frac * -y
        # approaching the top (x = 2R), where Eq 2 vanishes like sqrt(2R - x): close in
        # geometrically, crossing by at most `reach` (a singular point, as the release)
        left = top - y
        near = RELEASE_APPROACH_FRACTION * left + reach if left > 0.0 else math.inf
        return (gap if gap < near else near) / v

    return bound


def _zero_overlap_bound(setup: ImpactSetup,
                        scale: float) -> Callable[[float, float], float]:
    """Step bound of a contact that ends at zero overlap (s).

    Leaving the wall (y = overlap > 0, v < 0) a step covers at most 0.9 of the overlap
    plus the length ℓ = 0.1 (rtol / α_d)^0.8 δ (δ the contact's length scale; the first
    step of a contact is sized alike), (0.9 y + ℓ) / |v|: the steps close in on the release
    geometrically and cross it by at most about ℓ. The release is a singular point like the
    start (the Tsuji term's x_c^0.25), whose error the embedded estimate misjudges (a
    residual of 1.5e-6 of the work at 42 m/s); and a step that ends past the release ends
    off the wall, so a flight off the wall (a soft contact deep under gravity at a slow
    impact, far longer than its flight) is seen at the step's end and not jumped over.
    """
    rtol = setup.params.numerics.rtol
    reach = 0.1 * (rtol / max(setup.damping_alpha, 1e-3)) ** 0.8 * scale
    frac = RELEASE_APPROACH_FRACTION

    def leaving(y: float, v: float) -> float:
        return (frac * (y if y > 0.0 else 0.0) + reach) / -v if v < 0.0 else math.inf

    return leaving


def _first_step(setup: ImpactSetup, phase: str, y: float, v: float,
                scale: float) -> tuple[float, bool]:
    """Initial step of a segment (s), and whether the stepper may estimate a smaller one.

    At first wall contact the Tsuji term makes v(t) = v0 - K t^1.25 + ..., which no
    polynomial step represents and whose error the embedded estimate misjudges on a step
    starting at t = 0: that step must be small enough that its true error,
    ~ α_d (h/T)^1.25 v0 (T = overlap scale / v0), is about rtol: h = (rtol/α_d)^0.8 T, at
    most 1e-2 T (a tenth of that before issue 13's speed work: one step more per contact for
    the same measured e_n errors, benchmarks/results/simulator_work_precision.md). At first touch of the
    film the surface tension's sqrt(x) start is treated alike. Elsewhere the right-hand
    side is smooth at the start and the stepper estimates the step from it
    (:func:`simulate.stepper.integrate_segment`, ``estimate_first_step``), at most
    FIRST_STEP_CROSSINGS times the time to cross the segment's length scale: a short
    segment (below the cut-off) is then crossed in one step.
    """
    speed = max(abs(v), setup.rest_speed_m_s, 1e-12)
    rtol = setup.params.numerics.rtol
    if phase == "contact":
        singular = (rtol / max(setup.damping_alpha, 1e-3)) ** 0.8
        return min(singular, 1e-2) * scale / speed, False
    usual = FIRST_STEP_CROSSINGS * max(abs(y), scale) / speed
    sqrt_start = y == -setup.layer_m if phase == "penetration" else (
        phase == "emergence" and y == 2.0 * setup.radius_m - setup.layer_m)
    if sqrt_start and setup.enabled("surface_tension"):
        # F_t ~ 2 π R γ sqrt(2 x / R) at first touch (and likewise in sqrt(2R - x) where the
        # granule's top leaves the film): Δv error ~ (F/m) h (v h / R)^0.5
        p = setup.params
        force = 2.0 * math.pi * setup.radius_m * max(p.liquid.surface_tension_n_m, 1e-12)
        accel = force / setup.mass_kg * math.sqrt(2.0 * speed / setup.radius_m)
        return min(0.1 * max(abs(y), scale) / speed,
                   0.1 * (rtol * speed / accel) ** (2.0 / 3.0)), False
    return usual, True


def _assemble(setup: ImpactSetup, records: list[SegmentRecord], outcome: str,
              failure: str) -> SimulationResult:
    """The result of a run; its event times, intervals, statistics and message are derived
    from the records on first access (:meth:`SimulationResult.summarised_later`)."""
    params = setup.params
    m = setup.mass_kg
    v_impact = params.impact_velocity_m_s
    stuck = outcome == "stuck"
    # every force but gravity and buoyancy takes energy, and those two do no net work
    # between leaving x = 0 and returning above it: |v_R| <= v exactly, so a rebound faster
    # than the impact is integration error (1 + 6e-9 undamped at rtol 1e-9) and is clamped
    v_rebound = 0.0 if stuck else min(max(-records[-1].run.v_end, 0.0), v_impact)
    ruptured = not stuck and not setup.dry
    return SimulationResult.summarised_later(
        outcome, failure, params=params, e_n=v_rebound / v_impact, stuck=stuck,
        v_impact_m_s=v_impact, v_rebound_m_s=v_rebound,
        rupture_height_m=setup.rupture_height_m if ruptured else math.nan,
        rupture_rule=params.rupture.rule if ruptured else "",
        attraction_limit_m=setup.attraction_limit_m, kinetic_impact_j=0.5 * m * v_impact**2,
        kinetic_rebound_j=0.5 * m * v_rebound**2,
        status=-1 if failure else (1 if stuck else 0), setup=setup, records=tuple(records))
