"""``wetimpact process PATH... --out DIR``: track and fit every recording, write drops.csv."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from restitution.commands._options import jobs_option, out_dir_option, progress_option, scale_options
from restitution.commands._scene import scene_options, scene_settings

if TYPE_CHECKING:
    from restitution.batch.runner import BatchResult


@click.command(short_help="Track and fit every recording: e_n per drop -> drops.csv.")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=Path))
@out_dir_option("drops.csv, drops.parquet, tracks/, figures/, run.json")
@scale_options
@jobs_option("Recordings processed")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Run the same tasks on a dask.distributed scheduler (e.g. tcp://host:8786) "
                   "instead of local processes; needs the 'dask' extra and a shared file system.")
@click.option("--no-figures", is_flag=True, help="Skip the per-drop v(x) and overlay PNGs.")
@scene_options
@progress_option
def process(paths: tuple[Path, ...], out_dir: Path, fps: float | None, mm_per_px: float | None,
            diameter_mm: float | None, jobs: int, scheduler: str | None, no_figures: bool,
            progress: bool | None, **scene: object) -> None:
    """Track every recording in PATH... and fit its impact: e_n, v, v_R per drop.

    PATH is a recording (AVI/MP4/MOV/MKV, TIFF stack, Photron .mraw, Phantom .cine) or a
    folder searched for them; image folders count as one recording. Each recording becomes
    one row of DIR/drops.csv (also DIR/drops.parquet when pyarrow is installed), with its
    track table in DIR/tracks/ and its figures in DIR/figures/drops/. A recording that
    fails becomes a row with status "error" and the reason; the exit status is then 1.
    Re-running skips recordings whose files and settings did not change.

    The frame rate and the condition (layer_thickness_mm, viscosity_mPas, ...) come from
    a sidecar <stem>.json beside each recording or an experiment.json in its folder (see
    docs/recordings.md); drops.csv gives e_n (dimensionless), velocities in m/s, times in
    ms from frame 0 and heights in mm.

    The tracker sees each frame through a region of interest, a turn and a flip (--roi,
    --rotate / --wall-side, --flip, or the metadata keys roi_px, rotate_deg, wall_side,
    flip); every tracker and fit setting can be given in a TOML file (--settings, see
    docs/own_experiment.md). The settings used are recorded in DIR/run.json.

    \b
    Examples:
      wetimpact process recordings/ --out results/
      wetimpact process drop_01.avi drop_02.avi --out results/ --fps 4000 --mm-per-px 0.025
      wetimpact process recordings/ --out results/ -j 2 --no-figures
      wetimpact process side_view.mp4 --out results/ --fps 16000 --roi 0:400:420:640 --wall-side bottom
      wetimpact process recordings/ --out results/ --settings lab.toml
    """
    from restitution.batch.runner import (
        BatchIncomplete,
        BatchInterrupted,
        ProcessSettings,
        process_recordings,
    )
    from restitution.errors import RestitutionError
    from tracking.errors import TrackingError

    _check_plausible(fps=fps, mm_per_px=mm_per_px, granule_diameter_mm=diameter_mm)
    track, fit, view = scene_settings(**scene)
    settings = ProcessSettings(fps=fps, mm_per_px=mm_per_px, granule_diameter_mm=diameter_mm,
                               figures=not no_figures, track=track, fit=fit, view=view)
    try:
        result = process_recordings(paths, out_dir, settings, jobs=jobs, scheduler=scheduler,
                                    progress=progress)
    except BatchInterrupted as stop:
        _summary(stop.result, out_dir)
        click.echo(f"stopped by {stop}: {stop.result.n_left} recording(s) not processed; the "
                   f"{len(stop.result.drops)} finished are in drops.csv and cached: re-run to "
                   "finish", err=True)
        click.get_current_context().exit(128 + stop.signal_number)
    except BatchIncomplete as stop:
        _summary(stop.result, out_dir)
        raise click.ClickException(f"{stop}: {stop.result.n_left} recording(s) not processed; "
                                   f"the {len(stop.result.drops)} finished are in drops.csv and "
                                   "cached: re-run to finish") from stop
    except (RestitutionError, TrackingError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    _summary(result, out_dir)
    if result.failures:
        n = len(result.drops)
        lines = "\n".join(f"  {video}: {error}" for video, error in result.failures)
        raise click.ClickException(f"{len(result.failures)} of {n} recordings failed:\n{lines}")


def _check_plausible(**values: float | None) -> None:
    """Refuse an option value no recording can have (``--fps 4e6``), before any work."""
    from tracking.errors import RecordingError
    from tracking.io.metadata import check_plausible

    names = {"granule_diameter_mm": "--diameter-mm"}
    for key, value in values.items():
        if value is not None:
            try:
                check_plausible(key, value, "option")
            except RecordingError as exc:
                hint = names.get(key, "--" + key.replace("_", "-"))
                raise click.BadParameter(exc.problem, param_hint=hint) from exc


def _summary(result: BatchResult, out_dir: Path) -> None:
    """What the run did, the drops table, and every warning about its inputs."""
    from restitution.batch.runner import scale_mismatches

    n = len(result.drops)
    n_ok = n - len(result.failures)
    n_stuck = int(result.drops.loc[result.drops["status"] == "ok", "stuck"].astype(bool).sum())
    click.echo(f"{n} recording{'s' if n != 1 else ''}: {n_ok} ok ({n_stuck} stuck), "
               f"{len(result.failures)} failed; "
               f"{result.n_processed} processed, {result.n_skipped} unchanged and skipped")
    click.echo(f"drops table: {out_dir / 'drops.csv'}")
    for path, why in result.skipped:
        click.echo(f"warning: skipped {path}: {why}", err=True)
    for line in scale_mismatches(result.drops):
        click.echo(f"warning: {line}", err=True)
