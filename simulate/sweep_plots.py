"""Figures of sweeps in the style of the paper: Fig 11 (e_n vs h_s), Fig 12 (energy parts
vs h_s) and Fig 9 (sticking thickness vs viscosity). Lab units on the axes only; colours,
symbols and labels of :mod:`simulate.plot_style`, the same as in the measured-vs-simulated
figures of a results folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from simulate import plot_style as style

#: energy parts of Fig 12, as sweep columns -> force names of :data:`simulate.plot_style.FORCES`
ENERGY_PARTS = {
    "dissipated_lubrication_j": "lubrication",
    "dissipated_contact_damping_j": "contact_damping",
    "dissipated_drag_j": "drag",
    "dissipated_surface_tension_j": "surface_tension",
    "dissipated_capillary_pressure_j": "capillary_pressure",
    "dissipated_bridge_viscous_j": "bridge_viscous",
    "dissipated_contact_elastic_j": "contact_elastic",
    "dissipated_buoyancy_j": "buoyancy",
    "dissipated_liquid_gravity_j": "liquid_gravity",
    "potential_gain_j": "potential_gain",
}


def _groups(table: pd.DataFrame, x: str) -> list[tuple[str, pd.DataFrame]]:
    others = [c for c in table.columns[: list(table.columns).index("e_n")] if c != x]
    if not others:
        return [("", table)]
    return [(style.series_label(dict(zip(others, np.atleast_1d(key), strict=True))), group)
            for key, group in table.groupby(others)]


def plot_restitution_vs_layer(table: pd.DataFrame, path: Path) -> Path:
    """Fig 11 style: e_n against the layer thickness (µm), one line per other setting."""
    fig = Figure(figsize=(5.5, 4.0))
    ax = fig.subplots()
    groups = _groups(table, "layer_thickness_m")
    colours = style.series_colours(range(len(groups)))
    for k, (label, group) in enumerate(groups):
        ax.plot(group["layer_thickness_m"] * 1e6, group["e_n"], marker=".", color=colours[k], label=label or None)
    ax.set_xlabel(style.axis_label("layer_thickness_m"))
    ax.set_ylabel(style.E_N_LABEL)
    ax.set_ylim(bottom=-0.03)  # the stuck points (e_n = 0) whole
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=style.LEGEND_SIZE)
    ax.set_title("simulated e_n vs layer thickness (cf. paper Fig 11)", fontsize=style.TITLE_SIZE)
    return _save(fig, path)


def plot_energy_vs_layer(table: pd.DataFrame, path: Path) -> Path:
    """Fig 12 style: impact kinetic energy and its dissipated parts (µJ) against h_s (µm)."""
    first = _groups(table, "layer_thickness_m")[0][1].sort_values("layer_thickness_m")
    h_um = first["layer_thickness_m"] * 1e6
    fig = Figure(figsize=(8.0, 4.2))
    ax = fig.subplots()
    ax.plot(h_um, first["kinetic_impact_j"] * 1e6, "k-", lw=2, label="E_kin at the film surface")
    ax.plot(h_um, first["dissipated_total_j"] * 1e6, "k--", label="E_diss,tot")
    for column, force in ENERGY_PARTS.items():
        if column in first and np.nanmax(np.abs(first[column].fillna(0.0))) > 0.0:
            label, colour = style.force_style(force)
            ax.plot(h_um, first[column].fillna(0.0) * 1e6, marker=".", color=colour, label=label)
    ax.set_xlabel(style.axis_label("layer_thickness_m"))
    ax.set_ylabel("energy (µJ)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=style.LEGEND_SIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("energy parts vs layer thickness (cf. paper Fig 12)", fontsize=style.TITLE_SIZE)
    return _save(fig, path)


def plot_sticking_thickness(table: pd.DataFrame, path: Path) -> Path:
    """Fig 9 style: sticking thickness h_st (µm) against viscosity (mPa s)."""
    fig = Figure(figsize=(5.5, 4.0))
    ax = fig.subplots()
    others = [c for c in table.columns if c not in ("viscosity_pa_s", "sticking_thickness_m")]
    groups = [("", table)] if not others else [
        (style.series_label(dict(zip(others, np.atleast_1d(k), strict=True))), g)
        for k, g in table.groupby(others)]
    colours = style.series_colours(range(len(groups)))
    for k, (label, group) in enumerate(groups):
        group = group.sort_values("viscosity_pa_s")
        ax.plot(group["viscosity_pa_s"] * 1e3, group["sticking_thickness_m"] * 1e6, marker="o",
                color=colours[k], label=label or None)
    ax.set_xscale("log")
    ax.set_xlabel(style.axis_label("viscosity_pa_s"))
    ax.set_ylabel("sticking thickness h_st (µm)")
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=style.LEGEND_SIZE)
    ax.set_title("simulated sticking thickness (cf. paper Fig 9)", fontsize=style.TITLE_SIZE)
    return _save(fig, path)


def _save(fig: Figure, path: Path) -> Path:
    """Lay out and write ``fig`` as a PNG (object API: no pyplot state, no backend switch)."""
    fig.tight_layout()
    return style.save_figure(fig, path, dpi=120)
