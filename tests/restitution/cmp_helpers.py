"""Helpers of the compare/report tests: hand-made results folders and a headless Chromium."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)


def chromium_path() -> str | None:
    """The headless browser used by the browser tests, or None when it is not installed."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def browser_render_status(chromium: str, page: Path, user_data_dir: Path) -> dict[str, str]:
    """Load ``page`` in headless Chromium and read back the report's ``#render-status``.

    The page's own load handler writes how many images decoded (``img.complete &&
    naturalWidth > 0``) and how many script errors happened into that element; the DOM is
    dumped after the load event has run (virtual time budget).
    """
    command = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={user_data_dir}",
               "--virtual-time-budget=10000", "--dump-dom", page.resolve().as_uri()]
    done = subprocess.run(command, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    match = re.search(r'<p id="render-status"([^>]*)>([^<]*)</p>', done.stdout)
    assert match, "no #render-status element in the dumped DOM"
    status = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', match.group(1)))
    status["text"] = match.group(2)
    return status


def save_line_figure(path: Path, size_in: tuple[float, float] = (6.0, 4.0)) -> Path:
    """A small real PNG figure (a line plot) at ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=size_in)
    ax.plot([0, 1, 2], [0.7, 0.6, 0.4])
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def make_results_folder(run_dir: Path) -> Path:
    """A results folder as process/stats/compare would leave it: tables, run.json, figures."""
    run_dir.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({
        "video": ["thin_01", "thin_02", "thin_10"], "status": ["ok", "ok", "ok"],
        "e_n": [0.61, 0.63, 0.62], "e_n_err": [0.01, 0.01, 0.01],
        "v_impact_m_s": [2.36, 2.35, 2.37], "stuck": [False, False, False],
        "layer_thickness_mm": [0.2, 0.2, 0.2], "viscosity_mPas": [4.5, 4.5, 4.5],
    }).to_csv(run_dir / "drops.csv", index=False)
    pd.DataFrame({"layer_thickness_mm": [0.2], "viscosity_mPas": [4.5], "n": [3],
                  "e_n_mean": [0.62], "e_n_ci_low": [0.61], "e_n_ci_high": [0.63]}
                 ).to_csv(run_dir / "stats.csv", index=False)
    pd.DataFrame({"layer_thickness_mm": [0.2], "viscosity_mPas": [4.5], "e_n_mean": [0.62],
                  "e_n_sim": [0.6], "inside_ci": [False], "sim_message": ["<b>ok</b>"]}
                 ).to_csv(run_dir / "compare.csv", index=False)
    (run_dir / "run.json").write_text('{"settings": {"jobs": 2}, "inputs": ["sample_videos"]}')
    save_line_figure(run_dir / "figures" / "compare_fig11_e_n_vs_layer.png")
    save_line_figure(run_dir / "figures" / "stats_e_n_vs_layer.png")
    for video in ("thin_01", "thin_02", "thin_10"):
        save_line_figure(run_dir / "figures" / "drops" / f"{video}_fig7.png", size_in=(8.0, 6.0))
    return run_dir
