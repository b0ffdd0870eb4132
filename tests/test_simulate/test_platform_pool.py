"""The one process-pool definition (simulate/_pool.py) and its start method: the platform's
default, never forced to fork (macOS has fork but its system libraries are not safe in a
forked child; Windows has none). The three pools (sweeps, render_batch, ``--jobs N``) run
under ``spawn`` as they run forked, which is what macOS and Windows run."""

from __future__ import annotations

import importlib
import multiprocessing
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from restitution.batch.executor import WorkerPool, run_tasks
from simulate import _pool
from simulate._pool import ProcessPool, start_method
from simulate.camera import CameraSettings, DropScatter, render_batch
from simulate.params import ImpactParams
from simulate.sweep import map_impacts


def _start_methods(chunk: list[int]) -> list[str]:
    """Module-level, so that a spawned worker can import it: how the worker was started."""
    return [multiprocessing.get_start_method() for _ in chunk]


def _worker_state(_: int) -> tuple[str, int]:
    import cv2

    return multiprocessing.get_start_method(), cv2.getNumThreads()


@pytest.fixture
def spawn(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every pool of the test started as on macOS and Windows."""
    monkeypatch.setattr(_pool, "start_method", lambda: "spawn")


def test_the_start_method_is_the_platforms_default(monkeypatch: pytest.MonkeyPatch) -> None:
    assert start_method() in multiprocessing.get_all_start_methods()
    monkeypatch.setattr(multiprocessing, "get_start_method", lambda allow_none=False: None)
    # macOS lists fork but starts with spawn; Linux up to 3.13 starts with fork
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn", "fork", "forkserver"])
    assert start_method() == "spawn"
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["fork", "spawn", "forkserver"])
    assert start_method() == "fork"
    monkeypatch.setattr(multiprocessing, "get_start_method", lambda allow_none=False: "forkserver")
    assert start_method() == "forkserver"  # a program's own choice wins


def test_asking_does_not_fix_the_programs_choice() -> None:
    code = ("import multiprocessing\nfrom simulate._pool import start_method\nstart_method()\n"
            "multiprocessing.set_start_method('spawn')\nprint(start_method())")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.split() == ["spawn"]


def test_the_three_pools_are_the_one_definition() -> None:
    assert issubclass(WorkerPool, ProcessPool)
    # the modules themselves (simulate.sweep is also the name of the sweep function)
    sweep, drops = (importlib.import_module(name) for name in ("simulate.sweep", "simulate.camera.drops"))
    assert sweep.ProcessPool is ProcessPool and drops.ProcessPool is ProcessPool
    with pytest.raises(ValueError, match="at least 1"):
        ProcessPool(0)


def test_a_sweep_runs_on_forked_workers_here_and_on_spawned_ones_where_that_is_the_default(
        monkeypatch: pytest.MonkeyPatch) -> None:
    here = map_impacts(_start_methods, range(30), processes=2, serial_s=0.0)
    assert set(here) == {start_method()}
    monkeypatch.setattr(_pool, "start_method", lambda: "spawn")
    assert map_impacts(_start_methods, range(30), processes=2, serial_s=0.0) == ["spawn"] * 30


def test_worker_pool_under_spawn_sets_its_own_thread_limits(spawn: None) -> None:
    pool = WorkerPool(2)
    try:
        assert not pool.forked
        results = dict(run_tasks(_worker_state, [(0,), (1,)], executor=pool))
    finally:
        pool.shutdown()
    assert sorted(results) == [0, 1]
    assert all(state == ("spawn", 1) for state in results.values()), results


def test_render_batch_under_spawn_writes_what_it_writes_in_process(tmp_path: Path, spawn: None) -> None:
    params = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)
    camera = CameraSettings(cols=128, col_centre_px=63.7, max_frames=20)
    alone = render_batch(params, 2, tmp_path / "one", DropScatter(), camera, fmt="tiff", seed=4)
    spawned = render_batch(params, 2, tmp_path / "two", DropScatter(), camera, fmt="tiff", seed=4, jobs=2)
    assert [p.name for p in alone] == [p.name for p in spawned]
    for a, b in zip(alone, spawned, strict=True):
        assert a.read_bytes() == b.read_bytes()
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "one" / "batch.truth.csv"),
                                  pd.read_csv(tmp_path / "two" / "batch.truth.csv"))
