"""report.html: what goes in, that it is self-contained, and that it renders in a real browser."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from cmp_helpers import browser_render_status, chromium_path, make_results_folder
from restitution.report import (
    THUMBNAIL_WIDTH_PX,
    ReportError,
    collect_report_inputs,
    write_report,
)


def test_figures_are_sorted_into_compare_stats_and_per_drop(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    inputs = collect_report_inputs(run_dir)
    assert [p.name for p in inputs.compare_figures] == ["compare_fig11_e_n_vs_layer.png"]
    assert [p.name for p in inputs.stats_figures] == ["stats_e_n_vs_layer.png"]
    # thin_01 must not swallow thin_10's figure: a video name ends at a non-alphanumeric
    assert {v: [p.name for p in ps] for v, ps in inputs.drop_figures.items()} == {
        "thin_01": ["thin_01_fig7.png"], "thin_02": ["thin_02_fig7.png"],
        "thin_10": ["thin_10_fig7.png"],
    }
    assert set(inputs.tables) == {"compare", "stats", "drops"}


def test_report_is_self_contained_and_escapes_table_text(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    page = write_report(run_dir).read_text(encoding="utf-8")
    # no reference to anything outside the file: every src is a data URI, no links/imports
    assert re.findall(r'src="(?!data:image/png;base64,)', page) == []
    assert "http://" not in page and "https://" not in page and "<link" not in page
    assert page.count("<img ") == 5  # 1 compare + 1 stats + 3 per-drop figures
    assert "&lt;b&gt;ok&lt;/b&gt;" in page  # table text is escaped, not injected as markup
    assert '"jobs": 2' in page  # run.json settings are shown


def test_per_drop_figures_are_shrunk_to_thumbnails(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    page = write_report(run_dir).read_text(encoding="utf-8")
    thumbs = re.findall(r'<figure class="thumb"><img src="data:image/png;base64,([^"]+)"', page)
    assert len(thumbs) == 3
    for data in thumbs:
        image = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
        assert image.shape[1] == THUMBNAIL_WIDTH_PX  # the source figures are 640 px wide


def test_empty_folder_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="no drops.csv"):
        collect_report_inputs(tmp_path)
    with pytest.raises(ReportError, match="does not exist"):
        collect_report_inputs(tmp_path / "missing")


@pytest.fixture
def chromium() -> str:
    path = chromium_path()
    if path is None:
        pytest.skip("chromium not installed")
    return path


@pytest.mark.browser
def test_report_loads_in_headless_chromium_and_every_figure_renders(
        tmp_path: Path, chromium: str) -> None:
    page = write_report(make_results_folder(tmp_path / "res"))
    status = browser_render_status(chromium, page, tmp_path / "profile")
    assert status["errors"] == "0", status
    assert status["images-total"] == "5", status
    assert status["images-ok"] == "5", status


@pytest.mark.browser
def test_browser_check_detects_a_figure_that_does_not_render(tmp_path: Path, chromium: str) -> None:
    """The check above could fail: a corrupt embedded PNG is counted as not rendered."""
    page = write_report(make_results_folder(tmp_path / "res"))
    text = page.read_text(encoding="utf-8")
    broken = text.replace('src="data:image/png;base64,', 'src="data:image/png;base64,AAAA', 1)
    page.write_text(broken, encoding="utf-8")
    status = browser_render_status(chromium, page, tmp_path / "profile")
    assert status["images-total"] == "5" and status["images-ok"] == "4", status


def test_report_command_writes_the_page_or_says_why_not(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from restitution.cli import main

    run_dir = make_results_folder(tmp_path / "res")
    outcome = CliRunner().invoke(main, ["report", str(run_dir), "-o", str(tmp_path / "r.html"),
                                        "--title", "Lab <run> 7"])
    assert outcome.exit_code == 0, outcome.output
    assert "<title>Lab &lt;run&gt; 7</title>" in (tmp_path / "r.html").read_text(encoding="utf-8")
    outcome = CliRunner().invoke(main, ["report", str(tmp_path / "empty")])
    assert outcome.exit_code == 1 and "does not exist" in outcome.output


def test_figures_of_stats_and_compare_carry_a_caption_saying_what_they_show(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    page = write_report(run_dir).read_text(encoding="utf-8")
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page, re.S)
    fig11 = next(c for c in captions if "compare_fig11_e_n_vs_layer.png" in c)
    assert fig11.startswith("Fig 11: e_n against the layer thickness")  # was the bare file stem
    assert "stats_e_n_vs_layer" in captions  # a figure of unknown kind keeps its name
