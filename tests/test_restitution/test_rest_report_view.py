"""The report as its reader meets it: failed recordings first and never folded away, the
headline numbers per condition in one narrow table, drops in natural order, the settings
folded, no debugging text, and (in headless Chromium at 1280 x 900) the failures above the
fold."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from cmp_helpers import browser_render_status, chromium_path, make_results_folder
from restitution.report.headline import conditions_table, failure_reason
from restitution.report.html_table import natural_key
from restitution.report.page import write_report


def _with_failures(run_dir: Path) -> Path:
    """The helper's results folder with two failed recordings (their errors name their path,
    as process writes them) and drops named so that text order is not natural order."""
    make_results_folder(run_dir)
    drops = pd.read_csv(run_dir / "drops.csv")
    drops["path"] = [f"/lab/rec/{v}.avi" for v in drops["video"]]
    failed = pd.DataFrame({
        "video": ["drop_10", "drop_2"], "status": ["error", "error"],
        "error": ["/lab/rec/drop_10.avi: file is truncated: the container lists 48 frames, only 7 can be decoded",
                  "/lab/rec/drop_2.avi: not an AVI file"],
        "path": ["/lab/rec/drop_10.avi", "/lab/rec/drop_2.avi"], "layer_thickness_mm": 0.2, "viscosity_mPas": 4.5})
    pd.concat([drops, failed]).to_csv(run_dir / "drops.csv", index=False)
    return run_dir


def _section(text: str, anchor: str) -> str:
    match = re.search(rf'<section id="{anchor}"[^>]*>(.*?)</section>', text, re.S)
    assert match, anchor
    return match.group(1)


def test_names_sort_in_natural_order() -> None:
    names = ["drop_10", "drop_2", "Drop_1", "h1000um", "h200um", "drop_2b"]
    assert sorted(names, key=natural_key) == ["Drop_1", "drop_2", "drop_2b", "drop_10", "h200um", "h1000um"]


def test_failed_recordings_open_the_report_with_their_reasons_in_natural_order(tmp_path: Path) -> None:
    text = write_report(_with_failures(tmp_path / "res")).read_text(encoding="utf-8")
    assert text.index('<section id="failed" class="alert">') < text.index('<section id="conditions"')
    failed = _section(text, "failed")
    assert "<details" not in failed  # never only in a collapsed table
    assert "2 of 5" in failed
    rows = re.findall(r"<tr><td[^>]*>(drop_\d+)</td><td[^>]*>([^<]*)</td>", failed)
    assert [r[0] for r in rows] == ["drop_2", "drop_10"]
    # the reason without the path in front of it (the path has a column of its own)
    assert rows[1][1] == "file is truncated: the container lists 48 frames, only 7 can be decoded"
    gallery = _section(text, "drops")
    order = [gallery.index(f"<h4>{v}") for v in ("drop_2", "drop_10", "thin_01", "thin_02", "thin_10")]
    assert order == sorted(order)
    assert '<div class="drop failed"><h4>drop_2' in gallery
    summary = re.search(r'<p class="summary">(.*?)</p>', text, re.S).group(1)
    assert "2 failed" in summary and "3 measured" in summary


def test_a_report_without_failures_says_so_in_one_line(tmp_path: Path) -> None:
    text = write_report(make_results_folder(tmp_path / "res")).read_text(encoding="utf-8")
    failed = _section(text, "failed")
    assert "None: all 3 recordings were measured" in failed and "<table" not in failed
    assert '<section id="failed" class="alert">' not in text


def test_failure_reason_keeps_a_message_that_does_not_start_with_the_path() -> None:
    assert failure_reason({"error": "no wall found", "path": "/x/a.avi"}) == "no wall found"
    assert failure_reason({"error": "a.avi: no wall found", "path": "/x/a.avi"}) == "no wall found"
    assert failure_reason({"error": float("nan"), "path": "/x/a.avi"}) == ""


def _compare_table() -> pd.DataFrame:
    """compare.csv of four conditions, with every column compare writes."""
    return pd.DataFrame({
        "condition": ["h500", "dry", "h200_eta50", "h200"], "layer_thickness_mm": [0.5, 0.0, 0.2, 0.2],
        "viscosity_mPas": [4.5, float("nan"), 50.0, 4.5], "surface_tension_mN_m": [43.6, float("nan"), 43.6, 43.6],
        "n_ok": [3, 3, 3, 3], "v_impact_m_s": [2.36] * 4, "e_n_mean": [0.53, 0.748, 0.0, 0.62],
        "e_n_ci_low": [0.50, 0.70, 0.0, 0.57], "e_n_ci_high": [0.56, 0.79, 0.0, 0.68],
        "e_n_sim": [0.40, 0.738, 0.0, 0.61], "e_n_residual": [0.13, 0.01, 0.0, 0.01],
        "inside_ci": [False, True, True, True], "rupture_height_mm": [2.1, float("nan"), float("nan"), 2.15],
        "rupture_height_mm_sim": [2.1, float("nan"), float("nan"), 1.9], "stuck_fraction": [0.0, 0.0, 1.0, 0.0],
        "stuck_sim": [False, False, True, False], "sim_status": 0, "sim_message": "ok"})


def _stats_table(compare: pd.DataFrame) -> pd.DataFrame:
    return compare[["condition", "layer_thickness_mm", "viscosity_mPas", "surface_tension_mN_m"]].assign(
        n=[3, 3, 3, 5], n_failed=[0, 0, 0, 2], n_stuck=[0, 0, 3, 0])


def test_the_headline_table_holds_the_key_numbers_of_every_condition() -> None:
    compare = _compare_table()
    html = conditions_table(compare, _stats_table(compare))
    headers = re.findall(r"<th[^>]*>([^<]*)</th>", html)
    assert headers == ["condition", "h_s (µm)", "η (mPa·s)", "drops measured", "v (m/s)",
                       "e_n measured [95 % CI]", "e_n simulated", "stuck: measured / simulated",
                       "rupture height (mm)"]  # γ is the same for every liquid: named above the table
    assert "Every liquid: γ = 43.6 mN/m" in html
    rows = re.findall(r"<tr>(.*?)</tr>", html.split("<tbody>")[1])
    assert [re.search(r"<td[^>]*>([^<]*)</td>", r).group(1) for r in rows] == ["dry", "h200", "h200_eta50", "h500"]
    dry, h200, stuck, h500 = rows
    assert "0.748" in dry and "[0.700, 0.790]" in dry and "0.738" in dry and "inside CI" in dry
    assert "3 of 5" in h200 and "(2 failed)" in h200
    assert "(sim 1.90)" in h200 and "(sim" not in h500  # only where the model's height differs
    assert "every drop stuck" in stuck and "(sticks)" in stuck and "3 of 3 / sticks" in stuck
    assert "outside CI" in h500


def test_settings_are_folded_and_there_is_no_debugging_text(tmp_path: Path) -> None:
    text = write_report(_with_failures(tmp_path / "res")).read_text(encoding="utf-8")
    settings = _section(text, "settings")
    assert settings.count("<details>") == 3 and '"jobs": 2' in settings  # run.json, versions, files
    assert re.search(r'<p id="render-status" hidden', text)  # read by the browser tests, not shown


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="chromium not installed")
def test_the_failed_recordings_are_above_the_fold_at_1280_px(tmp_path: Path) -> None:
    chromium = chromium_path()
    page = write_report(_with_failures(tmp_path / "res"))
    status = browser_render_status(chromium, page, tmp_path / "profile", window="1280,900")
    # the viewport of a 1280 x 900 window (headless Chromium keeps ~140 px of it for its frame)
    fold = int(status["window-height"])
    assert status["window-width"] == "1280" and 700 <= fold <= 900, status
    assert 0 < int(status["failed-top"]) < int(status["failed-bottom"]) <= fold, status
    # the check can fail: the same block pushed down by a tall element is reported below the fold
    text = page.read_text(encoding="utf-8")
    page.write_text(text.replace("<section id=\"failed\"", "<div style=\"height: 1200px\"></div>"
                                 "<section id=\"failed\"", 1), encoding="utf-8")
    status = browser_render_status(chromium, page, tmp_path / "profile2", window="1280,900")
    assert int(status["failed-bottom"]) > int(status["window-height"]), status


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="chromium not installed")
def test_every_column_of_the_headline_table_is_in_view_at_1280_px(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    compare = _compare_table()
    compare["condition"] = [f"{c}um_eta4.5mPas_v2.36" for c in compare["condition"]]  # the sample's names
    compare.to_csv(run_dir / "compare.csv", index=False)
    _stats_table(compare).to_csv(run_dir / "stats.csv", index=False)
    page = write_report(run_dir)
    status = browser_render_status(chromium_path(), page, tmp_path / "profile", window="1280,900")
    assert status["headline-overflow"] == "0", status
    # the check can fail: in a 700 px window the same table runs past its box
    status = browser_render_status(chromium_path(), page, tmp_path / "profile2", window="700,900")
    assert int(status["headline-overflow"]) > 0, status
