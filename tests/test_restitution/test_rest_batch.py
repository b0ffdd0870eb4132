"""`wetimpact process` / `stats` plumbing: error rows, exit status, outputs, skip-unchanged.

The tracker is replaced by synthetic track tables with known truth (rest_synthetic), so
these tests check the batch layer alone; the camera + tracker chain is tested in
test_rest_end_to_end.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile
from click.testing import CliRunner
from rest_synthetic import make_drop

from restitution.cli import main

DROPS = {"drop_a": dict(e_n=0.5, seed=1), "drop_b": dict(e_n=0.4, seed=2), "drop_c": dict(stuck=True, seed=3)}


@pytest.fixture()
def recordings(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "recs"
    folder.mkdir()
    frames = np.full((140, 48, 32), 200, np.uint8)
    for name in DROPS:
        tifffile.imwrite(folder / f"{name}.tif", frames)
        (folder / f"{name}.json").write_text(json.dumps({"fps": 4000, "mm_per_px": 0.025}))
    (folder / "experiment.json").write_text(json.dumps({"layer_thickness_mm": 0.2, "viscosity_mPas": 4.5}))
    (folder / "broken.tif").write_bytes(b"this is not a tiff file")
    (folder / "broken.json").write_text(json.dumps({"fps": 4000}))

    def fake_track(rec, **kwargs):
        track, meta, _ = make_drop(**DROPS[rec.path.stem])
        return track, meta

    monkeypatch.setattr("tracking.track.track_recording", fake_track)
    return folder


def test_process_writes_rows_errors_and_skips_unchanged(recordings: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    runner = CliRunner()
    result = runner.invoke(main, ["process", str(recordings), "--out", str(out), "--no-progress"])
    assert result.exit_code == 1, result.output
    assert "1 of 4 recordings failed" in result.output and "broken" in result.output
    assert "Traceback" not in result.output

    drops = pd.read_csv(out / "drops.csv").set_index("video")
    for column in ("status", "error", "e_n", "e_n_err", "v_impact_m_s", "v_rebound_m_s", "stuck",
                   "t_impact_ms", "t_rupture_ms", "rupture_height_mm", "mm_per_px", "fps",
                   "fps_source", "layer_thickness_mm", "viscosity_mPas"):
        assert column in drops.columns
    assert drops.loc["broken", "status"] == "error" and isinstance(drops.loc["broken", "error"], str)
    for name, spec in DROPS.items():
        _, _, truth = make_drop(**spec)
        row = drops.loc[name]
        assert row["status"] == "ok"
        assert bool(row["stuck"]) == truth.stuck
        assert row["e_n"] == pytest.approx(truth.e_n, abs=0.005)  # the fit tests' tolerance
        assert row["fps_source"] == "sidecar" and row["layer_thickness_mm"] == 0.2
        assert (out / row["track_file"]).is_file()
        figures = [row["figure_vx_file"], row["figure_overlay_file"]]
        assert [Path(f).name for f in figures] == [f"{name}_vx.png", f"{name}_overlay.jpg"]
        assert all((out / f).is_file() for f in figures)
    assert pd.read_parquet(out / "drops.parquet").shape == pd.read_csv(out / "drops.csv").shape
    assert json.loads((out / "run.json").read_text())["condition_columns"] == ["layer_thickness_mm", "viscosity_mPas"]

    again = runner.invoke(main, ["process", str(recordings), "--out", str(out), "--no-progress"])
    assert "1 processed, 3 unchanged and skipped" in again.output
    # figures off changes no result: nothing is redone for it
    bare = runner.invoke(main, ["process", str(recordings), "--out", str(out), "--no-progress", "--no-figures"])
    assert "1 processed, 3 unchanged and skipped" in bare.output
    rerun = pd.read_csv(out / "drops.csv").set_index("video")
    assert rerun.loc[list(DROPS), "e_n"].equals(drops.loc[list(DROPS), "e_n"])
    changed = runner.invoke(main, ["process", str(recordings), "--out", str(out), "--no-progress", "--fps", "4000"])
    assert "4 processed, 0 unchanged" in changed.output  # a new setting invalidates the cache

    stats = runner.invoke(main, ["stats", str(out)])
    assert stats.exit_code == 0, stats.output
    table = pd.read_csv(out / "stats.csv")
    assert len(table) == 1  # the broken recording keeps its condition from experiment.json
    assert (table.loc[0, "n"], table.loc[0, "n_ok"], table.loc[0, "n_stuck"]) == (4, 3, 1)
    assert table.loc[0, "e_n_mean"] == pytest.approx(drops["e_n"].dropna().mean())
    assert (out / "figures" / "stats" / "en_distribution.png").is_file()


def test_process_and_stats_errors_are_messages(tmp_path: Path) -> None:
    runner = CliRunner()
    missing = runner.invoke(main, ["process", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")])
    assert missing.exit_code == 1 and "no such file or folder" in missing.output
    bad_fps = runner.invoke(main, ["process", str(tmp_path), "--out", str(tmp_path / "o"), "--fps", "-3"])
    assert bad_fps.exit_code == 2 and "--fps': -3.0 is not in the range x>0" in bad_fps.output
    no_drops = runner.invoke(main, ["stats", str(tmp_path)])
    assert no_drops.exit_code == 1 and "drops.csv not found" in no_drops.output
    for result in (missing, bad_fps, no_drops):
        assert "Traceback" not in result.output


def test_dask_scheduler_runs_the_same_tasks(recordings: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    from restitution.batch.runner import ProcessSettings, process_recordings

    settings = ProcessSettings(figures=False)
    local = process_recordings([recordings], tmp_path / "local", settings).drops
    # in-process workers (processes=False) see the patched tracker, like a cluster sees the files
    # a random port for the scheduler's HTTP server: 8787 may be taken by another test's cluster
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        remote = process_recordings([recordings], tmp_path / "dask", settings,
                                    scheduler=cluster.scheduler_address).drops
    assert remote["video"].tolist() == local["video"].tolist()
    assert remote["status"].tolist() == local["status"].tolist()
    np.testing.assert_allclose(remote["e_n"].to_numpy(float), local["e_n"].to_numpy(float), equal_nan=True)
    assert json.loads((tmp_path / "dask" / "run.json").read_text())["scheduler"] == cluster.scheduler_address


def test_the_drops_table_from_the_row_journal_is_that_of_the_rows(tmp_path: Path, monkeypatch) -> None:
    """The run keeps its rows on disk and lays the table out chunk by chunk: the same table (to
    the CSV byte) as drops_table of every row at once, with condition fields, error rows and
    cells of mixed types spread over the chunks."""
    from restitution.batch import runner
    from restitution.outputs import CONDITIONS_KEY

    monkeypatch.setattr(runner, "TABLE_CHUNK_ROWS", 3)
    rng = np.random.default_rng(0)
    rows = []
    for i in range(11):
        row = {"video": f"d{i}", "path": f"/r/d{i}.avi", "status": "ok" if i % 4 else "error",
               "error": "" if i % 4 else f"/r/d{i}.avi: broken", CONDITIONS_KEY: {"operator": ["Anna", 1][i % 2]}}
        if i % 4:
            row |= {"e_n": float(rng.uniform()), "n_frames": 50 + i, "stuck": bool(i % 3), "v_impact_m_s": np.inf}
        if i > 6:
            row[CONDITIONS_KEY] |= {"layer_thickness_mm": 0.2}
        rows.append(row)
    names = [r["video"] for r in rows]
    with runner._Run(tmp_path, tmp_path / ".staging" / "run", names, ["key"] * len(rows)) as run:
        for i in (5, 0, 10, 3, 1, 2, 4, 9, 8, 6, 7):  # as the workers finish them
            run.finish(i, rows[i])
        drops, conditions = run.drops()
    expected, expected_conditions = runner.drops_table(rows)
    assert conditions == expected_conditions == ["layer_thickness_mm", "operator"]
    assert list(drops.columns) == list(expected.columns)
    assert drops.to_csv(index=False) == expected.to_csv(index=False)
    assert {c: str(t) for c, t in drops.dtypes.items()} == {c: str(t) for c, t in expected.dtypes.items()}


def test_the_tracker_stops_where_the_rebound_fit_ends_unless_the_settings_say() -> None:
    from dataclasses import replace

    from restitution.batch.runner import ProcessSettings
    from restitution.drop.fit import FitSettings
    from tracking.track import TrackSettings

    fit = FitSettings(rebound_window_s=4e-3)
    assert ProcessSettings(fit=fit).track.after_rupture_s == fit.rebound_span_s == pytest.approx(6.75e-3)
    given = ProcessSettings(fit=fit, track=replace(TrackSettings(), after_rupture_s=20e-3))
    assert given.track.after_rupture_s == 20e-3
    assert ProcessSettings().as_dict()["track"]["after_rupture_s"] == FitSettings().rebound_span_s
