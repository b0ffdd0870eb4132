"""``wetimpact run PATH... --out DIR``: process -> stats -> compare -> report in one go."""

from __future__ import annotations

import time
from pathlib import Path

import click

from restitution.commands._options import POSITIVE
from restitution.commands._scene import scene_options
from restitution.commands.compare import DEFAULT_DROP_FIGURES, compare
from restitution.commands.process import process
from restitution.commands.report import report
from restitution.commands.stats import stats


@click.command(short_help="process -> stats -> compare -> report in one go.")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Results folder DIR (drops.csv, stats.csv, compare.csv, report.html, ...).")
@click.option("--fps", type=POSITIVE, default=None,
              help="Camera frame rate in Hz for every recording; overrides headers and sidecars "
                   "[default: sidecar / experiment.json / header].")
@click.option("--mm-per-px", type=POSITIVE, default=None, help="Image scale in mm per pixel [default: sidecar, else "
              "calibrated from the granule diameter].")
@click.option("--diameter-mm", type=POSITIVE, default=None,
              help="Granule diameter in mm, for the scale calibration; overrides sidecars "
                   "[default: granule_diameter_mm of the sidecar / experiment.json].")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Recordings processed in parallel (local processes).")
@click.option("--params", "params_file",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              default=None, help="Model parameter file for compare (see `wetimpact compare`).")
@click.option("--fit", "fit_names", multiple=True, metavar="NAME",
              help="Fit this open model parameter in compare (repeatable; see `wetimpact compare`).")
@click.option("--drop-figures", type=click.IntRange(min=0), default=DEFAULT_DROP_FIGURES,
              show_default=True, help="Drops per condition drawn over their simulation.")
@scene_options
@click.option("--progress/--no-progress", default=None,
              help="Progress bars on stderr (default: only when stderr is a terminal).")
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
    from restitution.condition.model_fit import validate_fit_names
    from simulate.param_file import load_params_file

    try:
        if fit_names:
            validate_fit_names(fit_names)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--fit") from exc
    if params_file is not None:
        try:
            load_params_file(params_file)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--params") from exc
