"""The results folder DIR of a batch run: its layout, its lock, and results swapped in whole.

A run never writes its per-drop outputs into their final place while it works: they go to
``DIR/.staging/<run id>/`` (same layout below it), and :func:`commit` moves them into place
together with the new ``drops.csv``, ``drops.parquet`` and ``run.json``. The commit first
writes a journal (``DIR/.commit.json``) listing every move and deletion, and the next run
finishes a journal that a crash left behind (:func:`finish_commit`), so DIR holds either
the previous run's results or the new ones, never half of each, whenever a run starts or
ends. One run at a time writes into DIR (:func:`locked`).
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import shutil
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from restitution.errors import ProcessError
from restitution.outputs import write_json

#: hidden sub-folder of DIR holding the outputs of runs not yet committed
STAGING_DIR = ".staging"
#: the commit journal in DIR while a commit is applied
JOURNAL = ".commit.json"
#: the lock file of DIR
LOCK_FILE = ".wetimpact.lock"
#: folders a run writes into, and the tables, relative to DIR
OUTPUT_FOLDERS = ("tracks", "figures", "figures/drops", "cache")
TABLES = ("drops.csv", "drops.parquet", "run.json")


def new_run_id() -> str:
    """A run id that sorts by start time: ``20261221T140301-3fa2c1``."""
    return f"{time.strftime('%Y%m%dT%H%M%S')}-{secrets.token_hex(3)}"


def staging_dir(out: Path, run_id: str) -> Path:
    """Where the run ``run_id`` writes its per-drop outputs until the commit."""
    return out / STAGING_DIR / run_id


def check_layout(out: Path) -> None:
    """Create DIR and its output folders, and make sure each can be written, before any work.

    Raises
    ------
    ProcessError
        DIR or one of its folders cannot be created or written (a file named ``tracks`` or
        ``cache`` in the way, a folder named ``drops.csv``, no permission).
    """
    for name in TABLES:
        if (out / name).is_dir():
            raise ProcessError(f"{out / name} is a folder: the {name} of the run goes there; "
                               "move it away or choose another --out")
    for folder in (out, *(out / name for name in OUTPUT_FOLDERS), out / STAGING_DIR):
        what = "the output folder " if folder == out else ""
        if folder.exists() and not folder.is_dir():
            raise ProcessError(f"{folder} is a file where the run writes a folder: move it away "
                               "or choose another --out")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ProcessError(f"cannot create {what}{folder}: {exc.strerror or exc}") from exc
        try:
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as exc:
            raise ProcessError(f"cannot write into {what}{folder}: {exc.strerror or exc}") from exc


@contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold DIR's lock while the block runs (released by the system if the process dies).

    Raises
    ------
    ProcessError
        Another process holds it (a second ``wetimpact process`` into the same DIR).
    """
    import fcntl

    path = out / LOCK_FILE
    with path.open("a+", encoding="utf-8") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES):
                raise ProcessError(f"cannot lock {path}: {exc.strerror or exc}") from exc
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            raise ProcessError(f"another wetimpact run (pid {holder}) is writing into {out}: "
                               "wait for it to end, or choose another --out") from exc
        handle.seek(0)
        handle.truncate()
        handle.write(str(os.getpid()))
        handle.flush()
        try:
            yield
        finally:
            handle.seek(0)
            handle.truncate()
            fcntl.flock(handle, fcntl.LOCK_UN)


def commit(out: Path, moves: Sequence[tuple[Path, Path]], deletions: Sequence[Path]) -> None:
    """Swap a run's results into DIR as one step that a crash cannot leave half done.

    Parameters
    ----------
    out : Path
        DIR.
    moves : sequence of (Path, Path)
        Staged files and their final places in DIR, applied in this order (the tables last:
        drops.csv is what readers look at).
    deletions : sequence of Path
        Files in DIR the run replaces with nothing (outputs of a recording that failed now).
    """
    journal = {"moves": [[str(a.relative_to(out)), str(b.relative_to(out))] for a, b in moves],
               "deletions": [str(p.relative_to(out)) for p in deletions]}
    write_json(out / JOURNAL, journal)
    _apply(out, journal)


def finish_commit(out: Path) -> bool:
    """Finish the commit a crash interrupted, if any (see :func:`commit`), and clear the
    staging folders.

    Returns
    -------
    bool
        Whether there was a commit to finish.
    """
    path = out / JOURNAL
    if not path.is_file():
        return False
    try:
        journal = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):  # written atomically: a damaged one is not a commit's
        path.unlink(missing_ok=True)
        return False
    _apply(out, journal)
    return True


def _apply(out: Path, journal: dict) -> None:
    """Delete, then move (a move already made is not made again), then drop the journal and
    every staging folder: what they held is in DIR now or was never committed."""
    for name in journal.get("deletions", []):
        (out / name).unlink(missing_ok=True)
    for source, target in journal.get("moves", []):
        if (out / source).is_file():
            (out / target).parent.mkdir(parents=True, exist_ok=True)
            os.replace(out / source, out / target)
    (out / JOURNAL).unlink(missing_ok=True)
    shutil.rmtree(out / STAGING_DIR, ignore_errors=True)
