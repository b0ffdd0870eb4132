"""One whole comparison of a results folder: what ``wetimpact compare DIR`` does, from Python.

:func:`run_compare` reads drops.csv and stats.csv, optionally fits open model parameters
(writing ``fitted_params.json``), simulates every measured condition (``compare.csv``,
``compare.json``), simulates the Fig 11/12 curves (``compare_curves.csv``) and draws the
comparison figures, per-drop overlays included, and optionally fits and ranks the models of
:mod:`simulate.models` (``compare_models.csv``). The pieces are the functions of
:mod:`restitution.condition.compare` and :mod:`restitution.condition.model_fit`; this module
only puts them in order and decides which files they write.

Examples
--------
>>> from restitution.condition.compare_run import CompareOptions, run_compare
>>> run = run_compare("results", CompareOptions(fit_names=("cutoff_gap",)))  # doctest: +SKIP
>>> run.table[["layer_thickness_mm", "e_n_mean", "e_n_sim"]]  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd
    from tqdm import tqdm

    from restitution.condition.compare import CompareSettings
    from restitution.condition.model_fit import ModelFit

# The heavy imports (pandas, SciPy, the simulator, matplotlib) are made where they are used, so
# that the command line can read the defaults below without paying for them (`--help`).

#: per-condition drops drawn as measured-over-simulated overlays by default
DEFAULT_DROP_FIGURES = 2

#: layer thicknesses per simulated curve of the Fig 11/12 figures by default
DEFAULT_CURVE_POINTS = 25


@dataclass(frozen=True)
class CompareOptions:
    """What one comparison does (the options of ``wetimpact compare``).

    Attributes
    ----------
    params_file : Path or None
        Model parameter file (:mod:`simulate.param_file`) for everything the measurement does
        not give; None: the paper's section-6 defaults.
    use_measured_rupture : bool
        Feed each condition's measured mean rupture height into the simulation when the
        parameters' rupture rule takes a given height (the paper's approach).
    fit_names : tuple of str
        Open parameters to fit to the measured e_n first (names of
        :data:`restitution.condition.model_fit.FITTABLE`); the comparison then shows the
        fitted model.
    fit_out : Path or None
        Where the fitted parameter file goes; None: ``<run_dir>/fitted_params.json``.
    models : tuple of str
        Models of :mod:`simulate.models` to fit and rank as well (empty: none).
    curve_points : int
        Layer thicknesses per simulated curve, >= 2.
    drop_figures : int
        Drops per condition drawn over their own simulation, >= 0.
    figures : bool
        Simulate the curves and draw the figures (False: the tables only).

    Raises
    ------
    ValueError
        An unknown or repeated fit or model name, or a count out of range.
    """

    params_file: Path | None = None
    use_measured_rupture: bool = True
    fit_names: tuple[str, ...] = ()
    fit_out: Path | None = None
    models: tuple[str, ...] = ()
    curve_points: int = DEFAULT_CURVE_POINTS
    drop_figures: int = DEFAULT_DROP_FIGURES
    figures: bool = True

    def __post_init__(self) -> None:
        if self.fit_names:
            from restitution.condition.model_fit import validate_fit_names

            validate_fit_names(self.fit_names)
        if self.models:
            from simulate.models import parse_model_names

            parse_model_names(",".join(self.models))
        if self.curve_points < 2 or self.drop_figures < 0:
            raise ValueError(f"curve_points must be >= 2 and drop_figures >= 0, got "
                             f"{self.curve_points} and {self.drop_figures}")


@dataclass(frozen=True)
class CompareRun:
    """What :func:`run_compare` computed and wrote.

    Attributes
    ----------
    table : pandas.DataFrame
        compare.csv (see :func:`restitution.condition.compare.compare_conditions`).
    csv_path : Path
        compare.csv.
    settings : CompareSettings
        The settings simulated (the fitted parameters when a fit ran).
    fit : ModelFit or None
        The least-squares fit, when ``fit_names`` were given.
    fit_path : Path or None
        The fitted parameter file.
    ranking : pandas.DataFrame or None
        compare_models.csv, when ``models`` were given.
    figures : list of Path
        Every figure written.
    """

    table: pd.DataFrame
    csv_path: Path
    settings: CompareSettings
    fit: ModelFit | None = None
    fit_path: Path | None = None
    ranking: pd.DataFrame | None = None
    figures: list[Path] = field(default_factory=list)


def run_compare(run_dir: str | Path, options: CompareOptions = CompareOptions(), *,
                progress: bool | None = None) -> CompareRun:
    """Compare the measured conditions of a results folder with the simulator, writing files.

    Parameters
    ----------
    run_dir : str or Path
        A results folder of ``wetimpact process`` and ``wetimpact stats`` (drops.csv and
        stats.csv); everything is written into it.
    options : CompareOptions
    progress : bool or None
        Progress bars on stderr; None: only when stderr is a terminal.

    Returns
    -------
    CompareRun

    Raises
    ------
    CompareError
        Missing or unusable tables, or a condition that cannot be simulated.
    ValueError
        A bad parameter file (:class:`simulate.errors.ParamFileError`) or fit request.
    OSError
        A file that cannot be read or written.
    """
    from restitution.condition.compare import (
        CompareSettings,
        compare_conditions,
        read_run_tables,
        write_compare,
    )
    from simulate.param_file import load_params_file
    from simulate.params import ImpactParams

    run_dir = Path(run_dir)
    drops, stats = read_run_tables(run_dir)
    base = (load_params_file(options.params_file) if options.params_file
            else ImpactParams.paper_default())
    settings = CompareSettings(base, use_measured_rupture=options.use_measured_rupture)
    extra: dict[str, object] = {
        "params_file": str(options.params_file) if options.params_file else None}
    fit = fit_path = None
    if options.fit_names:
        fit, fit_path = _fit(drops, stats, settings, options.fit_names,
                             options.fit_out or run_dir / "fitted_params.json", progress)
        settings = CompareSettings(fit.params, settings.use_measured_rupture)
        extra["fit"] = {**fit.as_dict(), "file": str(fit_path)}
    with _bar(len(stats), "simulate conditions", progress) as bar:
        table = compare_conditions(drops, stats, settings, progress=bar.update)
    csv_path, _ = write_compare(run_dir, table, settings, extra)
    figures = (_write_figures(run_dir, table, drops, settings, options, progress)
               if options.figures else [])
    ranking = None
    if options.models:
        ranking, model_figures = _rank_models(run_dir, drops, stats, settings, options.models,
                                              options.figures, progress)
        figures.extend(model_figures)
    return CompareRun(table, csv_path, settings, fit, fit_path, ranking, figures)


def _bar(total: int | None, desc: str, enabled: bool | None) -> tqdm:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=None if enabled is None else not enabled,
                leave=False)


def _fit(drops: pd.DataFrame, stats: pd.DataFrame, settings: CompareSettings,
         names: Sequence[str], fit_path: Path, progress: bool | None) -> tuple[ModelFit, Path]:
    """The least-squares fit of the open parameters ``names``, and its parameter file."""
    from restitution.condition.compare import measured_conditions
    from restitution.condition.model_fit import fit_model, write_fitted_params

    measured, columns = measured_conditions(drops, stats)
    with _bar(None, f"fit {', '.join(names)}", progress) as bar:
        fit = fit_model(measured, settings.base_params, names, condition_columns=columns,
                        use_measured_rupture=settings.use_measured_rupture, progress=bar.update)
    return fit, write_fitted_params(fit_path, fit)


def _rank_models(run_dir: Path, drops: pd.DataFrame, stats: pd.DataFrame,
                 settings: CompareSettings, names: Sequence[str], figures: bool,
                 progress: bool | None) -> tuple[pd.DataFrame, list[Path]]:
    """Fit and rank the models; write compare_models*.csv and (with figures) their figure."""
    from restitution.condition.compare import measured_conditions
    from restitution.condition.model_fit import plot_models, rank_models
    from restitution.outputs import write_table
    from simulate.models import get_model

    measured, columns = measured_conditions(drops, stats)
    models = [get_model(n, base=settings.base_params) if n == "paper" else get_model(n)
              for n in names]
    with _bar(len(models) * len(measured), "fit models", progress) as bar:
        ranking, predictions, fitted = rank_models(
            measured, models, settings.base_params, condition_columns=columns,
            use_measured_rupture=settings.use_measured_rupture, progress=bar.update)
    write_table(run_dir / "compare_models.csv", ranking)
    write_table(run_dir / "compare_models_predictions.csv", predictions)
    paths = [plot_models(
        measured, fitted, settings.base_params,
        run_dir / "figures" / "compare_models_fig11_e_n_vs_layer.png",
        condition_columns=columns)] if figures else []
    return ranking, paths


def _write_figures(run_dir: Path, table: pd.DataFrame, drops: pd.DataFrame,
                   settings: CompareSettings, options: CompareOptions,
                   progress: bool | None) -> list[Path]:
    """compare_curves.csv and every comparison figure (an earlier compare's removed first)."""
    from restitution.condition import compare_plots
    from restitution.condition.compare import CURVE_GROUP_COLUMNS, layer_sweeps
    from restitution.outputs import write_table

    figures_dir = run_dir / "figures"
    # An earlier compare's figures (liquids or drops no longer in the run) would otherwise
    # stay beside the new ones and end up in the report.
    for stale in [*figures_dir.glob("compare_*.png"),
                  *(figures_dir / "compare_drops").glob("*.png")]:
        stale.unlink(missing_ok=True)
    n_curves = max(1, len(table[[c for c in CURVE_GROUP_COLUMNS if c in table]].drop_duplicates()))
    with _bar(n_curves * options.curve_points, "simulate curves", progress) as bar:
        sweeps = layer_sweeps(table, settings, n_points=options.curve_points,
                              progress=bar.update)
    write_table(run_dir / "compare_curves.csv", sweeps)
    paths = [compare_plots.plot_e_n_vs_layer(table, sweeps,
                                             figures_dir / "compare_fig11_e_n_vs_layer.png")]
    for curve, sweep in sweeps.groupby("curve", sort=True):
        paths.append(compare_plots.plot_energy_vs_layer(
            sweep, figures_dir / f"compare_fig12_energy_vs_layer_{curve}.png"))
    paths.append(_bridge_figure(table, settings, figures_dir / "compare_fig13_bridge_forces.png"))
    paths.extend(_drop_overlays(run_dir, table, drops, settings, options.drop_figures, progress))
    return paths


def _bridge_figure(table: pd.DataFrame, settings: CompareSettings, path: Path) -> Path:
    """Fig 13 for the thickest measured layer whose simulated granule ruptured its bridge."""
    from restitution.condition import compare_plots
    from restitution.condition.compare import params_for_condition
    from simulate.integrate import simulate_impact

    candidates = table[(table["layer_thickness_mm"] > 0) & ~table["stuck_sim"].astype(bool)]
    row = (candidates.sort_values("layer_thickness_mm").iloc[-1] if len(candidates)
           else table.sort_values("layer_thickness_mm").iloc[-1])
    params = params_for_condition(row, settings.base_params,
                                  v_impact_m_s=float(row["v_impact_m_s"]),
                                  rupture_height_mm=float(row.get("rupture_height_mm", math.nan)),
                                  use_measured_rupture=settings.use_measured_rupture)
    return compare_plots.plot_bridge_forces(simulate_impact(params), path)


def _drop_overlays(run_dir: Path, table: pd.DataFrame, drops: pd.DataFrame,
                   settings: CompareSettings, per_condition: int,
                   progress: bool | None) -> list[Path]:
    """Measured x(t), v(x) of the first ``per_condition`` good drops of every condition over
    the simulation at the drop's own impact speed."""
    import pandas as pd

    from restitution.condition import compare_plots
    from restitution.condition.compare import condition_columns, params_for_condition
    from restitution.outputs import inside, safe_name
    from simulate.integrate import simulate_impact

    columns = condition_columns(drops, table)
    good = drops[(drops["status"].astype(str) == "ok") & drops["track_file"].notna()] \
        if "track_file" in drops else drops.iloc[:0]
    chosen = good.groupby(columns, dropna=False, sort=True).head(per_condition)
    paths = []
    with _bar(len(chosen), "drop overlays", progress) as bar:
        for _, drop in chosen.iterrows():
            track_path = run_dir / str(drop["track_file"])
            if not (track_path.is_file()
                    and track_path.resolve().is_relative_to(run_dir.resolve())):
                continue
            track = pd.read_csv(track_path)
            measured = track[["t_s", "x_m", "v_m_s"]].dropna()
            params = params_for_condition(
                drop, settings.base_params, v_impact_m_s=float(drop["v_impact_m_s"]),
                rupture_height_mm=float(drop.get("rupture_height_mm", math.nan)),
                use_measured_rupture=settings.use_measured_rupture,
            )
            result = simulate_impact(params)
            title = (f"{drop['video']}: measured e_n {drop['e_n']:.3f}, "
                     f"simulated {result.e_n:.3f}")
            # the file name from the video's sanitised stem, kept inside run_dir (a drops.csv
            # edited to say video "../../x" wrote outside it)
            name = f"{safe_name(drop['video'])}_sim.png"
            paths.append(compare_plots.plot_drop_overlay(
                measured, result, t_impact_s=float(drop["t_impact_ms"]) * 1e-3, title=title,
                path=inside(run_dir, run_dir / "figures" / "compare_drops" / name)))
            bar.update(1)
    return paths
