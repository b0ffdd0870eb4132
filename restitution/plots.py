"""Figures: per-drop v(x) curves (paper Fig 7), overlay images, and the statistics figures.

Only the object-oriented matplotlib API (``Figure`` + Agg canvas) is used, never pyplot,
so figures can be drawn from worker threads and processes. Every file is written
atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from restitution.fit import FlightFit, ImpactFit
from restitution.kinematics import Kinematics
from restitution.outputs import atomic_write

if TYPE_CHECKING:
    from tracking.io import FrameSource
    from tracking.track import TrackMeta

#: BGR colours of the overlay
_GREEN, _RED, _BLUE, _YELLOW = (0, 200, 0), (0, 0, 255), (255, 128, 0), (0, 220, 220)


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    # fast zlib level: per-drop figures are many, and level 6 costs ~40 % of a figure's time
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png",
                                                      pil_kwargs={"compress_level": 1}))


def _fit_curve(fit: FlightFit, t_from: float, t_to: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(t_from, t_to, 60)
    return fit.position(t) * 1e3, fit.velocity(t)


def save_velocity_curve(kin: Kinematics, fit: ImpactFit, path: Path, *, title: str = "") -> Path:
    """The drop's velocity-displacement curve with both fits, in the style of the paper's Fig 7.

    Parameters
    ----------
    kin : Kinematics
        The drop (smoothed ``v_m_s`` against ``x_m``).
    fit : ImpactFit
        Its fits; drawn over their windows and extended to contact / rupture.
    path : Path
        PNG to write.
    title : str
        Figure title (the video name).

    Returns
    -------
    Path
    """
    fig = Figure(figsize=(6.4, 4.2))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.12, top=0.92)  # fixed: layout engines redraw
    ax = fig.add_subplot()
    table = kin.table
    ax.plot(table["x_m"] * 1e3, table["v_m_s"], ".-", color="0.55", lw=0.8, ms=3, label="measured (smoothed)")
    if fit.approach is not None and np.isfinite(fit.t_contact_s):
        ax.plot(*_fit_curve(fit.approach, fit.approach.t_s[0], fit.t_contact_s), "-", color="tab:blue", lw=2,
                label=f"approach fit, v = {fit.v_m_s:.3f} m/s")
    if fit.rebound is not None and np.isfinite(fit.t_rupture_s):
        ax.plot(*_fit_curve(fit.rebound, fit.t_rupture_s, fit.rebound.t_s[-1]), "-", color="tab:red", lw=2,
                label=f"rebound fit, |v_R| = {fit.v_r_m_s:.3f} m/s")
    ax.axvline(0.0, color="tab:cyan", lw=1, ls="--", label="film surface (x = 0)")
    if not kin.dry and np.isfinite(kin.layer_thickness_m):
        ax.axvline(kin.layer_thickness_m * 1e3, color="k", lw=1, ls=":", label="wall (x = h_s)")
    ax.axhline(0.0, color="0.8", lw=0.8)
    status = "stuck" if fit.stuck else f"e_n = {fit.e_n:.3f} ± {fit.e_n_err:.3f}"
    ax.set_title(f"{title}  {status}" if fit.success else f"{title}  failed: {fit.message}", fontsize=9)
    ax.set_xlabel("displacement x (mm)")
    ax.set_ylabel("velocity v (m/s, downward > 0)")
    ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def _key_frames(track: pd.DataFrame, fit: ImpactFit) -> list[int]:
    """Positions in ``track`` of the frames worth seeing: approach, contact, deepest, rupture, rebound."""
    ok = track[track["quality"] != "lost"]
    if ok.empty:
        return []
    t = ok["t_s"].to_numpy()
    picks = [int(ok.index[0])]
    for instant in (fit.t_contact_s, fit.t_rupture_s):
        if np.isfinite(instant):
            picks.append(int(ok.index[np.argmin(np.abs(t - instant))]))
    picks.append(int(ok["row_px"].idxmax()))
    bridged = ok.index[ok["bridge"].astype(bool)] if "bridge" in ok.columns else []
    if len(bridged):
        picks.append(int(bridged[-1]))  # the last frame with a neck
    if fit.rebound is not None:
        picks.append(int(ok.index[np.argmin(np.abs(t - fit.rebound.t_s[-1]))]))
    return sorted(set(picks))


def save_overlay(frames: FrameSource, track: pd.DataFrame, meta: TrackMeta, fit: ImpactFit, path: Path) -> Path:
    """A strip of key frames with the tracked circle, neck, surface and wall lines drawn on them.

    Each tile is labelled with its frame number and time from frame 0 (ms). Colours: green
    the tracked outline and centre, red the bridge neck, blue the film surface, yellow the
    wall.

    Parameters
    ----------
    frames : tracking.io.FrameSource
        The recording's frames.
    track : pandas.DataFrame
        Its Track table.
    meta : tracking.track.TrackMeta
        Surface and wall rows.
    fit : ImpactFit
        Picks the contact and rupture frames.
    path : Path
        PNG to write.

    Returns
    -------
    Path
    """
    import cv2

    tiles = []
    for i in _key_frames(track, fit):
        row = track.loc[i]
        image = np.asarray(frames[int(row["frame"])], dtype=float)
        image = np.clip(255.0 * image / max(float(image.max()), 1.0), 0, 255).astype(np.uint8)
        tile = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        width = tile.shape[1]
        for line_row, colour in ((meta.surface_row_px, _BLUE), (meta.wall_row_px, _YELLOW)):
            if np.isfinite(line_row):
                cv2.line(tile, (0, int(round(line_row))), (width - 1, int(round(line_row))), colour, 1)
        centre = (int(round(row["col_px"])), int(round(row["row_px"])))
        cv2.circle(tile, centre, int(round(row["radius_px"])), _GREEN, 1)
        cv2.drawMarker(tile, centre, _GREEN, cv2.MARKER_CROSS, 6, 1)
        if bool(row.get("bridge", False)) and np.isfinite(row.get("neck_px", np.nan)):
            half = 0.5 * row["neck_px"]
            neck_row = int(round(row["neck_row_px"]))
            cv2.line(tile, (int(round(row["col_px"] - half)), neck_row), (int(round(row["col_px"] + half)), neck_row), _RED, 1)
        label = f"f{int(row['frame'])}  t = {1e3 * float(row['t_s']):.2f} ms"
        (text_w, text_h), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)
        cv2.rectangle(tile, (0, 0), (text_w + 6, text_h + 8), (255, 255, 255), -1)  # readable on any image
        cv2.putText(tile, label, (3, text_h + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
        tiles.append(tile)
    if not tiles:
        tiles = [np.zeros((*frames.shape, 3), np.uint8)]
    strip = np.hstack(tiles)

    def write(tmp: Path) -> None:
        ok, data = cv2.imencode(".png", strip)
        if not ok:
            raise OSError(f"cannot encode the overlay image {path}")
        tmp.write_bytes(data.tobytes())

    return atomic_write(path, write)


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
        Output of :func:`restitution.stats.per_condition`.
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

    Parameters
    ----------
    stats : pandas.DataFrame
        Output of :func:`restitution.stats.per_condition`.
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
