"""Atomic writes, the skip-unchanged cache key and the parallel executor (local and dask)."""

from __future__ import annotations

import operator
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from restitution.errors import ProcessError
from restitution.batch.executor import open_executor, run_tasks, workers_decode_ahead
from restitution.outputs import (
    CONDITIONS_KEY,
    atomic_write,
    csv_text,
    input_key,
    load_cached_row,
    parse_flag,
    store_cached_row,
    write_text,
)


def test_atomic_write_leaves_no_partial_file(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "a.csv"
    atomic_write(target, lambda tmp: tmp.write_text("old"))

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in target.parent.iterdir()] == ["a.csv"]  # no temporary left behind


def test_input_key_changes_with_file_sidecar_and_settings(tmp_path: Path) -> None:
    rec = tmp_path / "drop.avi"
    rec.write_bytes(b"frames")
    key = input_key(rec, {"fps": None})
    assert input_key(rec, {"fps": None}) == key
    assert input_key(rec, {"fps": 4000.0}) != key
    (tmp_path / "drop.json").write_text('{"fps": 4000}')
    with_sidecar = input_key(rec, {"fps": None})
    assert with_sidecar != key
    os.utime(rec, ns=(1, 1))
    assert input_key(rec, {"fps": None}) != with_sidecar


def test_cache_reuses_only_ok_rows_with_the_same_key(tmp_path: Path) -> None:
    conditions = {"layer_thickness_mm": 0.2, "viscosity_mPas": float("nan")}
    store_cached_row(tmp_path, "d1", "k1", {"video": "d1", "status": "ok", "e_n": 0.5, "x": float("nan"),
                                            CONDITIONS_KEY: conditions})
    row = load_cached_row(tmp_path, "d1", "k1")
    assert row is not None and row["e_n"] == 0.5 and row["x"] != row["x"]  # NaN survives
    assert row[CONDITIONS_KEY]["layer_thickness_mm"] == 0.2 and np.isnan(row[CONDITIONS_KEY]["viscosity_mPas"])
    assert load_cached_row(tmp_path, "d1", "k2") is None
    store_cached_row(tmp_path, "d2", "k1", {"video": "d2", "status": "error", CONDITIONS_KEY: {}})
    assert load_cached_row(tmp_path, "d2", "k1") is None
    # a row cached by a version that mixed its condition fields into it is redone
    store_cached_row(tmp_path, "d3", "k1", {"video": "d3", "status": "ok", "layer_thickness_mm": 0.2})
    assert load_cached_row(tmp_path, "d3", "k1") is None


@pytest.mark.parametrize("jobs", [1, 2])
def test_local_executor_runs_every_task(jobs: int) -> None:
    args = [(i, 3) for i in range(6)]
    with open_executor(jobs=jobs) as executor:
        results = dict(run_tasks(operator.mul, args, executor=executor))
    assert results == {i: 3 * i for i in range(6)}


def test_dask_cluster_runs_through_the_same_path() -> None:
    distributed = pytest.importorskip("distributed")
    # a random port for the scheduler's HTTP server: 8787 may be taken by another test's cluster
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        with open_executor(scheduler=cluster.scheduler_address) as executor:
            results = dict(run_tasks(operator.mul, [(i, 3) for i in range(6)], executor=executor))
    assert results == {i: 3 * i for i in range(6)}


def test_bad_executor_settings_are_clear() -> None:
    with pytest.raises(ProcessError, match="--jobs must be at least 1"):
        with open_executor(jobs=0):
            pass


def test_atomic_write_gives_ordinary_file_permissions(tmp_path: Path) -> None:
    # results are shared between lab members and served as HTML: not the 0600 of a temp file
    mask = os.umask(0o022)
    try:
        target = write_text(tmp_path / "report.html", "<html></html>")
    finally:
        os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o644


@pytest.mark.parametrize(("cell", "expected"), [
    (True, True), (False, False), (1, True), (0, False), (1.0, True), (0.0, False),
    (float("nan"), False), (None, False), ("True", True), ("true", True), (" TRUE ", True),
    ("1", True), ("1.0", True), ("yes", True), ("False", False), ("0", False), ("0.0", False),
    ("", False), ("no", False), ("nan", False),
])
def test_boolean_cells_read_back_the_same_everywhere(cell, expected):
    # drops.csv's `stuck` as pandas writes it (True / 1.0), as a user may have typed it (yes),
    # or empty: stats, compare and the report all read it through parse_flag.
    assert parse_flag(cell) is expected


@pytest.mark.parametrize(("workers", "cores", "ahead"), [(2, 2, False), (2, 4, True), (3, 4, False), (1, 2, True)])
def test_pool_workers_decode_ahead_only_with_a_core_to_spare(workers, cores, ahead):
    # Each worker's decode-ahead thread needs a core of its own (benchmarks/process_batch.py).
    assert workers_decode_ahead(workers, cores) is ahead


def test_a_column_of_mixed_cells_does_not_stop_the_parquet_table(tmp_path: Path) -> None:
    # A sidecar field given as a number in one recording and as text in the next: pyarrow has
    # no type for the column; it is written as text, and drops.csv is written regardless.
    pytest.importorskip("pyarrow")
    from restitution.batch.runner import _write_tables

    drops = pd.DataFrame({"video": ["a", "b"], "status": ["ok", "ok"], "error": ["", ""],
                          "operator": [1, "Anna"], "e_n": [0.5, 0.6]})
    _write_tables(tmp_path, drops)
    back = pd.read_parquet(tmp_path / "drops.parquet")
    assert back["operator"].tolist() == ["1", "Anna"] and back["e_n"].tolist() == [0.5, 0.6]
    assert (tmp_path / "drops.csv").is_file()


def _slow_square(x: int) -> int:
    import time

    time.sleep(0.05)
    return x * x


def test_an_interrupt_drops_the_queued_tasks(tmp_path: Path) -> None:
    # Ctrl-C while collecting: the tasks not yet started are cancelled, so the command stops
    # after the running one instead of working through the whole queue.
    started = time.perf_counter()
    done = []
    with pytest.raises(KeyboardInterrupt):
        with open_executor(jobs=1) as executor:
            for index, result in run_tasks(_slow_square, [(i,) for i in range(40)], executor=executor):
                done.append(result)
                if len(done) == 2:
                    raise KeyboardInterrupt
    assert done == [0, 1]
    assert time.perf_counter() - started < 1.0  # 40 tasks of 0.05 s would take 2 s


def test_every_numeric_condition_field_is_checked_in_drops_tables() -> None:
    # restitution.tables keeps its own list of the known condition fields so that stats and
    # compare need not import the readers (and OpenCV); it must not fall behind the metadata's keys.
    from restitution import tables
    from restitution.outputs import NUMERIC_DROP_COLUMNS
    from tracking.io.metadata import NON_CONDITION_KEYS, NUMERIC_KEYS, TEXT_KEYS

    numeric = set(NUMERIC_KEYS) - NON_CONDITION_KEYS
    assert numeric <= set(NUMERIC_DROP_COLUMNS)
    assert numeric | TEXT_KEYS == set(tables.DROPS.names(tables.CONDITION))


def test_csv_text_is_the_text_pandas_writes() -> None:
    """The per-drop tables' writer gives pandas' bytes for every kind of cell a table holds."""
    rng = np.random.default_rng(3)
    floats = np.concatenate([rng.normal(size=1000) * 10.0 ** rng.integers(-320, 300, 1000),
                             rng.normal(size=1000) * 10.0 ** rng.integers(-6, 18, 1000),
                             [np.nan, np.inf, -np.inf, -0.0, 0.0, 1e16, 1e-300, 5e-324, 0.1, 1 / 3]])
    n = floats.size
    columns = {
        "video": np.full(n, "a,b \"quoted\" drop", dtype=object),
        "x_m": floats,
        "frame": np.arange(n, dtype=np.int64) - 3,
        "bridge": np.arange(n) % 3 == 0,
        "quality": pd.array(["ok", None, "lost", "line\nbreak", ""] * (n // 5), dtype="str").to_numpy(),
        "float32": np.clip(floats, -1e38, 1e38).astype(np.float32),
        "all_nan": np.full(n, np.nan),
    }
    assert csv_text(columns) == pd.DataFrame(columns).to_csv(index=False)
    assert csv_text({"x": np.zeros(0)}) == pd.DataFrame({"x": np.zeros(0)}).to_csv(index=False)
    with pytest.raises(TypeError, match="'when'"):
        csv_text({"when": np.array(["2026-01-01"], dtype="datetime64[D]")})


def test_physical_columns_are_the_merged_track_table(tmp_path: Path) -> None:
    """tracks/<video>.csv as the Track left-merged with the kinematics' x and v: frames the
    kinematics dropped get NaN, the Track's row order is kept."""
    from restitution import tables
    from restitution.batch.runner import physical_columns

    n = 8
    track = pd.DataFrame({name: np.arange(n, dtype=float) + k for k, name in enumerate(tables.TRACK.names())})
    track = track.drop(columns=["video", "x_m", "v_m_s"]).assign(
        frame=np.array([5, 0, 1, 2, 3, 4, 7, 6]), n_edge_points=np.arange(n), bridge=np.arange(n) % 2 == 0,
        in_film=False, touching_wall=True, quality=pd.array(["ok"] * (n - 1) + ["lost"], dtype="str"))
    kin = pd.DataFrame({"frame": [4, 1, 2, 7], "x_m": [0.4, 0.1, 0.2, 0.7], "v_m_s": [4.0, 1.0, 2.0, 7.0]})
    merged = track.merge(kin, on="frame", how="left").assign(video="d")[list(tables.TRACK.names())]
    assert csv_text(physical_columns("d", track, kin)) == merged.to_csv(index=False)
    assert csv_text(physical_columns("d", track, kin.iloc[:0])) == \
        track.assign(video="d", x_m=np.nan, v_m_s=np.nan)[list(tables.TRACK.names())].to_csv(index=False)
