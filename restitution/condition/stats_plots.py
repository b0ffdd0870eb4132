"""The statistics figures of `wetimpact stats` (paper Fig 8-10, the e_n distributions).

The per-drop figures are drawn with OpenCV in :mod:`restitution.drop.figures`. Only the
object-oriented matplotlib API (``Figure`` + Agg canvas) is used, never pyplot,
so figures can be drawn from worker threads and processes. Every file is written
atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from restitution.outputs import atomic_write


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png",
                                                      pil_kwargs={"compress_level": 1}))


#: how a condition column is named in a legend: symbol and unit
_LEGEND_NAMES = {"layer_thickness_mm": ("h_s", "mm"), "viscosity_mPas": ("η", "mPa s"),
                 "surface_tension_mN_m": ("γ", "mN/m")}


def _series_label(by: Sequence[str], key: Any) -> str | None:
    """Legend text of one series, e.g. ``h_s = 0.2 mm, η = 20 mPa s``; ``dry wall`` for h_s = 0."""
    if not by:
        return None
    values = dict(zip(by, key if isinstance(key, tuple) else (key,)))
    if values.get("layer_thickness_mm") == 0:
        return "dry wall"
    parts = []
    for name, value in values.items():
        symbol, unit = _LEGEND_NAMES.get(name, (name, ""))
        if isinstance(value, float) and np.isnan(value):
            parts.append(f"{symbol} not given")
        elif isinstance(value, (int, float)):
            parts.append(f"{symbol} = {value:g} {unit}".rstrip())
        else:
            parts.append(f"{symbol} = {value}")
    return ", ".join(parts)


def stats_series(stats: pd.DataFrame, x: str, by: Sequence[str], *,
                 start_at_dry: bool = False) -> list[tuple[str | None, pd.DataFrame]]:
    """The lines of a statistics figure: one per combination of the ``by`` columns.

    Parameters
    ----------
    stats : pandas.DataFrame
        Output of :func:`restitution.condition.stats.per_condition`.
    x : str
        Column on the x axis.
    by : sequence of str
        Columns held fixed along one line (those missing from ``stats`` are ignored), so a
        line never joins conditions that differ in anything but ``x``.
    start_at_dry : bool
        Prepend the dry conditions (``x == 0``) to every wet line (the paper's Fig 8).

    Returns
    -------
    list of (str or None, pandas.DataFrame)
        Legend label and the rows of each line, sorted by ``x``; lines without a finite
        ``x`` are left out.
    """
    by = [c for c in by if c in stats.columns]
    groups: list[tuple[Any, pd.DataFrame]] = (
        list(stats.groupby(by if len(by) > 1 else by[0], dropna=False)) if by else [(None, stats)]
    )
    if start_at_dry and by:
        dry = stats[stats[x] == 0]
        wet = [(key, part) for key, part in groups if not (part[x] == 0).all()]
        if len(dry) and wet:
            groups = [(key, pd.concat([dry, part])) for key, part in wet]
    return [(_series_label(by, key), part.sort_values(x)) for key, part in groups
            if part[x].notna().any()]


def _series_plot(stats: pd.DataFrame, x: str, by: Sequence[str], xlabel: str, title: str, path: Path,
                 *, start_at_dry: bool = False) -> Path:
    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    series = stats_series(stats, x, by, start_at_dry=start_at_dry)
    for label, part in series:
        lo = (part["e_n_mean"] - part["e_n_ci_low"]).clip(lower=0)
        hi = (part["e_n_ci_high"] - part["e_n_mean"]).clip(lower=0)
        ax.errorbar(part[x], part["e_n_mean"], yerr=[lo, hi], fmt="o-", capsize=3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("restitution coefficient e_n (mean, 95 % CI)")
    ax.set_ylim(bottom=-0.02)  # stuck conditions (e_n = 0) stay whole markers, not half ones
    ax.set_title(title, fontsize=9)
    if series and series[0][0] is not None:
        ax.legend(fontsize=7)
    return _save(fig, path)


def save_stats_figures(stats: pd.DataFrame, drops: pd.DataFrame, condition_columns: Sequence[str], figures_dir: Path) -> list[Path]:
    """The statistics figures that the conditions allow (paper Fig 8, 9, 10) and the distributions.

    Legends and tick labels carry the users' condition text, so no text of these figures is
    read as mathtext (a label ``$\\undefinedcmd{x}$`` is drawn as typed, not parsed).

    Parameters
    ----------
    stats : pandas.DataFrame
        Output of :func:`restitution.condition.stats.per_condition`.
    drops : pandas.DataFrame
        The drops table (for the distributions).
    condition_columns : sequence of str
        Condition fields the stats are grouped by.
    figures_dir : Path
        Folder for the PNGs.

    Returns
    -------
    list of Path
        Written files: ``en_vs_layer_thickness.png`` (when layer_thickness_mm varies),
        ``en_vs_viscosity.png`` (when viscosity_mPas varies), ``en_vs_impact_velocity.png``,
        ``en_distribution.png``.
    """
    with matplotlib.rc_context({"text.parse_math": False}):
        return _stats_figures(stats, drops, condition_columns, figures_dir)


def _stats_figures(stats: pd.DataFrame, drops: pd.DataFrame, condition_columns: Sequence[str],
                   figures_dir: Path) -> list[Path]:
    written = []
    varies = {c: stats[c].nunique(dropna=True) > 1 for c in condition_columns if c in stats.columns}
    if varies.get("layer_thickness_mm"):
        written.append(_series_plot(stats, "layer_thickness_mm", ["viscosity_mPas"], "layer thickness h_s (mm)",
                                    "e_n vs layer thickness per viscosity (cf. Fig 8)", figures_dir / "en_vs_layer_thickness.png",
                                    start_at_dry=True))
    if varies.get("viscosity_mPas"):
        written.append(_series_plot(stats, "viscosity_mPas", ["layer_thickness_mm"], "viscosity (mPa s)",
                                    "e_n vs viscosity (cf. Fig 9)", figures_dir / "en_vs_viscosity.png"))
    if stats["v_impact_mean_m_s"].notna().any():
        written.append(_series_plot(stats, "v_impact_mean_m_s", ["layer_thickness_mm", "viscosity_mPas"], "impact velocity v (m/s)",
                                    "e_n vs impact velocity (cf. Fig 10)", figures_dir / "en_vs_impact_velocity.png"))
    written.append(_distribution_plot(stats, drops, figures_dir / "en_distribution.png"))
    return written


def _distribution_plot(stats: pd.DataFrame, drops: pd.DataFrame, path: Path) -> Path:
    fig = Figure(figsize=(max(4.0, 1.1 * len(stats) + 2), 4.6), layout="constrained")
    ax = fig.add_subplot()
    rng = np.random.default_rng(0)
    for k, (_, cond) in enumerate(stats.iterrows()):
        values = drops.loc[drops["video"].isin(str(cond["videos"]).split(";")), "e_n"].dropna().to_numpy()
        if values.size:
            ax.boxplot(values, positions=[k], widths=0.5, showfliers=False)
            ax.plot(k + rng.uniform(-0.15, 0.15, values.size), values, ".", alpha=0.6)
    ax.set_xticks(range(len(stats)), [str(label) for label in stats["condition_label"]], rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("e_n per drop")
    ax.set_title("e_n distribution per condition", fontsize=9)
    return _save(fig, path)
