"""One results schema (restitution.tables): roles come from the table definitions, never from a
column missing from a list; the tables are tidy and concatenate across runs.

The tracker is replaced by synthetic track tables with known truth (rest_synthetic), as in
test_rest_batch.py: these tests are about the tables, not the measurement.
"""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile
from rest_synthetic import make_drop

import tracking
from restitution import tables
from restitution.batch.runner import ProcessSettings, process_recordings
from restitution.condition.compare import CompareError, condition_columns
from restitution.condition.stats import write_stats
from restitution.drop.fit import ImpactFit

#: synthetic drops by recording stem: two films, and a lab's own condition field (operator)
DROPS = {"thin_a": dict(e_n=0.5, seed=1), "thin_b": dict(e_n=0.45, seed=2),
         "thick_a": dict(e_n=0.3, seed=3, layer_m=500e-6), "thick_b": dict(stuck=True, seed=4, layer_m=500e-6)}
FOLDERS = {"thin": {"layer_thickness_mm": 0.2, "viscosity_mPas": 4.5, "operator": "Anna"},
           "thick": {"layer_thickness_mm": 0.5, "viscosity_mPas": 4.5, "operator": "Ben"}}
SETTINGS = ProcessSettings(figures=False)


@pytest.fixture()
def recordings(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Two condition folders of two blank TIFF recordings each; the tracker returns the synthetic
    drop of a recording's stem."""
    root = tmp_path / "recs"
    frames = np.full((140, 48, 32), 200, np.uint8)
    for folder, conditions in FOLDERS.items():
        (root / folder).mkdir(parents=True)
        (root / folder / "experiment.json").write_text(json.dumps({"fps": 4000, "mm_per_px": 0.025, **conditions}))
        for name in (n for n in DROPS if n.startswith(folder)):
            tifffile.imwrite(root / folder / f"{name}.tif", frames)

    def fake_track(rec, **kwargs):
        track, meta, _ = make_drop(**DROPS[rec.path.stem])
        return track, meta

    monkeypatch.setattr("tracking.track.track_recording", fake_track)
    return root


def _groups(run_dir: Path) -> pd.DataFrame:
    """The conditions `wetimpact stats` finds in a results folder, by default."""
    run = write_stats(run_dir, figures=False)
    return run.stats[[*run.group_by, "condition_label", "n"]]


def test_a_lab_condition_is_recorded_positively_and_a_new_result_column_is_no_condition(
        recordings: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before = process_recordings([recordings], tmp_path / "before", SETTINGS)
    recorded = json.loads((tmp_path / "before" / "run.json").read_text())["condition_columns"]
    # the lab's own field is a condition because the metadata said so when it was read
    assert recorded == ["layer_thickness_mm", "operator", "viscosity_mPas"]
    groups = _groups(tmp_path / "before")
    assert list(groups.columns) == [*recorded, "condition_label", "n"] and groups["n"].tolist() == [2, 2]

    as_row = ImpactFit.as_row
    monkeypatch.setattr(ImpactFit, "as_row", lambda fit: {**as_row(fit), "v_peak_m_s": fit.v_m_s})
    # a result column the schema does not know stops the run instead of becoming a condition
    with pytest.raises(ValueError, match=r"v_peak_m_s.*restitution\.tables\.DROPS"):
        process_recordings([recordings], tmp_path / "undeclared", SETTINGS)

    peak = tables.Column("v_peak_m_s", "m/s", "float", tables.RESULT, "peak speed")
    monkeypatch.setattr(tables, "DROPS", dataclasses.replace(tables.DROPS, columns=(*tables.DROPS.columns, peak)))
    after = process_recordings([recordings], tmp_path / "after", SETTINGS)
    assert after.drops["v_peak_m_s"].tolist() == before.drops["v_impact_m_s"].tolist()
    assert json.loads((tmp_path / "after" / "run.json").read_text())["condition_columns"] == recorded
    pd.testing.assert_frame_equal(_groups(tmp_path / "after"), groups)  # stats groups unchanged


def _write(run_dir: Path, drops: pd.DataFrame) -> Path:
    run_dir.mkdir(parents=True)
    drops.to_csv(run_dir / "drops.csv", index=False)
    return run_dir


def _hand_made_drops() -> pd.DataFrame:
    return pd.DataFrame({"video": ["a", "b", "c", "d"], "status": "ok", "e_n": [0.5, 0.52, 0.3, 0.32],
                         "e_n_err": 0.01, "stuck": False, "v_impact_m_s": 2.36,
                         "layer_thickness_mm": [0.2, 0.2, 0.5, 0.5], "humidity_pct": [40, 60, 40, 60]})


def test_stats_and_compare_take_the_roles_from_tables(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    drops = _hand_made_drops()
    # no run.json: the conditions are those tables.DROPS declares; humidity_pct is none of them
    assert write_stats(_write(tmp_path / "plain", drops), figures=False).group_by == ["layer_thickness_mm"]
    # run.json names it: a condition
    recorded = _write(tmp_path / "recorded", drops)
    (recorded / "run.json").write_text(json.dumps({"condition_columns": ["humidity_pct", "layer_thickness_mm"]}))
    assert write_stats(recorded, figures=False).group_by == ["layer_thickness_mm", "humidity_pct"]
    # declared a condition in tables.py: a condition without run.json too
    humidity = tables.Column("humidity_pct", "%", "float", tables.CONDITION, "air humidity")
    declared = dataclasses.replace(tables.DROPS, columns=(*tables.DROPS.columns, humidity))
    monkeypatch.setattr(tables, "DROPS", declared)
    assert write_stats(_write(tmp_path / "declared", drops), figures=False).group_by == [
        "layer_thickness_mm", "humidity_pct"]

    # compare: the conditions of stats.csv are the columns tables.STATS does not declare
    stats = pd.read_csv(tmp_path / "declared" / "stats.csv")
    assert condition_columns(drops, stats) == ["layer_thickness_mm", "humidity_pct"]
    trimmed = stats.assign(e_n_trimmed_mean=0.4)
    with pytest.raises(CompareError, match="e_n_trimmed_mean, which drops.csv lacks"):
        condition_columns(drops, trimmed)  # not declared: taken for a grouping field
    trim = tables.Column("e_n_trimmed_mean", "1", "float", tables.RESULT, "trimmed mean")
    monkeypatch.setattr(tables, "STATS", dataclasses.replace(tables.STATS, columns=(*tables.STATS.columns, trim)))
    assert condition_columns(drops, trimmed) == ["layer_thickness_mm", "humidity_pct"]


@pytest.mark.parametrize("module", ["stats", "compare"])
def test_stats_and_compare_do_not_import_the_batch_runner(module: str) -> None:
    source = Path(__file__).parents[2] / "restitution" / "condition" / f"{module}.py"
    imported = {node.module for node in ast.walk(ast.parse(source.read_text()))
                if isinstance(node, ast.ImportFrom) and node.module}
    assert "restitution.tables" in imported or "restitution" in imported
    assert not any(name.startswith("restitution.batch") for name in imported)


def test_the_tables_are_laid_out_as_declared(recordings: Path, tmp_path: Path) -> None:
    from restitution.condition.compare import COMPARE_COLUMNS
    from tracking.neck_series import NECK_COLUMNS
    from tracking.track import TRACK_COLUMNS

    result = process_recordings([recordings], tmp_path / "out", SETTINGS)
    out = tmp_path / "out"
    conditions = ["layer_thickness_mm", "operator", "viscosity_mPas"]
    assert list(result.drops.columns) == tables.DROPS.layout(conditions)
    assert json.loads((out / "run.json").read_text())["native"] is tracking.NATIVE
    for video, track_file in zip(result.drops["video"], result.drops["track_file"]):
        track = tables.TRACK.read_csv(out / track_file)
        assert list(track.columns) == list(tables.TRACK.names())
        assert (track["video"] == video).all()  # the tracks of many drops concatenate
    run = write_stats(out, figures=False)
    assert list(run.stats.columns) == tables.STATS.layout(conditions)
    assert list(pd.read_csv(out / "stats_drops.csv").columns) == tables.STATS_DROPS.layout(conditions)
    assert sorted(run.members["video"]) == sorted(DROPS)
    # the tracker's tables are what the schema says they are
    assert list(tables.PIXEL_TRACK.names()) == ["video", *TRACK_COLUMNS]
    assert list(tables.NECK_TRACK.names()) == ["video", *NECK_COLUMNS]
    assert COMPARE_COLUMNS == tables.COMPARE.names()


def test_two_runs_concatenate_with_their_dtypes(recordings: Path, tmp_path: Path) -> None:
    (recordings / "thick" / "broken.tif").write_bytes(b"not a tiff")  # an error row: no e_n, no counts
    thin = process_recordings([recordings / "thin"], tmp_path / "thin", SETTINGS)
    thick = process_recordings([recordings / "thick"], tmp_path / "thick", SETTINGS)
    assert not thin.failures and len(thick.failures) == 1
    # what the declared dtypes are for: pandas alone reads the empty error column of a run
    # without failures as numbers, and the two runs' column as object when concatenated
    plain = [pd.read_csv(tmp_path / f / "drops.csv") for f in ("thin", "thick")]
    assert plain[0]["error"].dtype == "float64" and pd.concat(plain)["error"].dtype == object
    for name, schema in (("drops.csv", tables.DROPS), ("stats.csv", tables.STATS),
                         ("stats_drops.csv", tables.STATS_DROPS)):
        runs = []
        for folder in ("thin", "thick"):
            write_stats(tmp_path / folder, figures=False)
            runs.append(schema.read_csv(tmp_path / folder / name))
        both = pd.concat(runs, ignore_index=True)
        assert list(runs[0].columns) == list(runs[1].columns) == list(both.columns)
        declared = schema.dtypes(both.columns)
        assert {c: str(both[c].dtype) for c in declared} == declared, name
    drops = pd.concat([tables.DROPS.read_csv(tmp_path / f / "drops.csv") for f in ("thin", "thick")])
    assert drops["stuck"].tolist() == [False, False, pd.NA, False, True]  # the error row has none
    assert drops["n_approach"].isna().sum() == 1


def test_a_cell_of_the_wrong_type_is_named_with_its_file(tmp_path: Path) -> None:
    path = tmp_path / "drops.csv"
    _hand_made_drops().assign(stuck="maybe").to_csv(path, index=False)
    with pytest.raises(ValueError, match=f"{path}: not a drops.csv table"):
        tables.DROPS.read_csv(path)


def test_a_placeholder_column_stands_for_every_name_of_its_shape() -> None:
    energy = tables.COMPARE_CURVES.column("energy_drag_j")
    assert energy is not None and energy.unit == "J"
    assert tables.COMPARE_CURVES.column("energy_j") is None
    assert tables.COMPARE_CURVES.role("viscosity_mPas") == "condition"  # a curve's grouping field
    with pytest.raises(ValueError, match="role"):
        tables.Column("x", "m", "float", "input", "")
