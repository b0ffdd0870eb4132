"""Tracking only, for many recordings: ``wetimpact track PATH... --out DIR``.

No scale and no fit: every recording's Track table in pixels and seconds goes to
``DIR/tracks/<video>.csv`` (with a ``video`` column), and one row per recording to
``DIR/track_summary.csv`` (what the tracker found about the recording as a whole, or why it
failed). With ``neck=True`` the recording is a liquid column without a granule (a CaBER
filament, a coalescence neck): the table is the neck per frame (:mod:`tracking.neck_series`).

Discovery and names are those of ``wetimpact process`` (:func:`tracking.io.discover_recordings`,
:func:`restitution.batch.runner.video_names`); a recording that fails is a row with the reason and
never stops the others.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from restitution import tables
from restitution.batch.runner import _crashed_row, _error_text, video_names
from restitution.errors import ProcessError
from restitution.batch.executor import open_executor, run_tasks
from restitution.outputs import write_table
from tracking.io.open import RESULTS_MARKERS

if TYPE_CHECKING:
    from tracking.io.view import View
    from tracking.track import TrackSettings

log = logging.getLogger(__name__)

SUMMARY_FILE = tables.TRACK_SUMMARY.file


@dataclass(frozen=True)
class TrackOnlySettings:
    """What ``wetimpact track`` may be told.

    Attributes
    ----------
    fps : float, optional
        Frame rate override, Hz.
    track : TrackSettings
        The tracker's settings.
    view : View or None
        Region of interest, turn and flip for every recording; None: each recording's metadata.
    neck : bool
        Measure a liquid column's neck in every frame instead of tracking a granule.
    """

    fps: float | None = None
    track: TrackSettings = field(default_factory=lambda: _default_track())
    view: View | None = None
    neck: bool = False


def _default_track() -> TrackSettings:
    from tracking.track import TrackSettings

    return TrackSettings()


@dataclass(frozen=True)
class TrackBatchResult:
    """Outcome of :func:`track_recordings`.

    Attributes
    ----------
    summary : DataFrame
        track_summary.csv, one row per recording.
    failures : list of (str, str)
        ``(video, error)`` of every recording that failed.
    skipped : list of (str, str)
        Entries of the inputs that could not be searched, and why.
    """

    summary: pd.DataFrame
    failures: list[tuple[str, str]]
    skipped: list[tuple[str, str]] = field(default_factory=list)


def track_one(path: str, video: str, out_dir: str, settings: TrackOnlySettings) -> dict[str, Any]:
    """Open and track one recording, write its table; the summary row. Never raises."""
    from tracking.io import open_recording

    start = time.perf_counter()
    row: dict[str, Any] = {"video": video, "path": path, "status": "ok", "error": "",
                           "mode": "neck" if settings.neck else "granule"}
    try:
        with open_recording(Path(path), fps=settings.fps) as rec:
            row.update(fps=rec.fps, fps_source=rec.fps_source, n_frames=rec.n_frames,
                       warning="; ".join(rec.warnings))
            viewed = rec.with_view(settings.view if settings.view is not None else rec.view)
            table = _neck(viewed, row) if settings.neck else _granule(viewed, row, settings.track)
        layout = tables.NECK_TRACK if settings.neck else tables.PIXEL_TRACK
        table = table.assign(video=video)[list(layout.names())]
        track_file = Path(out_dir) / "tracks" / f"{video}.csv"
        write_table(track_file, table)
        row["track_file"] = str(track_file.relative_to(out_dir))
    except Exception as exc:  # one bad recording is a row, never the end of the batch
        log.debug("recording %s failed", path, exc_info=True)
        row.update(status="error", error=_error_text(Path(path), exc))
    row["elapsed_s"] = time.perf_counter() - start
    return row


def _granule(viewed: Any, row: dict[str, Any], settings: TrackSettings) -> pd.DataFrame:
    from tracking.track import track_recording

    track, meta = track_recording(viewed, settings=settings)
    row.update(wall_row_px=meta.wall_row_px, surface_row_px=meta.surface_row_px, tilt_rad=meta.tilt_rad,
               col_ref_px=meta.col_ref_px, dry=meta.dry, rupture_frame=meta.rupture_frame,
               rupture_t_s=meta.rupture_t_s, rupture_t_err_s=meta.rupture_t_err_s, radius_free_px=meta.radius_free_px,
               radius_free_err_px=meta.radius_free_err_px, moved_px=meta.moved_px, static=meta.static,
               n_tracked=int((track["quality"] != "lost").sum()), n_decoded=meta.n_decoded)
    if meta.static:
        row["warning"] = "; ".join(w for w in [row.get("warning"), "the tracked object hardly moved (static: "
                                               "a dark object of the scene, or a granule at rest)"] if w)
    return track


def _neck(viewed: Any, row: dict[str, Any]) -> pd.DataFrame:
    from tracking.neck_series import neck_series

    table, rupture = neck_series(viewed.frames, viewed.times_s)
    row.update(rupture_frame=None if rupture is None else rupture.frame,
               rupture_t_s=math.nan if rupture is None else rupture.t_s,
               rupture_t_err_s=math.nan if rupture is None else rupture.t_err_s,
               n_tracked=int(table["connected"].sum()), n_decoded=len(table))
    if not table["connected"].any():
        raise ValueError("no dark column joins the top of the view to its bottom in any frame: give --roi "
                         "rows between the two ends of the liquid (plates, drops), columns around it")
    return table


def _check_out(out: Path) -> None:
    """DIR may not be a `wetimpact process` results folder (its tracks/ would be overwritten)."""
    if out.exists() and not out.is_dir():
        raise ProcessError(f"{out}: the output folder is a file")
    if all((out / name).is_file() for name in RESULTS_MARKERS):
        raise ProcessError(f"{out}: a `wetimpact process` results folder (its tracks/ would be overwritten): "
                           "give `track` another --out")
    try:
        (out / "tracks").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProcessError(f"cannot create the output folder {out}: {exc.strerror or exc}") from exc


def order_summary(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The summary rows as a table laid out as :data:`restitution.tables.TRACK_SUMMARY`."""
    stray = tables.TRACK_SUMMARY.undeclared(dict.fromkeys(k for row in rows for k in row))
    if stray:
        raise ValueError(f"summary rows hold {', '.join(stray)}: not a column of "
                         "restitution.tables.TRACK_SUMMARY; declare the column there")
    summary = pd.DataFrame([{"error": "", "warning": "", **row} for row in rows],
                           columns=list(tables.TRACK_SUMMARY.names()))
    for name in tables.TRACK_SUMMARY.names(dtypes=("int",)):  # counts and frames, empty when unknown
        summary[name] = pd.to_numeric(summary[name], errors="coerce").astype("Int64")
    return summary


def track_recordings(paths: Sequence[Path | str], out_dir: Path | str,
                     settings: TrackOnlySettings = TrackOnlySettings(), *, jobs: int = 1,
                     progress: bool | None = False) -> TrackBatchResult:
    """Track every recording found in ``paths`` into DIR (tracks/, track_summary.csv).

    Raises
    ------
    ProcessError
        No recordings found, or DIR cannot be written (or is a ``process`` results folder).
    tracking.errors.RecordingError
        A given path does not exist.
    """
    from tracking.io import discover_recordings

    out = Path(out_dir).absolute()
    _check_out(out)
    found = discover_recordings([Path(p) for p in paths])
    recordings = [p.absolute() for p in found.recordings if not p.resolve().is_relative_to(out.resolve())]
    if not recordings:
        raise ProcessError(f"no recordings found in {', '.join(map(str, paths))}")
    names = video_names(recordings)
    tasks = [(str(p), name, str(out), settings) for p, name in zip(recordings, names)]
    rows: dict[int, dict[str, Any]] = {}

    def crashed(j: int, exc: BaseException) -> dict[str, Any]:
        return _crashed_row(recordings[j], names[j], exc)

    with open_executor(jobs=jobs) as executor:
        for j, row in run_tasks(track_one, tasks, executor=executor, progress=progress, on_error=crashed):
            rows[j] = row
    summary = order_summary([rows[j] for j in sorted(rows)])
    write_table(out / SUMMARY_FILE, summary)
    failed = summary[summary["status"] != "ok"]
    return TrackBatchResult(summary, list(zip(failed["video"], failed["error"])),
                            [(str(p), why) for p, why in found.skipped])
