"""The top of the report: one sentence on the run, what failed and why, and the headline
numbers of every condition in a table narrow enough for a 1280 px screen.

Which columns are conditions and quantities comes from :mod:`restitution.tables`; what a
reader sees first of them is chosen here. The full tables follow folded in the page.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from restitution import tables
from restitution.condition.compare import ci_summary
from restitution.outputs import parse_flag
from restitution.report.html_table import NO_UNIT, natural_key, table_html
from simulate import plot_style as style

#: failed recordings listed by name at the top of the report (the rest are counted)
FAILED_SHOWN = 500


def quantity_columns() -> list[str]:
    """The condition quantities the headline table shows when they differ between conditions
    (when they are the same everywhere they are named once above it).

    Returns
    -------
    list of str
        The numeric conditions :data:`restitution.tables.DROPS` declares, in the order the
        figures' scheme (:data:`simulate.plot_style.QUANTITIES`) lists them (h_s, η, γ, ...),
        those it does not know after.
    """
    order = list(style.QUANTITIES)
    return sorted(tables.DROPS.names(tables.CONDITION, dtypes=("float",)),
                  key=lambda c: order.index(c) if c in order else len(order))


#: the quantities of the liquid (meaningless on a dry wall)
LIQUID_QUANTITIES = ("viscosity_mPas", "surface_tension_mN_m", "liquid_density_kg_m3")

#: stats.csv counts merged into the rows of compare.csv
STATS_COUNTS = ("n", "n_failed", "n_stuck")


def is_true(value: object) -> bool:
    """A flag cell of a results table: True, False, or missing (``pd.NA`` of a declared
    boolean column; NaN or empty in a table shown as it stands) as False."""
    return value is not pd.NA and parse_flag(value)


def run_summary(drops: pd.DataFrame | None, compare: pd.DataFrame | None,
                stats: pd.DataFrame | None) -> str:
    """One sentence: recordings measured, stuck and failed; conditions; the model's verdict.

    Parameters
    ----------
    drops, compare, stats : pandas.DataFrame or None
        drops.csv, compare.csv and stats.csv when they exist.

    Returns
    -------
    str
        HTML.
    """
    parts = []
    if drops is not None and "status" in drops:
        ok = drops["status"].astype(str) == "ok"
        stuck = int(drops.loc[ok, "stuck"].map(is_true).sum()) if "stuck" in drops else 0
        failed = int((~ok).sum())
        text = f"<b>{len(drops)}</b> recording{'s' if len(drops) != 1 else ''}: {int(ok.sum())} measured"
        text += f" ({stuck} stuck)" if stuck else ""
        text += f", <span class=\"bad\"><b>{failed} failed</b></span>" if failed else ", none failed"
        parts.append(text)
    conditions = compare if compare is not None else stats
    if conditions is not None:
        parts.append(f"{len(conditions)} condition{'s' if len(conditions) != 1 else ''}")
    sentence = "; ".join(parts) + "." if parts else ""
    if compare is not None and {"inside_ci", "e_n_ci_low", "e_n_ci_high", "e_n_residual"} <= set(compare):
        rms = float(np.sqrt(np.nanmean(np.square(compare["e_n_residual"].astype(float)))))
        sentence += (f" The simulated e_n lies inside the measured 95 % confidence interval for "
                     f"<b>{html.escape(ci_summary(compare))}</b>; rms of measured minus simulated "
                     f"e_n: <b>{rms:.4f}</b>.")
    return sentence


def failure_reason(row: pd.Series | dict) -> str:
    """A failed drop's error message without the recording's path in front (the report shows
    the path apart, or not at all)."""
    error = "" if pd.isna(row.get("error")) else str(row.get("error"))
    path = "" if pd.isna(row.get("path")) else str(row.get("path"))
    for prefix in (path, Path(path).name if path else ""):
        if prefix and error.startswith(prefix + ": "):
            return error[len(prefix) + 2:]
    return error


def failed_block(drops: pd.DataFrame | None) -> str:
    """The failed recordings, each with its reason (never folded away), or the line saying
    none failed; recordings measured with a warning are listed folded below.

    Parameters
    ----------
    drops : pandas.DataFrame or None
        drops.csv.

    Returns
    -------
    str
        HTML.
    """
    if drops is None or "status" not in drops:
        return "<p class=\"note\">No drops.csv.</p>"
    failed = drops[drops["status"].astype(str) != "ok"]
    parts = []
    if failed.empty:
        parts.append(f"<p class=\"good\">None: all {len(drops)} recordings were measured.</p>")
    else:
        failed = failed.iloc[sorted(range(len(failed)), key=lambda i: natural_key(failed["video"].iloc[i]))] \
            if "video" in failed else failed
        shown = failed.head(FAILED_SHOWN)
        table = pd.DataFrame({"recording": shown.get("video", pd.Series(dtype=str)).astype(str),
                              "why it failed": [failure_reason(r) for _, r in shown.iterrows()]})
        if "path" in shown:
            table["file"] = shown["path"].astype(str).to_numpy()
        parts.append(f"<p class=\"bad\"><b>{len(failed)} of {len(drops)}</b> recordings failed; they "
                     "are left out of every number below.</p>")
        parts.append(table_html(table, text_columns=tuple(table.columns), css_class="failed"))
        if len(failed) > FAILED_SHOWN:
            parts.append(f"<p class=\"note\">The first {FAILED_SHOWN} are listed; "
                         f"{len(failed) - FAILED_SHOWN} more are in drops.csv (status = error).</p>")
    if "warning" in drops:
        warned = drops[(drops["status"].astype(str) == "ok") & drops["warning"].notna()
                       & (drops["warning"].astype(str).str.strip() != "")]
        if len(warned):
            table = pd.DataFrame({"recording": warned["video"].astype(str).to_numpy(),
                                  "warning": warned["warning"].astype(str).to_numpy()})
            parts.append(f"<details><summary>{len(warned)} recording{'s' if len(warned) != 1 else ''} "
                         "measured with a warning</summary>"
                         f"{table_html(table.head(FAILED_SHOWN), text_columns=('recording', 'warning'))}</details>")
    return "\n".join(parts)


def condition_rows(compare: pd.DataFrame | None, stats: pd.DataFrame | None) -> pd.DataFrame | None:
    """One row per condition with what the headline table needs: compare.csv with stats.csv's
    drop counts, or stats.csv alone; in natural order of the condition names.

    Returns
    -------
    pandas.DataFrame or None
        None when neither table exists.
    """
    if compare is None and stats is None:
        return None
    if compare is None:
        rows = stats.rename(columns={"v_impact_mean_m_s": "v_impact_m_s", "rupture_height_mean_mm": "rupture_height_mm"})
    else:
        rows = compare
        key = [c for c in tables.group_columns(compare.columns, tables.COMPARE) if stats is not None and c in stats]
        counts = [c for c in STATS_COUNTS if stats is not None and c in stats]
        if key and counts and not stats.duplicated(key).any():
            rows = compare.merge(stats[key + counts], on=key, how="left")
    rows = rows.reset_index(drop=True)
    label = _labels(rows)
    return rows.assign(label_=label).iloc[sorted(range(len(rows)), key=lambda i: natural_key(label[i]))]


def _labels(rows: pd.DataFrame) -> list[str]:
    """A condition's name: its ``condition`` or ``condition_label`` when given, else its
    quantities (``h_s = 200 µm, η = 4.5 mPa·s``)."""
    for column in ("condition", "condition_label"):
        if column in rows and rows[column].notna().all() and rows[column].nunique() == len(rows):
            return rows[column].astype(str).tolist()
    varying = [c for c in quantity_columns() if c in rows and rows[c].nunique(dropna=False) > 1]
    return [style.series_label({c: r[c] for c in varying}) or "all drops" for _, r in rows.iterrows()]


def _number(value: object, digits: int = 3) -> str:
    if value is pd.NA:  # a missing count (nullable Int64)
        return ""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return html.escape(str(value))
    return "" if math.isnan(number) else f"{number:.{digits}f}"


def _e_n_measured(row: pd.Series) -> str:
    if row.get("stuck_fraction", 0) >= 1:
        return "0 <span class=\"note\">(every drop stuck)</span>"
    ci = ""
    if np.isfinite(float(row.get("e_n_ci_low", math.nan))):
        ci = f" <span class=\"ci\">[{_number(row['e_n_ci_low'])}, {_number(row['e_n_ci_high'])}]</span>"
    return _number(row.get("e_n_mean")) + ci


def _e_n_simulated(row: pd.Series) -> str:
    value = "0 <span class=\"note\">(sticks)</span>" if is_true(row.get("stuck_sim")) else _number(row.get("e_n_sim"))
    if pd.isna(row.get("e_n_sim")) or not np.isfinite(float(row.get("e_n_ci_low", math.nan))):
        return value
    if is_true(row.get("inside_ci")):
        return f"{value} <span class=\"good\">inside CI</span>"
    return f"{value} <span class=\"bad\">outside CI</span>"


def _drops(row: pd.Series) -> str:
    n_ok = row.get("n_ok")
    text = _number(n_ok, 0)
    if pd.notna(row.get("n")):
        text += f" of {_number(row['n'], 0)}"
    failed = row.get("n_failed")
    if pd.notna(failed) and failed > 0:
        text += f" <span class=\"bad\">({_number(failed, 0)} failed)</span>"
    return text


def _stuck(row: pd.Series) -> str:
    fraction = row.get("stuck_fraction")
    if pd.notna(row.get("n_stuck")) and pd.notna(row.get("n_ok")):
        measured = f"{_number(row['n_stuck'], 0)} of {_number(row['n_ok'], 0)}"
    else:
        measured = "" if pd.isna(fraction) else f"{100 * float(fraction):.0f} %"
    if "stuck_sim" not in row.index or pd.isna(row["stuck_sim"]):
        return measured
    return f"{measured} / {'sticks' if is_true(row['stuck_sim']) else 'rebounds'}"


def _rupture(row: pd.Series) -> str:
    measured, simulated = row.get("rupture_height_mm", math.nan), row.get("rupture_height_mm_sim", math.nan)
    text = _number(measured, 2)
    if pd.notna(simulated) and not (pd.notna(measured) and abs(float(simulated) - float(measured)) < 5e-3):
        text += f" <span class=\"note\">(sim {_number(simulated, 2)})</span>"
    return text


def _quantity_header(column: str) -> str:
    """A quantity's header: its symbol and lab unit in the figures' scheme (``h_s (µm)``), else
    its name and the unit :data:`restitution.tables.DROPS` declares."""
    if column in style.QUANTITIES:
        symbol, unit, _ = style.QUANTITIES[column]
        return f"{symbol} ({unit})"
    unit = tables.DROPS.column(column).unit
    return column if unit in NO_UNIT else f"{column} ({unit})"


def conditions_table(compare: pd.DataFrame | None, stats: pd.DataFrame | None) -> str:
    """The headline table: per condition its quantities that differ, drops measured (and
    failed), impact speed, measured e_n with its 95 % CI, simulated e_n and whether it lies in
    that CI, stuck drops (measured / simulated), rupture height.

    Parameters
    ----------
    compare, stats : pandas.DataFrame or None
        compare.csv and stats.csv when they exist.

    Returns
    -------
    str
        HTML: a line naming the quantities common to every condition, then the table; "" when
        neither table exists.
    """
    rows = condition_rows(compare, stats)
    if rows is None:
        return ""
    wet = rows[rows["layer_thickness_mm"] != 0] if "layer_thickness_mm" in rows else rows
    present = [c for c in quantity_columns() if c in rows]
    # a dry wall has no liquid: a liquid quantity varies if it differs between wet conditions
    over = {c: wet if c in LIQUID_QUANTITIES else rows for c in present}
    same = [c for c in present if c != "layer_thickness_mm" and len(over[c]) and over[c][c].notna().all()
            and over[c][c].nunique() == 1]
    varying = [c for c in present if c not in same and rows[c].nunique(dropna=False) > 1]
    table = pd.DataFrame({"condition": [html.escape(v) for v in rows["label_"]]})
    for column in varying:
        table[_quantity_header(column)] = [_number(style.lab_value(column, float(v)), 4).rstrip("0").rstrip(".")
                                           if pd.notna(v) else "" for v in rows[column]]
    table["drops measured"] = [_drops(r) for _, r in rows.iterrows()]
    if "v_impact_m_s" in rows:
        table["v (m/s)"] = [_number(v, 2) for v in rows["v_impact_m_s"]]
    table["e_n measured [95 % CI]"] = [_e_n_measured(r) for _, r in rows.iterrows()]
    if "e_n_sim" in rows:
        table["e_n simulated"] = [_e_n_simulated(r) for _, r in rows.iterrows()]
    if "stuck_fraction" in rows or "n_stuck" in rows:
        table["stuck: measured" + (" / simulated" if "stuck_sim" in rows else "")] = \
            [_stuck(r) for _, r in rows.iterrows()]
    if "rupture_height_mm" in rows:
        table["rupture height (mm)"] = [_rupture(r) for _, r in rows.iterrows()]
    common = [", ".join(style.quantity_text(c, over[c][c].iloc[0]) for c in same if (c in LIQUID_QUANTITIES) == liquid)
              for liquid in (False, True)]
    said = "; ".join(f"{head}: {html.escape(text)}" for head, text in
                     zip(("Every condition", "every liquid"), common) if text)
    intro = f"<p class=\"note\">{said[0].upper() + said[1:]}.</p>" if said else ""
    return intro + table_html(table, text_columns=("condition",), html_columns=tuple(table.columns),
                              css_class="headline")
