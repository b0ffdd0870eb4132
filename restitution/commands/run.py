"""``wetimpact run PATH... --out DIR``: process -> stats -> compare -> report in one go."""

from __future__ import annotations

import time
from pathlib import Path

import click

from restitution.commands._options import (
    check_fit_names,
    drop_figures_option,
    fit_names_option,
    jobs_option,
    load_params_option,
    out_dir_option,
    params_option,
    progress_option,
    scale_options,
)
from restitution.commands._scene import scene_options
from restitution.commands.compare import compare
from restitution.commands.process import process
from restitution.commands.report import report
from restitution.commands.stats import stats


@click.command(short_help="process -> stats -> compare -> report in one go.")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=Path))
@out_dir_option("drops.csv, stats.csv, compare.csv, report.html, ...")
@scale_options
@jobs_option("Recordings processed")
@params_option("for compare's simulations")
@fit_names_option("compare then simulates the fitted model")
@drop_figures_option
@scene_options
@progress_option
@click.pass_context
def run(ctx: click.Context, paths: tuple[Path, ...], out_dir: Path, fps: float | None,
        mm_per_px: float | None, diameter_mm: float | None, jobs: int, params_file: Path | None,
        fit_names: tuple[str, ...], drop_figures: int, progress: bool | None, **scene: object) -> None:
    """The whole story in one command: process, stats, compare, report.

    Tracks and fits every recording in PATH... (`wetimpact process`), summarises the drops
    per condition (`wetimpact stats`), simulates every condition with the paper's model
    (`wetimpact compare`) and writes DIR/report.html (`wetimpact report`). Recordings that
    fail become error rows; the later steps still run on the others, and the exit status is
    then 1. When compare cannot run (e.g. no layer_thickness_mm in the metadata), the report
    still shows the measurements, and the exit status is 1.

    \b
    Examples:
      wetimpact run sample_videos --out results        # the bundled synthetic recordings
      wetimpact run recordings/ --out results/ -j 2 --fit cutoff_gap
    """
    _check_compare_options(params_file, fit_names)  # before minutes of tracking, not after
    started = time.time()
    failed_recordings: click.ClickException | None = None
    click.echo("== process")
    try:
        ctx.invoke(process, paths=paths, out_dir=out_dir, fps=fps, mm_per_px=mm_per_px,
                   diameter_mm=diameter_mm, jobs=jobs, progress=progress, **scene)
    except click.ClickException as exc:
        drops_file = out_dir / "drops.csv"
        if not (drops_file.is_file() and drops_file.stat().st_mtime >= started):
            raise
        if not _any_drop_ok(drops_file):
            raise click.ClickException(f"no recording could be processed, so stats, compare and "
                                       f"report were not run: {exc.format_message()}") from exc
        failed_recordings = exc
        click.echo(f"warning: {exc.format_message()}", err=True)
    click.echo("== stats")
    ctx.invoke(stats, run_dir=out_dir)
    click.echo("== compare")
    failed_compare: click.ClickException | None = None
    try:
        ctx.invoke(compare, run_dir=out_dir, params_file=params_file, fit_names=fit_names,
                   drop_figures=drop_figures, progress=progress)
    except click.ClickException as exc:  # the report still shows the measurements
        failed_compare = exc
        click.echo(f"warning: compare failed, the report shows the measurements only: "
                   f"{exc.format_message()}", err=True)
    click.echo("== report")
    ctx.invoke(report, run_dir=out_dir)
    problems = [f"compare failed: {failed_compare.format_message()}"] if failed_compare else []
    if failed_recordings is not None:
        problems.append(failed_recordings.format_message())
    if problems:
        raise click.ClickException("finished, but " + "; ".join(problems))


def _any_drop_ok(drops_file: Path) -> bool:
    """Whether the drops table just written holds at least one drop of status "ok"."""
    import pandas as pd

    return bool((pd.read_csv(drops_file, usecols=["status"])["status"].astype(str) == "ok").any())


def _check_compare_options(params_file: Path | None, fit_names: tuple[str, ...]) -> None:
    """Fail on a bad --params file or --fit name now, as `wetimpact compare` would later."""
    check_fit_names(fit_names)
    if params_file is not None:
        load_params_option(params_file)
