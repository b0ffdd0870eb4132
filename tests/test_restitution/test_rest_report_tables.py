"""The report takes the roles, units and dtypes of the results tables from restitution.tables:
its per-drop table shows the declared results (with their units) and the drops' conditions, a
column added by hand is neither; the headline's conditions and quantities are the declared
ones; the tables are read in their declared dtypes (a hand-edited cell: as it stands, said);
the outliers come from stats_drops.csv."""

from __future__ import annotations

import dataclasses
import html
import json
import re
from pathlib import Path

import pandas as pd
import pytest

from cmp_helpers import make_results_folder
from restitution import tables
from restitution.report.headline import conditions_table
from restitution.report.page import collect_report_inputs, write_report


def _declare(monkeypatch: pytest.MonkeyPatch, name: str, schema: str, column: tables.Column) -> None:
    """``column`` added to the table ``schema`` of restitution.tables, for this test."""
    table = getattr(tables, schema)
    monkeypatch.setattr(tables, schema, dataclasses.replace(table, columns=(*table.columns, column)))
    assert getattr(tables, schema).column(name) is column


def _drop_table(page: Path) -> tuple[list[str], list[list[str]]]:
    """The per-drop table of a report: its header cells (as HTML) and its rows' cells."""
    text = page.read_text(encoding="utf-8")
    table = re.search(r"<summary>Per-drop table.*?<table>(.*?)</table>", text, re.S).group(1)
    headers = re.findall(r"<th[^>]*>(.*?)</th>", table)
    rows = [re.findall(r"<td[^>]*>(.*?)</td>", row) for row in re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1])]
    return headers, rows


def _names(headers: list[str]) -> list[str]:
    return [re.sub(r"<br>.*|<[^>]+>", "", h) for h in headers]


def test_the_drop_table_shows_the_declared_results_with_their_units_and_the_runs_conditions(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    drops = pd.read_csv(run_dir / "drops.csv").assign(v_peak_m_s=[2.41, 2.42, 2.43], humidity_pct=[40, 45, 50])
    drops.to_csv(run_dir / "drops.csv", index=False)
    headers, _ = _drop_table(write_report(run_dir))
    # neither declared nor recorded as a condition: not shown (and never taken for a condition)
    assert _names(headers) == ["video", "status", "e_n", "e_n_err", "v_impact_m_s", "stuck",
                               "layer_thickness_mm", "viscosity_mPas"]
    assert collect_report_inputs(run_dir).conditions == ["layer_thickness_mm", "viscosity_mPas"]
    # the header carries the declared unit and meaning; a dimensionless number no unit
    impact = tables.DROPS.column("v_impact_m_s")
    assert headers[4] == f'<span title="{html.escape(impact.doc)}">v_impact_m_s</span><br><span class="unit">m/s</span>'
    assert headers[2] == f'<span title="{html.escape(tables.DROPS.column("e_n").doc)}">e_n</span>'

    _declare(monkeypatch, "v_peak_m_s", "DROPS",
             tables.Column("v_peak_m_s", "m/s", "float", tables.RESULT, "peak speed of the approach"))
    # the run recorded humidity_pct as a condition field of its metadata
    (run_dir / "run.json").write_text(json.dumps({"settings": {"jobs": 2}, "condition_columns": [
        "humidity_pct", "layer_thickness_mm", "viscosity_mPas"]}))
    headers, rows = _drop_table(write_report(run_dir))
    assert _names(headers) == ["video", "status", "e_n", "e_n_err", "v_impact_m_s", "stuck", "v_peak_m_s",
                               "layer_thickness_mm", "viscosity_mPas", "humidity_pct"]
    assert headers[6] == '<span title="peak speed of the approach">v_peak_m_s</span><br><span class="unit">m/s</span>'
    assert headers[9] == "humidity_pct"  # a lab's field: a condition, no declared unit
    assert [r[6] for r in rows] == ["2.41", "2.42", "2.43"] and [r[9] for r in rows] == ["40", "45", "50"]


def _compare_and_stats() -> tuple[pd.DataFrame, pd.DataFrame]:
    """compare.csv and stats.csv of three conditions that differ in h_s and a lab's humidity."""
    compare = pd.DataFrame({
        "condition": ["a", "b", "c"], "layer_thickness_mm": [0.2, 0.2, 0.5], "humidity_pct": [40.0, 60.0, 40.0],
        "n_ok": [3, 3, 3], "v_impact_m_s": 2.36, "e_n_mean": [0.62, 0.6, 0.53], "e_n_ci_low": [0.57, 0.55, 0.5],
        "e_n_ci_high": [0.68, 0.65, 0.56], "e_n_sim": [0.61, 0.61, 0.52], "e_n_residual": [0.01, -0.01, 0.01],
        "inside_ci": True, "stuck_fraction": 0.0, "stuck_sim": False, "sim_status": 0, "sim_message": "ok"})
    stats = compare[["condition", "layer_thickness_mm", "humidity_pct"]].assign(
        n=[5, 3, 3], n_failed=[2, 0, 0], n_stuck=0)
    return compare, stats


def _headline(compare: pd.DataFrame, stats: pd.DataFrame) -> tuple[list[str], list[str]]:
    html = conditions_table(compare, stats)
    rows = re.findall(r"<tr>(.*?)</tr>", html.split("<tbody>")[1])
    return re.findall(r"<th[^>]*>([^<]*)</th>", html), rows


def test_the_headline_quantities_are_the_declared_numeric_conditions(monkeypatch: pytest.MonkeyPatch) -> None:
    compare, stats = _compare_and_stats()
    headers, rows = _headline(compare, stats)
    assert headers[:3] == ["condition", "h_s (µm)", "drops measured"]  # humidity_pct: not declared
    assert "3 of 5" in rows[0] and "(2 failed)" in rows[0]  # merged on both conditions
    _declare(monkeypatch, "humidity_pct", "DROPS",
             tables.Column("humidity_pct", "%", "float", tables.CONDITION, "air humidity"))
    headers, rows = _headline(compare, stats)
    assert headers[:4] == ["condition", "h_s (µm)", "humidity_pct (%)", "drops measured"]
    assert [re.findall(r"<td[^>]*>([^<]*)</td>", r)[2] for r in rows] == ["40", "60", "40"]


def test_the_headline_merges_stats_on_the_conditions_compare_declares_none_of(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A column compare.csv writes is no condition once declared in tables.COMPARE: the drop
    counts of stats.csv are merged on the conditions alone."""
    compare, stats = _compare_and_stats()
    compare = compare.assign(e_n_median=[0.61, 0.6, 0.53])  # a new result of compare's
    stats = stats.assign(e_n_median=[0.615, 0.6, 0.53])  # stats' own, unrounded
    _, rows = _headline(compare, stats)
    assert "3 of 5" not in rows[0]  # undeclared: taken for a condition, the rows do not meet
    _declare(monkeypatch, "e_n_median", "COMPARE",
             tables.Column("e_n_median", "1", "float", tables.RESULT, "median e_n"))
    _, rows = _headline(compare, stats)
    assert "3 of 5" in rows[0] and "(2 failed)" in rows[0]


def test_the_tables_are_read_in_their_declared_dtypes(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    compare = pd.read_csv(run_dir / "compare.csv")
    compare = compare.assign(stuck_fraction=[0.0], stuck_sim=[None], sim_status=[-1])  # not simulated
    compare.to_csv(run_dir / "compare.csv", index=False)
    inputs = collect_report_inputs(run_dir)
    assert str(inputs.tables["drops"]["stuck"].dtype) == "boolean"
    assert str(inputs.tables["compare"]["sim_status"].dtype) == "Int64"
    assert inputs.tables["compare"]["stuck_sim"].isna().all() and not inputs.notes
    text = write_report(run_dir).read_text(encoding="utf-8")
    headline = re.search(r'<table class="headline">(.*?)</table>', text, re.S).group(1)
    assert "0.600" in headline and "(sticks)" not in headline and "rebounds" not in headline  # no verdict
    assert "&lt;NA&gt;" not in text


def test_a_cell_of_the_wrong_type_shows_the_table_as_it_stands_and_says_so(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    drops = pd.read_csv(run_dir / "drops.csv").astype({"e_n_err": object})
    drops.loc[0, "e_n_err"] = "?"
    drops.to_csv(run_dir / "drops.csv", index=False)
    inputs = collect_report_inputs(run_dir)
    assert inputs.tables["drops"]["e_n_err"].tolist() == ["?", "0.01", "0.01"]
    assert inputs.notes == ["drops.csv is shown as it stands: a cell is not of its column's type (could not "
                            "convert string to float: '?'; edited by hand?)."]
    text = write_report(run_dir).read_text(encoding="utf-8")
    assert "± ?" in text and "could not convert string to float: &#x27;?&#x27;" in text


def test_the_outliers_are_those_stats_drops_flags(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    members = pd.DataFrame({"layer_thickness_mm": 0.2, "viscosity_mPas": 4.5, "condition_label": "all drops",
                            "video": ["thin_01", "thin_02", "thin_10"], "outlier": [False, False, False]})
    members.to_csv(run_dir / "stats_drops.csv", index=False)
    headers, _ = _drop_table(write_report(run_dir))
    assert "outlier" not in _names(headers)  # none flagged: no column
    members.assign(outlier=[False, True, False]).to_csv(run_dir / "stats_drops.csv", index=False)
    page = write_report(run_dir)
    headers, rows = _drop_table(page)
    assert _names(headers)[-1] == "outlier"
    assert headers[-1] == f'<span title="{html.escape(tables.STATS_DROPS.column("outlier").doc)}">outlier</span>'
    assert [r[-1] for r in rows] == ["", "yes", ""]
    gallery = page.read_text(encoding="utf-8").split('<section id="drops">')[1]
    assert gallery.count("an outlier of its condition") == 1
    assert re.search(r"<h4>thin_02<span[^>]*>[^<]*an outlier of its condition", gallery)
