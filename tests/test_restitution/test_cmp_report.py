"""report.html: what goes in, embedded and linked figures, the paged gallery at 10,000 drops,
and that it renders in a real browser."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from urllib.parse import unquote

import pandas as pd
import pytest

from cmp_helpers import browser_render_status, chromium_path, make_results_folder, save_line_figure
from restitution.drop.figures import drop_figure_paths
from restitution.report.headline import FAILED_SHOWN
from restitution.report.html_table import MAX_CELL_CHARS
from restitution.report.page import (
    GALLERY_PAGE_DROPS,
    SETTINGS_LIST_SHOWN,
    ReportError,
    collect_report_inputs,
    gallery_page_name,
    write_report,
)


def test_figures_are_sorted_into_compare_stats_and_per_drop(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    inputs = collect_report_inputs(run_dir)
    assert [p.name for p in inputs.compare_figures] == ["compare_fig11_e_n_vs_layer.png"]
    assert [p.name for p in inputs.stats_figures] == ["stats_e_n_vs_layer.png"]
    assert {v: [(caption, p.name) for caption, p in files] for v, files in inputs.drop_figures.items()} == {
        video: [("v(x), Fig 7", f"{video}_vx.png")] for video in ("thin_01", "thin_02", "thin_10")}
    assert set(inputs.tables) == {"compare", "stats", "drops"}


def test_a_drops_figures_are_the_files_its_row_names(tmp_path: Path) -> None:
    """drops.csv's figure_vx_file and figure_overlay_file, and compare's figure of the drop;
    nothing found by its name under figures/, nothing outside the results folder."""
    run_dir = make_results_folder(tmp_path / "res")
    drops = pd.read_csv(run_dir / "drops.csv")
    elsewhere = save_line_figure(run_dir / "figures" / "mine" / "first.png")  # named by the row: shown
    drops["figure_overlay_file"] = ["figures/mine/first.png", "../outside.png", ""]
    save_line_figure(tmp_path / "outside.png")
    drops.loc[2, "figure_vx_file"] = "figures/drops/gone.png"  # named but not there
    drops.to_csv(run_dir / "drops.csv", index=False)
    sim = save_line_figure(run_dir / "figures" / "compare_drops" / "thin_01_sim.png")
    # by name only, never by a row: a stale figure of process and one of compare
    save_line_figure(drop_figure_paths(run_dir, "thin_10")["overlay"].with_name("thin_10_overlay.png"))
    save_line_figure(run_dir / "figures" / "compare_drops" / "thin_1_sim.png")
    inputs = collect_report_inputs(run_dir)
    assert {v: [(caption, p) for caption, p in files] for v, files in inputs.drop_figures.items()} == {
        "thin_01": [("v(x), Fig 7", run_dir / drops.loc[0, "figure_vx_file"]), ("measured vs simulated", sim),
                    ("frames with fits", elsewhere)],
        "thin_02": [("v(x), Fig 7", run_dir / drops.loc[1, "figure_vx_file"])]}
    # a folder of figures that is neither per-drop folder holds statistics figures
    assert [p.name for p in inputs.stats_figures] == ["first.png", "stats_e_n_vs_layer.png"]


def _links(page: Path) -> list[str]:
    return re.findall(r'(?:src|href)="(?!data:)([^"#]+)', page.read_text(encoding="utf-8"))


def test_condition_figures_are_embedded_and_drop_figures_linked_as_clickable_thumbnails(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    page = write_report(run_dir)
    text = page.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text and "<link" not in text
    assert text.count("<img ") == 5 and text.count('src="data:image/png;base64,') == 2  # compare + stats
    thumbs = re.findall(r'<figure class="thumb"><a href="([^"]+)"><img src="([^"]+)"', text)
    assert len(thumbs) == 3 and all(href == src for href, src in thumbs)  # a click opens the figure
    assert all((page.parent / unquote(link)).is_file() for link in _links(page))
    assert "&lt;b&gt;ok&lt;/b&gt;" in text  # table text is escaped, not injected as markup
    assert '"jobs": 2' in text  # run.json settings are shown


def test_links_are_relative_to_where_the_page_is_written(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    page = write_report(run_dir, tmp_path / "elsewhere" / "lab.html")
    links = _links(page)
    assert links and all((page.parent / unquote(link)).is_file() for link in links)
    assert all(link.startswith("../res/figures/") for link in links)


def test_failed_recordings_come_first_with_their_reasons(tmp_path: Path) -> None:
    run_dir = make_results_folder(tmp_path / "res")
    drops = pd.read_csv(run_dir / "drops.csv")
    drops.loc[1, ["status", "error"]] = ["error", "thin_02.avi: file is truncated"]
    drops.to_csv(run_dir / "drops.csv", index=False)
    text = write_report(run_dir).read_text(encoding="utf-8")
    failed = text.index('<section id="failed"')
    assert failed < text.index('<section id="conditions">')
    assert "1 of 3" in text[failed:] and "thin_02.avi: file is truncated" in text[failed:]


def _many_drops_folder(run_dir: Path, n: int, n_failed: int) -> Path:
    """A results folder of ``n`` drops, the first ``n_failed`` failed, every other drop's
    figures hard links to two real files in the sharded layout of `process`."""
    make_results_folder(run_dir)
    videos = [f"drop_{i:05d}" for i in range(n)]
    failed = [i < n_failed for i in range(n)]
    errors = [f"drop_{i:05d}.avi: no wall found" if f else "" for i, f in enumerate(failed)]
    errors[0] += ": " + "a long message; " * 100  # a cell longer than the page shows
    figures = [drop_figure_paths(run_dir, video)["vx"] for video in videos]
    pd.DataFrame({
        "video": videos, "status": ["error" if f else "ok" for f in failed], "error": errors,
        "e_n": [0.6 + 1e-5 * i for i in range(n)], "e_n_err": 0.001, "stuck": False,
        "layer_thickness_mm": 0.2, "viscosity_mPas": 4.5,
        "figure_vx_file": ["" if bad else path.relative_to(run_dir).as_posix() for path, bad in zip(figures, failed)],
    }).to_csv(run_dir / "drops.csv", index=False)
    vx = save_line_figure(run_dir.parent / "one_vx.png")
    for target, bad in zip(figures, failed):
        if not bad:
            target.parent.mkdir(parents=True, exist_ok=True)
            os.link(vx, target)
    return run_dir


def test_the_report_of_10000_drops_stays_small_and_pages_the_gallery(tmp_path: Path) -> None:
    n, n_failed = 10_000, 30
    run_dir = _many_drops_folder(tmp_path / "res", n, n_failed)
    page = write_report(run_dir)
    pages = sorted((run_dir / "report_drops").glob("page-*.html"))
    assert len(pages) == n // GALLERY_PAGE_DROPS
    assert page.stat().st_size < 2e5  # the bound is 20 MB; it does not grow with n
    assert max(p.stat().st_size for p in pages) < 1e6
    text = page.read_text(encoding="utf-8")
    assert text.count("<img ") == 2  # only the per-condition figures: drops are on the pages
    assert "more characters in the CSV file" in text  # the long error is cut
    assert f"{n_failed} of {n}" in text and "drop_00029.avi: no wall found" in text
    assert all((page.parent / unquote(link)).is_file() for link in _links(page))
    last = pages[-1].read_text(encoding="utf-8")
    assert "drop_09999" in last and last.count('<figure class="thumb">') == GALLERY_PAGE_DROPS
    assert all((pages[-1].parent / unquote(link)).is_file() for link in _links(pages[-1]))


def test_the_report_stays_small_when_most_recordings_fail_or_warn(tmp_path: Path) -> None:
    # the failed and the warned recordings are the lists of report.html that grow with the
    # drops: each is cut at FAILED_SHOWN rows and every cell at MAX_CELL_CHARS, so the page is
    # bounded (the bound: 20 MB at any N) however many fail
    n_failed, n_warned = FAILED_SHOWN + 100, FAILED_SHOWN + 50
    run_dir = _many_drops_folder(tmp_path / "res", n_failed + n_warned, n_failed)
    drops = pd.read_csv(run_dir / "drops.csv")
    long = "a long message; " * 100
    drops["error"] = [f"{v}.avi: no wall found: {long}" if s == "error" else "" for v, s in zip(drops["video"], drops["status"])]
    drops["warning"] = [f"{v}: fps guessed: {long}" if s == "ok" else "" for v, s in zip(drops["video"], drops["status"])]
    drops.to_csv(run_dir / "drops.csv", index=False)
    text = write_report(run_dir).read_text(encoding="utf-8")
    assert text.index('<section id="failed"') < text.index('<section id="conditions">')
    last_shown, first_cut = f"drop_{FAILED_SHOWN - 1:05d}", f"drop_{FAILED_SHOWN:05d}"
    assert f"{last_shown}.avi: no wall found" in text and f"{first_cut}.avi: no wall found" not in text
    assert f"The first {FAILED_SHOWN} are listed; 100 more are in drops.csv" in text
    warned = [f"drop_{i:05d}: fps guessed" for i in range(n_failed, n_failed + n_warned)]
    assert f"{n_warned} recordings measured with a warning" in text
    assert warned[FAILED_SHOWN - 1] in text and warned[FAILED_SHOWN] not in text
    assert len(text.encode("utf-8")) < 2 * FAILED_SHOWN * 2 * MAX_CELL_CHARS + 5e5  # 2 lists of cut cells + the rest


def test_run_json_is_shown_with_its_lists_cut(tmp_path: Path) -> None:
    # run.json names every recording (55 bytes each: 550 kB of the page at 10,000 recordings)
    run_dir = make_results_folder(tmp_path / "res")
    recordings = [f"/data/lab/2026-12-21/rec_{i:05d}.avi" for i in range(10_000)]
    (run_dir / "run.json").write_text(json.dumps({"jobs": 2, "recordings": recordings, "recordings_left": []}))
    text = write_report(run_dir).read_text(encoding="utf-8")
    assert recordings[SETTINGS_LIST_SHOWN - 1] in text and recordings[SETTINGS_LIST_SHOWN] not in text
    assert f"... {10_000 - SETTINGS_LIST_SHOWN} more in run.json" in text
    assert '"recordings_left": []' in text and '"jobs": 2' in text
    assert len(text.encode("utf-8")) < 2e5


def test_a_shorter_report_removes_the_gallery_pages_it_no_longer_has(tmp_path: Path) -> None:
    run_dir = _many_drops_folder(tmp_path / "res", 3 * GALLERY_PAGE_DROPS, 0)
    write_report(run_dir)
    drops = pd.read_csv(run_dir / "drops.csv")
    drops.head(2 * GALLERY_PAGE_DROPS - 1).to_csv(run_dir / "drops.csv", index=False)
    write_report(run_dir)
    assert sorted(p.name for p in (run_dir / "report_drops").glob("*.html")) == [
        gallery_page_name(1), gallery_page_name(2)]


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
    # the question the figure answers, then what it shows (it was the bare file stem)
    assert fig11.startswith("Does the model reproduce the measured e_n?") and "(Fig 11)" in fig11
    assert "stats_e_n_vs_layer" in captions  # a figure of unknown kind keeps its name
