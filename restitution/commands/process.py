"""``wetimpact process PATH... --out DIR``: track and fit every recording, write drops.csv."""

from __future__ import annotations

from pathlib import Path

import click

from restitution.commands._options import POSITIVE


@click.command(short_help="Track and fit every recording: e_n per drop -> drops.csv.")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder DIR (drops.csv, drops.parquet, tracks/, figures/, run.json).")
@click.option("--fps", type=POSITIVE, default=None,
              help="Camera frame rate in Hz for every recording; overrides headers and sidecars "
                   "[default: the sidecar, experiment.json or the camera header; an AVI/MP4's "
                   "playback rate is never used].")
@click.option("--mm-per-px", type=POSITIVE, default=None,
              help="Image scale in mm per pixel [default: the sidecar / experiment.json, else "
                   "calibrated from the granule diameter].")
@click.option("--diameter-mm", type=POSITIVE, default=None,
              help="Granule diameter in mm, for the scale calibration; overrides sidecars "
                   "[default: granule_diameter_mm of the sidecar / experiment.json].")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Recordings processed in parallel (local processes).")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Run the same tasks on a dask.distributed scheduler (e.g. tcp://host:8786) "
                   "instead of local processes; needs the 'dask' extra and a shared file system.")
@click.option("--no-figures", is_flag=True, help="Skip the per-drop v(x) and overlay PNGs.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bars on stderr (default: only when stderr is a terminal).")
def process(paths: tuple[Path, ...], out_dir: Path, fps: float | None, mm_per_px: float | None,
            diameter_mm: float | None, jobs: int, scheduler: str | None, no_figures: bool,
            progress: bool | None) -> None:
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

    \b
    Examples:
      wetimpact process recordings/ --out results/
      wetimpact process drop_01.avi drop_02.avi --out results/ --fps 4000 --mm-per-px 0.025
      wetimpact process recordings/ --out results/ -j 2 --no-figures
    """
    from restitution.batch import ProcessSettings, process_recordings, scale_mismatches
    from restitution.errors import RestitutionError
    from tracking.errors import TrackingError

    settings = ProcessSettings(fps=fps, mm_per_px=mm_per_px, granule_diameter_mm=diameter_mm,
                               figures=not no_figures)
    try:
        result = process_recordings(paths, out_dir, settings, jobs=jobs, scheduler=scheduler,
                                    progress=progress)
    except (RestitutionError, TrackingError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    n = len(result.drops)
    n_ok = n - len(result.failures)
    n_stuck = int(result.drops.loc[result.drops["status"] == "ok", "stuck"].astype(bool).sum())
    click.echo(f"{n} recording{'s' if n != 1 else ''}: {n_ok} ok ({n_stuck} stuck), "
               f"{len(result.failures)} failed; "
               f"{result.n_processed} processed, {result.n_skipped} unchanged and skipped")
    click.echo(f"drops table: {out_dir / 'drops.csv'}")
    for line in scale_mismatches(result.drops):
        click.echo(f"warning: {line}", err=True)
    if result.failures:
        lines = "\n".join(f"  {video}: {error}" for video, error in result.failures)
        raise click.ClickException(f"{len(result.failures)} of {n} recordings failed:\n{lines}")
