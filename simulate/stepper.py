"""Adaptive Dormand-Prince 5(4) for one smooth segment of x'' = a(x, x'), with events.

Why not :func:`scipy.integrate.solve_ivp`: the state has two components, so NumPy's
per-call overhead dominates there; this stepper works on plain floats (about 10x less work
per step) and is otherwise the same method: the tableau, the embedded error estimate and
the quartic dense output of scipy's ``RK45`` (Dormand & Prince 1980; Shampine 1986), error
control in the weighted RMS norm with ``atol + rtol |y|`` per component, the starting step
of Hairer, Nørsett & Wanner, and events located on the dense output (Newton's method for
position events and events with a slope, the Illinois method for the others). Terminal
events only: a segment ends at the first event, and the driver (:mod:`simulate.integrate`)
starts the next one. Position events cost one comparison a step however many there are
(the window of the nearest levels around y); the others one call each.

The step loop, the step, the dense coefficients and Newton's method for an event run
compiled where simulate/_dopri.c was built (:data:`simulate.NATIVE`): the same floating-point
operations in the same order, bit-identical results; the Python functions here
(:data:`REFERENCE`) stay the reference and the fallback. With the compiled accelerations of
:mod:`simulate.fused_rhs` a step then makes no Python call but the step bound's and the
non-position events'.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from simulate import NATIVE, _dopri  # the compiled step loop, where it was built

# Dormand-Prince 5(4) tableau (as scipy.integrate.RK45)
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1, E3, E4, E5, E6, E7 = (-71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525,
                          1 / 40)
#: the non-zero coefficients above in one tuple, unpacked into locals by the step loop
_TABLEAU = (A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65,
            B1, B3, B4, B5, B6, E1, E3, E4, E5, E6, E7)
#: dense-output matrix P (rows: stages 1..7 without the zero stage-2 row; columns: σ^1..σ^4)
P = (
    (1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432),
    (0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799),
    (0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072),
    (0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632),
    (0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844),
    (0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423),
)

P_MATRIX = np.array(P)

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: the predictive controller's floor of the previous error, 1e-4, as its fifth root
_ROOT_FLOOR = 1e-4**0.2
#: a step re-taken up to an event with ``smooth_if`` aims this fraction beyond it
RETAKE_OVERSHOOT = 1e-3
#: ... located to this tolerance in σ for that aim
_AIM_TOL = 1e-6

Acceleration = Callable[[float, float], float]
#: dense-output coefficients of one step and component (σ^1..σ^4)
Quartic = tuple[float, float, float, float]


class Event(NamedTuple):
    """A terminal event g(y, v) = 0 crossed in the given direction.

    A named tuple, not a dataclass: a segment makes several and a frozen dataclass costs
    about three times as much to build (tens of µs per impact).

    Parameters
    ----------
    name : str
        Name reported when it fires.
    func : callable
        g(y, v) -> float, continuous in the segment.
    direction : int
        -1: fires when g falls through zero, +1: when it rises, 0: either.
    smooth : bool
        The segment's right-hand side is smooth across the event: the step that crosses
        it is kept and the end state read from its dense output. False (default): the
        right-hand side has a kink there, and the step is re-taken up to the event.
    smooth_if : callable, optional
        smooth_if(y, v) -> bool on the end state of the step that crosses a non-smooth
        event: True when the right-hand side is smooth up to there, the kink lying further
        on (the end of contact at zero force: the contact force is smooth while the overlap
        is positive). The step is then re-taken once, aimed just past the event
        (``RETAKE_OVERSHOOT``), instead of closing in on it from below in two.
    y_level : float, optional
        The event is the position y = y_level (``func`` must be y - y_level up to a
        positive factor): it is then located by Newton's method on the dense output of y,
        a few float operations instead of a regula falsi through ``func``.
    graze : bool
        Also look for the event inside a step whose two ends lie on the same side but in
        which the motion turns from upward to downward (v: - -> +): it is then tested at
        the step's minimum of y on the dense output. For the end of contact: a whole
        flight off the wall can fit inside one step of a contact much longer than the
        flight (a soft contact under gravity), and the release would be missed.
    slope : callable, optional
        slope(y, v, y', v') -> the time derivative of g along the motion: the event is then
        located by Newton's method on the dense output (3-4 evaluations instead of the
        regula falsi's ~8), falling back to the regula falsi if an iterate leaves the
        bracket.
    """

    name: str
    func: Callable[[float, float], float]
    direction: int
    smooth: bool = False
    smooth_if: Callable[[float, float], bool] | None = None
    y_level: float | None = None
    graze: bool = False
    slope: Callable[[float, float, float, float], float] | None = None


@dataclass
class SegmentRun:
    """Steps of one segment: step starts, sizes, states and dense coefficients.

    Times inside a segment are measured from its start ``t_origin`` (s): a contact a
    nanosecond long that starts a millisecond into the impact is then resolved to the
    step sizes it needs (measured from the impact's start, steps below 1e-14 of the
    elapsed time would not advance the clock in floating point).

    ``tau_start[i]``, ``h[i]``, ``y0[i]``, ``v0[i]`` and the quartic coefficients
    ``qy[i]``, ``qv[i]`` describe step i: y(t_origin + tau_start + σ h) = y0 + h Σ_j
    qy[i][j] σ^(j+1). The last step may end early (at an event): ``tau_end`` is the
    segment's length, ``t_end`` its end. During the integration each accepted step is kept
    as one flat tuple in ``steps`` (τ, h, y, v, the six y stages, the six v stages: one
    append per step); the lists above and the coefficients are made from them when asked
    for (Q = K P, one matrix product per segment).
    """

    t_origin: float = 0.0
    steps: list[tuple[float, ...]] = field(default_factory=list)
    tau_end: float = 0.0
    y_end: float = 0.0
    v_end: float = 0.0
    event: str | None = None
    status: str = "running"  # "event" | "time_limit" | "step_limit" | "failed"
    nfev: int = 0
    nsteps: int = 0
    nrejected: int = 0

    tau_start = property(lambda self: [st[0] for st in self.steps],
                         doc="Start of each step (s, from the segment's start).")
    h = property(lambda self: [st[1] for st in self.steps], doc="Size of each step (s).")
    y0 = property(lambda self: [st[2] for st in self.steps],
                  doc="y at the start of each step (m).")
    v0 = property(lambda self: [st[3] for st in self.steps],
                  doc="v at the start of each step (m/s).")
    ky = property(lambda self: [st[4:10] for st in self.steps],
                  doc="The six non-zero y stages of each step.")
    kv = property(lambda self: [st[10:16] for st in self.steps],
                  doc="The six non-zero v stages of each step.")

    @property
    def t_end(self) -> float:
        """End of the segment (s, from the impact's start)."""
        return self.t_origin + self.tau_end

    @property
    def sigma_last(self) -> float:
        """Fraction of the last step that belongs to the segment (it may end at an event)."""
        if not self.steps:
            return 1.0
        last = self.steps[-1]
        return (self.tau_end - last[0]) / last[1]

    @property
    def qy(self) -> np.ndarray:
        """Dense-output coefficients of y, shape (n_steps, 4)."""
        return np.asarray(self.steps, dtype=float).reshape(-1, 16)[:, 4:10] @ P_MATRIX

    @property
    def qv(self) -> np.ndarray:
        """Dense-output coefficients of v, shape (n_steps, 4)."""
        return np.asarray(self.steps, dtype=float).reshape(-1, 16)[:, 10:16] @ P_MATRIX


def dense_increment(q: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Σ_j q[..., j] σ^(j+1) for the quartic dense output (floats or arrays; times h to get Δy)."""
    return sigma * (q[..., 0] + sigma * (q[..., 1] + sigma * (q[..., 2] + sigma * q[..., 3])))


def _dense(y0: float, h: float, q: tuple[float, float, float, float], sigma: float) -> float:
    return y0 + h * sigma * (q[0] + sigma * (q[1] + sigma * (q[2] + sigma * q[3])))


def integrate_segment(acc: Acceleration, t0: float, y0: float, v0: float, *,
                      events: Sequence[Event], t_stop: float, rtol: float, atol_y: float,
                      atol_v: float, first_step: float, max_steps: int,
                      step_bound: Callable[[float, float], float] | None = None,
                      estimate_first_step: bool = False) -> SegmentRun:
    """Integrate y' = v, v' = acc(y, v) from t0 until the first event, t_stop or max_steps.

    Parameters
    ----------
    acc : callable
        acc(y, v) -> acceleration (m/s^2); y is the segment's local position (m).
    t0, y0, v0 : float
        Start time (s), position (m) and velocity (m/s).
    events : sequence of Event
        Terminal events; the earliest crossing ends the segment.
    t_stop : float
        Latest end time (s).
    rtol : float
        Relative tolerance.
    atol_y, atol_v : float
        Absolute tolerances of position (m) and velocity (m/s).
    first_step : float
        Initial step size (s); with ``estimate_first_step`` its upper bound.
    max_steps : int
        Bound on accepted + rejected steps.
    step_bound : callable, optional
        bound(y, v) -> largest step (s) from the state, applied before every step.
    estimate_first_step : bool
        Estimate the initial step from the right-hand side at the start (one more
        evaluation; :func:`_initial_step`), at most ``first_step``.

    Returns
    -------
    SegmentRun
        ``status`` says how it ended: ``"event"`` (``event`` names it), ``"time_limit"``
        (t_stop reached), ``"step_limit"`` (``max_steps`` steps tried) or ``"failed"``
        (the step size fell below what the clock resolves, or the right-hand side is not
        finite at the start).
    """
    run = SegmentRun(t_origin=t0)
    y, v = y0, v0
    a1 = acc(y, v)
    run.nfev = 1
    # Position events (``y_level``) are tested on y alone: a step crosses none of them
    # while y stays strictly inside the window (lo, hi) of the nearest levels at or
    # below and at or above its start (:func:`_level_window`), one comparison per step
    # however many there are; only a step that leaves the window tests them one by one
    # (:func:`_level_crossed`). The others are tested through their function, their values
    # at the step start kept in g_old (in the order of ``events``; the position events'
    # entries are filled in, as y - level, when a step crosses an event).
    levels: list[tuple[int, float, int]] = []
    others: list[tuple[int, Callable[[float, float], float], int]] = []
    g_old: list[float] = []
    grazing = False
    for i, ev in enumerate(events):
        if ev.y_level is None:
            others.append((i, ev.func, ev.direction))
            g_old.append(ev.func(y0, v0))
        else:
            levels.append((i, ev.y_level, ev.direction))
            g_old.append(0.0)
        if ev.graze:
            grazing = True
    lo, hi = _level_window(levels, y0)
    if estimate_first_step:
        first_step = _initial_step(acc, y, v, a1, rtol, atol_y, atol_v, first_step)
        run.nfev += 1
    # t: time since the segment's start
    status, tries_left, t, y, v, a1, h, hit, ky, kv, y_new, v_new = _loop(
        acc, step_bound, others, levels, g_old, _first_event, events, run.steps, t_stop - t0,
        y, v, a1, first_step, rtol, atol_y, atol_v, max_steps, _ROOT_FLOOR, lo, hi, grazing)
    if hit is not None:
        _count(run, max_steps - tries_left, len(run.steps) + 1)
        return _end_at_event(run, acc, events, hit, t, y, v, a1, h, ky, kv, y_new, v_new)
    run.status = status
    _count(run, max_steps - tries_left, len(run.steps))
    run.tau_end, run.y_end, run.v_end = t, y, v
    return run


#: the result of a step loop: (status, steps left, t, y, v, a at (y, v), h, the event hit and
#: the stages and end state of its step (None, None, None, nan, nan when no event was hit))
LoopResult = tuple[str, int, float, float, float, float, float, tuple | None,
                   tuple[float, ...] | None, tuple[float, ...] | None, float, float]


def _step_loop(acc: Acceleration, step_bound: Callable[[float, float], float] | None,
               others: list[tuple[int, Callable[[float, float], float], int]],
               levels: list[tuple[int, float, int]], g_old: list[float],
               first_event: Callable[..., tuple | None], events: Sequence[Event],
               steps: list[tuple[float, ...]], t_stop: float, y: float, v: float, a1: float,
               h: float, rtol: float, atol_y: float, atol_v: float, tries_left: int,
               root_floor: float, lo: float, hi: float, grazing: bool) -> LoopResult:
    """The step loop of :func:`integrate_segment`: steps from τ = 0 until an event, t_stop
    (s, from the segment's start) or ``tries_left`` steps tried.

    The reference of its compiled twin ``simulate._dopri.step_loop`` (the same arguments,
    operations and result, bit for bit; :data:`simulate.NATIVE` says which one runs). Accepted steps
    are appended to ``steps``; ``g_old`` holds the non-position events' values at the step
    start (``others``: (index in ``events``, g, direction)); ``levels``: the position events
    (index, y_level, direction) with their window (lo, hi) around y; ``a1``: acc(y, v);
    ``h``: the first step (s); ``root_floor``: :data:`_ROOT_FLOOR`; ``grazing``: some event
    is a ``graze`` event. A step that crosses an event (or may graze one) is handed to
    ``first_event`` (:func:`_first_event`); if it finds one, the loop returns with its answer.
    """
    t = 0.0
    rejected_last = False
    h_prev, root_prev = 0.0, root_floor  # root_prev: err_prev^0.2 of the last accepted step
    # the hot loop: the tableau, counters and the per-step bookkeeping in locals, and no
    # builtin calls on the way of a step that crosses no event (they cost as much as the
    # arithmetic)
    (a21, a31, a32, a41, a42, a43, a51, a52, a53, a54, a61, a62, a63, a64, a65,
     b1, b3, b4, b5, b6, e1, e3, e4, e5, e6, e7) = _TABLEAU
    store = steps.append
    isfinite = math.isfinite
    ay = y if y >= 0.0 else -y  # |y| and |v| at the step start (the error's scale)
    av = v if v >= 0.0 else -v
    while True:
        if tries_left <= 0:
            status = "step_limit"
            break
        left = t_stop - t
        if left <= 0.0:  # (t >= t_stop: a difference of floats is 0 only when they are equal)
            status = "time_limit"
            break
        if h < 1e-14 * t or h < 1e-300:  # the clock would no longer advance
            status = "failed"
            break
        if h > left:
            h = left
        if step_bound is not None:
            bound = step_bound(y, v)
            if bound < h:
                h = bound
        tries_left -= 1
        # one Dormand-Prince step (_dp_step, inlined: the call and its tuple cost ~10 %)
        v2 = v + h * a21 * a1
        k2v = acc(y + h * a21 * v, v2)
        v3 = v + h * (a31 * a1 + a32 * k2v)
        k3v = acc(y + h * (a31 * v + a32 * v2), v3)
        v4 = v + h * (a41 * a1 + a42 * k2v + a43 * k3v)
        k4v = acc(y + h * (a41 * v + a42 * v2 + a43 * v3), v4)
        v5 = v + h * (a51 * a1 + a52 * k2v + a53 * k3v + a54 * k4v)
        k5v = acc(y + h * (a51 * v + a52 * v2 + a53 * v3 + a54 * v4), v5)
        v6 = v + h * (a61 * a1 + a62 * k2v + a63 * k3v + a64 * k4v + a65 * k5v)
        k6v = acc(y + h * (a61 * v + a62 * v2 + a63 * v3 + a64 * v4 + a65 * v5), v6)
        y_new = y + h * (b1 * v + b3 * v3 + b4 * v4 + b5 * v5 + b6 * v6)
        v_new = v + h * (b1 * a1 + b3 * k3v + b4 * k4v + b5 * k5v + b6 * k6v)
        a7 = acc(y_new, v_new)
        ay_new = y_new if y_new >= 0.0 else -y_new
        av_new = v_new if v_new >= 0.0 else -v_new
        e_y = h * (e1 * v + e3 * v3 + e4 * v4 + e5 * v5 + e6 * v6 + e7 * v_new) / (
            atol_y + rtol * (ay if ay >= ay_new else ay_new))
        e_v = h * (e1 * a1 + e3 * k3v + e4 * k4v + e5 * k5v + e6 * k6v + e7 * a7) / (
            atol_v + rtol * (av if av >= av_new else av_new))
        err2 = 0.5 * (e_y * e_y + e_v * e_v)  # the squared RMS norm: no square root
        # too large, or not finite: a non-finite a7 makes e_v (E7 a7) and err2 NaN or
        # infinite, and NaN fails <=
        if not err2 <= 1.0:
            if isfinite(err2) and isfinite(a7):
                factor = SAFETY * err2**-0.1
                h *= factor if factor > MIN_FACTOR else MIN_FACTOR
            else:
                h *= MIN_FACTOR
            rejected_last = True
            continue
        # an event crossed in this step? (the test of _crossed, inlined)
        crossed = False
        if not lo < y_new < hi:
            crossed = _level_crossed(levels, y, y_new)
            if not crossed:
                lo, hi = _level_window(levels, y_new)
        if not crossed:
            for i, func, direction in others:
                g_new = func(y_new, v_new)
                g0 = g_old[i]
                if (g0 > 0.0 >= g_new if direction < 0 else
                        (g0 < 0.0 <= g_new if direction > 0 else
                         g0 * g_new <= 0.0 and g0 != 0.0)):
                    crossed = True
                    break
                g_old[i] = g_new
        if crossed or (grazing and v < 0.0 < v_new):
            for i, level, _ in levels:
                g_old[i] = y - level
            ky = (v, v3, v4, v5, v6, v_new)
            kv = (a1, k3v, k4v, k5v, k6v, a7)
            hit = first_event(events, g_old, y, v, h, ky, kv, y_new, v_new)
            if hit is not None:
                return "event", tries_left, t, y, v, a1, h, hit, ky, kv, y_new, v_new
        store((t, h, y, v, v, v3, v4, v5, v6, v_new, a1, k3v, k4v, k5v, k6v, a7))
        # step control: the standard factor, and Gustafsson's predictive one (as in Hairer's
        # RADAU5), whichever is smaller; the latter follows a step size that keeps
        # shrinking (the 1/gap lubrication approach) instead of growing into rejections
        # (one power per step: (err_prev / err)^0.2 = err_prev^0.2 err^-0.2, err^-0.2 =
        # err2^-0.1; err floored at 1e-10)
        err2_c = err2 if err2 > 1e-20 else 1e-20
        inv_root = err2_c**-0.1
        standard = SAFETY * inv_root
        factor = standard if standard < MAX_FACTOR else MAX_FACTOR
        if h_prev > 0.0:
            predictive = standard * (h / h_prev) * (root_prev * inv_root)
            if predictive < factor:
                factor = predictive
        if factor < MIN_FACTOR:
            factor = MIN_FACTOR
        h_prev, root_prev = h, (1.0 / inv_root if err2_c > 1e-8 else root_floor)
        if rejected_last:
            if factor > 1.0:
                factor = 1.0
            rejected_last = False
        t, y, v, a1, ay, av = t + h, y_new, v_new, a7, ay_new, av_new
        h *= factor
    return status, tries_left, t, y, v, a1, h, None, None, None, math.nan, math.nan


def _level_window(levels: Sequence[tuple[int, float, int]], y: float) -> tuple[float, float]:
    """The nearest position-event levels at or below and at or above y (-inf, inf: none).

    A step from y to y_new with lo < y_new < hi crosses none of them: a crossing needs a
    level between y and y_new other than y itself, and there is none strictly between lo
    and hi (a level equal to y is lo or hi: the step away from it, which cannot cross it,
    stays inside, and the window is then still the right one at y_new).
    """
    lo, hi = -math.inf, math.inf
    for _, level, _ in levels:
        if lo < level <= y:
            lo = level
        if y <= level < hi:
            hi = level
    return lo, hi


def _level_crossed(levels: Sequence[tuple[int, float, int]], y: float, y_new: float) -> bool:
    """Whether a step from y to y_new crosses a position event (g = y - level, in its
    direction; the test of :func:`_crossed`)."""
    for _, level, direction in levels:
        if _crossed(y - level, y_new - level, direction):
            return True
    return False


def _count(run: SegmentRun, tried: int, accepted: int) -> None:
    """The run's statistics from the steps tried and accepted (6 evaluations a step)."""
    run.nfev += 6 * tried
    run.nsteps, run.nrejected = accepted, tried - accepted


def _end_at_event(run: SegmentRun, acc: Acceleration, events: Sequence[Event],
                  hit: tuple[int, float, float, float, float, tuple[Quartic, Quartic]],
                  t: float, y: float, v: float, a1: float, h: float,
                  ky: tuple[float, ...], kv: tuple[float, ...], y_new: float,
                  v_new: float) -> SegmentRun:
    """Finish the segment in the accepted step (t, h) that crosses an event.

    ``hit`` is :func:`_first_event`'s answer: the event, where it lies in the step, its
    value at the step start, the point of the step beyond it used as the secant's far end
    (the step end, or the extremum of y for a grazed event) and its value there, and the
    step's dense-output coefficients.
    """
    index, sigma, g_old_event, sigma_far, g_far, (qy, qv) = hit
    ev = events[index]
    if ev.smooth and sigma < 1.0:
        sigma_end = sigma
        y_new, v_new = _dense(y, h, qy, sigma), _dense(v, h, qv, sigma)
    elif sigma < 1.0:
        # re-take the step up to the event, so that no stage straddles a kink of the
        # right-hand side there (film surface, end of contact); if the re-taken step
        # stops short of the event, stretch it by the secant once more
        h_full = h
        if ev.smooth_if is not None and sigma_far == 1.0 and ev.smooth_if(y_new, v_new):
            # smooth a little beyond the event: aim just past it, so that one
            # re-taken step crosses it (not two that close in on it)
            sigma = min(1.0, sigma * (1.0 + RETAKE_OVERSHOOT))
        for _ in range(2):
            h = sigma * h_full
            y_new, v_new, _, _, _, ky, kv = _dp_step(acc, y, v, a1, h)
            run.nfev += 6
            g_end = ev.func(y_new, v_new)
            if _crossed(g_old_event, g_end, ev.direction) or g_end == g_far:
                break
            sigma += (sigma_far - sigma) * g_end / (g_end - g_far)
        sigma_end = 1.0
        if _crossed(g_old_event, g_end, ev.direction) and g_end != 0.0:
            qy, qv = _dense_coefficients(ky), _dense_coefficients(kv)
            sigma_end = _locate(ev, y, v, h, qy, qv)
            y_new, v_new = _dense(y, h, qy, sigma_end), _dense(v, h, qv, sigma_end)
    else:
        sigma_end = 1.0
    _store(run, t, h, y, v, ky, kv)
    run.tau_end, run.y_end, run.v_end = t + sigma_end * h, y_new, v_new
    run.event = ev.name
    run.status = "event"
    return run


def _initial_step(acc: Acceleration, y: float, v: float, a: float, rtol: float,
                  atol_y: float, atol_v: float, h_max: float) -> float:
    """Starting step (s) by Hairer, Nørsett & Wanner's rule (as scipy's RK45), <= h_max.

    In the tolerance norm ||.||: a trial step h0 = 0.01 ||y|| / ||y'|| (1e-3 h_max when
    the state is near zero in that norm, instead of scipy's absolute 1e-6 s), one more
    evaluation there for ||y''||, and h = min(100 h0, (0.01 / max(||y'||, ||y''||))^(1/5)):
    the step whose fifth-order error term is about 0.01 of the tolerance.
    """
    sc_y, sc_v = atol_y + rtol * abs(y), atol_v + rtol * abs(v)
    d0 = math.sqrt(0.5 * ((y / sc_y) ** 2 + (v / sc_v) ** 2))
    d1 = math.sqrt(0.5 * ((v / sc_y) ** 2 + (a / sc_v) ** 2))
    h0 = 0.01 * d0 / d1 if d0 >= 1e-5 and d1 >= 1e-5 else 1e-3 * h_max
    h0 = min(h0, h_max)
    a1 = acc(y + h0 * v, v + h0 * a)
    d2 = math.sqrt(0.5 * ((a * h0 / sc_y) ** 2 + ((a1 - a) / sc_v) ** 2)) / h0
    if not math.isfinite(d2):
        return h0
    big = max(d1, d2)
    h1 = (0.01 / big) ** 0.2 if big > 1e-15 else max(1e-3 * h_max, 1e3 * h0)
    return min(100.0 * h0, h1, h_max)


def _dp_step(acc: Acceleration, y: float, v: float, a1: float, h: float) -> tuple[
        float, float, float, float, float, tuple[float, ...], tuple[float, ...]]:
    """One Dormand-Prince step: new state, FSAL acceleration, error estimates and stages."""
    k1y, k1v = v, a1
    y2 = y + h * A21 * k1y
    v2 = v + h * A21 * k1v
    k2v = acc(y2, v2)
    y3 = y + h * (A31 * k1y + A32 * v2)
    v3 = v + h * (A31 * k1v + A32 * k2v)
    k3v = acc(y3, v3)
    y4 = y + h * (A41 * k1y + A42 * v2 + A43 * v3)
    v4 = v + h * (A41 * k1v + A42 * k2v + A43 * k3v)
    k4v = acc(y4, v4)
    y5 = y + h * (A51 * k1y + A52 * v2 + A53 * v3 + A54 * v4)
    v5 = v + h * (A51 * k1v + A52 * k2v + A53 * k3v + A54 * k4v)
    k5v = acc(y5, v5)
    y6 = y + h * (A61 * k1y + A62 * v2 + A63 * v3 + A64 * v4 + A65 * v5)
    v6 = v + h * (A61 * k1v + A62 * k2v + A63 * k3v + A64 * k4v + A65 * k5v)
    k6v = acc(y6, v6)
    y_new = y + h * (B1 * k1y + B3 * v3 + B4 * v4 + B5 * v5 + B6 * v6)
    v_new = v + h * (B1 * k1v + B3 * k3v + B4 * k4v + B5 * k5v + B6 * k6v)
    a7 = acc(y_new, v_new)
    err_y = h * (E1 * k1y + E3 * v3 + E4 * v4 + E5 * v5 + E6 * v6 + E7 * v_new)
    err_v = h * (E1 * k1v + E3 * k3v + E4 * k4v + E5 * k5v + E6 * k6v + E7 * a7)
    return (y_new, v_new, a7, err_y, err_v, (k1y, v3, v4, v5, v6, v_new),
            (k1v, k3v, k4v, k5v, k6v, a7))


def _dense_coefficients(k: tuple[float, ...]) -> Quartic:
    """Q = K^T P over the six non-zero stages (stage 2 has a zero row in P), unrolled."""
    k1, k3, k4, k5, k6, k7 = k
    return (k1,
            k1 * _P01 + k3 * _P11 + k4 * _P21 + k5 * _P31 + k6 * _P41 + k7 * _P51,
            k1 * _P02 + k3 * _P12 + k4 * _P22 + k5 * _P32 + k6 * _P42 + k7 * _P52,
            k1 * _P03 + k3 * _P13 + k4 * _P23 + k5 * _P33 + k6 * _P43 + k7 * _P53)


# the columns σ^2..σ^4 of P as names (σ^1 is (1, 0, 0, 0, 0, 0): q_0 = k1)
(_P01, _P02, _P03), (_P11, _P12, _P13), (_P21, _P22, _P23), (_P31, _P32, _P33), \
    (_P41, _P42, _P43), (_P51, _P52, _P53) = (row[1:] for row in P)


def _store(run: SegmentRun, t: float, h: float, y: float, v: float, ky: tuple[float, ...],
           kv: tuple[float, ...]) -> None:
    run.steps.append((t, h, y, v, *ky, *kv))


def _crossed(g0: float, g1: float, direction: int) -> bool:
    """Whether g went from g0 to g1 through zero in the event's direction."""
    if direction < 0:
        return g0 > 0.0 >= g1
    if direction > 0:
        return g0 < 0.0 <= g1
    return g0 * g1 <= 0.0 and g0 != 0.0


def _locate(ev: Event, y: float, v: float, h: float, qy: Quartic, qv: Quartic,
            upper: float = 1.0, tol: float = 1e-15) -> float:
    """σ in [0, ``upper``] of the event's zero on the step's dense output (``upper`` <= 1: the
    bracket's end, where the event has crossed).

    Illinois (modified regula falsi) on the bracket [0, 1]: superlinear, never leaves the
    bracket, and without the per-call overhead of scipy's brentq (events are located
    several times per impact). Stops when the bracket is below 10 ``tol`` or the step in σ
    below ``tol`` (1e-15 by default: to rounding; a σ that only aims a re-taken step past the
    event needs less). ``qy``, ``qv``: the step's dense-output coefficients
    (:func:`_dense_coefficients`).
    """
    if ev.y_level is not None:
        sigma = locate_level(ev.y_level, y, h, qy, upper, tol)
        if sigma is not None:
            return sigma
    if ev.slope is not None:
        sigma = _locate_newton(ev, y, v, h, qy, qv, upper, tol)
        if sigma is not None:
            return sigma
    func = ev.func
    y1, y2, y3, y4 = qy
    v1, v2, v3, v4 = qv

    def g(s: float) -> float:  # the event on the dense output (_dense, inlined)
        return func(y + h * s * (y1 + s * (y2 + s * (y3 + s * y4))),
                    v + h * s * (v1 + s * (v2 + s * (v3 + s * v4))))

    a, b = 0.0, upper
    ga, gb = g(a), g(b)
    if gb == 0.0 or ga * gb > 0.0:
        return upper
    for _ in range(60):
        c = b - gb * (b - a) / (gb - ga)
        gc = g(c)
        if gc == 0.0:
            return c
        if gc * gb < 0.0:
            a, ga = b, gb  # the root lies between the two latest iterates
        else:
            ga *= 0.5  # Illinois: pull the retained end point
        step = abs(c - b)
        b, gb = c, gc
        if abs(b - a) < 10.0 * tol or step < tol:
            break
    return b


def _locate_newton(ev: Event, y: float, v: float, h: float, qy: Quartic, qv: Quartic,
                   upper: float, tol: float = 1e-15) -> float | None:
    """σ in [0, ``upper``] of the event's zero by Newton's method with its ``slope``, from the
    secant of the bracket's ends; None if an iterate leaves the bracket or 8 do not converge
    to ``tol`` in σ (the caller falls back to the regula falsi)."""
    func, slope = ev.func, ev.slope
    # the dense output's polynomials in σ, their coefficients scaled once:
    # y(σ) = y + σ (c1 + σ (c2 + σ (c3 + σ c4))), dy/dσ = h (q1 + σ (d2 + σ (d3 + σ d4)))
    y1, y2, y3, y4 = qy
    v1, v2, v3, v4 = qv
    cy1, cy2, cy3, cy4 = h * y1, h * y2, h * y3, h * y4
    cv1, cv2, cv3, cv4 = h * v1, h * v2, h * v3, h * v4
    dy2, dy3, dy4 = 2.0 * y2, 3.0 * y3, 4.0 * y4
    dv2, dv3, dv4 = 2.0 * v2, 3.0 * v3, 4.0 * v4
    g0 = func(y, v)
    gu = func(y + upper * (cy1 + upper * (cy2 + upper * (cy3 + upper * cy4))),
              v + upper * (cv1 + upper * (cv2 + upper * (cv3 + upper * cv4))))
    if g0 == gu or g0 * gu > 0.0:
        return None
    s = upper * g0 / (g0 - gu)
    # Newton's iteration inlined as in locate_level (no call per iterate: it runs at the end
    # of every segment)
    for _ in range(8):
        ys = y + s * (cy1 + s * (cy2 + s * (cy3 + s * cy4)))
        vs = v + s * (cv1 + s * (cv2 + s * (cv3 + s * cv4)))
        dg = h * slope(ys, vs, y1 + s * (dy2 + s * (dy3 + s * dy4)),
                       v1 + s * (dv2 + s * (dv3 + s * dv4)))
        if dg == 0.0:
            return None
        step = func(ys, vs) / dg
        s -= step
        if not 0.0 <= s <= upper:
            return None
        if -tol < step < tol:
            return s
    return None


def locate_level(level: float, y: float, h: float, qy: Quartic, upper: float = 1.0,
                 tol: float = 1e-15) -> float | None:
    """σ in [0, ``upper``] where the dense output of y reaches ``level``, by Newton's method.

    Starts from the linear interpolation between the bracket's ends (the bracket [0, upper]
    holds the root), converges in 3-4 iterations; None if an iterate leaves the bracket or
    8 do not converge to ``tol`` (the caller falls back to the regula falsi).
    """
    # y(σ) - level = p0 + σ (c1 + σ (c2 + σ (c3 + σ c4))), its derivative with d2..d4
    c1, c2, c3, c4 = h * qy[0], h * qy[1], h * qy[2], h * qy[3]
    d2, d3, d4 = 2.0 * c2, 3.0 * c3, 4.0 * c4
    p0 = y - level
    p1 = p0 + upper * (c1 + upper * (c2 + upper * (c3 + upper * c4)))
    if p0 == p1:
        return None
    s = upper * p0 / (p0 - p1)
    for _ in range(8):
        dp = c1 + s * (d2 + s * (d3 + s * d4))
        if dp == 0.0:
            return None
        step = (p0 + s * (c1 + s * (c2 + s * (c3 + s * c4)))) / dp
        s -= step
        if not 0.0 <= s <= upper:
            return None
        if -tol < step < tol:
            return s
    return None

#: The zero of v on a step's dense output: where y has its extremum.
_EXTREMUM = Event("extremum", lambda y, v: v, 0)


def _first_event(events: Sequence[Event], g_old: list[float], y: float, v: float, h: float,
                 ky: tuple[float, ...], kv: tuple[float, ...], y_new: float,
                 v_new: float) -> tuple[int, float, float, float, float,
                                        tuple[Quartic, Quartic]] | None:
    """Earliest event crossed in the step, or None.

    Returns (index, σ in (0, 1] of the event, g at the step start, σ_far and g there: the
    point beyond the event that a re-taken step's secant aims from (the step end, or the
    extremum of y for a grazed event), the step's dense-output coefficients of y and v).

    An event both of whose step ends lie on one side counts as crossed when the motion
    reverses in the step and the extremum of y lies on the other side: a smooth position
    event at either reversal (every segment with such events that a reversal could graze
    has an apex or reversal event, v = 0, so such a step always comes here), and a
    ``graze`` event when the motion turns from upward to downward (the caller sends those
    steps here).

    Updates ``g_old`` to the values at the step end.
    """
    best: tuple[int, float, float, float, float] | None = None
    qy: Quartic | None = None
    qv: Quartic | None = None
    reversed_at: float | None = None  # σ of the extremum of y when the motion reverses
    for i, ev in enumerate(events):
        g_new = ev.func(y_new, v_new)
        g0 = g_old[i]
        g_old[i] = g_new
        direction = ev.direction  # _crossed, inlined: this runs after every step
        if direction < 0:
            crossed = g0 > 0.0 >= g_new
        elif direction > 0:
            crossed = g0 < 0.0 <= g_new
        else:
            crossed = g0 * g_new <= 0.0 and g0 != 0.0
        grazable = v * v_new < 0.0 and ((ev.smooth and ev.y_level is not None)
                                        or (ev.graze and v < 0.0))
        if qy is None and (crossed or grazable):
            qy, qv = _dense_coefficients(ky), _dense_coefficients(kv)
        if crossed:
            # where σ only aims a step re-taken 0.1 % past the event (smooth_if), 1e-6 in σ
            # is ample (Newton's error after that step is ~1e-12)
            tol = _AIM_TOL if not ev.smooth and ev.smooth_if is not None \
                and ev.smooth_if(y_new, v_new) else 1e-15
            sigma = 1.0 if g_new == 0.0 else _locate(ev, y, v, h, qy, qv, tol=tol)
            far = (1.0, g_new)
        elif grazable:
            # A level grazed by a step that reverses the motion (a rebound's apex just past
            # the rupture height in steps grown long under constant forces; a flight off the
            # wall inside one long contact step): both ends lie on one side, the extremum of
            # y on the other.
            if reversed_at is None:
                reversed_at = _locate(_EXTREMUM, y, v, h, qy, qv)
            s_ext = reversed_at
            g_ext = ev.func(_dense(y, h, qy, s_ext), _dense(v, h, qv, s_ext))
            if not _crossed(g0, g_ext, direction):
                continue
            sigma = s_ext if g_ext == 0.0 else _locate(ev, y, v, h, qy, qv, upper=s_ext)
            far = (s_ext, g_ext)
        else:
            continue
        if best is None or sigma < best[1]:
            best = (i, sigma, g0, *far)
    if best is None:
        return None
    if qy is None:
        qy, qv = _dense_coefficients(ky), _dense_coefficients(kv)
    return (*best, (qy, qv))  # type: ignore[return-value]


#: The Python reference of each function of this module that runs compiled where
#: simulate/_dopri.c was built (the same operations in C: bit-identical results,
#: tests/test_simulate/test_sim_native.py).
REFERENCE = {"_loop": _step_loop, "_dp_step": _dp_step,
             "_dense_coefficients": _dense_coefficients, "locate_level": locate_level,
             "_locate_newton": _locate_newton}
#: the step loop :func:`integrate_segment` runs
_loop = _step_loop
if NATIVE:
    _loop, _dp_step = _dopri.step_loop, _dopri.dp_step
    _dense_coefficients, locate_level = _dopri.dense_coefficients, _dopri.locate_level
    _locate_newton = _dopri.locate_newton
