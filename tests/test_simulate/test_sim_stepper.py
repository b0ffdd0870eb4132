"""The Dormand-Prince stepper's event handling against exact solutions (compiled and Python).

A harmonic oscillator y'' = -ω² y, y(0) = 0, y'(0) = A ω has y = A sin ωt: the time it
reaches a level b < A is asin(b / A) / ω exactly. And the end of contact of a dry impact.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.phases import SEGMENTS, build_setup, exit_events
from simulate.stepper import Event, integrate_segment
from test_sim_native import each_code  # noqa: F401 (the fixture)

#: every test here runs on the compiled stepper and on its Python reference
pytestmark = pytest.mark.usefixtures("each_code")

OMEGA, AMPLITUDE, LEVEL = 2.0 * math.pi * 1e3, 1e-3, 0.6e-3
T_EXACT = math.asin(LEVEL / AMPLITUDE) / OMEGA


def _oscillator(event: Event, rtol: float):
    return integrate_segment(lambda y, v: -OMEGA * OMEGA * y, 0.0, 0.0, AMPLITUDE * OMEGA,
                             events=[event], t_stop=1.0, rtol=rtol, atol_y=rtol * AMPLITUDE,
                             atol_v=rtol * AMPLITUDE * OMEGA, first_step=1e-5,
                             max_steps=10000)


@pytest.mark.parametrize("smooth", [True, False])
def test_position_event_by_newton_equals_regula_falsi_and_exact(smooth: bool) -> None:
    by_func = _oscillator(Event("level", lambda y, v: y - LEVEL, 1, smooth=smooth), 1e-10)
    by_level = _oscillator(Event("level", lambda y, v: y - LEVEL, 1, smooth=smooth,
                                 y_level=LEVEL), 1e-10)
    assert by_func.event == by_level.event == "level"
    # the same root of the same quartic: agree to rounding (1e-12 of the time)
    assert by_level.t_end == pytest.approx(by_func.t_end, rel=1e-12, abs=0.0)
    # the integration's own error at rtol 1e-10: the event time to 1e-8 relative
    assert by_level.t_end == pytest.approx(T_EXACT, rel=1e-8)
    assert by_level.y_end == pytest.approx(LEVEL, rel=1e-8)


def test_release_step_is_retaken_once_and_no_contact_step_is_rejected() -> None:
    p = ImpactParams.paper_default().replace(layer_thickness_m=0.0)
    for rtol in (1e-4, 1e-6, 1e-9):
        r = simulate_impact(p.replace(rtol=rtol))
        run = r.records[0].run
        assert r.records[0].spec.name == "dry_contact" and run.event == "release"
        # 1 evaluation at the start, 6 per step tried, 6 for the one re-take of the step
        # that crosses the zero of the contact force (aimed just past it)
        assert run.nfev == 1 + 6 * (run.nsteps + run.nrejected) + 6
        # the step bound keeps every contact step inside the overlap on the way out, where
        # the steps that reached zero overlap (x^0.25 damping switched off) were rejected
        # (2 rejections at rtol 1e-4 without it); none is rejected now
        assert run.nrejected == 0, rtol
        # the force-zero end is still where it belongs (T1b with gravity, anchors 7)
        assert r.e_n == pytest.approx(0.73819, abs=1e-4)


def test_events_built_field_by_field_match_their_fields() -> None:
    # simulate.phases builds its events as tuple.__new__(Event, (...)) with every field in
    # order (cheaper than Event(...)'s keyword binding): that order is Event's
    assert Event._fields == ("name", "func", "direction", "smooth", "smooth_if", "y_level",
                             "graze", "slope")
    setup = build_setup(ImpactParams.paper_default().replace(layer_thickness_m=1e-3))
    for spec in SEGMENTS.values():
        if spec.name.startswith("dry"):
            continue
        for ev in exit_events(setup, spec, 2.0):
            assert isinstance(ev, Event) and ev.name in dict(spec.exits)
            assert ev.direction in (-1, 1) and isinstance(ev.smooth, bool)
            assert isinstance(ev.graze, bool) and callable(ev.func)
            assert ev.y_level is None or isinstance(ev.y_level, float)
            if ev.y_level is not None and math.isfinite(ev.y_level):  # func is y - level
                assert ev.func(ev.y_level + 1e-6, 0.3) > 0.0 > ev.func(ev.y_level - 1e-6, 0.3)


def test_setup_and_result_built_without_their_init_have_every_field() -> None:
    # build_setup and the integrator fill the frozen dataclasses' __dict__ at once
    for layer in (0.0, 1e-4, 1e-3):
        p = ImpactParams.paper_default().replace(layer_thickness_m=layer)
        setup = build_setup(p)
        assert {f.name for f in dataclasses.fields(setup)} <= set(vars(setup))
        r = simulate_impact(p)
        for f in dataclasses.fields(r):  # the summary fields derived on first access
            getattr(r, f.name)
        assert {f.name for f in dataclasses.fields(r)} <= set(vars(r))
        assert "_summary_of" not in vars(r)
