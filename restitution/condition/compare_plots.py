"""Figures of measured vs simulated, in the style of the paper's Fig 11-13.

Every function draws one figure from tables (or one simulation result) and writes a PNG;
none runs a simulation itself except :func:`plot_bridge_forces`, which needs the force
model along a trajectory. Axes are in lab units (mm, ms, m/s, uJ). As in
:mod:`restitution.condition.stats_plots`, only the object-oriented matplotlib API is used (no pyplot, no
global backend switch) and every file is written atomically.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from restitution.condition.compare import CURVE_GROUP_COLUMNS
from restitution.condition.stats_plots import (
    LIQUID_COLUMNS, constants, draw_means, liquid_colours, liquid_of, marker_legend, title_with_constants)
from simulate import plot_style as style

if TYPE_CHECKING:
    from simulate.results import SimulationResult

#: figure resolution, dots per inch
DPI = 110

#: measured frames shown around the simulated span in a drop overlay, as a fraction of it
OVERLAY_MARGIN = 0.25

#: ... but at least this long, s
OVERLAY_MIN_MARGIN_S = 1e-3


def _save(fig: Figure, path: Path) -> Path:
    return style.save_figure(fig, path, dpi=DPI, tight=True)


def plot_e_n_vs_layer(table: pd.DataFrame, sweeps: pd.DataFrame, path: Path) -> Path:
    """Fig 11: measured e_n (mean, 95 % CI bars) and the simulated curve vs layer thickness.

    Colour = liquid, as in the statistics figures (:func:`restitution.condition.stats_plots.liquid_colours`);
    ``x`` = the simulation at a measured condition (its own speed and rupture height), also
    for the dry wall, so a dry mean reads against its own simulation; ``v`` at 0 = every drop
    of the condition stuck.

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
    with matplotlib.rc_context({"text.parse_math": False}):
        fig = Figure(figsize=(6.4, 4.6), layout="constrained")
        ax = fig.subplots()
        colours = liquid_colours(table)
        group_columns = [c for c in CURVE_GROUP_COLUMNS if c in sweeps.columns and c in table.columns]
        shown = [c for c in LIQUID_COLUMNS if c in sweeps and c not in constants(table, LIQUID_COLUMNS)]
        entries = []
        for _, frame in sweeps.groupby("curve", sort=True):
            colour = colours.get(liquid_of(frame.iloc[0]), style.PALETTE[0])
            ax.plot(frame["layer_thickness_mm"] * 1e3, frame["e_n_sim"], "-", color=colour)
            entries.append(Line2D([], [], color=colour, label=style.series_label(
                {c: frame[c].iloc[0] for c in shown or LIQUID_COLUMNS if c in frame}) or "simulated"))
            mask = np.ones(len(table), bool)
            for column in group_columns:
                value = frame[column].iloc[0]
                mask &= (table[column] == value).to_numpy() | (pd.isna(value) & table[column].isna()).to_numpy()
            measured = table[mask & (table["layer_thickness_mm"] > 0).to_numpy()]
            draw_means(ax, measured, "layer_thickness_mm", colour, linestyle=None)
            ax.plot(measured["layer_thickness_mm"] * 1e3, measured["e_n_sim"], style.SIMULATED_MARKER,
                    color=colour, ms=8, mew=1.5, zorder=4)
        dry = table[table["layer_thickness_mm"] == 0]
        draw_means(ax, dry, "layer_thickness_mm", style.DRY_COLOUR, linestyle=None)
        ax.plot(np.zeros(len(dry)), dry["e_n_sim"], style.SIMULATED_MARKER, color=style.DRY_COLOUR, ms=8,
                mew=1.5, zorder=4)
        entries += [Line2D([], [], color="0.4", label="simulated, against the layer thickness"),
                    Line2D([], [], color="0.4", marker=style.SIMULATED_MARKER, ms=8, ls="none",
                           label="simulated at the measured condition")]
        ax.set_xlabel(style.axis_label("layer_thickness_mm"))
        ax.set_ylabel(style.E_N_LABEL)
        ax.set_ylim(bottom=-0.03)  # e_n = 0 (stuck) markers whole, not cut in half
        ax.grid(alpha=0.3)
        ax.legend(handles=entries + marker_legend(table), fontsize=style.LEGEND_SIZE)
        ax.set_title(title_with_constants("e_n vs layer thickness, measured and simulated ({}cf. paper Fig 11)",
                            table, LIQUID_COLUMNS), fontsize=style.TITLE_SIZE)
        return _save(fig, path)


#: a force whose energy stays below this fraction of E_kin at every thickness is not drawn
#: in Fig 12 (it is named in a note instead)
MINOR_ENERGY = 0.01


def energy_parts(sweep: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Which forces Fig 12 draws: those taking at least :data:`MINOR_ENERGY` of E_kin somewhere.

    Parameters
    ----------
    sweep : pandas.DataFrame
        One curve of :func:`restitution.condition.compare.layer_sweeps`.

    Returns
    -------
    (list of str, list of str)
        The ``energy_<force>_j`` columns drawn, largest peak first, and those left out (never
        zero everywhere: a force that took nothing is neither).
    """
    columns = [c for c in sweep.columns if c.startswith("energy_") and c.endswith("_j")]
    floor = MINOR_ENERGY * float(np.nanmax(sweep["e_kin_j"]))
    peak = {c: float(np.nanmax(np.abs(sweep[c].fillna(0.0)))) for c in columns}
    drawn = sorted((c for c in columns if peak[c] >= floor), key=peak.get, reverse=True)
    return drawn, [c for c in columns if 0 < peak[c] < floor]


def plot_energy_vs_layer(sweep: pd.DataFrame, path: Path) -> Path:
    """Fig 12: simulated energy parts per force vs layer thickness, sticking point marked.

    Each force has the colour and label of :data:`simulate.plot_style.FORCES`; its legend
    entry gives its share at the sticking thickness h_st. Forces that never take
    :data:`MINOR_ENERGY` of E_kin are left out and named under the legend.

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
    columns = [c for c in sweep.columns if c.startswith("energy_") and c.endswith("_j")]
    drawn, minor = energy_parts(sweep)
    h_st = float(sweep["sticking_thickness_mm"].iloc[0])
    at = sweep.iloc[int(np.argmin(np.abs(sweep["layer_thickness_mm"] - h_st)))] if math.isfinite(h_st) else None
    with matplotlib.rc_context({"text.parse_math": False}):
        fig = Figure(figsize=(6.4, 5.6), layout="constrained")
        ax = fig.subplots()
        ax.plot(h_um, sweep["e_kin_j"] * 1e6, "k-", lw=2, label="E_kin at the film surface")
        dissipative = [c for c in columns if c != "energy_gravity_j"]
        ax.plot(h_um, sweep[dissipative].fillna(0.0).sum(axis=1) * 1e6, "k--",
                label="E_diss,tot: all forces but gravity")
        for column in drawn:
            label, colour = style.force_style(column[len("energy_"):-len("_j")])
            if at is not None and np.isfinite(at[column]):
                label += f" ({at[column] * 1e6:.2f} µJ at h_st)"
            ax.plot(h_um, sweep[column] * 1e6, color=colour, label=label)
        if at is not None:  # past h_st the granule does not come back: no rebound to account for
            ax.axvspan(h_st * 1e3, h_um.max(), color="0.85", alpha=0.6, lw=0,
                       label=f"granule sticks (h_s > h_st ≈ {h_st * 1e3:.0f} µm)")
        ax.set_xlim(0, h_um.max())
        ax.set_xlabel(style.axis_label("layer_thickness_mm"))
        ax.set_ylabel("energy (µJ)")
        ax.grid(alpha=0.3)
        notes = [] if at is not None else [f"no sticking up to {h_um.max():.0f} µm"]
        if minor:
            names = ", ".join(style.force_style(c[len("energy_"):-len("_j")])[0].split(": ")[-1] for c in minor)
            notes.append(f"not drawn (< {MINOR_ENERGY:.0%} of E_kin everywhere): {names}")
        handles = ax.get_legend_handles_labels()[0] + [
            Line2D([], [], ls="none", label=textwrap.fill(note, 48)) for note in notes]
        fig.legend(handles=handles, fontsize=style.LEGEND_SIZE, loc="outside lower center", ncols=2)
        liquid = {c: sweep[c].iloc[0] for c in LIQUID_COLUMNS if c in sweep}
        ax.set_title(f"energy taken by each force, {style.series_label(liquid) or 'simulated'} "
                     "(cf. paper Fig 12)", fontsize=style.TITLE_SIZE)
        return _save(fig, path)


def free_flight(t_s: np.ndarray, t0_s: float, x0_m: float, v0_m_s: float, g_m_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of a granule in free flight under gravity alone (no air drag).

    Parameters
    ----------
    t_s : ndarray
        Times, s.
    t0_s, x0_m, v0_m_s : float
        The state it starts from: time (s), displacement (m, downward +), velocity (m/s,
        downward +).
    g_m_s2 : float
        Gravity, m/s^2.

    Returns
    -------
    (ndarray, ndarray)
        x (m) and v (m/s) at ``t_s``.
    """
    tau = np.asarray(t_s, float) - t0_s
    return x0_m + v0_m_s * tau + 0.5 * g_m_s2 * tau**2, v0_m_s + g_m_s2 * tau


#: the parts of :func:`continued_simulation`, with their line style and legend text
SIMULATED_PARTS = {"impact": ("-", "simulated impact"),
                   "flight": ("--", "simulated free flight (gravity only)"),
                   "rest": (":", "simulated: at rest (stuck)")}


def continued_simulation(result: SimulationResult, t_from_s: float, t_to_s: float, *,
                         n: int = 50) -> list[tuple[str, pd.DataFrame]]:
    """The simulated trajectory over [``t_from_s``, ``t_to_s``] (s from surface contact): the
    simulation itself, free flight before it (from the impact speed at x = 0) and after it
    (from its last state; at rest where the granule stuck).

    Parameters
    ----------
    result : SimulationResult
    t_from_s, t_to_s : float
        The span to cover, s from surface contact (before 0 and after the simulated end, the
        continuation; inside, the simulation).
    n : int
        Samples of each continuation.

    Returns
    -------
    list of (str, pandas.DataFrame)
        A part of :data:`SIMULATED_PARTS` ("flight", "impact", "rest") and its ``t_s``,
        ``x_m``, ``v_m_s`` (downward +), in time order.
    """
    sim = result.trajectory[["t_s", "x_m", "v_m_s"]]
    g = result.params.gravity_m_s2
    end_s = float(sim["t_s"].max())
    parts = []
    if t_from_s < 0:
        t = np.linspace(t_from_s, 0.0, n)
        x, v = free_flight(t, 0.0, 0.0, result.v_impact_m_s, g)
        parts.append(("flight", pd.DataFrame({"t_s": t, "x_m": x, "v_m_s": v})))
    parts.append(("impact", sim))
    if t_to_s > end_s:
        end = sim.iloc[-1]
        t = np.linspace(end_s, t_to_s, n)
        if result.stuck:  # it stays where the simulation left it
            parts.append(("rest", pd.DataFrame({"t_s": t, "x_m": end["x_m"], "v_m_s": 0.0})))
        else:
            x, v = free_flight(t, end_s, end["x_m"], end["v_m_s"], g)
            parts.append(("flight", pd.DataFrame({"t_s": t, "x_m": x, "v_m_s": v})))
    return parts


def plot_drop_overlay(measured: pd.DataFrame, result: SimulationResult, *, t_impact_s: float,
                      title: str, path: Path) -> Path:
    """Measured x(t) and v(x) of one drop over the simulated ones.

    The simulation covers the impact only (surface contact to rupture; a few microseconds of
    wall contact on a dry wall), so it is continued dashed over the measured frames before and
    after it (:func:`continued_simulation`): without that, a dry drop's simulation is a dot at
    x = 0 beside a V of measured points and reads as disagreement.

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
    span_s = float(result.trajectory["t_s"].max())
    t_rel_s = measured["t_s"] - t_impact_s
    margin_s = max(OVERLAY_MARGIN * span_s, OVERLAY_MIN_MARGIN_S)
    keep = (t_rel_s >= -margin_s) & (t_rel_s <= span_s + margin_s)
    measured, t_ms = measured[keep], t_rel_s[keep] * 1e3
    t_lo, t_hi = (float(t_rel_s[keep].min()), float(t_rel_s[keep].max())) if keep.any() else (0.0, span_s)
    with matplotlib.rc_context({"text.parse_math": False}):
        fig = Figure(figsize=(9.0, 3.8), layout="constrained")
        ax_x, ax_v = fig.subplots(1, 2)
        ax_x.plot(t_ms, measured["x_m"] * 1e3, style.MEASURED_MARKER, ms=3, color=style.MEASURED_COLOUR,
                  label="measured")
        ax_v.plot(measured["x_m"] * 1e3, measured["v_m_s"], style.MEASURED_MARKER, ms=3,
                  color=style.MEASURED_COLOUR, label="measured")
        labelled = set()
        for part, curve in continued_simulation(result, t_lo, t_hi):
            linestyle, text = SIMULATED_PARTS[part]
            label = None if part in labelled else text
            labelled.add(part)
            width = 2 if part == "impact" else 1.2
            ax_x.plot(curve["t_s"] * 1e3, curve["x_m"] * 1e3, linestyle, lw=width, color=style.SIMULATED_COLOUR,
                      label=label)
            ax_v.plot(curve["x_m"] * 1e3, curve["v_m_s"], linestyle, lw=width, color=style.SIMULATED_COLOUR,
                      label=label)
        ax_x.invert_yaxis()
        ax_x.set_xlabel("time from surface contact (ms)")
        ax_x.set_ylabel("displacement x (mm, downward; 0 at the film surface)")
        ax_v.axhline(0, color="0.6", lw=0.8)
        ax_v.set_xlabel("displacement x (mm)")
        ax_v.set_ylabel("velocity v (m/s, downward > 0)")
        for ax in (ax_x, ax_v):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=style.LEGEND_SIZE)
        fig.suptitle(title, fontsize=style.TITLE_SIZE)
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
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.subplots()
    if forces.empty:
        ax.text(0.5, 0.5, "no liquid bridge in this simulation (dry or stuck)",
                ha="center", va="center", transform=ax.transAxes)
    else:
        ax.plot(forces["height_mm"], forces["static_n"] * 1e3, "-", color=style.PALETTE[0], lw=4, alpha=0.5,
                label="static: bridge force F_t + F_cap at rest")
        ax.plot(forces["height_mm"], forces["dynamic_n"] * 1e3, "-", color=style.SIMULATED_COLOUR,
                label=f"dynamic: liquid force on the moving granule (v = "
                      f"{params.impact_velocity_m_s:.2f} m/s)")
        ax.axvline(forces["height_mm"].iloc[-1], color="0.5", ls="--", label="rupture")
        ax.axvline(0, color="0.7", ls=":", label="film surface")
        set_force_axis(ax, forces[["static_n", "dynamic_n"]].to_numpy(float) * 1e3)
        ax.legend(fontsize=style.LEGEND_SIZE)
    ax.set_xlabel("height of the granule bottom above the film surface (mm; < 0 in the film)")
    ax.set_ylabel("force towards the wall (mN)")
    ax.grid(alpha=0.3)
    ax.set_title(f"bridge forces, h_s = {params.layer.thickness_m * 1e6:.0f} µm, "
                 f"η = {params.liquid.viscosity_pa_s * 1e3:g} mPa·s, "
                 f"γ = {params.liquid.surface_tension_n_m * 1e3:g} mN/m (cf. paper Fig 13)",
                 fontsize=style.TITLE_SIZE - 1)
    return _save(fig, path)


#: linear range of Fig 13's symmetric-log axis when a force changes sign, mN
SYMLOG_LINEAR_MN = 0.01


def set_force_axis(ax: Axes, forces_mn: np.ndarray) -> None:
    """Scale and limits of Fig 13's force axis for the forces ``forces_mn`` (mN, any shape): lubrication near the wall is ~100x the bridge force, so the axis is
    logarithmic; symmetric-log (linear within :data:`SYMLOG_LINEAR_MN`) only when some force
    points away from the wall, and then only as far down as it goes (no empty half axis)."""
    finite = forces_mn[np.isfinite(forces_mn)]
    if finite.size == 0:
        return
    top = float(finite.max())
    if finite.min() > 0:
        ax.set_yscale("log")
        ax.set_ylim(float(finite.min()) / 2, top * 2)
    else:
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_yscale("symlog", linthresh=SYMLOG_LINEAR_MN)
        ax.set_ylim(float(finite.min()) * 2 if finite.min() < -SYMLOG_LINEAR_MN else -SYMLOG_LINEAR_MN, top * 2)
