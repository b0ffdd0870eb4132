"""Figures of measured vs simulated, in the style of the paper's Fig 11-13.

Every function draws one figure from tables (or one simulation result) and writes a PNG;
none runs a simulation itself except :func:`plot_bridge_forces`, which needs the force
model along a trajectory. Axes are in lab units (mm, ms, m/s, uJ). As in
:mod:`restitution.condition.stats_plots`, only the object-oriented matplotlib API is used (no pyplot, no
global backend switch) and every file is written atomically.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from restitution.condition.compare import CURVE_GROUP_COLUMNS
from restitution.outputs import atomic_write

if TYPE_CHECKING:
    from simulate.results import SimulationResult

#: figure resolution, dots per inch
DPI = 110

#: measured frames shown around the simulated span in a drop overlay, as a fraction of it
OVERLAY_MARGIN = 0.25

#: ... but at least this long, s
OVERLAY_MIN_MARGIN_S = 1e-3


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    return atomic_write(Path(path), lambda tmp: fig.savefig(tmp, dpi=DPI, bbox_inches="tight",
                                                             format="png"))


def _curve_label(frame: pd.DataFrame) -> str:
    first = frame.iloc[0]
    parts = []
    if "viscosity_mPas" in frame and pd.notna(first["viscosity_mPas"]):
        parts.append(f"η = {first['viscosity_mPas']:g} mPa·s")
    if "surface_tension_mN_m" in frame and pd.notna(first["surface_tension_mN_m"]):
        parts.append(f"γ = {first['surface_tension_mN_m']:g} mN/m")
    return ", ".join(parts) or "simulated"


def plot_e_n_vs_layer(table: pd.DataFrame, sweeps: pd.DataFrame, path: Path) -> Path:
    """Fig 11: measured e_n (mean, 95 % CI bars) and the simulated curve vs layer thickness.

    Parameters
    ----------
    table : pandas.DataFrame
        compare.csv (``layer_thickness_mm``, ``e_n_mean``, ``e_n_ci_low``, ``e_n_ci_high``,
        ``e_n_sim`` and the condition columns).
    sweeps : pandas.DataFrame
        From :func:`restitution.condition.compare.layer_sweeps`.
    path : Path
        PNG to write.

    Returns
    -------
    Path
    """
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    group_columns = [c for c in CURVE_GROUP_COLUMNS if c in sweeps.columns and c in table.columns]
    for i, (_, frame) in enumerate(sweeps.groupby("curve", sort=True)):
        color = f"C{i}"
        ax.plot(frame["layer_thickness_mm"] * 1e3, frame["e_n_sim"], "-", color=color,
                label=f"simulated, {_curve_label(frame)}")
        mask = np.ones(len(table), bool)
        for column in group_columns:
            value = frame[column].iloc[0]
            mask &= (table[column] == value).to_numpy() | (pd.isna(value) & table[column].isna()).to_numpy()
        measured = table[mask & (table["layer_thickness_mm"] > 0).to_numpy()]
        yerr = np.vstack([measured["e_n_mean"] - measured["e_n_ci_low"],
                          measured["e_n_ci_high"] - measured["e_n_mean"]])
        ax.errorbar(measured["layer_thickness_mm"] * 1e3, measured["e_n_mean"], yerr=yerr,
                    fmt="o", color=color, capsize=3,
                    label="measured mean, 95 % CI" if i == 0 else None)
        ax.plot(measured["layer_thickness_mm"] * 1e3, measured["e_n_sim"], "x", color=color,
                ms=8, label="simulated at the measured conditions" if i == 0 else None)
    dry = table[table["layer_thickness_mm"] == 0]
    if len(dry):
        yerr = np.vstack([dry["e_n_mean"] - dry["e_n_ci_low"], dry["e_n_ci_high"] - dry["e_n_mean"]])
        ax.errorbar(np.zeros(len(dry)), dry["e_n_mean"], yerr=yerr, fmt="s", color="k",
                    capsize=3, label="measured mean, dry wall")
    ax.set_xlabel("layer thickness $h_s$ (µm)")
    ax.set_ylabel("restitution coefficient $e_n$")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("e_n vs layer thickness: measured and simulated (cf. paper Fig 11)", fontsize=9)
    return _save(fig, path)


def _force_label(column: str) -> str:
    force = column[len("energy_"):-len("_j")]
    return "gravity ($\\Delta E_{mgh}$)" if force == "gravity" else force.replace("_", " ")


def plot_energy_vs_layer(sweep: pd.DataFrame, path: Path) -> Path:
    """Fig 12: simulated energy parts per force vs layer thickness, sticking point marked.

    Parameters
    ----------
    sweep : pandas.DataFrame
        One curve of :func:`restitution.condition.compare.layer_sweeps` (``layer_thickness_mm``,
        ``e_kin_j``, ``energy_<force>_j``, ``sticking_thickness_mm``).
    path : Path

    Returns
    -------
    Path
    """
    sweep = sweep.sort_values("layer_thickness_mm")
    h_um = sweep["layer_thickness_mm"].to_numpy() * 1e3
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    ax.plot(h_um, sweep["e_kin_j"] * 1e6, "k-", lw=2, label="$E_{kin}$ at the film surface")
    energy_columns = [c for c in sweep.columns if c.startswith("energy_") and c.endswith("_j")
                      and np.nanmax(np.abs(sweep[c].fillna(0.0))) > 0]
    dissipative = [c for c in energy_columns if c != "energy_gravity_j"]
    ax.plot(h_um, sweep[dissipative].fillna(0.0).sum(axis=1) * 1e6, "k--",
            label="$E_{diss,tot}$ (all forces but gravity)")
    for column in energy_columns:
        ax.plot(h_um, sweep[column] * 1e6, label=_force_label(column))
    h_st = float(sweep["sticking_thickness_mm"].iloc[0])
    if math.isfinite(h_st):
        ax.axvline(h_st * 1e3, color="0.4", ls="--")
        at = sweep.iloc[int(np.argmin(np.abs(sweep["layer_thickness_mm"] - h_st)))]
        text = "\n".join(f"{_force_label(c)}: {at[c] * 1e6:.2f} µJ" for c in energy_columns
                         if np.isfinite(at[c]))
        ax.text(1.02, 0.0, f"at the sticking point\n$h_{{st}}$ ≈ {h_st * 1e3:.0f} µm:\n{text}",
                transform=ax.transAxes, va="bottom", fontsize=7)
    else:
        ax.text(1.02, 0.0, f"no sticking up to {h_um.max():.0f} µm", transform=ax.transAxes,
                va="bottom", fontsize=7)
    ax.set_xlabel("layer thickness $h_s$ (µm)")
    ax.set_ylabel("energy (µJ)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.set_title(f"energy taken by each force ({_curve_label(sweep)}; cf. paper Fig 12)",
                 fontsize=9)
    return _save(fig, path)


def plot_drop_overlay(measured: pd.DataFrame, result: SimulationResult, *, t_impact_s: float,
                      title: str, path: Path) -> Path:
    """Measured x(t) and v(x) of one drop over the simulated ones.

    Parameters
    ----------
    measured : pandas.DataFrame
        The drop's physical track: ``t_s`` (from frame 0), ``x_m``, ``v_m_s`` (downward +).
    result : SimulationResult
        Simulation of the drop's condition at its own impact speed.
    t_impact_s : float
        Measured instant of surface contact from frame 0, s; the measured time axis is shifted
        by it so that t = 0 is surface contact in both.
    title : str
    path : Path

    Returns
    -------
    Path
    """
    sim = result.trajectory
    span_s = float(sim["t_s"].max())
    t_rel_s = measured["t_s"] - t_impact_s
    margin_s = max(OVERLAY_MARGIN * span_s, OVERLAY_MIN_MARGIN_S)
    measured = measured[(t_rel_s >= -margin_s) & (t_rel_s <= span_s + margin_s)]
    fig = Figure(figsize=(9.0, 3.6))
    ax_x, ax_v = fig.subplots(1, 2)
    t_ms = (measured["t_s"] - t_impact_s) * 1e3
    ax_x.plot(t_ms, measured["x_m"] * 1e3, ".", ms=3, color="C0", label="measured")
    ax_x.plot(sim["t_s"] * 1e3, sim["x_m"] * 1e3, "-", color="C3", label="simulated")
    ax_x.invert_yaxis()
    ax_x.set_xlabel("time from surface contact (ms)")
    ax_x.set_ylabel("displacement x (mm, down)")
    ax_v.plot(measured["x_m"] * 1e3, measured["v_m_s"], ".", ms=3, color="C0", label="measured")
    ax_v.plot(sim["x_m"] * 1e3, sim["v_m_s"], "-", color="C3", label="simulated")
    ax_v.axhline(0, color="0.6", lw=0.8)
    ax_v.set_xlabel("displacement x (mm)")
    ax_v.set_ylabel("velocity v (m/s, down)")
    for ax in (ax_x, ax_v):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


#: samples of the bridge interval in the Fig 13 force curves
BRIDGE_SAMPLES = 400


def bridge_forces(result: SimulationResult) -> pd.DataFrame:
    """Static and dynamic forces on the granule on its way out: film (III) and bridge (IV).

    Static: the bridge force F_t + F_cap (Eq 2-3) of a granule *held at rest* at each height
    above the film, on the toroidal meniscus of the simulation (``result.bridge_geometry``).
    Dynamic: the force the liquid actually exerts on the moving granule in the simulation,
    m dv/dt - m g, from the end of wall contact to rupture: drag, lubrication and surface
    tension in the film, then the bridge force plus the weight of the carried liquid (and
    whatever else the simulator lets act in the bridge interval).

    Parameters
    ----------
    result : SimulationResult
        A simulation that reached rupture (finite ``t_emerge_s`` and ``t_rupture_s``).

    Returns
    -------
    pandas.DataFrame
        ``t_s``, ``height_mm`` (granule bottom above the film; negative inside it), ``v_m_s``
        (downward +), ``static_n`` (NaN inside the film), ``dynamic_n`` (N, positive =
        towards the wall). Empty when the simulation has no bridge interval.
    """
    t0, t1 = result.t_wall_release_s, result.t_rupture_s
    geometry = result.bridge_geometry
    if geometry is None or not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        return pd.DataFrame(columns=["t_s", "height_mm", "v_m_s", "static_n", "dynamic_n"])
    t = np.linspace(t0, t1, BRIDGE_SAMPLES)
    x, v = result.sol(t)
    height = -np.asarray(x)
    above = height >= 0.0
    static = np.full(height.shape, np.nan)
    static[above] = np.asarray(geometry.total_force(height[above]), dtype=float)
    static[above & ~(np.asarray(geometry.neck_radius_m(np.maximum(height, 0.0))) > 0)] = np.nan
    mass = result.params.granule.mass_kg
    dynamic = mass * np.gradient(v, t) - mass * result.params.gravity_m_s2
    return pd.DataFrame({"t_s": t, "height_mm": height * 1e3, "v_m_s": v,
                         "static_n": static, "dynamic_n": dynamic})


def plot_bridge_forces(result: SimulationResult, path: Path) -> Path:
    """Fig 13: static vs dynamic force on the granule with its bridge, vs height above the film.

    Parameters
    ----------
    result : SimulationResult
    path : Path

    Returns
    -------
    Path
    """
    params = result.params
    forces = bridge_forces(result)
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    if forces.empty:
        ax.text(0.5, 0.5, "no liquid bridge in this simulation (dry or stuck)",
                ha="center", va="center", transform=ax.transAxes)
    else:
        ax.plot(forces["height_mm"], forces["static_n"] * 1e3, "-", color="C0", lw=4, alpha=0.5,
                label="static: bridge force F_t + F_cap at rest")
        ax.plot(forces["height_mm"], forces["dynamic_n"] * 1e3, "-", color="C3",
                label=f"dynamic: liquid force on the moving granule (v = "
                      f"{params.impact_velocity_m_s:.2f} m/s)")
        ax.axvline(forces["height_mm"].iloc[-1], color="0.5", ls="--", label="rupture")
        ax.legend(fontsize=7)
        ax.axvline(0, color="0.7", ls=":")
    ax.axhline(0, color="0.6", lw=0.8)
    # lubrication near the wall is ~100x the bridge force: linear below 0.01 mN, log above
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_xlabel("height of the granule bottom above the film surface (mm; < 0 in the film)")
    ax.set_ylabel("force towards the wall (mN)")
    ax.grid(alpha=0.3)
    ax.set_title(f"bridge forces, h_s = {params.layer.thickness_m * 1e6:.0f} µm, "
                 f"η = {params.liquid.viscosity_pa_s * 1e3:g} mPa·s, "
                 f"γ = {params.liquid.surface_tension_n_m * 1e3:g} mN/m (cf. paper Fig 13)",
                 fontsize=8)
    return _save(fig, path)
