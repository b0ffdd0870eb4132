"""Output files of a batch run: atomic writes, reading tables back, and the skip-unchanged cache.

Every file is written to a temporary name in its destination folder and then moved into
place with :func:`os.replace`, so a crash or a parallel reader never sees half a file.
A recording is skipped on a re-run when its *input key* is unchanged: the key hashes the
recording's path, size, modification time and a digest of sampled blocks (and those of its
sidecar and the folder's ``experiment.json``; for an image folder, of every frame file), the
processing settings and the package version.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from restitution import tables
from simulate.atomic_file import atomic_write

#: sub-folder of DIR holding one JSON result per recording (row + input key)
CACHE_DIR = "cache"


def distribution_version(name: str, missing: str = "unknown") -> str:
    """Installed version of the distribution ``name``, or ``missing`` when it is not installed."""
    try:
        return version(name)
    except PackageNotFoundError:
        return missing


def package_version() -> str:
    """Installed wetimpact version, or ``"unknown"``."""
    return distribution_version("wetimpact")


def write_text(path: Path, text: str) -> Path:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path, data: Mapping[str, Any]) -> Path:
    """Atomically write ``data`` as indented JSON (NaN written as null)."""
    return write_text(path, json.dumps(jsonable(data), indent=2, sort_keys=True) + "\n")


def write_table(path: Path, table: pd.DataFrame) -> Path:
    """Atomically write ``table`` as CSV (``.csv``) or parquet (``.parquet``), without the index."""
    if path.suffix == ".parquet":
        return atomic_write(path, lambda tmp: table.to_parquet(tmp, index=False))
    return atomic_write(path, lambda tmp: table.to_csv(tmp, index=False))


def write_columns(path: Path, columns: Mapping[str, Any]) -> Path:
    """Atomically write the CSV text of :func:`csv_text` (``columns`` by name, in order) to ``path``."""
    data = csv_text(columns).encode("utf-8")
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def csv_text(columns: Mapping[str, Any]) -> str:
    """The CSV text ``pandas.DataFrame(columns).to_csv(index=False)`` gives, without the DataFrame.

    A per-drop table of ~50 rows costs pandas ~3 ms to lay out and format (its block
    machinery, not the formatting); this formats each column once, as pandas does (an integer
    or boolean column by NumPy's ``astype(str)``, missing values as empty cells, text
    cells as they are; a float's text is Python's ``repr``, the shortest round-trip text NumPy
    also gives), and hands the rows to :mod:`csv` with pandas' dialect (``,``, ``"``
    quoting where needed, ``os.linesep``): the same bytes.

    Parameters
    ----------
    columns : mapping of str to array-like
        Equal-length 1-D columns: float, integer or bool NumPy arrays, or text columns (str
        cells, missing cells None or NaN).

    Returns
    -------
    str

    Raises
    ------
    TypeError
        A column of another kind (pandas formats those in ways this does not copy).
    """
    cells = []
    for name, column in columns.items():
        values = np.asarray(column)
        if values.dtype == np.float64:  # Python's repr is NumPy's shortest round-trip text of a float64
            text = ["" if math.isnan(value) else repr(value) for value in values.tolist()]
        elif values.dtype.kind == "f":  # float32's shortest text, not that of its float64 value
            text = np.where(np.isnan(values), "", values.astype(str)).tolist()
        elif values.dtype.kind in "iub":
            text = values.astype(str).tolist()
        elif values.dtype.kind in "OU":
            text = ["" if _missing(cell) else _text_cell(name, cell) for cell in values.tolist()]
        else:
            raise TypeError(f"column {name!r} is of dtype {values.dtype}: not a float, integer, bool or text column")
        cells.append(text)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator=os.linesep)
    writer.writerow(list(columns))
    writer.writerows(zip(*cells))
    return out.getvalue()


def _missing(cell: Any) -> bool:
    return cell is None or cell is pd.NA or (isinstance(cell, float) and math.isnan(cell))


def _text_cell(name: str, cell: Any) -> str:
    if not isinstance(cell, str):
        raise TypeError(f"column {name!r} holds {type(cell).__name__} cells: not a text column")
    return cell


def read_csv_table(path: Path, error: type[Exception]) -> pd.DataFrame:
    """Read a CSV table of a results folder; a file that is not one raises ``error``.

    Parameters
    ----------
    path : Path
        The ``.csv`` file (its existence is the caller's check).
    error : type of Exception
        Raised, with a message naming ``path``, when the file is empty, not CSV or not text.

    Returns
    -------
    pandas.DataFrame
    """
    try:
        return pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not a readable CSV table ({exc})") from exc


#: drops.csv columns that hold numbers (results, their diagnostics and the physical condition
#: fields; :data:`restitution.tables.DROPS`): a hand-edited cell that is not a number is reported by
#: :func:`checked_numbers`.
NUMERIC_DROP_COLUMNS = tables.DROPS.names(dtypes=("float", "int"))
#: Result columns a drops.csv of an older version (or edited by hand) may lack: read as NaN.
OPTIONAL_DROP_COLUMNS = ("e_n_err", "rupture_height_mm")


def checked_numbers(drops: pd.DataFrame, path: Path, error: type[Exception]) -> pd.DataFrame:
    """drops.csv with its numeric columns as numbers, the optional ones added as NaN.

    Parameters
    ----------
    drops : pandas.DataFrame
        As read from ``path``.
    path : Path
        The file, for the message.
    error : type of Exception
        Raised for a cell that is not a number (empty cells and "nan" are missing values).

    Returns
    -------
    pandas.DataFrame
    """
    drops = drops.copy()
    for column in NUMERIC_DROP_COLUMNS:
        if column not in drops.columns:
            continue
        numbers = pd.to_numeric(drops[column], errors="coerce")
        text = drops[column].astype(str).str.strip()
        bad = drops[column].notna() & numbers.isna() & ~text.str.lower().isin(["", "nan"])
        if bad.any():
            first = bad.idxmax()
            who = f" (video {drops.at[first, 'video']})" if "video" in drops.columns else ""
            raise error(f"{path}: column {column}: {drops.at[first, column]!r} in row {first + 2}{who} "
                        f"is not a number ({int(bad.sum())} such cell{'s' if bad.sum() > 1 else ''})")
        drops[column] = numbers
    for column in OPTIONAL_DROP_COLUMNS:
        if column not in drops.columns:
            drops[column] = math.nan
    return drops


def recorded_conditions(run_dir: Path, error: type[Exception]) -> list[str] | None:
    """The condition columns ``wetimpact process`` recorded in DIR/run.json.

    Parameters
    ----------
    run_dir : Path
        A results folder.
    error : type of Exception
        Raised, naming run.json, when the file is there but is not a run record.

    Returns
    -------
    list of str or None
        run.json's ``condition_columns``; None when DIR has no run.json or its run.json does
        not list them (a drops.csv made otherwise: :func:`restitution.tables.drop_conditions`
        then takes the conditions :data:`restitution.tables.DROPS` declares).
    """
    path = Path(run_dir) / "run.json"
    if not path.is_file():
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise error(f"{path}: not a readable run record ({exc})") from exc
    listed = info.get("condition_columns") if isinstance(info, dict) else None
    if listed is None:
        return None
    if not (isinstance(listed, list) and all(isinstance(c, str) for c in listed)):
        raise error(f"{path}: condition_columns is not a list of column names: {listed!r}")
    return listed


#: How a true cell of a results table reads back: pandas writes True / 1.0, a user may type
#: yes / 1 (compared lower-case, stripped).
_TRUE_CELLS = frozenset({"true", "1", "1.0", "yes"})


def parse_flag(value: Any) -> bool:
    """A boolean cell of a results table (e.g. ``stuck`` in drops.csv) as read back by pandas.

    Parameters
    ----------
    value : object
        A bool, a number, or a string such as "True", "1.0" or "yes"; NaN and empty are False.

    Returns
    -------
    bool
    """
    if isinstance(value, str):
        return value.strip().lower() in _TRUE_CELLS
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return False
    return bool(value)


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types: mappings and sequences recursively, NumPy scalars as
    Python numbers, NaN and infinities as None (JSON has neither), anything else as its text."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


#: bytes read per sampled block of a fingerprint, and blocks per file
_BLOCK = 4096
_BLOCKS_PER_FILE = 8
_BLOCKS_PER_IMAGE = 2


def content_digest(path: Path, blocks: int = _BLOCKS_PER_FILE) -> str:
    """A cheap digest of a file's content: SHA-256 of ``blocks`` blocks of 4 KiB spread evenly
    from its start to its end (the whole file when it is that small).

    An edit inside a sampled block is seen even when size and modification time are put
    back; one between the blocks of a larger file is not (the cost stays ~32 KiB a file).
    """
    digest = hashlib.sha256()
    with path.open("rb") as file:
        size = os.fstat(file.fileno()).st_size
        if size <= blocks * _BLOCK:
            digest.update(file.read())
        else:
            step = (size - _BLOCK) / (blocks - 1)
            for k in range(blocks):
                file.seek(round(k * step))
                digest.update(file.read(_BLOCK))
    return digest.hexdigest()


def _file_stamp(path: Path) -> list[Any] | None:
    """What identifies a file's content: path, size, modification time and a content digest;
    for an image folder the same for every file in it, in name order (two frames swapped
    change it)."""
    try:
        st = path.stat()
        if path.is_dir():
            entries = sorted(p for p in path.iterdir() if p.is_file())
            return [str(path.resolve()), [[p.name, p.stat().st_size, p.stat().st_mtime_ns,
                                           content_digest(p, _BLOCKS_PER_IMAGE)] for p in entries]]
        return [str(path.resolve()), st.st_size, st.st_mtime_ns, content_digest(path)]
    except OSError:
        return None


def input_key(recording: Path, settings: Mapping[str, Any]) -> str:
    """Hash of everything a recording's result depends on.

    Parameters
    ----------
    recording : Path
        The recording (file or image folder).
    settings : mapping
        JSON-able processing settings.

    Returns
    -------
    str
        Hex SHA-256 over the recording's, its sidecar's and ``experiment.json``'s stamps
        (path, size, mtime and a digest of sampled blocks, per frame file for an image
        folder), the settings and the package version.
    """
    recording = Path(recording)
    sidecar = recording.with_name(recording.name + ".json") if recording.is_dir() else recording.with_suffix(".json")
    payload = {
        "recording": _file_stamp(recording),
        "sidecar": _file_stamp(sidecar),
        "experiment": _file_stamp(recording.parent / "experiment.json"),
        "settings": jsonable(settings),
        "version": package_version(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


#: characters kept in names of output files; every other run becomes "_"
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def safe_name(text: str) -> str:
    """``text`` as a file name that stays where it is put: letters, digits, ``_ . -`` only,
    no leading dot (``..`` and hidden names), never empty, at most 120 characters."""
    name = _UNSAFE.sub("_", str(text)).lstrip(".")[:120]
    return name or "_"


def inside(root: Path, path: Path) -> Path:
    """``path``, checked to lie below the folder ``root`` once both are resolved.

    Raises
    ------
    ValueError
        ``path`` would be outside ``root`` (a name holding ``..`` or an absolute path).
    """
    if not Path(path).resolve().is_relative_to(Path(root).resolve()):
        raise ValueError(f"refusing to write {path}: it lies outside {root}")
    return Path(path)


def cache_path(out_dir: Path, video: str) -> Path:
    """Where the cached result of ``video`` lives in ``out_dir``."""
    return Path(out_dir) / CACHE_DIR / f"{video}.json"


#: key of a drops row (as :func:`restitution.batch.runner.process_one` returns it and the cache
#: keeps it) under which the condition fields of the recording's metadata stand, by name
CONDITIONS_KEY = "conditions"


def _with_nan(values: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (float("nan") if v is None else v) for k, v in values.items()}


def load_cached_row(out_dir: Path, video: str, key: str) -> dict[str, Any] | None:
    """The cached drops row of ``video`` if it was made from the same inputs (``key``), else None.

    Error rows are never reused (a failure may be transient or fixed by now), nor rows without
    their condition fields under :data:`CONDITIONS_KEY` (cached by an older version, which
    mixed them into the row: which of its keys were conditions is not known).
    """
    path = cache_path(out_dir, video)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    row = data.get("row")
    if (data.get("key") != key or not isinstance(row, dict) or row.get("status") != "ok"
            or not isinstance(row.get(CONDITIONS_KEY), dict)):
        return None
    return {**_with_nan(row), CONDITIONS_KEY: _with_nan(row[CONDITIONS_KEY])}


def store_cached_row(out_dir: Path, video: str, key: str, row: Mapping[str, Any]) -> Path:
    """Remember ``row`` of ``video`` under the input ``key``."""
    return write_json(cache_path(out_dir, video), {"key": key, "row": dict(row)})
