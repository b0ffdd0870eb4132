"""Per-condition statistics of the drops table (``wetimpact stats``).

Drops are grouped by their condition fields (:func:`restitution.tables.drop_conditions`: the
condition columns run.json records, layer_thickness_mm, viscosity_mPas and a lab's own fields,
or without a run.json those :data:`restitution.tables.DROPS` declares). Only rows with
``status == "ok"`` enter the statistics; stuck drops count with ``e_n = 0`` (the paper's
convention: a stuck granule has zero restitution). The 95 % confidence interval of the mean is a percentile bootstrap,
because measured e_n is bounded and skewed near sticking, from 10 drops on; for fewer, where
a bootstrap is little more than the drops' range, Student's t; the sticking fraction gets a
Wilson score interval, which stays inside [0, 1] for 0 or n stuck drops.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from restitution import tables
from restitution.errors import StatsError
from restitution.outputs import checked_numbers, parse_flag, recorded_conditions

#: normal quantile of a two-sided 95 % interval
Z_95 = 1.959963984540054
#: bootstrap resamples for the CI of the mean
N_BOOTSTRAP = 4000
#: resampled values drawn at once by the bootstrap (8 bytes each for the indices, 8 for the
#: values: 4 MB whatever the number of drops)
BOOTSTRAP_CHUNK_VALUES = 1 << 18
#: Tukey fence factor for flagging outlier drops
OUTLIER_IQR_FACTOR = 1.5
#: condition_label of the drops that failed before their condition fields were read
UNKNOWN_CONDITION = "condition unknown (unreadable metadata)"


def bootstrap_mean_ci(values: np.ndarray, *, n_resamples: int = N_BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap 95 % confidence interval of the mean.

    Parameters
    ----------
    values : ndarray, shape (n,)
        Sample (NaN-free).
    n_resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling (the result is reproducible).

    Returns
    -------
    (float, float)
        Lower and upper bound; NaN for fewer than two values.

    Notes
    -----
    The resamples are drawn a block of rows at a time (:data:`BOOTSTRAP_CHUNK_VALUES` values
    a block), so the memory is bounded whatever n; numpy's Generator continues one stream
    across calls, so the blocks are the rows of the single ``(n_resamples, n)`` draw and the
    interval is the same as from that draw, bit for bit.
    """
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = np.empty(n_resamples)
    rows = max(1, BOOTSTRAP_CHUNK_VALUES // values.size)
    for start in range(0, n_resamples, rows):
        stop = min(start + rows, n_resamples)
        means[start:stop] = values[rng.integers(0, values.size, size=(stop - start, values.size))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


#: below this many drops the CI of the mean is Student's t, not the percentile bootstrap
SMALL_SAMPLE = 10


def mean_ci(values: np.ndarray) -> tuple[float, float]:
    """95 % confidence interval of the mean of one condition's e_n.

    Student's t interval below :data:`SMALL_SAMPLE` values: the percentile bootstrap of a
    handful of drops is about their range (3 drops: exactly min..max, which holds the mean of
    a symmetric spread 75 % of the time). From :data:`SMALL_SAMPLE` on, the percentile
    bootstrap (:func:`bootstrap_mean_ci`), which does not assume a normal spread.

    Parameters
    ----------
    values : ndarray, shape (n,)
        Sample (NaN-free).

    Returns
    -------
    (float, float)
        Lower and upper bound; NaN for fewer than two values.
    """
    values = np.asarray(values, dtype=float)
    if values.size >= SMALL_SAMPLE or values.size < 2:  # (NaN for fewer than two)
        return bootstrap_mean_ci(values)
    from scipy.stats import t

    half = float(t.ppf(0.975, values.size - 1)) * float(values.std(ddof=1)) / np.sqrt(values.size)
    mean = float(values.mean())
    return mean - half, mean + half


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes, n : int
        Count and trials.
    z : float
        Normal quantile (1.96 for 95 %).

    Returns
    -------
    (float, float)
        Bounds in [0, 1]; NaN when ``n == 0``.
    """
    if n == 0:
        return float("nan"), float("nan")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def outlier_mask(values: np.ndarray, factor: float = OUTLIER_IQR_FACTOR) -> np.ndarray:
    """True for values outside the Tukey fences ``[Q1 - f IQR, Q3 + f IQR]``."""
    values = np.asarray(values, dtype=float)
    if values.size < 4:
        return np.zeros(values.size, dtype=bool)
    q1, q3 = np.percentile(values, [25, 75])
    iqr = q3 - q1
    return (values < q1 - factor * iqr) | (values > q3 + factor * iqr)


def _label(keys: dict[str, object]) -> str:
    parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in keys.items()]
    return ", ".join(parts) if parts else "all drops"


def _outliers(group: pd.DataFrame) -> np.ndarray:
    """Per row of a condition's drops: a good drop whose e_n is outside the Tukey fences."""
    e_n = group["e_n"].to_numpy(dtype=float)
    used = (group["status"] == "ok").to_numpy() & np.isfinite(e_n)
    flags = np.zeros(len(group), dtype=bool)
    flags[used] = outlier_mask(e_n[used])
    return flags


def _summary(group: pd.DataFrame, outliers: np.ndarray) -> dict[str, object]:
    ok = group[group["status"] == "ok"]
    e_n = ok["e_n"].to_numpy(dtype=float)
    e_n = e_n[np.isfinite(e_n)]
    stuck = ok["stuck"].astype(bool).to_numpy()
    n_ok, n_stuck = len(ok), int(stuck.sum())
    ci = mean_ci(e_n)
    stuck_ci = wilson_interval(n_stuck, n_ok)
    quart = np.percentile(e_n, [25, 50, 75]) if e_n.size else [np.nan] * 3
    v = ok["v_impact_m_s"].to_numpy(dtype=float)
    bouncing = ok[~ok["stuck"].astype(bool)]
    return {
        "n": len(group),
        "n_ok": n_ok,
        "n_failed": len(group) - n_ok,
        "n_stuck": n_stuck,
        "e_n_mean": float(e_n.mean()) if e_n.size else np.nan,
        "e_n_std": float(e_n.std(ddof=1)) if e_n.size > 1 else np.nan,
        "e_n_median": float(quart[1]),
        "e_n_q25": float(quart[0]),
        "e_n_q75": float(quart[2]),
        "e_n_ci_low": ci[0],
        "e_n_ci_high": ci[1],
        "e_n_err_median": float(np.nanmedian(bouncing["e_n_err"])) if len(bouncing) else np.nan,
        "stuck_fraction": n_stuck / n_ok if n_ok else np.nan,
        "stuck_ci_low": stuck_ci[0],
        "stuck_ci_high": stuck_ci[1],
        "v_impact_mean_m_s": float(np.nanmean(v)) if np.isfinite(v).any() else np.nan,
        "v_impact_std_m_s": float(np.nanstd(v, ddof=1)) if np.isfinite(v).sum() > 1 else np.nan,
        "rupture_height_mean_mm": float(np.nanmean(bouncing["rupture_height_mm"])) if len(bouncing) and bouncing["rupture_height_mm"].notna().any() else np.nan,
        "n_outliers": int(outliers.sum()),
    }


def condition_groups(table: pd.DataFrame, keys: Sequence[str]) -> Iterator[tuple[dict[str, Any], pd.DataFrame]]:
    """The rows of ``table`` per combination of the ``keys`` columns, NaN being a value.

    Parameters
    ----------
    table : pandas.DataFrame
        A drops, stats or compare table.
    keys : sequence of str
        Columns to group by, all in ``table``; none: one group of every row.

    Yields
    ------
    (dict, pandas.DataFrame)
        ``{column: value}`` of the group, and its rows; groups sorted by their values.
    """
    if not keys:
        yield {}, table
        return
    for values, group in table.groupby(list(keys), dropna=False, sort=True):
        yield dict(zip(keys, values if isinstance(values, tuple) else (values,))), group


def per_condition(drops: pd.DataFrame, condition_columns: Sequence[str]) -> pd.DataFrame:
    """Statistics of e_n and sticking per condition: the stats table of :func:`summarise`.

    Parameters
    ----------
    drops : pandas.DataFrame
        The drops table (drops.csv): ``video``, ``status``, ``e_n``, ``e_n_err``, ``stuck``,
        ``v_impact_m_s``, ``rupture_height_mm`` and the condition fields.
    condition_columns : sequence of str
        Columns to group by (missing ones are ignored; none: one group of all drops).

    Returns
    -------
    pandas.DataFrame
        One row per condition, columns as :data:`restitution.tables.STATS` (units there): the
        condition fields, ``condition_label`` (the ``condition`` field, or the fields that
        differ between conditions), ``n``, ``n_ok``, ``n_failed``, ``n_stuck``, ``e_n_mean``,
        ``e_n_std``, ``e_n_median``, ``e_n_q25``, ``e_n_q75``, ``e_n_ci_low``, ``e_n_ci_high``
        (95 % CI of the mean, :func:`mean_ci`), ``e_n_err_median`` (median per-drop
        uncertainty), ``stuck_fraction``, ``stuck_ci_low``, ``stuck_ci_high`` (Wilson 95 %),
        ``v_impact_mean_m_s``, ``v_impact_std_m_s``, ``rupture_height_mean_mm``,
        ``n_outliers`` (drops outside the Tukey fences).
    """
    return summarise(drops, condition_columns)[0]


def summarise(drops: pd.DataFrame, condition_columns: Sequence[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The per-condition statistics and which drop belongs to which condition.

    Parameters
    ----------
    drops : pandas.DataFrame
        The drops table (see :func:`per_condition`).
    condition_columns : sequence of str
        Columns to group by (missing ones are ignored; none: one group of all drops).

    Returns
    -------
    stats : pandas.DataFrame
        stats.csv, one row per condition (:func:`per_condition`).
    members : pandas.DataFrame
        stats_drops.csv, one row per drop in the order of ``drops`` (same index), columns as
        :data:`restitution.tables.STATS_DROPS`: the condition fields, ``condition_label``,
        ``video``, ``outlier`` (bool: a good drop outside its condition's Tukey fences).

    Raises
    ------
    ValueError
        A column to group by is also a column of stats.csv or stats_drops.csv (``n``, ...).
    """
    keys = [c for c in condition_columns if c in drops.columns]
    clash = [c for c in keys if tables.STATS.column(c) is not None or tables.STATS_DROPS.column(c) is not None]
    if clash:
        raise ValueError(f"cannot group by {', '.join(clash)}: stats.csv / stats_drops.csv have a column of "
                         "that name")
    rows, members = [], []
    for cond, group in condition_groups(drops, keys):
        outliers = _outliers(group)
        rows.append({**cond, **_summary(group, outliers)})
        members.append(pd.DataFrame({**cond, "video": group["video"], "outlier": outliers}, index=group.index))
    table = pd.DataFrame(rows, columns=tables.STATS.layout(keys))
    table["condition_label"] = _labels(table, keys)
    for member, label in zip(members, table["condition_label"]):
        member["condition_label"] = label
    layout = tables.STATS_DROPS.layout(keys)
    return table, (pd.concat(members).sort_index()[layout] if members else pd.DataFrame(columns=layout))


def _labels(table: pd.DataFrame, keys: Sequence[str]) -> list[str]:
    """Short condition names: the free ``condition`` label if it tells the groups apart,
    else the condition fields that differ between the groups."""
    unknown = table[list(keys)].isna().all(axis=1) if keys else pd.Series(False, index=table.index)
    if "condition" in keys and table["condition"].nunique(dropna=False) == len(table):
        labels = [str(v) for v in table["condition"]]
    else:
        varying = [k for k in keys if table[k].nunique(dropna=False) > 1]
        labels = [_label({k: row[k] for k in varying}) for _, row in table.iterrows()]
    # drops whose recording and metadata could not be read have no condition at all
    return [UNKNOWN_CONDITION if u else label for label, u in zip(labels, unknown)]


#: drops.csv columns the statistics need
REQUIRED_DROP_COLUMNS = ("video", "status", "e_n", "e_n_err", "stuck", "v_impact_m_s")


@dataclass(frozen=True)
class StatsRun:
    """What :func:`write_stats` produced.

    Attributes
    ----------
    stats : pandas.DataFrame
        The stats table (see :func:`per_condition`).
    drops : pandas.DataFrame
        The drops table it was computed from.
    group_by : list of str
        Condition columns used.
    files : list of Path
        Written files: stats.csv, stats_drops.csv, then the figures.
    members : pandas.DataFrame
        The stats_drops table: each drop's condition and outlier flag (see :func:`summarise`).
    """

    stats: pd.DataFrame
    drops: pd.DataFrame
    group_by: list[str]
    files: list[Path]
    members: pd.DataFrame


def read_drops(run_dir: Path) -> pd.DataFrame:
    """Read DIR/drops.csv of `wetimpact process`, with ``stuck`` as bool.

    Raises
    ------
    StatsError
        File missing, unreadable, lacking the columns the statistics need, or without a
        single drop of status "ok".
    """
    path = Path(run_dir) / "drops.csv"
    if not path.is_file():
        raise StatsError(f"{path} not found: run `wetimpact process ... --out {run_dir}` first")
    try:
        drops = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise StatsError(f"cannot read {path}: {exc}") from exc
    missing = [c for c in REQUIRED_DROP_COLUMNS if c not in drops.columns]
    if missing:
        raise StatsError(f"{path} lacks the columns {missing}: is it a drops table of `wetimpact process`?")
    drops = checked_numbers(drops, path, StatsError)
    drops["stuck"] = drops["stuck"].map(parse_flag).astype(bool)
    if not (drops["status"].astype(str) == "ok").any():
        raise StatsError(f"{path}: {no_good_drops(drops)}; nothing to summarise")
    return drops


def no_good_drops(drops: pd.DataFrame) -> str:
    """Why a drops table has no drop to summarise: its size and the first failure's reason."""
    if drops.empty:
        return "the table holds no drops"
    first = drops.iloc[0]
    reason = first["error"] if "error" in drops.columns and isinstance(first["error"], str) else "no reason given"
    return (f"no drop has status 'ok' ({len(drops)} of {len(drops)} failed; first "
            f"{first['video']}: {reason})")


def write_stats(run_dir: Path, *, group_by: Sequence[str] | None = None, figures: bool = True) -> StatsRun:
    """Compute the per-condition statistics of DIR/drops.csv; write DIR/stats.csv,
    DIR/stats_drops.csv and figures.

    Parameters
    ----------
    run_dir : Path
        Results folder of `wetimpact process`.
    group_by : sequence of str, optional
        Columns to group by; default: every condition field of the drops table
        (:func:`restitution.tables.drop_conditions` of run.json's ``condition_columns``).
    figures : bool
        Also write DIR/figures/stats/*.png (:func:`restitution.condition.stats_plots.save_stats_figures`).

    Returns
    -------
    StatsRun

    Raises
    ------
    StatsError
        Bad drops table or run.json, or a ``group_by`` column that drops.csv lacks or that
        names a column of stats.csv.
    """
    from restitution.outputs import write_table

    run_dir = Path(run_dir)
    drops = read_drops(run_dir)
    unknown = [c for c in group_by or () if c not in drops.columns]
    if unknown:
        raise StatsError(f"cannot group by {', '.join(unknown)}: no such column in {run_dir / 'drops.csv'}")
    keys = (list(dict.fromkeys(group_by)) if group_by  # once each
            else tables.drop_conditions(drops.columns, recorded_conditions(run_dir, StatsError)))
    try:
        table, members = summarise(drops, keys)
    except ValueError as exc:
        raise StatsError(f"{run_dir / 'drops.csv'}: {exc}") from exc
    files = [write_table(run_dir / tables.STATS.file, table), write_table(run_dir / tables.STATS_DROPS.file, members)]
    if figures:
        from restitution.condition.stats_plots import save_stats_figures

        files += save_stats_figures(table, drops, keys, run_dir / "figures" / "stats")
    return StatsRun(stats=table, drops=drops, group_by=keys, files=files, members=members)
