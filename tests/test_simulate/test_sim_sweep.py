"""Sweeps: the parallel path gives the serial answers, in order; bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.params import ImpactParams
from simulate.sweep import MIN_PARALLEL, sweep

BASE = ImpactParams.paper_default().replace(rtol=1e-6)


def test_two_processes_reproduce_the_serial_sweep_in_order() -> None:
    grid = {"layer_thickness_m": np.linspace(0.0, 600e-6, MIN_PARALLEL + 6)}
    serial = sweep(BASE, grid, processes=1)
    parallel = sweep(BASE, grid, processes=2)
    # the same deterministic computation in another process: bit-identical
    assert parallel["layer_thickness_m"].tolist() == serial["layer_thickness_m"].tolist()
    assert parallel["e_n"].tolist() == serial["e_n"].tolist()


def test_grid_of_two_parameters_is_the_cartesian_product() -> None:
    table = sweep(BASE, {"layer_thickness_m": [100e-6, 300e-6], "viscosity_pa_s": [1e-3, 1e-2]},
                  processes=1)
    assert len(table) == 4
    assert list(table.columns[:2]) == ["layer_thickness_m", "viscosity_pa_s"]
    by = table.set_index(["layer_thickness_m", "viscosity_pa_s"])["e_n"]
    assert by[(100e-6, 1e-3)] > by[(100e-6, 1e-2)] and by[(300e-6, 1e-3)] > by[(300e-6, 1e-2)]
    assert {"dissipated_lubrication_j", "dissipated_contact_damping_j"} <= set(table.columns)


def test_bad_sweep_input_is_refused() -> None:
    with pytest.raises(ValueError, match="at least one parameter"):
        sweep(BASE, {})
    with pytest.raises(ValueError, match="unknown parameter `colour`"):
        sweep(BASE, {"colour": [1.0]})
    with pytest.raises(ValueError, match="`processes`"):
        sweep(BASE, {"layer_thickness_m": [1e-4]}, processes=0)
