"""The one definition of wetimpact's local process pools.

Used by :func:`simulate.sweep.map_impacts` (sweeps, sticking curves),
:func:`simulate.camera.drops.render_batch` (``jobs``) and
:class:`restitution.batch.executor.WorkerPool` (``--jobs N``). It lives in ``simulate`` because
imports flow one way (``restitution -> simulate``, never back); it is the project's own, not
part of the public API.

Start method: the platform's default, never forced. That is ``fork`` on Linux up to Python
3.13 (cheap: the workers inherit the imported modules), ``forkserver`` on Linux from Python
3.14, and ``spawn`` on macOS (where ``fork`` exists but system libraries are not safe in a
forked child) and Windows (no ``fork``). A program that chose one with
:func:`multiprocessing.set_start_method` gets that one. Under ``spawn`` and ``forkserver`` a
worker imports what it runs afresh: the functions sent to it must be module-level, and a
script that starts a pool needs the ``if __name__ == "__main__":`` guard.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def start_method() -> str:
    """The start method of the pools: the one the program set, else the platform's default.

    Asking does not fix the program's choice (a later :func:`multiprocessing.set_start_method`
    still works).
    """
    return multiprocessing.get_start_method(allow_none=True) or multiprocessing.get_all_start_methods()[0]


class ProcessPool(ProcessPoolExecutor):
    """A :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` processes started with
    :func:`start_method`.

    Parameters
    ----------
    workers : int
        Worker processes (>= 1).
    initializer : callable, optional
        Run in each worker when it starts, with ``initargs`` (module-level: it may be pickled).
    initargs : tuple

    Attributes
    ----------
    workers : int
    forked : bool
        The workers are forked from this process (they inherit its state: imported modules,
        thread limits, environment); else they start afresh and inherit only the environment.
    """

    def __init__(self, workers: int, *, initializer: Callable[..., Any] | None = None,
                 initargs: tuple[Any, ...] = ()) -> None:
        if workers < 1:
            raise ValueError(f"a process pool needs at least 1 worker, got {workers!r}")
        method = start_method()
        self.workers = workers
        self.forked = method == "fork"
        super().__init__(max_workers=workers, mp_context=multiprocessing.get_context(method),
                         initializer=initializer, initargs=initargs)
