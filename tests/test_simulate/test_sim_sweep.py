"""Sweeps: the parallel path gives the serial answers, in order; bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from simulate.params import ImpactParams
from simulate.sweep import map_impacts, sweep

BASE = ImpactParams.paper_default().replace(rtol=1e-6)


def test_two_processes_reproduce_the_serial_sweep_in_order(monkeypatch: pytest.MonkeyPatch) -> None:
    grid = {"layer_thickness_m": np.linspace(0.0, 600e-6, 30)}
    serial = sweep(BASE, grid, processes=1)
    monkeypatch.setattr("simulate.sweep.SERIAL_S", 0.0)  # every impact to the pool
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


def _pid_chunk(chunk: list[float]) -> list[tuple[int, float]]:
    import os
    import time

    out = []
    for seconds in chunk:
        time.sleep(seconds)
        out.append((os.getpid(), seconds))
    return out


def test_work_starts_in_this_process_and_the_rest_goes_to_the_pool() -> None:
    import os

    # quick items: all done here, no pool started
    quick = map_impacts(_pid_chunk, [0.0] * 20, processes=2, serial_s=10.0)
    assert {pid for pid, _ in quick} == {os.getpid()}
    # items of 0.05 s with a 0.12 s serial span: the first few here, the rest on the pool, in order
    slow = map_impacts(_pid_chunk, [0.05 + i * 1e-4 for i in range(12)], processes=2, serial_s=0.12)
    pids = [pid for pid, _ in slow]
    assert [s for _, s in slow] == [0.05 + i * 1e-4 for i in range(12)]
    here = pids.index(next(p for p in pids if p != os.getpid()))
    assert 2 <= here <= 4 and os.getpid() not in pids[here:]
    # one core: everything here however long it takes
    assert {pid for pid, _ in map_impacts(_pid_chunk, [0.01] * 3, processes=1, serial_s=0.0)} == {os.getpid()}
