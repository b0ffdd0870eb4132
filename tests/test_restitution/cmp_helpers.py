"""Helpers of the compare/report tests: hand-made results folders and a headless Chromium."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from simulate.params import ImpactParams  # noqa: E402

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)


def chromium_path() -> str | None:
    """The headless browser used by the browser tests, or None when it is not installed."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def browser_render_status(chromium: str, page: Path, user_data_dir: Path, *,
                          window: str | None = None) -> dict[str, str]:
    """Load ``page`` in headless Chromium and read back the report's ``#render-status``.

    The page's own load handler writes how many images decoded (``img.complete &&
    naturalWidth > 0``), how many script errors happened and where the failed-recordings
    block lies (``failed-top``, ``failed-bottom``, ``window-height``, CSS px) into that element;
    the DOM is dumped after the load event has run (virtual time budget). ``window`` is the
    browser's window size, e.g. ``"1280,900"``.
    """
    size = [f"--window-size={window}"] if window else []
    command = [chromium, *CHROMIUM_FLAGS, *size, f"--user-data-dir={user_data_dir}",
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
    """A results folder as process/stats/compare would leave it: tables, run.json, figures
    (each drop's v(x) figure where process puts it, named by its row's ``figure_vx_file``)."""
    from restitution.drop.figures import drop_figure_paths

    run_dir.mkdir(parents=True, exist_ok=True)
    videos = ["thin_01", "thin_02", "thin_10"]
    figures = [drop_figure_paths(run_dir, video)["vx"] for video in videos]
    pd.DataFrame({
        "video": videos, "status": ["ok", "ok", "ok"],
        "e_n": [0.61, 0.63, 0.62], "e_n_err": [0.01, 0.01, 0.01],
        "v_impact_m_s": [2.36, 2.35, 2.37], "stuck": [False, False, False],
        "layer_thickness_mm": [0.2, 0.2, 0.2], "viscosity_mPas": [4.5, 4.5, 4.5],
        "figure_vx_file": [path.relative_to(run_dir).as_posix() for path in figures],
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
    for path in figures:
        save_line_figure(path, size_in=(8.0, 6.0))
    return run_dir


@dataclass(frozen=True)
class AnalyticResult:
    """The few SimulationResult fields compare and model_fit read, from a closed form."""

    e_n: float
    stuck: bool
    rupture_height_m: float
    energy: pd.DataFrame
    status: int = 0
    message: str = "closed form"


#: dry restitution of the closed-form model (simulator_anchors.md T1, zero-overlap end)
E_DRY = 0.722625


def lubrication_model(params: ImpactParams) -> AnalyticResult:
    """Rigid-limit lubrication through the film (simulator_anchors.md T5, Davis/Ennis):

    e = e_dry - (1 + e_dry) ln(h_s / h_r) / St with St = m v / (6 pi eta R^2); stuck when
    e <= 0. Rupture height: the given one, or for "film_withdrawal" c V_cap(h_s)^(1/3).
    A fast, exactly known stand-in for the simulator to test the fitting machinery against.
    """
    radius = params.granule.radius_m
    stokes = params.granule.mass_kg * params.impact_velocity_m_s / (
        6 * math.pi * params.liquid.viscosity_pa_s * radius**2)
    h, h_r = params.layer.thickness_m, params.layer.lubrication_cutoff_m
    e = E_DRY - (1 + E_DRY) * math.log(h / h_r) / stokes if h > h_r else E_DRY
    stuck = e <= 0
    if params.rupture.rule == "given":
        height = params.rupture.height_m
    else:
        cap = math.pi * h**2 * (3 * radius - h) / 3
        height = params.rupture.withdrawal_constant * cap ** (1 / 3)
    work = pd.DataFrame({"phase": ["penetration", "contact"], "force": ["lubrication", "contact"],
                         "work_j": [-1e-6 * h / 1e-3, -2e-6]})
    work["dissipated_j"] = -work["work_j"]
    return AnalyticResult(e_n=0.0 if stuck else e, stuck=stuck,
                          rupture_height_m=math.nan if stuck else height, energy=work)


#: frame rate of the hand-made track tables, Hz
TRACK_FPS = 4000.0

#: drop-to-drop offset of e_n in the hand-made results folders
E_N_SCATTER = 0.002


def make_simulated_results(run_dir: Path, params: ImpactParams, layers_mm: tuple[float, ...], *,
                           drops_per_condition: int = 2) -> Path:
    """A results folder whose 'measurements' are the simulator's own output at ``params``.

    Every drop of a condition is the simulation of ``params`` at that layer (same speed), its
    e_n offset by +-``E_N_SCATTER`` in turn (an even number of drops keeps the mean exact and
    gives the confidence interval a width), so the measured mean e_n is the simulated one; drops.csv, tracks/<video>.csv (t_s,
    x_m, v_m_s at 4000 fps, 2 ms of free fall before surface contact) and stats.csv (by
    ``restitution.condition.stats.write_stats``, as `wetimpact stats` writes it) are written.
    """
    from restitution.condition.stats import write_stats
    from simulate.integrate import simulate_impact

    (run_dir / "tracks").mkdir(parents=True, exist_ok=True)
    rows = []
    for layer_mm in layers_mm:
        result = simulate_impact(params.replace(layer_thickness_m=layer_mm * 1e-3))
        v = params.impact_velocity_m_s
        g = params.gravity_m_s2
        t = np.arange(-2e-3, result.t_end_s, 1 / TRACK_FPS)
        x, v_t = result.sol(np.clip(t, 0.0, result.t_end_s))
        x = np.where(t < 0, v * t + 0.5 * g * t**2, x)
        v_t = np.where(t < 0, v + g * t, v_t)
        for i in range(drops_per_condition):
            video = f"h{round(layer_mm * 1000):04d}_{i:02d}"
            pd.DataFrame({"frame": np.arange(t.size), "t_s": t + 2e-3, "x_m": x,
                          "v_m_s": v_t}).to_csv(run_dir / "tracks" / f"{video}.csv", index=False)
            rows.append({
                "video": video, "status": "ok", "error": "",
                "e_n": result.e_n + E_N_SCATTER * (-1) ** i, "e_n_err": 0.005,
                "v_impact_m_s": v, "v_rebound_m_s": result.v_rebound_m_s, "stuck": result.stuck,
                "t_impact_ms": 2.0, "rupture_height_mm": result.rupture_height_m * 1e3,
                "layer_thickness_mm": layer_mm,
                "viscosity_mPas": params.liquid.viscosity_pa_s * 1e3,
                "track_file": f"tracks/{video}.csv",
            })
    pd.DataFrame(rows).to_csv(run_dir / "drops.csv", index=False)
    write_stats(run_dir, figures=False)
    return run_dir
