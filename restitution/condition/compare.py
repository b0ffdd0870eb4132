"""Measured vs simulated: run the paper's force balance for every measured condition.

For each condition of a results folder (the groups of ``stats.csv``) the simulator is run
with that condition's film and liquid (layer thickness, viscosity, surface tension, liquid
density, granule size and density when the metadata gives them), the *measured* mean impact
speed and, when the chosen rupture rule takes one, the *measured* mean rupture height. The
result, ``compare.csv``, puts the measured e_n (mean and 95 % confidence interval) beside the
simulated one.

Units: tables use the lab units of ``drops.csv`` / ``stats.csv`` (``_mm``, ``_mPas``,
``_mN_m``) at the edge; everything handed to the simulator is SI.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from restitution import tables
from restitution.errors import CompareError
from restitution.outputs import checked_numbers, parse_flag, read_csv_table, write_json, write_table
from restitution.condition.stats import condition_groups, no_good_drops
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.sweep import sticking_thickness

if TYPE_CHECKING:
    from simulate.results import SimulationResult

#: condition field of drops.csv / stats.csv -> (flat ImpactParams field, factor to SI)
CONDITION_TO_PARAM: dict[str, tuple[str, float]] = {
    "layer_thickness_mm": ("layer_thickness_m", 1e-3),
    "viscosity_mPas": ("viscosity_pa_s", 1e-3),
    "surface_tension_mN_m": ("surface_tension_n_m", 1e-3),
    "liquid_density_kg_m3": ("liquid_density_kg_m3", 1.0),
    "granule_diameter_mm": ("granule_diameter_m", 1e-3),
    "granule_density_kg_m3": ("granule_density_kg_m3", 1.0),
}

#: drops.csv columns compare needs
REQUIRED_DROP_COLUMNS = ("video", "status", "e_n", "v_impact_m_s", "stuck")

#: stats.csv columns compare needs
REQUIRED_STATS_COLUMNS = ("e_n_mean", "e_n_ci_low", "e_n_ci_high")

#: columns of compare.csv after the condition columns, in order (:data:`restitution.tables.COMPARE`)
COMPARE_COLUMNS = tables.COMPARE.names()

#: ``ImpactParams -> SimulationResult``; :func:`simulate.integrate.simulate_impact` by default
Simulator = Callable[[ImpactParams], "SimulationResult"]


@dataclass(frozen=True)
class CompareSettings:
    """How the measured conditions are turned into simulations.

    Attributes
    ----------
    base_params : ImpactParams
        Everything the measurement does not say (material, contact, numerics, rupture rule);
        default: the paper's section-6 case.
    use_measured_rupture : bool
        Feed the measured mean rupture height of a condition into the simulation when the
        base parameters' rupture rule takes a given height (the paper's approach).
    """

    base_params: ImpactParams
    use_measured_rupture: bool = True

    def as_dict(self) -> dict:
        """The settings as plain JSON-able values (written to ``compare.json``)."""
        return {"base_params": self.base_params.flat(),
                "use_measured_rupture": self.use_measured_rupture}


def read_run_tables(run_dir: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read ``drops.csv`` and ``stats.csv`` of a results folder and check their columns.

    Parameters
    ----------
    run_dir : str or Path
        Folder written by ``wetimpact process`` and ``wetimpact stats``.

    Returns
    -------
    drops, stats : pandas.DataFrame

    Raises
    ------
    CompareError
        If a file is missing, unreadable or lacks a needed column.
    """
    run_dir = Path(run_dir)
    drops = _read_table(run_dir / "drops.csv", REQUIRED_DROP_COLUMNS, "wetimpact process")
    drops = checked_numbers(drops, run_dir / "drops.csv", CompareError)
    if not (drops["status"].astype(str) == "ok").any():
        raise CompareError(f"{run_dir / 'drops.csv'}: {no_good_drops(drops)}; nothing to compare")
    stats = _read_table(run_dir / "stats.csv", REQUIRED_STATS_COLUMNS, "wetimpact stats")
    return drops, stats


def _read_table(path: Path, required: Sequence[str], producer: str) -> pd.DataFrame:
    if not path.is_file():
        raise CompareError(f"{path}: not found; run `{producer}` into this folder first")
    table = read_csv_table(path, CompareError)
    missing = [c for c in required if c not in table.columns]
    if missing:
        raise CompareError(f"{path}: missing column(s) {', '.join(missing)}")
    return table


def ci_summary(table: pd.DataFrame) -> str:
    """How many simulated e_n lie inside the measured 95 % CI, counting only conditions that
    have a CI (a condition with fewer than two good drops has none, so it is not a miss).

    Computed from ``e_n_sim``, ``e_n_ci_low`` and ``e_n_ci_high`` of a compare table (the
    ``inside_ci`` it also holds is not read back)."""
    low, high = table["e_n_ci_low"].astype(float), table["e_n_ci_high"].astype(float)
    has_ci = np.isfinite(low) & np.isfinite(high)
    sim = table["e_n_sim"].astype(float)
    inside = has_ci & (sim >= low) & (sim <= high)
    text = f"{int(inside.sum())} of {int(has_ci.sum())} conditions"
    if not has_ci.all():
        text += f"; {int((~has_ci).sum())} with fewer than two good drops have no CI"
    return text


def condition_columns(drops: pd.DataFrame, stats: pd.DataFrame) -> list[str]:
    """The columns that identify a condition: the condition fields stats.csv was grouped by.

    Parameters
    ----------
    drops : pandas.DataFrame
        The per-drop table.
    stats : pandas.DataFrame
        A per-condition table: stats.csv or a compare table (:func:`compare_conditions`).

    Returns
    -------
    list of str
        The columns of ``stats`` that neither :data:`restitution.tables.STATS` nor
        :data:`restitution.tables.COMPARE` declares (the fields `wetimpact stats` grouped by),
        in their order.

    Raises
    ------
    CompareError
        If one of them is not a column of drops.csv, or ``layer_thickness_mm`` is not among
        them (every comparison needs it).
    """
    columns = tables.group_columns(stats.columns, tables.STATS, tables.COMPARE)
    missing = [c for c in columns if c not in drops.columns]
    if missing:
        raise CompareError(f"stats.csv is grouped by {', '.join(missing)}, which drops.csv lacks: run "
                           "`wetimpact stats` again on this drops.csv")
    if "layer_thickness_mm" not in columns:
        raise CompareError(
            "drops.csv and stats.csv need a layer_thickness_mm condition column (give it in "
            "the recordings' sidecar or experiment.json)"
        )
    return columns


def measured_per_condition(drops: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """Per condition: the measured mean impact speed, rupture height and sticking fraction.

    Parameters
    ----------
    drops : pandas.DataFrame
        drops.csv; only rows with ``status == "ok"`` count.
    columns : sequence of str
        Condition columns (:func:`condition_columns`).

    Returns
    -------
    pandas.DataFrame
        One row per condition: the condition columns, ``n_ok``, ``v_impact_m_s`` (mean over
        the good drops, m/s), ``rupture_height_mm`` (mean over the drops that rebounded with
        a positive bridge height, mm; NaN if none, e.g. dry, or not measured), ``rupture_height_mm_sem`` (its standard error, mm),
        ``stuck_fraction``.
    """
    good = drops[drops["status"].astype(str) == "ok"].copy()
    if good.empty:
        raise CompareError("drops.csv has no drop with status 'ok'; nothing to compare")
    good["stuck"] = good["stuck"].map(parse_flag)
    if "rupture_height_mm" not in good:
        good["rupture_height_mm"] = np.nan
    # a bridge height exists only for drops that rebounded off a film (dry drops report 0)
    good["rebound_height_mm"] = good["rupture_height_mm"].where(
        ~good["stuck"] & (good["rupture_height_mm"] > 0))
    grouped = good.groupby(list(columns), dropna=False, sort=True)
    return grouped.agg(
        n_ok=("video", "size"),
        v_impact_m_s=("v_impact_m_s", "mean"),
        rupture_height_mm=("rebound_height_mm", "mean"),
        rupture_height_mm_sem=("rebound_height_mm", "sem"),
        stuck_fraction=("stuck", "mean"),
    ).reset_index()


def params_for_condition(condition: Mapping[str, object], base: ImpactParams, *,
                         v_impact_m_s: float, rupture_height_mm: float = math.nan,
                         use_measured_rupture: bool = True) -> ImpactParams:
    """The simulator's parameters for one measured condition.

    Parameters
    ----------
    condition : mapping
        Condition fields in lab units (keys of :data:`CONDITION_TO_PARAM`; others ignored,
        NaN values keep the base value).
    base : ImpactParams
        Parameters for everything the condition does not give.
    v_impact_m_s : float
        Measured mean impact speed, m/s.
    rupture_height_mm : float
        Measured mean rupture height, mm; used only when it is positive, the base rupture
        rule takes a given height and ``use_measured_rupture`` is true.
    use_measured_rupture : bool
        See above.

    Returns
    -------
    ImpactParams
    """
    if not (math.isfinite(v_impact_m_s) and v_impact_m_s > 0):
        raise CompareError(f"measured impact speed {v_impact_m_s!r} m/s is not a positive number")
    changes: dict[str, float] = {"impact_velocity_m_s": float(v_impact_m_s)}
    for column, (field_name, to_si) in CONDITION_TO_PARAM.items():
        value = condition.get(column)
        if value is not None and pd.notna(value):
            changes[field_name] = float(value) * to_si
    if (use_measured_rupture and math.isfinite(rupture_height_mm) and rupture_height_mm > 0
            and _takes_rupture_height(base)):
        changes["rupture_height_m"] = rupture_height_mm * 1e-3
    return base.replace(**changes)


def _takes_rupture_height(params: ImpactParams) -> bool:
    return params.rupture.rule == "given"


def measured_conditions(drops: pd.DataFrame, stats: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """The measured side of the comparison: one row per condition of stats.csv.

    Parameters
    ----------
    drops, stats : pandas.DataFrame
        drops.csv and stats.csv of a results folder.

    Returns
    -------
    table : pandas.DataFrame
        The columns of :func:`measured_per_condition` plus ``e_n_mean``, ``e_n_ci_low`` and
        ``e_n_ci_high`` from stats.csv.
    columns : list of str
        The condition columns (:func:`condition_columns`).
    """
    clash = [c for c in tables.group_columns(stats.columns, tables.STATS) if tables.COMPARE.column(c) is not None]
    if clash:
        raise CompareError(f"stats.csv is grouped by {', '.join(clash)}, a column of compare.csv too: run "
                           "`wetimpact stats` with other --by columns before compare")
    columns = condition_columns(drops, stats)
    _check_groups_are_conditions(drops, columns)
    measured = measured_per_condition(drops, columns)
    stats_part = stats[[*columns, *REQUIRED_STATS_COLUMNS]]
    table = measured.merge(stats_part, on=list(columns), how="inner")
    if table.empty:
        raise CompareError("no condition of stats.csv matches the drops of drops.csv")
    return table, columns


def _check_groups_are_conditions(drops: pd.DataFrame, columns: Sequence[str]) -> None:
    """Refuse stats.csv groups that mix physical conditions: a field the simulator takes
    (:data:`CONDITION_TO_PARAM`) that drops.csv has but stats.csv did not group by (``wetimpact
    stats --by``) and that differs inside a group would be simulated at one value for all.

    Raises
    ------
    CompareError
        Naming the field, the values mixed and the group.
    """
    good = drops[drops["status"].astype(str) == "ok"]
    for field in CONDITION_TO_PARAM:
        if field in columns or field not in good.columns:
            continue
        for key, group in good.groupby(list(columns), dropna=False):
            values = sorted(map(str, pd.unique(group[field].dropna())))
            if len(values) > 1 or (values and group[field].isna().any()):
                label = ", ".join(f"{c} {v}" for c, v in zip(columns, key if isinstance(key, tuple) else (key,)))
                raise CompareError(
                    f"stats.csv puts drops of different {field} ({', '.join(values)}) into one "
                    f"condition ({label}); run `wetimpact stats` with --by including {field} "
                    "(or without --by) before compare"
                )


def compare_conditions(drops: pd.DataFrame, stats: pd.DataFrame, settings: CompareSettings, *,
                       simulator: Simulator = simulate_impact,
                       progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Simulate every measured condition and put measured and simulated side by side.

    Parameters
    ----------
    drops, stats : pandas.DataFrame
        drops.csv and stats.csv of a results folder.
    settings : CompareSettings
        Base parameters and rupture-height handling.
    simulator : callable, optional
        ``ImpactParams -> SimulationResult``; default :func:`simulate.integrate.simulate_impact`.
    progress : callable, optional
        Called with 1 after each simulated condition (a progress bar's ``update``).

    Returns
    -------
    pandas.DataFrame
        One row per condition: the condition columns, then :data:`COMPARE_COLUMNS`:
        ``n_ok``; ``v_impact_m_s`` (measured mean, the simulation's input); ``e_n_mean``,
        ``e_n_ci_low``, ``e_n_ci_high`` (from stats.csv); ``e_n_sim``; ``e_n_residual``
        (measured mean minus simulated); ``inside_ci`` (simulated inside the measured CI);
        ``rupture_height_mm`` and ``rupture_height_mm_sim`` (mm; measured mean over drops
        that rebounded, NaN if none); ``stuck_fraction`` (measured) and ``stuck_sim``;
        ``sim_status`` / ``sim_message`` of the simulation.
    """
    table, columns = measured_conditions(drops, stats)
    rows = []
    for _, row in table.iterrows():
        if not pd.notna(row["layer_thickness_mm"]):
            # no film thickness: the base parameters' would be simulated as if it were this one
            rows.append(dict(_NOT_SIMULATED, sim_message="layer_thickness_mm unknown for this "
                             "condition (sidecar / experiment.json): not simulated"))
            if progress is not None:
                progress(1)
            continue
        params = params_for_condition(
            row, settings.base_params, v_impact_m_s=row["v_impact_m_s"],
            rupture_height_mm=row["rupture_height_mm"],
            use_measured_rupture=settings.use_measured_rupture,
        )
        result = simulator(params)
        rows.append(_simulated_columns(result))
        if progress is not None:
            progress(1)
    simulated = pd.DataFrame(rows, index=table.index)
    out = pd.concat([table, simulated], axis=1)
    out["e_n_residual"] = out["e_n_mean"] - out["e_n_sim"]
    out["inside_ci"] = (out["e_n_sim"] >= out["e_n_ci_low"]) & (out["e_n_sim"] <= out["e_n_ci_high"])
    return out[tables.COMPARE.layout(columns)]


#: The simulated columns of a condition that could not be simulated.
_NOT_SIMULATED = {"e_n_sim": math.nan, "rupture_height_mm_sim": math.nan, "stuck_sim": False,
                  "sim_status": -1, "sim_message": ""}


def _simulated_columns(result: SimulationResult) -> dict[str, object]:
    return {
        "e_n_sim": float(result.e_n),
        "rupture_height_mm_sim": float(result.rupture_height_m) * 1e3,
        "stuck_sim": bool(result.stuck),
        "sim_status": int(result.status),
        "sim_message": str(result.message),
    }


def write_compare(run_dir: str | Path, table: pd.DataFrame, settings: CompareSettings,
                  extra: Mapping[str, object] | None = None) -> tuple[Path, Path]:
    """Write ``compare.csv`` and ``compare.json`` (settings) atomically into ``run_dir``.

    Parameters
    ----------
    run_dir : str or Path
        The results folder.
    table : pandas.DataFrame
        From :func:`compare_conditions`.
    settings : CompareSettings
        Written to compare.json.
    extra : mapping, optional
        More JSON-able entries for compare.json (e.g. a fit summary).

    Returns
    -------
    (Path, Path)
        compare.csv and compare.json.
    """
    run_dir = Path(run_dir)
    csv_path = write_table(run_dir / "compare.csv", table)
    json_path = write_json(run_dir / "compare.json",
                           {"settings": settings.as_dict(), **dict(extra or {})})
    return csv_path, json_path


#: condition columns that define a curve of Fig 11 / 12 (everything except the layer)
CURVE_GROUP_COLUMNS = tuple(c for c in CONDITION_TO_PARAM if c != "layer_thickness_mm")


#: thickest film searched for the sticking point, m (about 1.7 granule diameters)
STICKING_SEARCH_MAX_M = 3e-3


def layer_sweeps(table: pd.DataFrame, settings: CompareSettings, *, n_points: int = 30,
                 simulator: Simulator = simulate_impact,
                 progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Simulated e_n and energy parts vs layer thickness for every liquid of a compare table.

    One curve per group of the non-layer condition columns (viscosity, surface tension, ...)
    of the wet conditions (dry ones have no liquid; every curve starts on a dry wall),
    at the group's mean measured impact speed, from a dry wall to 1.2 times the thickest
    measured layer or, when the granule sticks below :data:`STICKING_SEARCH_MAX_M`, to 1.1
    times the sticking thickness if that is further. With a given-height rupture rule and
    measured heights, the rupture height at each thickness is interpolated linearly between
    the measured conditions of the group (held constant beyond them). The sticking thickness
    comes from :func:`simulate.sweep.sticking_thickness` at the rupture height of the
    thickest measured condition (it always runs the real simulator).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`compare_conditions`.
    settings : CompareSettings
    n_points : int
        Thicknesses per curve (>= 2).
    simulator : callable, optional
    progress : callable, optional
        Called with 1 after each point of a curve.

    Returns
    -------
    pandas.DataFrame
        Long table: the group columns, ``curve`` (int id), ``layer_thickness_mm``, ``e_n_sim``,
        ``stuck_sim``, ``rupture_height_mm_sim``, ``sticking_thickness_mm`` (of the curve,
        NaN if none found), ``e_kin_j`` (kinetic energy at the film surface) and one
        ``energy_<force>_j`` column per force (energy the force took from the granule over
        the whole impact, J; negative = it gave energy to the granule).
    """
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2 for a curve, got {n_points}")
    group_columns = [c for c in CURVE_GROUP_COLUMNS if c in table.columns]
    wet = table[table["layer_thickness_mm"] > 0]
    curves_of = wet if len(wet) else table  # a dry wall has no liquid: it starts every curve
    rows = []
    for curve, (condition, group) in enumerate(condition_groups(curves_of, group_columns)):
        heights = group[["layer_thickness_mm", "rupture_height_mm"]].dropna().sort_values(
            "layer_thickness_mm")

        def height_mm(layer_mm: float) -> float:
            if not len(heights):
                return math.nan
            return float(np.interp(layer_mm, heights["layer_thickness_mm"],
                                   heights["rupture_height_mm"]))

        def params_at(layer_mm: float) -> ImpactParams:
            return params_for_condition(
                {**condition, "layer_thickness_mm": layer_mm}, settings.base_params,
                v_impact_m_s=float(group["v_impact_m_s"].mean()),
                rupture_height_mm=height_mm(layer_mm),
                use_measured_rupture=settings.use_measured_rupture,
            )

        thickest_mm = float(group["layer_thickness_mm"].max())
        h_st_m = sticking_thickness(params_at(thickest_mm), high_m=STICKING_SEARCH_MAX_M)
        h_st_m = h_st_m if math.isfinite(h_st_m) else math.nan
        top_mm = 1.2 * thickest_mm
        if math.isfinite(h_st_m):
            top_mm = max(top_mm, 1.1 * h_st_m * 1e3)
        for layer_mm in np.linspace(0.0, top_mm, n_points):
            params = params_at(float(layer_mm))
            result = simulator(params)
            row = {**condition, "curve": curve, "layer_thickness_mm": layer_mm,
                   **_simulated_columns(result), "sticking_thickness_mm": h_st_m * 1e3,
                   "e_kin_j": _impact_energy_j(params)}
            row.update(energy_by_force(result))
            rows.append(row)
            if progress is not None:
                progress(1)
    return pd.DataFrame(rows)


def energy_by_force(result: SimulationResult) -> dict[str, float]:
    """Energy each force took from the granule over the whole impact, J.

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    dict
        ``energy_<force>_j`` -> minus the force's work summed over all phases (the
        simulator's ``dissipated_j``).
    """
    taken = result.energy.groupby("force")["dissipated_j"].sum()
    return {f"energy_{force}_j": float(value) for force, value in taken.items()}


def _impact_energy_j(params: ImpactParams) -> float:
    return 0.5 * params.granule.mass_kg * params.impact_velocity_m_s**2
