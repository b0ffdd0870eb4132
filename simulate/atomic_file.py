"""Files written whole or not at all: a reader (or a crash) never sees half a file.

Here, below everything that writes results, because the simulator's sweep figures need it as
much as restitution's tables and figures (simulate imports nothing of restitution);
:mod:`restitution.outputs` builds its writers on it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills a temporary file, then it replaces ``path``.

    Parameters
    ----------
    path : Path
        Destination; its folder is created when missing.
    write : callable
        Called with the temporary path (same folder, same suffix) to write the content.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        # mkstemp creates 0600; give the file the mode an ordinary open() would have
        os.chmod(tmp, 0o666 & ~_current_umask())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
