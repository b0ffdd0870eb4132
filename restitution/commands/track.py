"""``wetimpact track PATH... --out DIR``: track only (pixels and seconds; no scale, no fit)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from restitution.commands._options import fps_option, jobs_option, out_dir_option, progress_option
from restitution.commands._scene import scene_options, scene_settings


@click.command(short_help="Track only: per-frame tables in pixels and seconds, no scale or fit.")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=Path))
@out_dir_option("tracks/<video>.csv, track_summary.csv")
@fps_option("the sidecar, experiment.json, conditions.csv or camera header")
@click.option("--neck", is_flag=True,
              help="The recordings show a liquid column without a granule (a filament thinning between "
                   "plates, a coalescence neck): measure its narrowest width in every frame inside the "
                   "view (neck_px, neck_row_px, connected) instead of tracking a granule.")
@jobs_option("Recordings tracked")
@scene_options
@progress_option
def track(paths: tuple[Path, ...], out_dir: Path, fps: float | None, neck: bool, jobs: int,
          progress: bool | None, **scene: Any) -> None:
    """Track every recording in PATH... without a scale or a fit.

    Writes DIR/tracks/<video>.csv (the Track table of docs/tracking.md with a video column;
    with --neck: frame, t_s, neck_px, neck_err_px, neck_row_px, connected, min_area_px,
    neck_method, axis_col_px) and DIR/track_summary.csv, one row per recording: status, error,
    warning, wall and surface rows, dry, rupture frame and time, free-fall radius, moved_px,
    static, frames tracked, in the recording and read. A recording that fails is a row with
    the reason; the others go on, and the exit status is then 1.

    \b
    Examples:
      wetimpact track recordings/ --out tracked/
      wetimpact track side_view.mp4 --out tracked/ --fps 16000 --roi 0:400:420:640
      wetimpact track caber_frames/ --out neck/ --fps 6700 --neck --roi 120:300:0:337
    """
    from restitution.commands.process import _check_plausible
    from restitution.errors import RestitutionError
    from restitution.batch.track_only import SUMMARY_FILE, TrackOnlySettings, track_recordings
    from tracking.errors import TrackingError

    _check_plausible(fps=fps)
    track_settings, _, view = scene_settings(**scene)
    settings = TrackOnlySettings(fps=fps, track=track_settings, view=view, neck=neck)
    try:
        result = track_recordings(paths, out_dir, settings, jobs=jobs, progress=progress)
    except (RestitutionError, TrackingError, OSError) as exc:
        raise click.ClickException(" ".join(str(exc).split())) from exc
    n = len(result.summary)
    click.echo(f"{n} recording{'s' if n != 1 else ''}: {n - len(result.failures)} tracked, "
               f"{len(result.failures)} failed")
    click.echo(f"summary: {out_dir / SUMMARY_FILE}; tables: {out_dir / 'tracks'}")
    for path, why in result.skipped:
        click.echo(f"warning: skipped {path}: {why}", err=True)
    for _, row in result.summary.iterrows():
        if isinstance(row["warning"], str) and row["warning"]:
            click.echo(f"warning: {row['video']}: {row['warning']}", err=True)
    if result.failures:
        lines = "\n".join(f"  {video}: {error}" for video, error in result.failures)
        raise click.ClickException(f"{len(result.failures)} of {n} recordings failed:\n{lines}")
