"""The compiled step loop and accelerations (simulate/_dopri.c) against their Python reference.

The C code does the Python code's floating-point operations in the same order (and raises
where Python raises), so the two are compared exactly: every stored step of every segment,
the event times, e_n and the work counts, on the benchmark cases at every benchmark rtol and
on random draws of the stress benchmark; each compiled function against its reference on
random arguments. ``python_code`` runs the reference in place of the compiled code (the
stepper tests run under both, through the ``each_code`` fixture).
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import sysconfig
from collections.abc import Iterator

import numpy as np
import pytest

import simulate
from simulate import fused_rhs, stepper
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.phases import SEGMENTS, build_setup, exit_events
from simulate.results import SimulationResult
from simulate.stress import draw_params

#: the code variants present: the compiled one (where it was built) and the Python reference
CODES = ["compiled", "python"] if stepper.NATIVE else ["python"]
needs_native = pytest.mark.skipif(not stepper.NATIVE, reason="simulate._dopri was not built")

B = ImpactParams.paper_default()
#: the cases of benchmarks/simulator_work_precision.py
BENCHMARK_CASES = [dict(layer_thickness_m=0.0), dict(layer_thickness_m=100e-6),
                   dict(layer_thickness_m=1e-3),
                   dict(layer_thickness_m=1e-3, viscosity_pa_s=0.3)]
BENCHMARK_RTOLS = [m * 10.0**-k for k in range(3, 11) for m in (1.0, 0.3)][:-1] + [1e-12]


@contextlib.contextmanager
def python_code() -> Iterator[None]:
    """Run the simulator's Python reference (stepper.REFERENCE, the fused closures)."""
    with pytest.MonkeyPatch.context() as patch:
        for name, func in stepper.REFERENCE.items():
            patch.setattr(stepper, name, func)
        patch.setattr(fused_rhs, "_dopri", None)
        yield


@pytest.fixture(scope="module", params=CODES)
def each_code(request: pytest.FixtureRequest) -> Iterator[str]:
    """The tests of a module that uses it run on each code variant (``CODES``)."""
    with python_code() if request.param == "python" else contextlib.nullcontext():
        yield request.param


def _trace(r: SimulationResult) -> list[object]:
    """Everything an impact's integration produced, exactly."""
    out: list[object] = [r.e_n, r.status, r.stuck, r.message, r.nfev, r.nsteps, r.nrejected,
                         sorted(r.t_events.items())]
    for rec in r.records:
        run = rec.run
        out += [rec.spec.name, run.t_origin, run.tau_end, run.y_end, run.v_end, run.event,
                run.status, run.nfev, run.nsteps, run.nrejected, run.steps]
    return out


def _same_in_both(params: ImpactParams) -> None:
    compiled = _trace(simulate_impact(params))
    with python_code():
        reference = _trace(simulate_impact(params))
    # == on floats: bit-identical (NaN only where both are NaN: compared by their repr)
    assert repr(compiled) == repr(reference), params


def test_the_flag_says_which_code_runs() -> None:
    assert isinstance(simulate.NATIVE, bool)
    assert simulate.NATIVE == stepper.NATIVE == (stepper._dopri is not None)
    assert (stepper._loop is stepper.REFERENCE["_loop"]) == (not stepper.NATIVE)


@needs_native
@pytest.mark.parametrize("case", range(len(BENCHMARK_CASES)))
def test_benchmark_cases_are_bit_identical_at_every_rtol(case: int) -> None:
    for rtol in BENCHMARK_RTOLS:
        _same_in_both(B.replace(rtol=rtol, **BENCHMARK_CASES[case]))


@needs_native
def test_random_draws_are_bit_identical() -> None:
    # the stress benchmark's draws (benchmarks/simulator_stress.py): far outside the usual
    # ranges, every end rule, forces switched off, sticking and failing impacts
    rng = np.random.default_rng(1313)
    for _ in range(60):
        _same_in_both(draw_params(rng))


@needs_native
def test_compiled_accelerations_equal_the_closures_bit_for_bit() -> None:
    cases = [dict(), dict(layer_thickness_m=0.0), dict(layer_thickness_m=3e-3,
                                                       granule_diameter_m=1e-3),
             dict(layer_thickness_m=0.0, gravity_m_s2=0.0, damping_alpha=0.0),
             dict(disabled_forces=frozenset({"drag", "surface_tension"})),
             dict(disabled_forces=frozenset({"capillary_pressure"})),
             dict(disabled_forces=frozenset({"capillary_pressure", "bridge_viscous"}))]
    rng = np.random.default_rng(7)
    kinds = set()
    for case in cases:
        setup = build_setup(B.replace(**case))
        for spec in SEGMENTS.values():
            if setup.dry != spec.name.startswith("dry"):
                continue
            compiled = fused_rhs.fused_acceleration(setup, spec)
            closure = fused_rhs.fused_acceleration(setup, spec, compiled=False)
            assert isinstance(compiled, simulate._dopri.Acceleration)
            kinds.add(compiled.kind)
            scale = max(setup.layer_m, setup.radius_m)
            for y in [*rng.uniform(-3.0 * scale, 3.0 * scale, 40), *rng.uniform(-1e-6, 1e-6, 20),
                      0.0, -0.0, setup.layer_m, -setup.layer_m, math.inf, math.nan]:
                y, v = float(y), float(rng.uniform(-5.0, 5.0))
                assert _outcome(compiled, y, v) == _outcome(closure, y, v), (spec.name, y, v)
    assert kinds == {"constant", "contact", "film", "wet", "stretched", "capillary"}


def _outcome(func: object, *args: float) -> str:
    """repr of func(*args), or the exception it raises."""
    try:
        return repr(func(*args))  # type: ignore[operator]
    except (ArithmeticError, ValueError) as exc:
        return f"{type(exc).__name__}: {exc}"


@needs_native
def test_compiled_accelerations_check_their_arguments() -> None:
    with pytest.raises(ValueError, match="unknown"):
        simulate._dopri.Acceleration("none", ())
    with pytest.raises(ValueError, match="binds 3 constants"):
        simulate._dopri.Acceleration("contact", (1.0, 2.0))
    acc = simulate._dopri.Acceleration("contact", (-9.81, 1e8, 0.5))
    assert acc.constants == (-9.81, 1e8, 0.5) and acc.kind == "contact"
    assert acc(-1.0, 2.0) == -9.81


@needs_native
def test_compiled_step_functions_equal_the_reference_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    ref = stepper.REFERENCE
    setup = build_setup(B)
    accs = [lambda y, v: -4e6 * y - 30.0 * v + 9.81,
            fused_rhs.fused_acceleration(setup, SEGMENTS["penetration_below_cutoff"])]
    contact = fused_rhs.fused_acceleration(setup, SEGMENTS["contact"])
    release = next(ev for ev in exit_events(setup, SEGMENTS["contact"]) if ev.name == "release")
    assert release.slope is not None
    found = 0
    for _ in range(300):
        k = tuple(float(x) for x in rng.normal(0.0, 10.0, 6))
        assert stepper._dense_coefficients(k) == ref["_dense_coefficients"](k)
        qy = stepper._dense_coefficients(k)
        level, y, h = (float(x) for x in rng.normal(0.0, 1.0, 3))
        upper = float(rng.uniform(0.1, 1.0))
        assert repr(stepper.locate_level(level, y, h, qy, upper)) == repr(
            ref["locate_level"](level, y, h, qy, upper))
        y, v = float(rng.uniform(-80e-6, 0.0)), float(rng.uniform(-3.0, 3.0))
        h = float(10.0 ** rng.uniform(-8, -4))
        for acc in accs:
            a1 = acc(y, v)
            assert stepper._dp_step(acc, y, v, a1, h) == ref["_dp_step"](acc, y, v, a1, h)
        # Newton on an end of contact at zero force, its slope called back
        y, v = float(rng.uniform(1e-7, 5e-6)), float(rng.uniform(-3.0, 0.5))
        h = float(10.0 ** rng.uniform(-8, -6))
        _, _, _, _, _, ky, kv = ref["_dp_step"](contact, y, v, contact(y, v), h)
        qy, qv = ref["_dense_coefficients"](ky), ref["_dense_coefficients"](kv)
        for tol in (1e-15, 1e-6):
            args = (release, y, v, h, qy, qv, float(rng.uniform(0.2, 1.0)), tol)
            assert repr(stepper._locate_newton(*args)) == repr(ref["_locate_newton"](*args))
            found += stepper._locate_newton(*args) is not None
    assert found > 10  # (both answers compared: a zero found, and None)


@needs_native
def test_errors_of_the_callbacks_pass_through() -> None:
    def broken(y: float, v: float) -> float:
        if y > 0.5:
            raise RuntimeError("from the right-hand side")
        return 1.0

    for code in CODES:
        with python_code() if code == "python" else contextlib.nullcontext():
            with pytest.raises(RuntimeError, match="right-hand side"):
                stepper.integrate_segment(broken, 0.0, 0.0, 1.0, events=[], t_stop=10.0,
                                          rtol=1e-6, atol_y=1e-6, atol_v=1e-6, first_step=0.1,
                                          max_steps=100)
            with pytest.raises(ZeroDivisionError):  # the error norm's scale is zero
                stepper.integrate_segment(lambda y, v: 0.0, 0.0, 0.0, 0.0, events=[],
                                          t_stop=1.0, rtol=0.0, atol_y=0.0, atol_v=0.0,
                                          first_step=0.1, max_steps=10)


def test_without_the_extension_the_python_code_runs_with_the_same_result() -> None:
    code = ("import sys; sys.modules['simulate._dopri'] = None\n"
            "import simulate, simulate.stepper as s\n"
            "from simulate.integrate import simulate_impact\n"
            "from simulate.params import ImpactParams\n"
            "r = simulate_impact(ImpactParams.paper_default())\n"
            "print(simulate.NATIVE, s.NATIVE, s._loop is s.REFERENCE['_loop'], repr(r.e_n))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split() == ["False", "False", "True", repr(simulate_impact(B).e_n)]
    assert done.stderr == ""


@pytest.mark.skipif(sys.implementation.name != "cpython"
                    or bool(sysconfig.get_config_var("Py_GIL_DISABLED")),
                    reason="the stable ABI is CPython's, and not yet the free-threaded build's")
@needs_native
def test_the_extension_is_built_for_the_stable_abi() -> None:
    name = os.path.basename(simulate._dopri.__file__)
    assert name.endswith(".pyd") if sys.platform == "win32" else ".abi3." in name, name
