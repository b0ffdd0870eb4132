"""One code path for running per-recording tasks: local processes or a dask.distributed cluster.

Both back-ends are :class:`concurrent.futures.Executor` objects: a
:class:`~concurrent.futures.ProcessPoolExecutor` (``--jobs N``), a one-thread pool
(``--jobs 1``) or the executor view of a :class:`distributed.Client`
(``--scheduler ADDRESS``). :func:`run_tasks` submits and collects through that single
interface, so the batch code does not know where its tasks run.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any

from tqdm import tqdm

from restitution.errors import ProcessError

#: seconds to wait for a dask scheduler to answer
SCHEDULER_TIMEOUT_S = 10.0


@contextmanager
def open_executor(*, jobs: int = 1, scheduler: str | None = None) -> Iterator[Executor]:
    """Open the executor the tasks run on, and shut it down afterwards.

    Parameters
    ----------
    jobs : int
        Local worker processes (1: a single worker thread in this process). Ignored when
        ``scheduler`` is given.
    scheduler : str, optional
        Address of a running dask.distributed scheduler (``tcp://host:8786``, or an
        ``inproc://`` address of an in-process LocalCluster).

    Yields
    ------
    concurrent.futures.Executor

    Raises
    ------
    ProcessError
        ``jobs`` < 1, dask.distributed not installed, or the scheduler cannot be reached.
    """
    if scheduler:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ProcessError(
                "--scheduler needs dask.distributed: pip install 'wetimpact[dask]'"
            ) from exc
        _check_address(scheduler)
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ProcessError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from exc
        try:
            yield client.get_executor(pure=False)
        finally:
            client.close()
        return
    if jobs < 1:
        raise ProcessError(f"--jobs must be at least 1, got {jobs}")
    pool: Executor
    if jobs == 1:
        pool = ThreadPoolExecutor(max_workers=1)
    else:
        from tracking.io import set_decode_ahead

        cores = os.cpu_count() or jobs
        workers = min(jobs, cores)
        pool = ProcessPoolExecutor(max_workers=workers, initializer=set_decode_ahead,
                                   initargs=(workers_decode_ahead(workers, cores),))
    try:
        yield pool
    except BaseException:
        # Ctrl-C (or an error) while tasks are queued: they are dropped, only the running
        # ones finish (the results collected so far are kept by the caller), instead of the
        # whole queue running on behind an interrupted command.
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)


def workers_decode_ahead(workers: int, cores: int) -> bool:
    """Whether the worker processes decode their videos ahead on a second thread each: only
    where that thread finds a free core. Where the workers already keep every core busy it
    only costs hand-overs (benchmarks/results/process_batch.md: the 50-drop batch with
    ``--jobs 2`` on 2 cores, with and without).

    Parameters
    ----------
    workers, cores : int
        Worker processes, and the machine's cores.

    Returns
    -------
    bool
    """
    return 2 * workers <= cores


def _check_address(scheduler: str) -> None:
    """Reject a network address without host and port before dask tries it (a Client built on
    one fails slowly and leaves a traceback behind at exit)."""
    from distributed.comm import get_address_host_port, parse_address

    try:
        if parse_address(scheduler)[0] in ("tcp", "tls", "ws", "wss"):
            get_address_host_port(scheduler)
    except ValueError as exc:
        raise ProcessError(f"--scheduler {scheduler!r} is not a scheduler address like "
                           f"tcp://host:8786 ({exc})") from exc


def run_tasks(
    func: Callable[..., Any],
    arguments: Sequence[tuple[Any, ...]],
    *,
    executor: Executor,
    progress: bool | None = False,
    description: str = "recordings",
    on_error: Callable[[int, BaseException], Any] | None = None,
) -> Iterator[tuple[int, Any]]:
    """Run ``func(*args)`` for every ``args`` in ``arguments`` and yield results as they finish.

    Parameters
    ----------
    func : callable
        A module-level function (it must pickle for process and cluster workers). It should
        report failures in its return value; an exception it raises (or a worker process
        that died under it) is re-raised here, unless ``on_error`` is given.
    arguments : sequence of tuple
        Positional arguments of each call.
    executor : concurrent.futures.Executor
        From :func:`open_executor`.
    progress : bool or None
        Show a tqdm progress bar on stderr; None: only when stderr is a terminal.
    description : str
        Label of the progress bar.
    on_error : callable, optional
        ``on_error(index, exception)`` gives the result of a call that raised, so one
        crashed task does not end the others.

    Yields
    ------
    (int, object)
        Index into ``arguments`` and the call's return value, in completion order.
    """
    futures = {executor.submit(func, *args): i for i, args in enumerate(arguments)}
    disable = None if progress is None else not progress
    with tqdm(total=len(futures), desc=description, unit="rec", disable=disable) as bar:
        for future in as_completed(futures):
            bar.update(1)
            index = futures[future]
            try:
                result = future.result()
            except Exception as exc:
                if on_error is None:
                    raise
                result = on_error(index, exc)
            yield index, result
