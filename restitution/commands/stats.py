"""``wetimpact stats DIR``: per-condition statistics of DIR/drops.csv, stats.csv and figures."""

from __future__ import annotations

from pathlib import Path

import click


@click.command(short_help="Per-condition e_n statistics and figures -> stats.csv.")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@click.option("--by", "group_by", multiple=True, metavar="COLUMN",
              help="Group by this drops.csv column (repeatable) [default: every condition field, "
                   "e.g. layer_thickness_mm, viscosity_mPas].")
@click.option("--no-figures", is_flag=True, help="Write stats.csv only.")
def stats(run_dir: Path, group_by: tuple[str, ...], no_figures: bool) -> None:
    """Group the drops of DIR/drops.csv by condition and summarise e_n and sticking.

    Writes DIR/stats.csv (n, n_ok, n_stuck, mean, std, median, quartiles, bootstrap 95 %
    CI of the mean, sticking fraction with its Wilson 95 % interval, outlier drops) and,
    unless --no-figures, DIR/figures/stats/: e_n vs layer thickness per viscosity (Fig 8),
    vs viscosity (Fig 9), vs impact velocity (Fig 10), and the e_n distribution per
    condition. Stuck drops count with e_n = 0; failed drops are left out and counted.

    \b
    Examples:
      wetimpact stats results/
      wetimpact stats results/ --by layer_thickness_mm --by viscosity_mPas
    """
    from restitution.errors import StatsError
    from restitution.condition.stats import write_stats

    try:
        run = write_stats(run_dir, group_by=group_by or None, figures=not no_figures)
    except (StatsError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    keys = run.group_by
    n_conditions, n_drops = len(run.stats), len(run.drops)
    for key in keys:
        # a per-drop note in the sidecars (date, operator, comment) makes every drop a condition
        values = run.drops[key].dropna()
        if len(values) >= 3 and values.nunique() == len(values):
            click.echo(f"warning: {key} differs for every drop, so each drop is a condition of its "
                       "own; choose the grouping fields with --by", err=True)
    click.echo(f"{n_conditions} condition{'s' if n_conditions != 1 else ''} from {n_drops} "
               f"drop{'s' if n_drops != 1 else ''} "
               f"(grouped by {', '.join(keys) or 'nothing'})")
    varying = [k for k in keys if run.stats[k].nunique(dropna=False) > 1] or keys[:1]
    shown = [*varying, "n_ok", "n_stuck", "e_n_mean", "e_n_ci_low", "e_n_ci_high"]
    click.echo(run.stats[shown].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for path in run.files:
        click.echo(f"wrote {path}")
