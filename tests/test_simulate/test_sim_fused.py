"""The fused right-hand sides agree with the sum of the per-force functions (Eq 1)."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.params import ImpactParams
from simulate.phases import SEGMENTS, acceleration, build_setup, force_terms

CASES = [dict(), dict(layer_thickness_m=0.0), dict(layer_thickness_m=3e-3,
                                                   granule_diameter_m=1e-3),
         dict(layer_thickness_m=0.0, gravity_m_s2=0.0, damping_alpha=0.0),
         dict(disabled_forces=frozenset({"drag", "surface_tension"}))]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_fused_acceleration_equals_sum_of_forces(case: int) -> None:
    setup = build_setup(ImpactParams.paper_default().replace(**CASES[case]))
    rng = np.random.default_rng(case)
    names = ["dry_contact", "dry_flight"] if setup.dry else [
        n for n in SEGMENTS if not n.startswith("dry")]
    for name in names:
        spec = SEGMENTS[name]
        acc = acceleration(setup, spec)
        terms = force_terms(setup, spec)
        origin = setup.origin_m(spec)
        for _ in range(50):
            if spec.phase == "contact":
                y = rng.uniform(-1e-6, 5e-6)
            elif spec.phase == "bridge":
                y = -rng.uniform(0.0, setup.rupture_height_m)
            else:  # anywhere in the film, gap > 0 where lubrication acts
                y = -rng.uniform(1e-9, max(origin, 1e-6))
            v = rng.uniform(-3.0, 3.0)
            total = sum(t if isinstance(t, float) else t(y, v) for t in terms.values())
            expected = total / setup.mass_kg
            # same formulas, summed in another order: agreement to rounding (1e-12 of the
            # largest single force / m, which bounds the cancellation error)
            scale = max([abs(t if isinstance(t, float) else t(y, v)) for t in terms.values()]
                        + [1e-30]) / setup.mass_kg
            assert acc(y, v) == pytest.approx(expected, abs=1e-12 * scale), (name, y, v)
