"""``wetimpact compare DIR``: measured vs simulated per condition, figures, optional model fit.

The work is :func:`restitution.condition.compare_run.run_compare`; this module turns the
options into :class:`~restitution.condition.compare_run.CompareOptions` and prints the result.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from restitution.commands._options import (
    check_fit_names,
    drop_figures_option,
    fit_names_option,
    load_params_option,
    params_option,
    progress_option,
)
from restitution.condition.compare_run import DEFAULT_CURVE_POINTS

if TYPE_CHECKING:
    import pandas as pd

    from restitution.condition.compare_run import CompareRun
    from restitution.condition.model_fit import ModelFit


@click.command(short_help="Measured vs simulated e_n per condition -> compare.csv.")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@params_option("for everything the measurement does not give")
@click.option("--rupture", type=click.Choice(["measured", "model"]), default="measured",
              show_default=True,
              help="measured: feed each condition's measured mean rupture height into the "
                   "simulation (when the parameters' rupture rule takes a given height, as in "
                   "the paper); model: leave the rupture to the parameters' rule.")
@fit_names_option("compare.csv then shows the fitted model")
@click.option("--fit-out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Where --fit writes the fitted parameter file; reuse it with --params "
                   "[default: DIR/fitted_params.json].")
@click.option("--models", "model_names", default=None, metavar="LIST",
              help="Also fit these models of simulate.models (comma-separated: paper, stokes, "
                   "master, dem) to the measured conditions and rank them (weighted residual, "
                   "AIC, leave-one-condition-out error) -> DIR/compare_models.csv [default: "
                   "none, only the paper's model is simulated].")
@click.option("--curve-points", type=click.IntRange(min=2), default=DEFAULT_CURVE_POINTS,
              show_default=True,
              help="Layer thicknesses per simulated curve of the Fig 11/12 figures.")
@drop_figures_option
@click.option("--no-figures", is_flag=True, help="Write compare.csv / compare.json only.")
@progress_option
def compare(run_dir: Path, params_file: Path | None, rupture: str, fit_names: tuple[str, ...],
            fit_out: Path | None, model_names: str | None, curve_points: int,
            drop_figures: int, no_figures: bool, progress: bool | None) -> None:
    """Simulate every measured condition of DIR and put measured and simulated side by side.

    DIR is a results folder of `wetimpact process` and `wetimpact stats`. For each condition
    the paper's force balance runs with the condition's film and liquid, the measured mean
    impact speed and (with --rupture measured) the measured mean rupture height. Writes
    DIR/compare.csv (measured e_n mean and 95 % CI, simulated e_n, residual, inside-CI flag,
    rupture heights, sticking), DIR/compare.json (settings, fit), DIR/compare_curves.csv and
    DIR/figures/compare_*.png (e_n vs layer thickness as in Fig 11, energy parts as in
    Fig 12, bridge forces as in Fig 13) plus per-drop overlays in DIR/figures/compare_drops/.

    \b
    Examples:
      wetimpact compare results/
      wetimpact compare results/ --fit cutoff_gap      # writes results/fitted_params.json
      wetimpact compare other_results/ --params results/fitted_params.json
      wetimpact compare results/ --models paper,stokes,master,dem
    """
    from restitution.condition.compare_run import CompareOptions, run_compare
    from restitution.errors import CompareError

    names = check_fit_names(fit_names)
    models = _model_names(model_names)
    if params_file is not None:
        load_params_option(params_file)  # a bad file is refused before any work
    options = CompareOptions(params_file=params_file, use_measured_rupture=rupture == "measured",
                             fit_names=names, fit_out=fit_out, models=models,
                             curve_points=curve_points, drop_figures=drop_figures,
                             figures=not no_figures)
    try:
        run = run_compare(run_dir, options, progress=progress)
    except (CompareError, ValueError, OSError) as exc:
        text = str(exc)  # name the results folder when the message does not
        raise click.ClickException(text if str(run_dir) in text else f"{run_dir}: {text}") from exc
    _print_run(run, run_dir)


def _model_names(text: str | None) -> tuple[str, ...]:
    """--models LIST as names; a bad list is a usage error."""
    if text is None:
        return ()
    from simulate.models import parse_model_names

    try:
        return parse_model_names(text)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--models") from exc


def _print_run(run: CompareRun, run_dir: Path) -> None:
    """The fit, the compare table, the model ranking and where the files went."""
    from restitution.condition.compare import ci_summary

    if run.fit is not None and run.fit_path is not None:
        click.echo(_fit_summary(run.fit, run.fit_path))
    table = run.table
    shown = [c for c in ("layer_thickness_mm", "viscosity_mPas", "n_ok", "e_n_mean", "e_n_ci_low",
                         "e_n_ci_high", "e_n_sim", "inside_ci", "rupture_height_mm",
                         "rupture_height_mm_sim", "stuck_fraction", "stuck_sim") if c in table]
    click.echo(table[shown].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    click.echo(f"simulated e_n inside the measured 95 % CI for {ci_summary(table)}; "
               f"rms residual {_rms(table['e_n_residual']):.4f}")
    if run.ranking is not None:
        click.echo("models fitted to the measured conditions (compare_models.csv):")
        click.echo(run.ranking[["rank", "model", "fitted", "chi2", "weighted_rms", "rms_e_n",
                                "aic", "loco_rms_e_n", "loco_weighted_rms"]].to_string(
            index=False, float_format=lambda v: f"{v:.4g}"))
    if run.figures:
        click.echo(f"figures: {len(run.figures)} in {run_dir / 'figures'}")
    click.echo(f"compare table: {run.csv_path}")


def _rms(values: pd.Series) -> float:
    import numpy as np

    values = np.asarray(values, float)
    return float(np.sqrt(np.nanmean(values**2))) if np.isfinite(values).any() else float("nan")


def _fit_summary(fit: ModelFit, fit_path: Path) -> str:
    table = fit.summary_table().to_string(index=False, float_format=lambda v: f"{v:.4g}")
    status = "converged" if fit.success else f"did not converge ({fit.message})"
    return (f"least-squares fit {status} after {fit.nfev} evaluations over {fit.n_residuals} "
            f"residuals\n{table}\n"
            f"chi2 {fit.chi2_before:.4g} -> {fit.chi2_after:.4g}; rms e_n residual "
            f"{fit.rms_e_n_before:.4f} -> {fit.rms_e_n_after:.4f}\n"
            f"fitted parameters: {fit_path} (reuse with --params)")
