"""The Dormand-Prince stepper (simulate.stepper) held to the standard of scipy's solver tests.

The tableau's order conditions (exactly, in rationals), the embedded error estimate against
the true local error, the order of the dense output, the step limit and the step bound, and
agreement with :func:`scipy.integrate.solve_ivp` (RK45: the same method) on random smooth
problems, event times included. Problems are written as y'' = a(y, v), the stepper's form.
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import RK45, solve_ivp

from simulate import stepper as S
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.stepper import Event, SegmentRun, dense_increment, integrate_segment
from test_sim_native import each_code  # noqa: F401 (the fixture)

#: every test here runs on the compiled stepper and on its Python reference
pytestmark = pytest.mark.usefixtures("each_code")

# ---------------------------------------------------------------------------------------
# the tableau as exact rationals, recovered from the module's floats


def _exact(x: float) -> Fraction:
    """The rational with denominator <= 10^6 that the float x rounds (the Dormand-Prince
    coefficients' denominators are at most 339200: two such rationals lie at least
    1e-12 apart, far more than the float's rounding, so the recovery is unique)."""
    q = Fraction(x).limit_denominator(10**6)
    assert float(q) == x, x  # the float is that rational, correctly rounded
    return q


ZERO = Fraction(0)
#: stages 1..7 (index 0..6); row 7 is the FSAL stage at the step end
A = [[ZERO] * 7 for _ in range(7)]
A[1][0] = _exact(S.A21)
A[2][:2] = map(_exact, (S.A31, S.A32))
A[3][:3] = map(_exact, (S.A41, S.A42, S.A43))
A[4][:4] = map(_exact, (S.A51, S.A52, S.A53, S.A54))
A[5][:5] = map(_exact, (S.A61, S.A62, S.A63, S.A64, S.A65))
B = [_exact(S.B1), ZERO, _exact(S.B3), _exact(S.B4), _exact(S.B5), _exact(S.B6), ZERO]
A[6] = list(B)  # first same as last: the 7th stage is the derivative at the step end
C = [ZERO, *map(_exact, (S.C2, S.C3, S.C4, S.C5)), Fraction(1), Fraction(1)]
E = [_exact(S.E1), ZERO, *map(_exact, (S.E3, S.E4, S.E5, S.E6, S.E7))]


@functools.cache
def _trees(order: int) -> tuple[tuple, ...]:
    """The rooted trees with ``order`` nodes, each a sorted tuple of its subtrees."""
    if order == 1:
        return ((),)
    found: set[tuple] = set()

    def grow(children: tuple, left: int) -> None:
        if left == 0:
            found.add(tuple(sorted(children)))
            return
        for k in range(1, left + 1):
            for sub in _trees(k):
                grow(children + (sub,), left - k)

    grow((), order - 1)
    return tuple(sorted(found))


def _order(tree: tuple) -> int:
    return 1 + sum(_order(sub) for sub in tree)


def _density(tree: tuple) -> int:
    """γ(t) = |t| Π γ(subtree): the exact solution's weight of the tree is 1 / γ(t)."""
    return _order(tree) * math.prod(_density(sub) for sub in tree)


def _stage_weights(tree: tuple) -> list[Fraction]:
    """Φ_i(t) = Π_subtrees Σ_j a_ij Φ_j(subtree), for every stage i."""
    out = [Fraction(1)] * 7
    for sub in tree:
        inner = _stage_weights(sub)
        out = [out[i] * sum(A[i][j] * inner[j] for j in range(7)) for i in range(7)]
    return out


def _weight(b: list[Fraction], tree: tuple) -> Fraction:
    return sum(bi * phi for bi, phi in zip(b, _stage_weights(tree), strict=True))


def test_tableau_is_scipys_rk45() -> None:
    # the same method as solve_ivp's RK45, coefficient for coefficient (same floats)
    assert list(RK45.C) == [float(c) for c in C[:6]]
    assert RK45.A.shape == (6, 5)
    assert [list(row) for row in RK45.A] == [[float(a) for a in row[:5]] for row in A[:6]]
    assert list(RK45.B) == [float(b) for b in B[:6]]
    assert list(RK45.E) == [float(e) for e in E]
    # the dense output: scipy's P without its zero row of stage 2
    assert not RK45.P[1].any()
    assert np.array_equal(RK45.P[[0, 2, 3, 4, 5, 6]], S.P_MATRIX)


def test_tableau_consistency() -> None:
    # c_i = Σ_j a_ij (the stages sample the right times), explicit (a_ij = 0 for j >= i)
    for i in range(7):
        assert sum(A[i]) == C[i], i
        assert all(a == 0 for a in A[i][i:]), i


def test_rooted_trees_up_to_order_six() -> None:
    # 1, 1, 2, 4, 9, 20 trees (OEIS A000081): the conditions below are all of them
    assert [len(_trees(n)) for n in range(1, 7)] == [1, 1, 2, 4, 9, 20]


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_solution_weights_meet_every_order_condition_up_to_five(order: int) -> None:
    # exactly (rationals): Σ b_i Φ_i(t) = 1 / γ(t) for every tree of this order
    for tree in _trees(order):
        assert _weight(B, tree) == Fraction(1, _density(tree)), tree


def test_solution_is_of_order_five_exactly() -> None:
    missed = [t for t in _trees(6) if _weight(B, t) != Fraction(1, _density(t))]
    assert missed  # Dormand-Prince 5(4) is not of order 6


def test_embedded_weights_are_of_order_four_exactly() -> None:
    # the error estimate h Σ E_i k_i is the difference of the 5th-order solution and the
    # embedded 4th-order one: E is orthogonal to every tree up to order 4 (then b - E has
    # order 4 like b), and not to all of order 5 (the estimate is O(h^5), not smaller)
    embedded = [b - e for b, e in zip(B, E, strict=True)]
    for order in range(1, 5):
        for tree in _trees(order):
            assert _weight(E, tree) == 0, tree
            assert _weight(embedded, tree) == Fraction(1, _density(tree)), tree
    assert any(_weight(embedded, t) != Fraction(1, _density(t)) for t in _trees(5))
    assert sum(E) == 0 and E[6] != 0  # uses the FSAL stage


def test_dense_output_conditions() -> None:
    # b_i(σ) = Σ_k P_ik σ^(k+1): continuous (b_i(1) = b_i: the interpolant ends on the
    # step's solution) and of order 4 for all σ: Σ_i b_i(σ) Φ_i(t) = σ^|t| / γ(t) for
    # |t| <= 4, i.e. Σ_i P_ik Φ_i(t) = [k + 1 = |t|] / γ(t). P's entries are ratios of
    # 11-digit integers, not recoverable as rationals: checked in floats, to 1e-14 (the
    # sums have entries up to ~10, rounding ~1e-15 each)
    p = np.zeros((7, 4))
    p[[0, 2, 3, 4, 5, 6]] = S.P_MATRIX
    assert p.sum(axis=1) == pytest.approx([float(b) for b in B], abs=1e-14)
    for order in range(1, 5):
        for tree in _trees(order):
            phi = np.array([float(x) for x in _stage_weights(tree)])
            expected = np.zeros(4)
            expected[order - 1] = 1.0 / _density(tree)
            assert phi @ p == pytest.approx(expected, abs=1e-14), tree


# ---------------------------------------------------------------------------------------
# smooth problems with known solutions: y'' = a(y, v), (y, v)(t) exact

PROBLEMS = {
    # harmonic oscillator from a general phase: y = 0.3 cos t + sin t
    "harmonic": (lambda y, v: -y, 0.3, 1.0,
                 lambda t: (0.3 * math.cos(t) + math.sin(t), math.cos(t) - 0.3 * math.sin(t))),
    # nonlinear in y, blowing up at t = 1: y = 1 / (1 - t)
    "cubic": (lambda y, v: 2.0 * y**3, 1.0, 1.0, lambda t: (1.0 / (1.0 - t), (1.0 - t)**-2)),
    # nonlinear in v: y = e^t
    "v_squared": (lambda y, v: v * v / y, 1.0, 1.0, lambda t: (math.exp(t), math.exp(t))),
    # damped (ζ = 0.25): y = e^(-t/4) sin(ω t) / ω, ω = sqrt(15)/4
    "damped": (lambda y, v: -y - 0.5 * v, 0.0, 1.0,
               lambda t: (math.exp(-t / 4) * math.sin(0.968245836551854 * t) / 0.968245836551854,
                          math.exp(-t / 4) * (math.cos(0.968245836551854 * t)
                                              - math.sin(0.968245836551854 * t)
                                              / (4 * 0.968245836551854)))),
}


def _one_step(name: str, h: float) -> tuple[SegmentRun, float, float]:
    """One accepted step of size h from the exact start (tolerances so loose that it is
    accepted as tried; t_stop = h ends the segment there)."""
    acc, y0, v0, _ = PROBLEMS[name]
    run = integrate_segment(acc, 0.0, y0, v0, events=[], t_stop=h, rtol=1.0, atol_y=1.0,
                            atol_v=1.0, first_step=h, max_steps=10)
    assert run.status == "time_limit" and run.nsteps == 1 and run.nrejected == 0
    return run, y0, v0


def _slope(hs: list[float], errors: list[float]) -> float:
    return float(np.polyfit(np.log(hs), np.log(errors), 1)[0])


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_error_estimate_is_conservative(name: str) -> None:
    # The estimate is the 4th-order embedded solution's error, O(h^5); the step advances
    # the 5th-order one (local extrapolation), whose true error is O(h^6): the estimate
    # exceeds the true local error, by a factor ~1/h (measured 2.2-220x over these steps;
    # the smallest, 2.2, for the cubic at h = 0.2, a fifth of the way to its blow-up).
    acc, y0, v0, exact = PROBLEMS[name]
    hs = [0.2, 0.1, 0.05, 0.025]
    estimated, actual = [], []
    for h in hs:
        y_new, v_new, _, err_y, err_v, _, _ = S._dp_step(acc, y0, v0, acc(y0, v0), h)
        ye, ve = exact(h)
        estimated.append(math.hypot(err_y, err_v))
        actual.append(math.hypot(y_new - ye, v_new - ve))
        # the inlined step of the integration loop is this step, to the last bit
        run, _, _ = _one_step(name, h)
        assert (run.y_end, run.v_end) == (y_new, v_new)
    ratios = [e / a for e, a in zip(estimated, actual, strict=True)]
    assert min(ratios) >= 1.0, ratios
    assert ratios == sorted(ratios)  # ... and more so as the steps shrink
    # the asymptotic orders (slopes over halving steps): the estimate O(h^5) (±0.35: the
    # largest steps are not yet quite asymptotic), the true error at least O(h^6) (the
    # cubic's h^6 term is small: its slope is ~7 over these steps)
    assert _slope(hs, estimated) == pytest.approx(5.0, abs=0.35)
    assert _slope(hs, actual) >= 5.65


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_dense_output_is_fourth_order(name: str) -> None:
    # The quartic interpolant is of order 4: inside a step its error is O(h^5) (one order
    # below the step end's O(h^6)); at σ = 1 it is the step's own solution.
    _, _, _, exact = PROBLEMS[name]
    hs = [0.08, 0.04, 0.02, 0.01]
    for sigma in (0.25, 0.5, 0.75):
        errors = []
        for h in hs:
            run, y0, v0 = _one_step(name, h)
            y = y0 + h * float(dense_increment(run.qy[0], np.float64(sigma)))
            v = v0 + h * float(dense_increment(run.qv[0], np.float64(sigma)))
            ye, ve = exact(sigma * h)
            errors.append(math.hypot(y - ye, v - ve))
        # slope 5 to ±0.3 (measured 4.9-5.1)
        assert _slope(hs, errors) == pytest.approx(5.0, abs=0.3), (sigma, errors)
    run, y0, v0 = _one_step(name, 0.05)
    # continuity at the step end: Σ_k P_ik = b_i, to rounding (a few ulp of y)
    assert y0 + 0.05 * float(dense_increment(run.qy[0], np.float64(1.0))) == pytest.approx(
        run.y_end, rel=1e-14, abs=1e-15)
    assert v0 + 0.05 * float(dense_increment(run.qv[0], np.float64(1.0))) == pytest.approx(
        run.v_end, rel=1e-14, abs=1e-15)


# ---------------------------------------------------------------------------------------
# the step limit, the step bound and the time limit

def _oscillate(**kwargs: object) -> SegmentRun:
    options = {"events": [], "t_stop": 100.0, "rtol": 1e-8, "atol_y": 1e-10, "atol_v": 1e-10,
               "first_step": 1e-3, "max_steps": 100000}
    options.update(kwargs)
    return integrate_segment(lambda y, v: -y, 0.0, 1.0, 0.0, **options)  # type: ignore[arg-type]


def test_step_limit_ends_cleanly_with_its_status() -> None:
    run = _oscillate(max_steps=7)
    assert run.status == "step_limit" and run.event is None
    assert run.nsteps + run.nrejected == 7 and len(run.steps) == run.nsteps
    assert run.nfev == 1 + 6 * 7  # one evaluation at the start, six per step tried
    # it ends on its last accepted step: the state there, the time there, and the
    # dense output of that step ends on it (to rounding)
    last = run.steps[-1]
    assert run.tau_end == last[0] + last[1] and run.sigma_last == pytest.approx(1.0)
    end = last[2] + last[1] * float(dense_increment(run.qy[-1], np.float64(1.0)))
    assert end == pytest.approx(run.y_end, rel=1e-14)
    assert run.y_end == pytest.approx(math.cos(run.tau_end), rel=1e-7)  # still accurate


def test_step_bound_is_honoured_and_changes_only_the_work() -> None:
    free = _oscillate(t_stop=5.0)
    bounded = _oscillate(t_stop=5.0, step_bound=lambda y, v: 0.01)
    assert max(free.h) > 0.05 and max(bounded.h) <= 0.01
    assert bounded.nsteps >= 500 > free.nsteps
    assert bounded.status == free.status == "time_limit"
    # same solution to the tolerance (rtol 1e-8 on an O(1) solution, 5 time units)
    assert bounded.y_end == pytest.approx(free.y_end, abs=1e-7)
    assert free.y_end == pytest.approx(math.cos(5.0), abs=1e-7)


def test_time_limit_ends_exactly_there() -> None:
    run = _oscillate(t_stop=3.0)
    assert run.status == "time_limit" and run.tau_end == pytest.approx(3.0, rel=1e-15)
    assert run.t_end == pytest.approx(3.0, rel=1e-15)


def test_impact_out_of_steps_fails_with_a_clear_message() -> None:
    p = ImpactParams.paper_default().replace(max_steps=10)
    r = simulate_impact(p)
    assert r.status == -1 and not r.success
    assert "step_limit in segment" in r.message
    assert r.nsteps + r.nrejected <= 10


# ---------------------------------------------------------------------------------------
# agreement with solve_ivp on random smooth problems

settings.register_profile("stepper_standard", max_examples=25, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])

#: y'' = -k y - c v - ε y³ + f: an oscillator, damped (ζ = c / (2 sqrt k) <= 0.35: it
#: turns within its first half period), hardened (ε >= 0: bounded, no blow-up), pushed
PROBLEM = {"k": st.floats(0.5, 4.0), "c": st.floats(0.0, 0.7), "eps": st.floats(0.0, 1.0),
           "f": st.floats(-1.0, 1.0), "y0": st.floats(-1.0, 1.0), "v0": st.floats(-1.0, 1.0)}
RTOL, ATOL = 1e-8, 1e-10


def _problem(k: float, c: float, eps: float, f: float):
    def acc(y: float, v: float) -> float:
        return -k * y - c * v - eps * y * y * y + f

    def rhs(_t: float, s: np.ndarray) -> list[float]:
        return [s[1], acc(s[0], s[1])]

    return acc, rhs


def _reference(rhs, y0: float, v0: float, t_end: float, events=None):
    # DOP853 at rtol 1e-13: four to five orders more accurate than either solver tested
    return solve_ivp(rhs, (0.0, t_end), [y0, v0], method="DOP853", rtol=1e-13, atol=1e-14,
                     events=events)


@settings(settings.get_profile("stepper_standard"))
@given(**PROBLEM, t_end=st.floats(1.0, 4.0))
def test_agrees_with_solve_ivp_rk45(k: float, c: float, eps: float, f: float, y0: float,
                                    v0: float, t_end: float) -> None:
    assume(c < 0.7 * math.sqrt(k))
    acc, rhs = _problem(k, c, eps, f)
    ours = integrate_segment(acc, 0.0, y0, v0, events=[], t_stop=t_end, rtol=RTOL,
                             atol_y=ATOL, atol_v=ATOL, first_step=t_end,
                             max_steps=100000, estimate_first_step=True)
    theirs = solve_ivp(rhs, (0.0, t_end), [y0, v0], method="RK45", rtol=RTOL, atol=ATOL)
    ref = _reference(rhs, y0, v0, t_end).y[:, -1]
    assert ours.status == "time_limit" and theirs.success
    assert ours.tau_end == pytest.approx(t_end, rel=1e-15)
    ours_err = math.hypot(ours.y_end - ref[0], ours.v_end - ref[1])
    theirs_err = math.hypot(*(theirs.y[:, -1] - ref))
    # The same method and norm with different step-size control (our predictive
    # controller, our starting step): the global errors are alike, a few rtol per unit
    # time. Ours within 1e-7 absolute (~3 rtol x t_end x |y| ~ 1 at most, with margin),
    # and no worse than 10x scipy's plus 1e-8 (the spread of global errors between
    # step sequences at this rtol)
    assert ours_err <= 1e-7, (ours_err, theirs_err)
    assert ours_err <= 10.0 * theirs_err + 1e-8, (ours_err, theirs_err)
    # the work is comparable too (the same method: within a factor 2 of scipy's steps)
    assert ours.nsteps <= 2 * (theirs.t.size - 1) + 2


@settings(settings.get_profile("stepper_standard"))
@given(**PROBLEM, how=st.sampled_from(["level", "level_smooth", "turn_illinois",
                                       "turn_newton"]))
def test_event_times_agree_with_solve_ivp(k: float, c: float, eps: float, f: float,
                                          y0: float, v0: float, how: str) -> None:
    assume(c < 0.7 * math.sqrt(k) and abs(v0) > 0.1)
    acc, rhs = _problem(k, c, eps, f)
    direction = -1 if v0 > 0.0 else 1  # v falls (rises) through zero at the first turn

    def turn_event(_t: float, s: np.ndarray) -> float:
        return s[1]

    turn_event.terminal, turn_event.direction = True, direction  # type: ignore[attr-defined]
    turn = _reference(rhs, y0, v0, 20.0, [turn_event])
    # a turn well inside the first steps (not at t ~ 0.01, where a level half-way to it is
    # crossed twice within scipy's first step, and missed)
    assume(turn.t_events[0].size == 1 and turn.t_events[0][0] > 0.2)
    if how.startswith("level"):
        # a level half-way to the first turning point: crossed once, at a speed well away
        # from zero; kept in the crossing step (smooth) or re-taken up to it
        level = 0.5 * (y0 + float(turn.y_events[0][0][0]))
        event = Event("level", lambda y, v: y - level, -direction, y_level=level,
                      smooth=how == "level_smooth")

        def scipy_event(_t: float, s: np.ndarray) -> float:
            return s[0] - level

        scipy_event.direction = -direction  # type: ignore[attr-defined]
    else:
        # the first turning point, v = 0, through the event function: by the Illinois
        # method, or by Newton's with its slope dv/dt
        slope = (lambda y, v, dy, dv: dv) if how == "turn_newton" else None
        event = Event("turn", lambda y, v: v, direction, slope=slope)
        scipy_event = turn_event
    scipy_event.terminal = True  # type: ignore[attr-defined]
    ours = integrate_segment(acc, 0.0, y0, v0, events=[event], t_stop=20.0, rtol=RTOL,
                             atol_y=ATOL, atol_v=ATOL, first_step=20.0, max_steps=100000,
                             estimate_first_step=True)
    theirs = solve_ivp(rhs, (0.0, 20.0), [y0, v0], method="RK45", rtol=RTOL, atol=ATOL,
                       events=[scipy_event])
    ref = turn if scipy_event is turn_event else _reference(rhs, y0, v0, 20.0, [scipy_event])
    assert ours.status == "event" and ours.event == event.name
    assert theirs.t_events[0].size == ref.t_events[0].size == 1
    t_ref = float(ref.t_events[0][0])
    # Both locate the zero on the dense output (quartic, order 4) of the step that crosses
    # it, to about the integration's own accuracy: 1e-7 absolute over times of order 1
    # (~10x the largest deviation seen in 1500 draws, 1.1e-8), and ours no worse than 10x
    # scipy's + 1e-8 (3.5x margin over 1500 draws)
    ours_err = abs(ours.t_end - t_ref)
    theirs_err = abs(float(theirs.t_events[0][0]) - t_ref)
    assert ours_err <= 1e-7, (ours_err, theirs_err)
    assert ours_err <= 10.0 * theirs_err + 1e-8, (ours_err, theirs_err)
    # and the state there is the event's: the level (Newton on the dense output of y, to
    # rounding when the step is kept; a re-taken step may end a hair short of it, by the
    # secant's miss: up to 9e-12 seen), or v = 0 (to rounding: the root in σ to 1e-15)
    if how == "level_smooth":
        assert ours.y_end == pytest.approx(level, abs=1e-14)
    elif how == "level":
        assert ours.y_end == pytest.approx(level, abs=1e-10)
    else:
        assert abs(ours.v_end) <= 1e-14
