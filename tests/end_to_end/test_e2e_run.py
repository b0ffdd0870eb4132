"""The README's main command, `wetimpact run sample_videos --out results`, end to end.

Runs the chain once on the bundled synthetic recordings and checks what a user gets: every
output file, e_n per drop against the camera's ground truth, the comparison with the
simulator, and (where Debian's chromium is installed, as .ci/run ensures) the report
rendered in a real headless browser. One test function, so that pytest-xdist does not run
the chain once per worker.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main

# the headless-browser helper of the report tests lives beside them (tests/test_restitution/)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test_restitution"))
from cmp_helpers import browser_render_status, chromium_path  # noqa: E402

#: per-drop truth written by the synthetic camera beside each recording
TRUTH_SUFFIX = ".truth.json"


@pytest.fixture
def sample_videos(project_root: Path) -> Path:
    folder = project_root / "sample_videos"
    if not any(folder.rglob(f"*{TRUTH_SUFFIX}")):
        pytest.skip("sample_videos has no synthetic recordings with ground truth yet")
    return folder


def _run_readme_command(sample_videos: Path, work: Path) -> Path:
    """Run the README command in a scratch folder, exactly as a user types it."""
    cwd = Path.cwd()
    shutil.copytree(sample_videos, work / "sample_videos")
    os.chdir(work)
    try:
        outcome = CliRunner().invoke(main, ["run", "sample_videos", "--out", "results"])
    finally:
        os.chdir(cwd)
    assert outcome.exit_code == 0, outcome.output + repr(outcome.exception)
    return work / "results"


def test_readme_main_command_end_to_end(sample_videos: Path, tmp_path: Path) -> None:
    results = _run_readme_command(sample_videos, tmp_path)
    _check_every_output_is_written(results)
    _check_e_n_per_drop_is_near_the_truth(results, sample_videos)
    _check_compare_simulates_every_measured_condition(results)
    chromium = chromium_path()
    if chromium is not None:
        _check_report_renders_every_figure(results, chromium, tmp_path / "profile")


def _truth_of(recording: Path) -> dict:
    """The camera's summary truth beside a recording (``<stem>.truth.json``)."""
    summary = json.loads(recording.with_name(recording.name.split(".")[0] + TRUTH_SUFFIX).read_text())
    return summary.get("summary", summary)


def _check_every_output_is_written(results: Path) -> None:
    for name in ("drops.csv", "stats.csv", "compare.csv", "compare.json", "run.json",
                 "report.html", "figures/compare_fig11_e_n_vs_layer.png"):
        assert (results / name).is_file(), name
    drops = pd.read_csv(results / "drops.csv")
    assert (drops["status"] == "ok").all(), drops[["video", "status", "error"]]
    assert all((results / f).is_file() for f in drops["track_file"])


def _check_e_n_per_drop_is_near_the_truth(results: Path, sample_videos: Path) -> None:
    drops = pd.read_csv(results / "drops.csv")
    assert len(drops) == len(list(sample_videos.rglob(f"*{TRUTH_SUFFIX}")))
    truth = [_truth_of(results.parent / p) for p in drops["path"]]
    e_true = np.array([t["e_n"] for t in truth])
    assert (drops["stuck"].astype(bool).to_numpy() == np.array([bool(t["stuck"]) for t in truth])).all()
    error = np.abs(drops["e_n"].to_numpy() - e_true)
    # issue 5's accuracy targets for the tracker + fit on the synthetic camera: median 0.005,
    # 95th percentile 0.015; on a handful of drops the worst drop stands for the 95th percentile
    assert np.median(error) <= 0.005, drops[["video", "e_n"]].assign(e_true=e_true)
    assert error.max() <= 0.015, drops[["video", "e_n"]].assign(e_true=e_true)


def _check_compare_simulates_every_measured_condition(results: Path) -> None:
    stats = pd.read_csv(results / "stats.csv")
    table = pd.read_csv(results / "compare.csv")
    assert len(table) == len(stats)
    assert table["e_n_sim"].between(0.0, 1.0).all() and (table["sim_status"] >= 0).all()
    dry = table[table["layer_thickness_mm"] == 0.0]
    # a dry wall with the paper's alpha_d = 0.23 (contact ends at zero force): e_n = 0.7382
    # independent of speed (simulator_anchors.md T1b); 2e-3 allows for gravity over the ~5 us
    # contact and the solver tolerance
    assert np.allclose(dry["e_n_sim"], 0.7382, atol=2e-3)


def _check_report_renders_every_figure(results: Path, chromium: str, profile: Path) -> None:
    page = results / "report.html"
    n_figures = page.read_text(encoding="utf-8").count("<img ")
    # compare (Fig 11, one Fig 12 per liquid, Fig 13), stats and per-drop figures
    assert n_figures >= 3 + len(pd.read_csv(results / "drops.csv"))
    status = browser_render_status(chromium, page, profile)
    assert status["errors"] == "0", status
    assert status["images-ok"] == status["images-total"] == str(n_figures), status
