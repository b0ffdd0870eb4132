"""``wetimpact compare DIR``: measured vs simulated per condition, figures, optional model fit."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import click

if TYPE_CHECKING:
    import pandas as pd
    from tqdm import tqdm

    from restitution.condition.compare import CompareSettings
    from restitution.condition.model_fit import ModelFit

#: per-condition drops drawn as measured-over-simulated overlays by default
DEFAULT_DROP_FIGURES = 2


@click.command(short_help="Measured vs simulated e_n per condition -> compare.csv.")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@click.option("--params", "params_file",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None,
              help="Model parameter file (JSON, e.g. from --fit) used instead of the paper's "
                   "section-6 defaults for everything the measurement does not give.")
@click.option("--rupture", type=click.Choice(["measured", "model"]), default="measured",
              show_default=True,
              help="measured: feed each condition's measured mean rupture height into the "
                   "simulation (when the parameters' rupture rule takes a given height, as in "
                   "the paper); model: leave the rupture to the parameters' rule.")
@click.option("--fit", "fit_names", multiple=True, metavar="NAME",
              help="Fit this open model parameter to the measured e_n by least squares "
                   "(repeatable): cutoff_gap, contact_angle_advancing, contact_angle_receding, "
                   "rupture_constant. compare.csv then shows the fitted model.")
@click.option("--fit-out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Where --fit writes the fitted parameter file (default DIR/fitted_params.json); "
                   "reuse it with --params.")
@click.option("--models", "model_names", default=None, metavar="LIST",
              help="Also fit these models of simulate.models (comma-separated: paper, stokes, "
                   "master, dem) to the measured conditions and rank them (weighted residual, "
                   "AIC, leave-one-condition-out error) -> DIR/compare_models.csv [default: "
                   "none, only the paper's model is simulated].")
@click.option("--curve-points", type=click.IntRange(min=2), default=25, show_default=True,
              help="Layer thicknesses per simulated curve of the Fig 11/12 figures.")
@click.option("--drop-figures", type=click.IntRange(min=0), default=DEFAULT_DROP_FIGURES,
              show_default=True,
              help="Drops per condition drawn as measured x(t), v(x) over the simulated ones.")
@click.option("--no-figures", is_flag=True, help="Write compare.csv / compare.json only.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bars on stderr (default: only when stderr is a terminal).")
def compare(run_dir: Path, params_file: Path | None, rupture: str, fit_names: tuple[str, ...],
            fit_out: Path | None, model_names: str | None, curve_points: int,
            drop_figures: int, no_figures: bool, progress: bool | None) -> None:
    """Simulate every measured condition of DIR and put measured and simulated side by side.

    DIR is a results folder of `wetimpact process` and `wetimpact stats`. For each condition
    the paper's force balance runs with the condition's film and liquid, the measured mean
    impact speed and (with --rupture measured) the measured mean rupture height. Writes
    DIR/compare.csv (measured e_n mean and 95 % CI, simulated e_n, residual, inside-CI flag,
    rupture heights, sticking), DIR/compare.json (settings, fit) and DIR/figures/compare_*.png
    (e_n vs layer thickness as in Fig 11, energy parts as in Fig 12, bridge forces as in
    Fig 13) plus per-drop overlays in DIR/figures/compare_drops/.

    \b
    Examples:
      wetimpact compare results/
      wetimpact compare results/ --fit cutoff_gap      # writes results/fitted_params.json
      wetimpact compare other_results/ --params results/fitted_params.json
      wetimpact compare results/ --models paper,stokes,master,dem
    """
    from restitution.condition.compare import (
        CompareSettings,
        ci_summary,
        compare_conditions,
        measured_conditions,
        read_run_tables,
        write_compare,
    )
    from restitution.errors import CompareError
    from restitution.condition.model_fit import validate_fit_names
    from simulate.param_file import load_params_file
    from simulate.params import ImpactParams

    from simulate.models import parse_model_names

    try:
        names = validate_fit_names(fit_names) if fit_names else ()
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--fit") from exc
    try:
        models = parse_model_names(model_names) if model_names is not None else ()
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--models") from exc
    try:
        drops, stats = read_run_tables(run_dir)
        base = load_params_file(params_file) if params_file else ImpactParams.paper_default()
        settings = CompareSettings(base, use_measured_rupture=rupture == "measured")
        extra: dict[str, object] = {"params_file": str(params_file) if params_file else None}
        if names:
            measured, columns = measured_conditions(drops, stats)
            fit, fit_path = _fit(measured, columns, settings, names,
                                 fit_out or run_dir / "fitted_params.json", progress)
            settings = CompareSettings(fit.params, settings.use_measured_rupture)
            extra["fit"] = {**fit.as_dict(), "file": str(fit_path)}
            click.echo(_fit_summary(fit, fit_path))
        with _bar(len(stats), "simulate conditions", progress) as bar:
            table = compare_conditions(drops, stats, settings, progress=bar.update)
        csv_path, _ = write_compare(run_dir, table, settings, extra)
        figures = [] if no_figures else _write_figures(run_dir, table, drops, settings,
                                                        curve_points, drop_figures, progress)
        ranking = None
        if models:
            ranking, model_paths = _rank_models(run_dir, drops, stats, settings, models,
                                                no_figures, progress)
            figures.extend(model_paths)
    except (CompareError, ValueError, OSError) as exc:
        text = str(exc)  # name the results folder when the message does not
        raise click.ClickException(text if str(run_dir) in text else f"{run_dir}: {text}") from exc
    shown = [c for c in ("layer_thickness_mm", "viscosity_mPas", "n_ok", "e_n_mean", "e_n_ci_low",
                         "e_n_ci_high", "e_n_sim", "inside_ci", "rupture_height_mm",
                         "rupture_height_mm_sim", "stuck_fraction", "stuck_sim") if c in table]
    click.echo(table[shown].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    click.echo(f"simulated e_n inside the measured 95 % CI for {ci_summary(table)}; "
               f"rms residual {_rms(table['e_n_residual']):.4f}")
    if ranking is not None:
        click.echo("models fitted to the measured conditions (compare_models.csv):")
        click.echo(ranking[["rank", "model", "fitted", "chi2", "weighted_rms", "rms_e_n", "aic",
                            "loco_rms_e_n", "loco_weighted_rms"]].to_string(
            index=False, float_format=lambda v: f"{v:.4g}"))
    if figures:
        click.echo(f"figures: {len(figures)} in {run_dir / 'figures'}")
    click.echo(f"compare table: {csv_path}")


def _rank_models(run_dir: Path, drops: pd.DataFrame, stats: pd.DataFrame,
                 settings: CompareSettings, names: Sequence[str], no_figures: bool,
                 progress: bool | None) -> tuple[pd.DataFrame, list[Path]]:
    """compare --models: fit and rank the models, write compare_models*.csv and the figure."""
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
    paths = [] if no_figures else [plot_models(
        measured, fitted, settings.base_params,
        run_dir / "figures" / "compare_models_fig11_e_n_vs_layer.png", condition_columns=columns)]
    return ranking, paths


def _bar(total: int | None, desc: str, enabled: bool | None) -> tqdm:
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=None if enabled is None else not enabled, leave=False)


def _rms(values: pd.Series) -> float:
    import numpy as np

    values = np.asarray(values, float)
    return float(np.sqrt(np.nanmean(values**2))) if np.isfinite(values).any() else float("nan")


def _fit(measured: pd.DataFrame, columns: Sequence[str], settings: CompareSettings,
         names: Sequence[str], fit_path: Path, progress: bool | None) -> tuple[ModelFit, Path]:
    from restitution.condition.model_fit import fit_model, write_fitted_params

    with _bar(None, f"fit {', '.join(names)}", progress) as bar:
        fit = fit_model(measured, settings.base_params, names, condition_columns=columns,
                        use_measured_rupture=settings.use_measured_rupture, progress=bar.update)
    return fit, write_fitted_params(fit_path, fit)


def _fit_summary(fit: ModelFit, fit_path: Path) -> str:
    table = fit.summary_table().to_string(index=False, float_format=lambda v: f"{v:.4g}")
    status = "converged" if fit.success else f"did not converge ({fit.message})"
    return (f"least-squares fit {status} after {fit.nfev} evaluations over {fit.n_residuals} "
            f"residuals\n{table}\n"
            f"chi2 {fit.chi2_before:.4g} -> {fit.chi2_after:.4g}; rms e_n residual "
            f"{fit.rms_e_n_before:.4f} -> {fit.rms_e_n_after:.4f}\n"
            f"fitted parameters: {fit_path} (reuse with --params)")


def _write_figures(run_dir: Path, table: pd.DataFrame, drops: pd.DataFrame,
                   settings: CompareSettings, curve_points: int, drop_figures: int,
                   progress: bool | None) -> list[Path]:
    from restitution.condition import compare_plots
    from restitution.condition.compare import CURVE_GROUP_COLUMNS, layer_sweeps
    from restitution.outputs import write_table

    figures_dir = run_dir / "figures"
    # An earlier compare's figures (liquids or drops no longer in the run) would otherwise
    # stay beside the new ones and end up in the report.
    for stale in [*figures_dir.glob("compare_*.png"), *(figures_dir / "compare_drops").glob("*.png")]:
        stale.unlink(missing_ok=True)
    n_curves = max(1, len(table[[c for c in CURVE_GROUP_COLUMNS if c in table]].drop_duplicates()))
    with _bar(n_curves * curve_points, "simulate curves", progress) as bar:
        sweeps = layer_sweeps(table, settings, n_points=curve_points, progress=bar.update)
    write_table(run_dir / "compare_curves.csv", sweeps)
    paths = [compare_plots.plot_e_n_vs_layer(table, sweeps,
                                             figures_dir / "compare_fig11_e_n_vs_layer.png")]
    for curve, sweep in sweeps.groupby("curve", sort=True):
        paths.append(compare_plots.plot_energy_vs_layer(
            sweep, figures_dir / f"compare_fig12_energy_vs_layer_{curve}.png"))
    paths.append(_bridge_figure(table, settings, figures_dir / "compare_fig13_bridge_forces.png"))
    paths.extend(_drop_overlays(run_dir, table, drops, settings, drop_figures, progress))
    return paths


def _bridge_figure(table: pd.DataFrame, settings: CompareSettings, path: Path) -> Path:
    """Fig 13 for the thickest measured layer whose simulated granule ruptured its bridge."""
    import math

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
    """Measured x(t), v(x) over the simulation of the drop's own impact speed."""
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
            if not (track_path.is_file() and track_path.resolve().is_relative_to(run_dir.resolve())):
                continue
            track = pd.read_csv(track_path)
            measured = pd.DataFrame({"t_s": track["t_s"], "x_m": track["x_mm"] * 1e-3,
                                     "v_m_s": track["v_m_s"]}).dropna()
            params = params_for_condition(
                drop, settings.base_params, v_impact_m_s=float(drop["v_impact_m_s"]),
                rupture_height_mm=float(drop.get("rupture_height_mm", float("nan"))),
                use_measured_rupture=settings.use_measured_rupture,
            )
            result = simulate_impact(params)
            title = (f"{drop['video']}: measured e_n {drop['e_n']:.3f}, "
                     f"simulated {result.e_n:.3f}")
            paths.append(compare_plots.plot_drop_overlay(
                measured, result, t_impact_s=float(drop["t_impact_ms"]) * 1e-3, title=title,
                # the file name from the video's sanitised stem, kept inside DIR (a drops.csv
                # edited to say video "../../x" wrote outside it)
                path=inside(run_dir, run_dir / "figures" / "compare_drops" / f"{safe_name(drop['video'])}_sim.png")))
            bar.update(1)
    return paths
