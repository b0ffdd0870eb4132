"""The statistics figures of `wetimpact stats` (paper Fig 8-10, the e_n distributions).

A figure is drawn only when it answers a question the conditions pose: e_n against the layer
thickness when the thickness varies (Fig 8), against the viscosity when it varies (Fig 9),
against the impact velocity when one film and liquid were dropped at different speeds
(Fig 10; :func:`speeds_differ`). Colours, markers and labels are those of
:mod:`simulate.plot_style`, shared with the comparison figures: colour = liquid (black: dry
wall), ``o`` = mean with its 95 % CI, ``v`` = every drop stuck.

The per-drop figures are drawn with OpenCV in :mod:`restitution.drop.figures`. Only the
object-oriented matplotlib API (``Figure`` + Agg canvas) is used, never pyplot, so figures can
be drawn from worker threads and processes. Every file is written atomically.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter

from restitution.outputs import parse_flag
from simulate import plot_style as style

#: condition columns that tell one liquid from another (its colour in every figure)
LIQUID_COLUMNS = ("viscosity_mPas", "surface_tension_mN_m")

#: Fig 10 is drawn when, for one film and liquid, the mean impact speeds of its conditions
#: span at least this fraction of their mean (a lab's nominally equal drop heights scatter
#: by ~2 %)
SPEED_SPREAD = 0.1

#: figure file names, by what they show
FIGURE_NAMES = {"layer": "en_vs_layer_thickness.png", "viscosity": "en_vs_viscosity.png",
                "velocity": "en_vs_impact_velocity.png", "distribution": "en_distribution.png"}

#: grey levels and line styles of the films in Fig 9 (colour there would read as a liquid)
_FILM_GREYS = ("0.55", "0.3", "0.0")
_FILM_STYLES = ("-", "--", ":", "-.")


def _save(fig: Figure, path: Path) -> Path:
    return style.save_figure(fig, path, dpi=100, fast=True)


def liquid_of(row: pd.Series | dict) -> tuple:
    """The liquid of a condition row: its :data:`LIQUID_COLUMNS` values (None where missing or
    NaN), the key of :func:`liquid_colours`."""
    values = [row.get(c) for c in LIQUID_COLUMNS]
    return tuple(None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)
                 for v in values)


def liquid_colours(table: pd.DataFrame) -> dict[tuple, str]:
    """A colour per liquid of the wet conditions of ``table`` (stats.csv or compare.csv: both
    give every condition, so a liquid has one colour in all the figures of a results folder).

    Returns
    -------
    dict
        :func:`liquid_of` key -> matplotlib colour.
    """
    wet = table[table["layer_thickness_mm"] != 0] if "layer_thickness_mm" in table else table
    return style.series_colours(liquid_of(row) for _, row in wet.iterrows())


def _series_label(by: Sequence[str], shown: Sequence[str], key: Any) -> str | None:
    """Legend text of one series of the ``by`` columns, naming the ``shown`` ones, e.g.
    ``h_s = 200 µm, η = 20 mPa·s``; ``dry wall`` for h_s = 0."""
    if not by:
        return None
    values = dict(zip(by, key if isinstance(key, tuple) else (key,)))
    return "dry wall" if style.is_dry(values) else style.series_label({c: values[c] for c in shown})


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
        Legend label (:func:`simulate.plot_style.series_label` of the ``by`` columns that
        differ between the wet lines; all of them when none does) and the rows of each line,
        sorted by ``x``; lines without a finite ``x`` are left out.
    """
    by = [c for c in by if c in stats.columns]
    shown = [c for c in by if c not in constants(stats, by)] or by
    groups: list[tuple[Any, pd.DataFrame]] = (
        list(stats.groupby(by if len(by) > 1 else by[0], dropna=False)) if by else [(None, stats)]
    )
    if start_at_dry and by:
        dry = stats[stats[x] == 0]
        wet = [(key, part) for key, part in groups if not (part[x] == 0).all()]
        if len(dry) and wet:
            groups = [(key, pd.concat([dry, part])) for key, part in wet]
    return [(_series_label(by, shown, key), part.sort_values(x)) for key, part in groups
            if part[x].notna().any()]


def constants(stats: pd.DataFrame, columns: Sequence[str]) -> dict[str, object]:
    """The ``columns`` with one and the same given value in every wet condition of ``stats``
    (named once in a figure's title instead of in every legend entry)."""
    wet = stats[stats["layer_thickness_mm"] != 0] if "layer_thickness_mm" in stats else stats
    return {c: wet[c].iloc[0] for c in columns
            if c in wet and len(wet) and wet[c].notna().all() and wet[c].nunique() == 1}


def title_with_constants(text: str, stats: pd.DataFrame, columns: Sequence[str]) -> str:
    """A figure title: ``text`` with ``{}`` replaced by the :func:`constants` among ``columns``,
    e.g. ``e_n vs layer thickness ({}cf. Fig 8)`` -> ``... (γ = 43.6 mN/m; cf. Fig 8)``."""
    same = constants(stats, columns)
    return text.format(", ".join(style.quantity_text(c, v) for c, v in same.items()) + "; " if same else "")


def speeds_differ(stats: pd.DataFrame) -> bool:
    """Whether e_n against the impact velocity means something: some film and liquid was
    dropped at mean speeds spanning at least :data:`SPEED_SPREAD` of their mean.

    Parameters
    ----------
    stats : pandas.DataFrame
        Output of :func:`restitution.condition.stats.per_condition` (``v_impact_mean_m_s``, m/s).

    Returns
    -------
    bool
    """
    if "v_impact_mean_m_s" not in stats:
        return False
    for _, line in stats_series(stats, "v_impact_mean_m_s", ["layer_thickness_mm", *LIQUID_COLUMNS]):
        v = line["v_impact_mean_m_s"].dropna().to_numpy(float)
        if v.size >= 2 and v.max() - v.min() >= SPEED_SPREAD * v.mean():
            return True
    return False


def _all_stuck(part: pd.DataFrame) -> np.ndarray:
    """Rows where every measured drop stuck (e_n = 0 by definition, no interval to draw)."""
    if "stuck_fraction" not in part:
        return np.zeros(len(part), bool)
    return (part["stuck_fraction"] >= 1).to_numpy()  # NaN (no drop measured) is not stuck


def draw_means(ax: Axes, part: pd.DataFrame, x: str, colour: str, linestyle: str | None = "-") -> None:
    """Measured means of one series: CI bars (``o``), conditions where every drop stuck as
    ``v`` at 0, the dry wall as a black square; with ``linestyle`` a line through them all."""
    xs = style.lab_value(x, part[x].to_numpy(float))
    mean = part["e_n_mean"].to_numpy(float)
    if linestyle is not None:
        ax.plot(xs, mean, linestyle, color=colour, lw=1.2)
    stuck = _all_stuck(part)
    dry = (part["layer_thickness_mm"] == 0).to_numpy() if "layer_thickness_mm" in part else np.zeros(len(part), bool)
    bars = ~stuck & ~dry
    err = np.vstack([(mean - part["e_n_ci_low"]).clip(lower=0), (part["e_n_ci_high"] - mean).clip(lower=0)])
    ax.errorbar(xs[bars], mean[bars], yerr=err[:, bars], fmt=style.MEASURED_MARKER, color=colour, capsize=3)
    ax.plot(xs[stuck], mean[stuck], style.STUCK_MARKER, color=colour, ms=8)
    if dry.any():
        ax.errorbar(xs[dry], mean[dry], yerr=err[:, dry], fmt=style.DRY_MARKER, color=style.DRY_COLOUR,
                    mfc="white", ms=7, capsize=3)


def marker_legend(stats: pd.DataFrame) -> list[Line2D]:
    """Legend entries saying what the markers are (those that occur in ``stats``)."""
    entries = [Line2D([], [], color="0.4", marker=style.MEASURED_MARKER, ls="none",
                      label="measured mean, 95 % CI")]
    if "layer_thickness_mm" in stats and (stats["layer_thickness_mm"] == 0).any():
        entries.append(Line2D([], [], color=style.DRY_COLOUR, marker=style.DRY_MARKER, mfc="white", ms=7,
                              ls="none", label="dry wall (measured)"))
    if _all_stuck(stats).any():
        entries.append(Line2D([], [], color="0.4", marker=style.STUCK_MARKER, ms=8, ls="none",
                              label="every drop stuck (e_n = 0)"))
    return entries


def _finish(ax: Axes, series_entries: list[Line2D], stats: pd.DataFrame, x: str, title: str) -> None:
    ax.set_xlabel(style.axis_label(x))
    ax.set_ylabel(f"{style.E_N_LABEL} (mean, 95 % CI)")
    ax.set_ylim(bottom=-0.03)  # stuck conditions (e_n = 0) stay whole markers, not half ones
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=style.TITLE_SIZE)
    ax.legend(handles=series_entries + marker_legend(stats), fontsize=style.LEGEND_SIZE)


def _by_liquid_plot(stats: pd.DataFrame, x: str, by: Sequence[str], title: str, path: Path, *,
                    start_at_dry: bool = False) -> Path:
    """Fig 8 or 10: one line per series of ``by``, coloured by its liquid (line style: film)."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    colours = liquid_colours(stats)
    styles: dict[Hashable, str] = {}
    entries, drawn = [], []
    for label, part in stats_series(stats, x, by, start_at_dry=start_at_dry):
        wet = part[part["layer_thickness_mm"] != 0] if "layer_thickness_mm" in part else part
        colour = colours.get(liquid_of(wet.iloc[-1]), style.DRY_COLOUR) if len(wet) else style.DRY_COLOUR
        film = wet["layer_thickness_mm"].iloc[-1] if len(wet) and x != "layer_thickness_mm" else None
        linestyle = styles.setdefault(film, _FILM_STYLES[len(styles) % len(_FILM_STYLES)])
        draw_means(ax, part, x, colour, linestyle)
        drawn.append(part)
        if len(wet):
            entries.append(Line2D([], [], color=colour, ls=linestyle, label=label))
    _finish(ax, entries, pd.concat(drawn) if drawn else stats, x, title)
    return _save(fig, path)


def _by_film_plot(stats: pd.DataFrame, title: str, path: Path) -> Path:
    """Fig 9: e_n against the viscosity, one grey line per film (colour means liquid elsewhere)."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    entries, drawn = [], []
    for k, (label, part) in enumerate(stats_series(stats, "viscosity_mPas", ["layer_thickness_mm"])):
        grey, linestyle = _FILM_GREYS[k % len(_FILM_GREYS)], _FILM_STYLES[k % len(_FILM_STYLES)]
        draw_means(ax, part, "viscosity_mPas", grey, linestyle)
        drawn.append(part)
        entries.append(Line2D([], [], color=grey, ls=linestyle, label=label))
    viscosities = np.unique(stats["viscosity_mPas"].dropna().to_numpy(float))
    if viscosities.size and viscosities.min() > 0 and viscosities.max() / viscosities.min() > 10:
        ax.set_xscale("log")  # ticks at the measured viscosities, written as numbers (no mathtext)
        ax.set_xticks(viscosities, [f"{v:g}" for v in viscosities])
        ax.xaxis.set_minor_formatter(NullFormatter())
    _finish(ax, entries, pd.concat(drawn) if drawn else stats, "viscosity_mPas", title)
    return _save(fig, path)


def save_stats_figures(stats: pd.DataFrame, drops: pd.DataFrame, condition_columns: Sequence[str], figures_dir: Path) -> list[Path]:
    """The statistics figures that the conditions allow (paper Fig 8, 9, 10) and the distributions.

    Legends and tick labels carry the users' condition text, so no text of these figures is
    read as mathtext (a label ``$\\undefinedcmd{x}$`` is drawn as typed, not parsed). A figure
    the conditions no longer allow is removed from ``figures_dir`` (it would show an earlier
    run's conditions).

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
        ``en_vs_viscosity.png`` (when viscosity_mPas varies), ``en_vs_impact_velocity.png``
        (when :func:`speeds_differ`), ``en_distribution.png``.
    """
    with matplotlib.rc_context({"text.parse_math": False}):
        written = _stats_figures(stats, drops, condition_columns, figures_dir)
    for name in set(FIGURE_NAMES.values()) - {p.name for p in written}:
        (figures_dir / name).unlink(missing_ok=True)
    return written


def _stats_figures(stats: pd.DataFrame, drops: pd.DataFrame, condition_columns: Sequence[str],
                   figures_dir: Path) -> list[Path]:
    written = []
    varies = {c: stats[c].nunique(dropna=True) > 1 for c in condition_columns if c in stats.columns}
    if varies.get("layer_thickness_mm"):
        written.append(_by_liquid_plot(stats, "layer_thickness_mm", LIQUID_COLUMNS,
                                       title_with_constants("e_n vs layer thickness, per liquid ({}cf. Fig 8)", stats, LIQUID_COLUMNS),
                                       figures_dir / FIGURE_NAMES["layer"], start_at_dry=True))
    if varies.get("viscosity_mPas"):
        written.append(_by_film_plot(stats, title_with_constants("e_n vs viscosity, per film ({}cf. Fig 9)", stats,
                                                   LIQUID_COLUMNS[1:]),
                                     figures_dir / FIGURE_NAMES["viscosity"]))
    if speeds_differ(stats):
        written.append(_by_liquid_plot(stats, "v_impact_mean_m_s", ["layer_thickness_mm", *LIQUID_COLUMNS],
                                       title_with_constants("e_n vs impact velocity, per film and liquid ({}cf. Fig 10)",
                                              stats, LIQUID_COLUMNS),
                                       figures_dir / FIGURE_NAMES["velocity"]))
    written.append(_distribution_plot(stats, drops, condition_columns, figures_dir / FIGURE_NAMES["distribution"]))
    return written


def _of_condition(drops: pd.DataFrame, condition: pd.Series, columns: Sequence[str]) -> np.ndarray:
    """Which drops have the condition's values in every grouping column (NaN matching NaN)."""
    mask = np.ones(len(drops), bool)
    for column in (c for c in columns if c in drops and c in condition.index):
        value = condition[column]
        mask &= drops[column].isna().to_numpy() if pd.isna(value) else (drops[column] == value).to_numpy()
    return mask


def _distribution_plot(stats: pd.DataFrame, drops: pd.DataFrame, condition_columns: Sequence[str],
                       path: Path) -> Path:
    """Every drop's e_n per condition, one row per condition (its name readable), coloured by
    liquid; stuck drops as ``v`` at 0."""
    fig = Figure(figsize=(6.4, max(2.4, 0.45 * len(stats) + 1.4)), layout="constrained")
    ax = fig.add_subplot()
    colours = liquid_colours(stats)
    rng = np.random.default_rng(0)
    any_stuck = False
    for k, (_, cond) in enumerate(stats.iterrows()):
        chosen = drops[_of_condition(drops, cond, condition_columns) & drops["e_n"].notna()]
        if chosen.empty:
            continue
        dry = cond.get("layer_thickness_mm") == 0
        colour = style.DRY_COLOUR if dry else colours.get(liquid_of(cond), style.DRY_COLOUR)
        values = chosen["e_n"].to_numpy(float)
        stuck = chosen["stuck"].map(parse_flag).to_numpy(bool) if "stuck" in chosen else np.zeros(len(chosen), bool)
        any_stuck |= bool(stuck.any())
        ax.boxplot(values, positions=[k], widths=0.5, orientation="horizontal", showfliers=False,
                   medianprops={"color": colour}, boxprops={"color": "0.5"},
                   whiskerprops={"color": "0.5"}, capprops={"color": "0.5"})
        jitter = k + rng.uniform(-0.15, 0.15, values.size)
        ax.plot(values[~stuck], jitter[~stuck], style.MEASURED_MARKER, ms=4, color=colour, alpha=0.7)
        ax.plot(values[stuck], jitter[stuck], style.STUCK_MARKER, ms=6, color=colour, alpha=0.7)
    ax.set_yticks(range(len(stats)), [str(label) for label in stats["condition_label"]], fontsize=8)
    ax.invert_yaxis()  # the first condition on top, as in the tables
    ax.set_xlim(left=-0.03)
    ax.set_xlabel(f"{style.E_N_LABEL} of each drop")
    ax.grid(alpha=0.3, axis="x")
    title = "e_n of every drop, per condition (box: quartiles"
    ax.set_title(title + ("; v: stuck drop, e_n = 0)" if any_stuck else ")"), fontsize=style.TITLE_SIZE)
    return _save(fig, path)
