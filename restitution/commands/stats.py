"""``wetimpact stats DIR``: per-condition statistics of DIR/drops.csv, stats.csv and figures."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@click.option("--by", "group_by", multiple=True, metavar="COLUMN",
              help="Group by these drops.csv columns instead of every condition field (repeatable).")
@click.option("--no-figures", is_flag=True, help="Write stats.csv only.")
def stats(run_dir: Path, group_by: tuple[str, ...], no_figures: bool) -> None:
    """Group the drops of DIR/drops.csv by condition and summarise e_n and sticking.

    Writes DIR/stats.csv (n, n_ok, n_stuck, mean, std, median, quartiles, bootstrap 95 %
    CI of the mean, sticking fraction with its Wilson 95 % interval, outlier drops) and,
    unless --no-figures, DIR/figures/stats/: e_n vs layer thickness per viscosity (Fig 8),
    vs viscosity (Fig 9), vs impact velocity (Fig 10), and the e_n distribution per
    condition. Stuck drops count with e_n = 0; failed drops are left out and counted.
    """
    import pandas as pd

    from restitution.batch import condition_columns
    from restitution.outputs import write_table
    from restitution.stats import per_condition

    drops_file = run_dir / "drops.csv"
    if not drops_file.is_file():
        raise click.ClickException(f"{drops_file} not found: run `wetimpact process ... --out {run_dir}` first")
    try:
        drops = pd.read_csv(drops_file, keep_default_na=True)
    except (OSError, ValueError) as exc:
        raise click.ClickException(f"cannot read {drops_file}: {exc}") from exc
    missing = [c for c in ("video", "status", "e_n", "stuck", "v_impact_m_s") if c not in drops.columns]
    if missing:
        raise click.ClickException(f"{drops_file} lacks the columns {missing}: is it a drops table of `wetimpact process`?")
    unknown = [c for c in group_by if c not in drops.columns]
    if unknown:
        raise click.ClickException(f"--by {', '.join(unknown)}: no such column in {drops_file}")
    keys = list(group_by) or condition_columns(drops)
    drops["stuck"] = drops["stuck"].astype(str).str.lower().isin(["true", "1", "1.0"])
    table = per_condition(drops, keys)
    write_table(run_dir / "stats.csv", table)
    click.echo(f"{len(table)} conditions from {len(drops)} drops (grouped by {', '.join(keys) or 'nothing'})")
    shown = [*keys, "n_ok", "n_stuck", "e_n_mean", "e_n_ci_low", "e_n_ci_high"]
    click.echo(table[shown].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    if not no_figures:
        from restitution.plots import save_stats_figures

        paths = save_stats_figures(table, drops, keys, run_dir / "figures" / "stats")
        click.echo(f"figures: {', '.join(str(p) for p in paths)}")
    click.echo(f"stats table: {run_dir / 'stats.csv'}")
