"""Many recordings -> the drops table: open, track, fit, write per-drop outputs, in parallel.

The unit of work is :func:`process_one` (one recording -> one row; it never raises), run
through :mod:`restitution.batch.executor` on local processes or a dask cluster.
:func:`process_recordings` adds what a batch needs around it: unique video names, the
skip-unchanged cache, one run at a time per DIR, and the commit that swaps the run's outputs
into DIR whole (:mod:`restitution.batch.run_dir`); Ctrl-C, SIGTERM or a lost dask scheduler stop
it with what finished committed (docs/reliability.md).
"""

from __future__ import annotations

import logging
import pickle
import signal
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

import numpy as np
import pandas as pd

from restitution import tables
from restitution.errors import ProcessError
from restitution.drop.figures import FIGURE_SUFFIXES, drop_figure_paths, save_drop_figures
from restitution.batch.executor import SchedulerLost, open_executor, run_tasks, stop_on_signals
from restitution.drop.fit import FitSettings, fit_impact
from restitution.drop.frame_keeper import keep_frames
from restitution.drop.kinematics import to_physical
from restitution.outputs import (
    CONDITIONS_KEY,
    cache_path,
    distribution_version,
    input_key,
    load_cached_row,
    package_version,
    safe_name,
    store_cached_row,
    write_columns,
    write_json,
    write_table,
)
from restitution.batch.run_dir import STAGING_DIR, check_layout, commit, finish_commit, locked, new_run_id, staging_dir
import tracking
from tracking.errors import RecordingError

if TYPE_CHECKING:
    from tracking.io.view import View
    from tracking.track import TrackSettings

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class ProcessSettings:
    """What `wetimpact process` may be told; everything that changes a result.

    Attributes
    ----------
    fps : float, optional
        Frame rate override, Hz.
    mm_per_px : float, optional
        Scale override, mm per pixel.
    granule_diameter_mm : float, optional
        Granule diameter override, mm (for the scale calibration when no scale is known).
    fit : FitSettings
        Fit windows and priors.
    figures : bool
        Write the per-drop v(x) and overlay PNGs.
    track : TrackSettings
        The tracker's settings (``--settings FILE``'s [track] section, ``--wall-row``). Its
        ``after_rupture_s`` left None becomes the fit's :attr:`FitSettings.rebound_span_s`:
        the tracker decodes and analyses no frame the rebound fit does not read.
    view : View or None
        Region of interest, turn and flip for every recording (``--roi``, ``--rotate``,
        ``--flip``, ``--wall-side``, or [view]); None: each recording's own metadata
        (``roi_px``, ``rotate_deg``, ``flip``, ``wall_side``) decides.
    """

    fps: float | None = None
    mm_per_px: float | None = None
    granule_diameter_mm: float | None = None
    fit: FitSettings = field(default_factory=FitSettings)
    figures: bool = True
    track: TrackSettings = field(default_factory=lambda: _default_track_settings())
    view: View | None = None

    def __post_init__(self) -> None:
        if self.track.after_rupture_s is None:
            object.__setattr__(self, "track", replace(self.track, after_rupture_s=self.fit.rebound_span_s))

    def as_dict(self) -> dict[str, Any]:
        """JSON-able view (for run.json and the cache key)."""
        return asdict(self)


def _default_track_settings() -> TrackSettings:
    """The tracker's defaults (imported when first needed: stats and compare import this
    module without the readers)."""
    from tracking.track import TrackSettings

    return TrackSettings()


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`process_recordings`.

    Attributes
    ----------
    drops : pandas.DataFrame
        One row per recording (drops.csv).
    n_processed, n_skipped : int
        Recordings processed now, and those taken unchanged from the cache.
    failures : list of (str, str)
        ``(video, error)`` of every recording that failed.
    skipped : list of (str, str)
        Entries of the inputs that could not be searched (a link loop, no permission), and why.
    run_id : str
        The run's id (in run.json).
    n_left : int
        Recordings not processed because the run was stopped (Ctrl-C, SIGTERM, a lost
        scheduler); they are not in ``drops``.
    """

    drops: pd.DataFrame
    n_processed: int
    n_skipped: int
    failures: list[tuple[str, str]]
    skipped: list[tuple[str, str]] = field(default_factory=list)
    run_id: str = ""
    n_left: int = 0


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C, SIGTERM or SIGHUP stopped the batch; what finished is committed to DIR.

    Attributes
    ----------
    result : BatchResult
        The committed part.
    signal_number : int
        The signal (``signal.SIGINT`` for Ctrl-C).
    """

    def __init__(self, result: BatchResult, signal_number: int) -> None:
        super().__init__(signal.Signals(signal_number).name)
        self.result = result
        self.signal_number = signal_number


class BatchIncomplete(ProcessError):
    """The dask scheduler was lost mid-run; what finished is committed to DIR.

    Attributes
    ----------
    result : BatchResult
        The committed part.
    """

    def __init__(self, message: str, result: BatchResult) -> None:
        super().__init__(message)
        self.result = result


def video_names(paths: Sequence[Path]) -> list[str]:
    """A unique, file-name-safe name per recording: its stem, prefixed by its folder if needed."""
    def stem(p: Path) -> str:
        return p.name if p.is_dir() else p.name.split(".")[0]

    counts = Counter(stem(p) for p in paths)
    names = [safe_name(stem(p) if counts[stem(p)] == 1 else f"{p.parent.name}__{stem(p)}") for p in paths]
    seen: Counter[str] = Counter()
    unique = []
    for name in names:
        seen[name] += 1
        unique.append(name if seen[name] == 1 else f"{name}__{seen[name]}")
    return unique


#: the columns of tracks/<video>.csv taken from the kinematics table
_KIN_COLUMNS = ("x_m", "v_m_s")


def physical_columns(video: str, track: pd.DataFrame, kin_table: pd.DataFrame) -> dict[str, np.ndarray]:
    """The per-drop table written to tracks/ (:data:`restitution.tables.TRACK`), by column: the
    video, the Track, and x (m) and v (m/s) of the frames the kinematics use (NaN for the others).

    The same table as ``track.merge(kin_table, on="frame", how="left")`` (the Track's row
    order), as arrays for :func:`restitution.outputs.write_columns` (no DataFrame is built).
    """
    frames = track["frame"].to_numpy()
    columns = {"video": np.full(len(frames), video, dtype=object)}
    columns |= {name: track[name].to_numpy() for name in tables.TRACK.names() if name not in (*columns, *_KIN_COLUMNS)}
    columns |= {name: np.full(len(frames), np.nan) for name in _KIN_COLUMNS}
    kin_frames = kin_table["frame"].to_numpy()
    if kin_frames.size:
        order = np.argsort(kin_frames, kind="stable")
        at = np.minimum(np.searchsorted(kin_frames[order], frames), kin_frames.size - 1)
        found = kin_frames[order][at] == frames
        for name in _KIN_COLUMNS:
            columns[name][found] = kin_table[name].to_numpy(float)[order][at[found]]
    return {name: columns[name] for name in tables.TRACK.names()}


#: drops.csv columns naming a drop's figures, one per kind of :func:`restitution.drop.figures.drop_figure_paths`
FIGURE_COLUMNS = {kind: f"figure_{kind}_file" for kind in FIGURE_SUFFIXES}


def _is_result(key: str) -> bool:
    """Whether drops.csv declares ``key`` as a column other than a condition field."""
    return tables.DROPS.role(key) not in (None, tables.CONDITION)


def _conditions_from_files(path: Path, settings: ProcessSettings) -> dict[str, Any]:
    """Condition fields of a recording that could not be opened (sidecar, experiment.json)."""
    from tracking.io.metadata import condition_fields, resolve_metadata

    given = {"granule_diameter_mm": settings.granule_diameter_mm}
    try:
        fields = condition_fields(resolve_metadata(path, {}, given, require_fps=False))
    except Exception:  # the metadata may be as broken as the recording: then there is none
        return {}
    return {key: value for key, value in fields.items() if not _is_result(key)}


def _checked_conditions(rec: Any) -> dict[str, Any]:
    """The condition fields of an opened recording; a metadata key that names a result column
    (``video``, ``path``, ``status``, ``e_n``, ...) is refused: it would overwrite the result
    (and ``video`` names output files).

    Raises
    ------
    RecordingError
        Naming the file that holds the key.
    """
    conditions = dict(rec.conditions)
    clash = sorted(key for key in conditions if _is_result(key))
    if clash:
        key = clash[0]
        raise RecordingError(rec.metadata[key].origin,
                             f"metadata key {key!r} is a result column of drops.csv and may not be "
                             f"set by metadata ({', '.join(clash)}): rename it, e.g. to 'note_{key}'")
    return conditions


def per_drop_files(out: Path, video: str) -> list[Path]:
    """Every file a recording's results may have in DIR: its track table and its figures."""
    return [out / "tracks" / f"{video}.csv", *drop_figure_paths(out, video).values()]


def _error_text(path: Path, exc: Exception) -> str:
    """One line naming the recording and what went wrong (file errors already name their file)."""
    text = " ".join((str(exc) or type(exc).__name__).split())
    named = isinstance(exc, RecordingError) or str(path) in text
    return text if named else f"{path}: {text}"


def process_one(path: str, video: str, out_dir: str, settings: ProcessSettings) -> dict[str, Any]:
    """Open, track and fit one recording; write its track table and figures. Never raises.

    Parameters
    ----------
    path : str
        Recording file or image folder.
    video : str
        Its unique name in this batch (file names of its outputs).
    out_dir : str
        Output folder DIR (``tracks/`` and ``figures/`` are written below it).
    settings : ProcessSettings
        Overrides and fit settings.

    Returns
    -------
    dict
        The drops row: ``status`` "ok" or "error" with ``error`` saying why, and under
        :data:`restitution.outputs.CONDITIONS_KEY` the condition fields the recording's
        metadata gave (``{name: value}``; :func:`drops_table` makes them columns).
    """
    from tracking.io import open_recording
    from tracking.track import track_recording

    start = time.perf_counter()
    out = Path(out_dir)
    row: dict[str, Any] = {"video": video, "path": str(path), "status": "error", "error": ""}
    # Outputs of an earlier run of this recording: a failure now must not leave them behind
    # (the report would show the old figures beside the error).
    for stale in per_drop_files(out, video):
        stale.unlink(missing_ok=True)
    try:
        overrides = {"granule_diameter_mm": settings.granule_diameter_mm} if settings.granule_diameter_mm else None
        with open_recording(Path(path), fps=settings.fps, mm_per_px=settings.mm_per_px, overrides=overrides) as rec:
            conditions = _checked_conditions(rec)
            row.update(fps=rec.fps, fps_source=rec.fps_source, n_frames=rec.n_frames)
            row[CONDITIONS_KEY] = conditions
            viewed = rec.with_view(settings.view if settings.view is not None else rec.view)
            tracked = keep_frames(viewed) if settings.figures else viewed  # the overlay reuses its frames
            track, meta = track_recording(tracked, settings=settings.track)
            spread = rec.metadata.get("granule_diameter_err_mm")
            kin = to_physical(
                track, meta, mm_per_px=rec.mm_per_px,
                granule_diameter_mm=conditions.get("granule_diameter_mm"),
                granule_diameter_err_mm=None if spread is None else float(spread.value),
            )
            fit = fit_impact(kin, settings.fit)
            row.update(fit.as_row())
            row["warning"] = "; ".join(w for w in [*rec.warnings, fit.warning] if w)
            if not fit.success:
                row["error"] = f"{path}: {fit.message}"
            row.update(
                mm_per_px=kin.scale.m_per_px * 1e3, scale_source=kin.scale.source,
                layer_thickness_image_mm=kin.layer_thickness_m * 1e3,
                granule_diameter_image_mm=2.0 * float(meta.radius_free_px) * kin.scale.m_per_px * 1e3,
            )
            track_file = out / "tracks" / f"{video}.csv"
            write_columns(track_file, physical_columns(video, track, kin.table))
            row["track_file"] = str(track_file.relative_to(out))
            if settings.figures:
                save_drop_figures(out, video, tracked.frames, track, meta, kin, fit)
                row.update({FIGURE_COLUMNS[kind]: str(p.relative_to(out))
                            for kind, p in drop_figure_paths(out, video).items()})
    except Exception as exc:  # one bad recording must become an error row, never end the batch
        log.debug("recording %s failed", path, exc_info=True)
        if CONDITIONS_KEY not in row:
            row[CONDITIONS_KEY] = _conditions_from_files(Path(path), settings)
        row.update(status="error", error=_error_text(Path(path), exc))
    row["elapsed_s"] = time.perf_counter() - start
    return row


#: relative difference between the granule's diameter in the image (at the scale used) and
#: its stated diameter above which the scale is probably wrong (sample scatter is ~2 %)
SCALE_MISMATCH = 0.1


def scale_mismatches(drops: pd.DataFrame) -> list[str]:
    """Drops whose granule, at the scale used, is not the stated diameter: one line each.

    Only drops with a given scale (``scale_source == "given"``) and a stated
    ``granule_diameter_mm`` can disagree; a calibrated scale agrees by construction.
    """
    needed = {"granule_diameter_image_mm", "granule_diameter_mm", "scale_source", "mm_per_px"}
    if not needed <= set(drops.columns):
        return []
    good = drops[(drops["status"] == "ok") & (drops["scale_source"] == "given")]
    image = pd.to_numeric(good["granule_diameter_image_mm"], errors="coerce")
    stated = pd.to_numeric(good["granule_diameter_mm"], errors="coerce")
    off = good[(image / stated - 1.0).abs() > SCALE_MISMATCH]
    return [f"{row['video']}: the granule measures {row['granule_diameter_image_mm']:.2f} mm across at "
            f"{row['mm_per_px']:g} mm/px, but granule_diameter_mm is {row['granule_diameter_mm']:g}: "
            f"check mm_per_px (or leave it out to calibrate from the diameter)"
            for _, row in off.iterrows()]


def _crashed_row(path: Path, video: str, exc: BaseException) -> dict[str, Any]:
    """The drops row of a recording whose worker died or whose task could not run at all."""
    why = " ".join((str(exc) or type(exc).__name__).split())
    return {"video": video, "path": str(path), "status": "error",
            "error": f"{path}: the worker processing it failed ({type(exc).__name__}: {why}); "
                     f"a native crash or lack of memory kills every task of its pool: re-run "
                     f"(finished recordings are skipped), with --jobs 1 to see which one fails"}


def drops_table(rows: Sequence[Mapping[str, Any]]) -> tuple[pd.DataFrame, list[str]]:
    """The drops table of a run's rows, laid out as :data:`restitution.tables.DROPS`.

    Parameters
    ----------
    rows : sequence of mapping
        Rows of :func:`process_one` (their condition fields under
        :data:`restitution.outputs.CONDITIONS_KEY`; a row without them has none).

    Returns
    -------
    drops : pandas.DataFrame
        One row per recording: every declared column (NaN where a row has no value), the
        condition fields (sorted by name) where DROPS puts them.
    conditions : list of str
        The condition columns: every condition field of any row.

    Raises
    ------
    ValueError
        A row holds a field that is neither a column of DROPS nor a condition field (a result
        column added to the rows must be declared in restitution/tables.py first).
    """
    flat = [{**row.get(CONDITIONS_KEY, {}), **{k: v for k, v in row.items() if k != CONDITIONS_KEY}}
            for row in rows]
    conditions = sorted({name for row in rows for name in row.get(CONDITIONS_KEY, {})})
    stray = tables.DROPS.undeclared(sorted({k for row in rows for k in row if k != CONDITIONS_KEY}))
    if stray:
        raise ValueError(f"drops rows hold {', '.join(stray)}: not a column of restitution.tables.DROPS "
                         "nor a condition field; declare the column there")
    return pd.DataFrame(flat, columns=tables.DROPS.layout(conditions)), conditions


def _versions() -> dict[str, str]:
    """Versions of Python and the libraries that shape the numbers (for run.json)."""
    import platform

    found = {"python": platform.python_version()}
    for name in ("numpy", "pandas", "scipy", "opencv-python-headless", "matplotlib", "dask", "pyarrow"):
        if installed := distribution_version(name, missing=""):
            found[name] = installed
    return found


def _row_files(row: dict[str, Any], figures: bool = True) -> list[str]:
    """The per-drop files a drops row names (track table, and figures if asked for), relative to DIR."""
    names = [row.get(key) for key in ("track_file", *(FIGURE_COLUMNS.values() if figures else ()))]
    return [name for name in names if isinstance(name, str) and name]


def _outputs_exist(root: Path, row: dict[str, Any], figures: bool) -> bool:
    """Whether every per-drop file of a cached row (track table, figures if wanted) is in ``root``."""
    names = _row_files(row, figures)
    return len(names) == 1 + figures * len(FIGURE_COLUMNS) and all((root / name).is_file() for name in names)


def _write_tables(folder: Path, drops: pd.DataFrame) -> bool:
    """Write drops.csv and drops.parquet into ``folder``; whether the Parquet table was written."""
    write_table(folder / "drops.csv", drops)
    try:
        import pyarrow
    except ImportError:
        log.info("pyarrow not installed: drops.parquet not written")
        return False
    # A column of mixed cells (a sidecar field given as 1 in one recording, "Anna" in the
    # next) has no Parquet type: such columns are written as text. Parquet is the extra
    # format; it never costs the run (drops.csv is written).
    mixed = {c: str for c in drops.columns
             if drops[c].dtype == object and drops[c].dropna().map(type).nunique() > 1}
    try:
        write_table(folder / "drops.parquet", drops.astype({"error": str, "status": str, **mixed}))
    except (pyarrow.ArrowException, ValueError, TypeError) as exc:
        log.warning("drops.parquet not written (drops.csv is): %s", exc)
        return False
    return True


#: rows of the drops table laid out into a DataFrame at a time when the run ends (the rows
#: themselves wait on disk, in the run's row journal)
TABLE_CHUNK_ROWS = 2000
#: the run's row journal in its staging folder: every finished row, pickled, in the order they came
ROW_JOURNAL = "rows.pickles"


@dataclass
class _Run:
    """One run's bookkeeping: for each recording (by index) where its row is in the row journal,
    the per-drop files it names and the folder they are in now (DIR for results committed
    earlier, a staging folder otherwise).

    The rows themselves are not kept in memory: each is appended to ``<stage>/rows.pickles``
    as it finishes (pickled: the table read back is the one the rows make, to the bit) and read
    back in chunks of :data:`TABLE_CHUNK_ROWS` to lay out the drops table, so a run of 10,000
    recordings holds a few numbers per recording while it works, not 10,000 rows.
    """

    out: Path
    stage: Path
    names: list[str]
    keys: list[str]
    offsets: dict[int, int] = field(default_factory=dict)
    files: dict[int, list[str]] = field(default_factory=dict)
    roots: dict[int, Path] = field(default_factory=dict)
    conditions: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.stage.mkdir(parents=True, exist_ok=True)
        self._journal = open(self.stage / ROW_JOURNAL, "ab")  # noqa: SIM115 (closed by close())

    def take_earlier(self, figures: bool) -> None:
        """Results of earlier runs with the same inputs: staged by a run that was stopped
        before its commit (newest first), or committed."""
        staged = sorted(p for p in (self.out / STAGING_DIR).iterdir() if p != self.stage)[::-1]
        for i, (name, key) in enumerate(zip(self.names, self.keys)):
            for root in (*staged, self.out):
                row = load_cached_row(root, name, key)
                if row is not None and _outputs_exist(root, row, figures):
                    self._keep(i, row, root)
                    break

    def finish(self, i: int, row: dict[str, Any]) -> None:
        """Keep a result of this run (cached in the staging folder at once when it is ok). The
        cache entry is written first: a stop signal between the two then loses the row (it is
        redone), never leaves a row in drops.csv without its cache entry."""
        if row["status"] == "ok":
            store_cached_row(self.stage, self.names[i], self.keys[i], row)
        self._keep(i, row, self.stage)

    def _keep(self, i: int, row: dict[str, Any], root: Path) -> None:
        self.offsets[i] = self._journal.tell()
        pickle.dump(row, self._journal, protocol=pickle.HIGHEST_PROTOCOL)
        self._journal.flush()
        self.files[i], self.roots[i] = _row_files(row), root
        self.conditions.update(row.get(CONDITIONS_KEY, {}))

    def close(self) -> None:
        """Close the row journal (before the commit removes the staging folder)."""
        self._journal.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def drops(self) -> tuple[pd.DataFrame, list[str]]:
        """The drops table of every row kept (by recording index) and its condition columns,
        as :func:`drops_table` of all rows at once lays it out."""
        self._journal.flush()
        done = sorted(self.offsets)
        if not done:
            return drops_table([])
        conditions = sorted(self.conditions)
        layout = tables.DROPS.layout(conditions)
        with open(self.stage / ROW_JOURNAL, "rb") as journal:
            def row(i: int) -> dict[str, Any]:
                journal.seek(self.offsets[i])
                return pickle.load(journal)

            chunks = [drops_table([row(i) for i in done[k:k + TABLE_CHUNK_ROWS]])[0].reindex(columns=layout)
                      for k in range(0, len(done), TABLE_CHUNK_ROWS)]
        return (chunks[0] if len(chunks) == 1 else pd.concat(chunks, ignore_index=True)), conditions

    def commit(self, drops: pd.DataFrame, run_info: dict[str, Any]) -> None:
        """Swap every result taken from a staging folder, and the tables, into DIR."""
        self.close()
        out, moves, deletions = self.out, [], []
        for i, names in self.files.items():
            root, name = self.roots[i], self.names[i]
            if root == out:
                continue
            files = [f for f in names if (root / f).is_file()]
            moves += [(root / f, out / f) for f in files]
            if cache_path(root, name).is_file():
                moves.append((cache_path(root, name), cache_path(out, name)))
            kept = {out / f for f in files}
            deletions += [p for p in per_drop_files(out, name) if p not in kept]
        parquet = _write_tables(self.stage, drops)
        write_json(self.stage / "run.json", run_info)
        tables = ["drops.parquet"] * parquet + ["run.json", "drops.csv"]
        moves += [(self.stage / t, out / t) for t in tables]
        if not parquet:
            deletions.append(out / "drops.parquet")  # it would describe an earlier run
        commit(out, moves, deletions)


def _stop_reason(stop: BaseException | None, received: list[int]) -> str | None:
    """Why a run ended early, for run.json: the signal's name or the lost scheduler."""
    if stop is None:
        return None
    if isinstance(stop, SchedulerLost):
        return str(stop)
    return signal.Signals(received[-1]).name if received else "KeyboardInterrupt"


def process_recordings(
    paths: Sequence[Path | str],
    out_dir: Path | str,
    settings: ProcessSettings = ProcessSettings(),
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool | None = False,
) -> BatchResult:
    """Process recordings (or folders of them) into DIR; see docs/restitution.md for the outputs.

    The run's per-drop outputs are staged and swapped into DIR with the tables at the end,
    so DIR holds either the previous run's results or this one's (docs/reliability.md);
    results finished before a stop or a crash are cached and not redone by the next run.

    Parameters
    ----------
    paths : sequence of path
        Recordings or folders holding recordings (found with
        :func:`tracking.io.discover_recordings`).
    out_dir : path
        Output folder; created when missing.
    settings : ProcessSettings
        Overrides and fit settings.
    jobs : int
        Local worker processes.
    scheduler : str, optional
        dask.distributed scheduler address; the same tasks then run on that cluster.
    progress : bool or None
        Show a progress bar; None: only when stderr is a terminal.

    Returns
    -------
    BatchResult

    Raises
    ------
    ProcessError
        No recordings found, DIR not writable or in use by another run, or the executor
        cannot start.
    BatchIncomplete
        The dask scheduler was lost mid-run (what finished is committed).
    BatchInterrupted
        Ctrl-C, SIGTERM or SIGHUP (what finished is committed).
    """
    from tracking.io import discover_recordings

    out = Path(out_dir).absolute()
    check_layout(out)
    with locked(out):
        finish_commit(out)  # a commit a crash cut short
        found = discover_recordings([Path(p) for p in paths])
        # DIR may sit inside an input folder: its own figures are never recordings
        recordings = [p.absolute() for p in found.recordings if not p.resolve().is_relative_to(out.resolve())]
        if not recordings:
            raise ProcessError(f"no recordings found in {', '.join(map(str, paths))}")
        # Figures change no result: a recording is redone for them only when they are asked
        # for and missing (_outputs_exist), not whenever the setting differs.
        result_settings = {k: v for k, v in settings.as_dict().items() if k != "figures"}
        with _Run(out, staging_dir(out, new_run_id()), video_names(recordings),
                  [input_key(p, result_settings) for p in recordings]) as run:
            run.take_earlier(settings.figures)
            todo = [i for i in range(len(recordings)) if i not in run.offsets]
            stop: BaseException | None = None
            received: list[int] = []
            if todo:
                tasks = [(str(recordings[i]), run.names[i], str(run.stage), settings) for i in todo]
                visible = [str(out), *(str(recordings[i]) for i in todo)] if scheduler else []

                def crashed(j: int, exc: BaseException) -> dict[str, Any]:
                    return _crashed_row(recordings[todo[j]], run.names[todo[j]], exc)

                try:
                    with stop_on_signals() as received, \
                            open_executor(jobs=jobs, scheduler=scheduler, visible=visible) as executor:
                        for j, row in run_tasks(process_one, tasks, executor=executor, progress=progress,
                                                on_error=crashed):
                            run.finish(todo[j], row)
                except (KeyboardInterrupt, SchedulerLost) as exc:
                    stop = exc
            done = sorted(run.offsets)
            drops, conditions = run.drops()
            failed = drops[drops["status"] != "ok"]
            result = BatchResult(
                drops=drops, n_processed=sum(run.roots[i] == run.stage for i in done),
                n_skipped=sum(run.roots[i] != run.stage for i in done),
                failures=list(zip(failed["video"], failed["error"])),
                skipped=[(str(p), why) for p, why in found.skipped], run_id=run.stage.name,
                n_left=len(recordings) - len(done),
            )
            run.commit(drops, {
                "run_id": result.run_id,
                "complete": stop is None,
                "stopped_by": _stop_reason(stop, received),
                "wetimpact_version": package_version(),
                "versions": _versions(),
                "settings": settings.as_dict(),
                "jobs": jobs,
                "scheduler": scheduler,
                "inputs": [str(p) for p in paths],
                "recordings": [str(p) for p in recordings],
                "recordings_left": [str(recordings[i]) for i in range(len(recordings)) if i not in run.offsets],
                "skipped_inputs": [list(entry) for entry in result.skipped],
                "condition_columns": conditions,
                "native": tracking.NATIVE,  # the compiled tracker loops ran (else their NumPy twins)
            })
    if isinstance(stop, SchedulerLost):
        raise BatchIncomplete(str(stop), result) from stop
    if stop is not None:
        raise BatchInterrupted(result, received[-1] if received else signal.SIGINT) from stop
    return result
