"""One code path for running per-recording tasks: in this process, local processes, or a dask
cluster.

:func:`open_executor` gives a :class:`concurrent.futures.Executor` of one of three kinds, each
with the same two additions: ``window`` (tasks submitted ahead of the results taken: twice
the tasks that run at once) and ``abort()`` (stop now, for Ctrl-C). :func:`run_tasks`
submits through that interface and yields results as they finish, so the batch code
neither knows where its tasks run nor holds 10,000 futures.

- ``--jobs 1``: :class:`InlineExecutor` runs each task in the calling thread when it is
  submitted (Ctrl-C interrupts the task itself).
- ``--jobs N``: :class:`WorkerPool` processes. They ignore SIGINT (the parent stops them, at
  once, keeping what finished), exit by themselves when the parent dies (kill -9), and run
  OpenCV, BLAS and numexpr on one thread each.
- ``--scheduler ADDRESS``: :class:`ClusterExecutor` on a running dask scheduler. Reaching it
  is bounded (:data:`SCHEDULER_TIMEOUT_S`, also for a listener that never answers); every
  worker must run this wetimpact version and see the recordings and DIR; tasks run with one
  thread each for OpenCV, BLAS and numexpr; a scheduler lost mid-run is one clear error.
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait
from contextlib import contextmanager
from typing import Any

from tqdm import tqdm

from restitution.errors import ProcessError
from restitution.outputs import package_version
from simulate import _pool
from simulate._pool import ProcessPool

#: seconds to reach a dask scheduler and hear it answer (its own connect timeout waits for
#: ever on a listener that accepts and stays silent)
SCHEDULER_TIMEOUT_S = float(os.environ.get("WETIMPACT_SCHEDULER_TIMEOUT_S", "10"))
#: seconds a cancelled task waits for the client to notice that its scheduler is gone
LOST_GRACE_S = 2.0
#: seconds an aborted pool worker is given to end before it is killed
ABORT_WAIT_S = 1.0
#: seconds between a pool worker's checks that its parent is alive
PARENT_CHECK_S = 0.5
#: the thread-count variables of OpenMP, OpenBLAS, MKL and numexpr
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


class SchedulerLost(ProcessError):
    """The dask scheduler went away while tasks were running."""


#: signals that stop a batch as Ctrl-C does (a `kill`, a closed terminal)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def stop_on_signals() -> Iterator[list[int]]:
    """While the block runs, SIGTERM and SIGHUP stop it as Ctrl-C does (KeyboardInterrupt).

    Yields
    ------
    list of int
        Receives the numbers of the signals that arrived. Outside the main thread (where no
        handler can be set) it stays empty and the signals keep their handlers.
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def interrupt(signum: int, frame: Any) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, interrupt) for sig in STOP_SIGNALS}
    try:
        yield received
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def open_executor(*, jobs: int = 1, scheduler: str | None = None,
                  visible: Sequence[str] = ()) -> Iterator[Executor]:
    """Open the executor the tasks run on, and shut it down afterwards.

    Parameters
    ----------
    jobs : int
        Local worker processes (1: in this process). Ignored when ``scheduler`` is given.
    scheduler : str, optional
        Address of a running dask.distributed scheduler (``tcp://host:8786``, or an
        ``inproc://`` address of an in-process LocalCluster).
    visible : sequence of str
        Absolute paths every cluster worker must see (the recordings and DIR).

    Yields
    ------
    InlineExecutor, WorkerPool or ClusterExecutor

    Raises
    ------
    ProcessError
        ``jobs`` < 1, dask.distributed not installed, the scheduler cannot be reached in
        time, or a worker runs another version or cannot see a path of ``visible``.
    """
    executor: InlineExecutor | WorkerPool | ClusterExecutor
    if scheduler:
        executor = ClusterExecutor(scheduler, visible)
    elif jobs < 1:
        raise ProcessError(f"--jobs must be at least 1, got {jobs}")
    elif jobs == 1:
        executor = InlineExecutor()
    else:
        executor = WorkerPool(jobs)
    try:
        yield executor
    except BaseException:
        # Ctrl-C (or an error) while tasks are queued or running: stop them now; the results
        # collected so far are kept by the caller.
        executor.abort()
        raise
    finally:
        executor.shutdown(wait=True)


class InlineExecutor(Executor):
    """Runs each task in the calling thread at :meth:`submit` (``--jobs 1``)."""

    window = 1

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # reported through the future, as the other executors do
            future.set_exception(exc)
        return future

    def abort(self) -> None:
        """Nothing runs behind the caller's back: an interrupt has stopped it already."""


class WorkerPool(ProcessPool):
    """Local worker processes (``--jobs N``; see the module docstring), on the project's one
    process pool (:class:`simulate._pool.ProcessPool`: the platform's start method).

    Parameters
    ----------
    jobs : int
        Processes wanted; at most one per core is started.
    """

    def __init__(self, jobs: int) -> None:
        cores = os.cpu_count() or jobs
        workers = min(jobs, cores)
        self.window = 2 * workers
        self._restore_threads = limit_threads()  # forked workers inherit these limits
        own_limits = _pool.start_method() != "fork"
        super().__init__(workers, initializer=_start_pool_worker,
                         initargs=(os.getpid(), workers_decode_ahead(workers, cores), own_limits))

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        super().shutdown(wait=wait, cancel_futures=cancel_futures)
        if wait and self._restore_threads is not None:
            self._restore_threads()
            self._restore_threads = None

    def abort(self) -> None:
        """Drop the queued tasks and end the running ones at once (their partial outputs are
        never collected)."""
        # ProcessPoolExecutor has no public way to stop a running task before Python 3.14
        running = list((getattr(self, "_processes", None) or {}).values())
        super().shutdown(wait=False, cancel_futures=True)
        for process in running:
            process.terminate()
        for process in running:
            process.join(ABORT_WAIT_S)
            if process.is_alive():
                process.kill()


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


def _start_pool_worker(parent: int, decode_ahead: bool, own_limits: bool = False) -> None:
    """Set up one pool worker: Ctrl-C is its parent's to handle, it dies with its parent, and
    it decodes ahead as decided for the pool. A forked worker has its thread limits from the
    parent; one started afresh (spawn, forkserver: ``own_limits``) sets them itself."""
    from tracking.io import set_decode_ahead

    if own_limits:
        limit_threads()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in STOP_SIGNALS[1:]:  # the parent's handlers of a stop are not the worker's
        signal.signal(sig, signal.SIG_DFL)
    threading.Thread(target=_exit_with_parent, args=(parent,), name="parent-watch", daemon=True).start()
    set_decode_ahead(decode_ahead)


def _exit_with_parent(parent: int) -> None:
    """End this process once ``parent`` is gone (killed with -9, it cannot end its pool)."""
    while os.getppid() == parent:
        time.sleep(PARENT_CHECK_S)
    os._exit(1)


def limit_threads() -> Callable[[], None]:
    """One thread each for OpenCV, the BLAS and OpenMP libraries and numexpr in this process.

    Set in a pool's parent before it forks its workers (a forked child that changes an
    OpenBLAS or OpenCV thread pool its parent had running can hang on the pool's lock), and
    in each dask worker process before its first task.

    Returns
    -------
    callable
        Puts the previous thread counts back.
    """
    import sys

    import cv2
    from threadpoolctl import threadpool_limits

    environ = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))  # for libraries loaded from now on
    opencv = cv2.getNumThreads()
    cv2.setNumThreads(1)
    loaded = threadpool_limits(1)  # those loaded already
    numexpr = sys.modules.get("numexpr")
    numexpr_threads = numexpr.set_num_threads(1) if numexpr is not None else None

    def restore() -> None:
        for name, value in environ.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        cv2.setNumThreads(opencv)
        loaded.restore_original_limits()
        if numexpr is not None:
            numexpr.set_num_threads(numexpr_threads)

    return restore


_cluster_worker_limited = False


def _in_cluster_worker(func: Callable[..., Any], *args: Any) -> Any:
    """``func(*args)`` on a dask worker, its numerical libraries on one thread (set once per
    worker process, for good)."""
    global _cluster_worker_limited
    if not _cluster_worker_limited:
        limit_threads()
        _cluster_worker_limited = True
    return func(*args)


def _worker_report(paths: Sequence[str]) -> dict[str, Any]:
    """What a cluster worker runs and sees: its wetimpact version and the paths it lacks."""
    import socket

    return {"version": package_version(), "host": socket.gethostname(),
            "missing": [p for p in paths if not os.path.exists(p)]}


class ClusterExecutor(Executor):
    """Tasks on a dask.distributed cluster (see the module docstring).

    Parameters
    ----------
    scheduler : str
        Scheduler address.
    visible : sequence of str
        Absolute paths every worker must see.
    """

    def __init__(self, scheduler: str, visible: Sequence[str]) -> None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ProcessError("--scheduler needs dask.distributed: pip install 'wetimpact[dask]'") from exc
        self.scheduler = scheduler
        _check_address(scheduler)
        _quiet_distributed()
        _probe(scheduler)
        try:
            self._client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ProcessError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from exc
        try:
            self.window = 2 * max(sum(self._client.nthreads().values()), 1)
            self._check_workers(visible)
        except BaseException:
            self._client.close()
            raise
        self._executor = self._client.get_executor(pure=False)

    def _check_workers(self, visible: Sequence[str]) -> None:
        """Every worker runs this version and sees every path, or a ProcessError says which not."""
        ours = package_version()
        reports = self._client.run(_worker_report, list(visible))
        if not reports:
            raise ProcessError(f"the dask scheduler at {self.scheduler} has no workers")
        for worker, report in sorted(reports.items()):
            if report["version"] != ours:
                raise ProcessError(f"dask worker {worker} runs wetimpact {report['version']}, this "
                                   f"client {ours}: install the same version on every worker")
            if report["missing"]:
                missing = report["missing"]
                raise ProcessError(
                    f"dask worker {worker} (host {report['host']}) cannot see {missing[0]}"
                    + (f" and {len(missing) - 1} more path(s)" if len(missing) > 1 else "")
                    + ": the workers need the recordings and --out on a file system they share "
                      "with this machine, under the same absolute paths")

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        return self._executor.submit(_in_cluster_worker, fn, *args, **kwargs)

    def check(self, exc: BaseException) -> None:
        """Raise :class:`SchedulerLost` when ``exc`` of a task means the scheduler is gone (the
        client then cancels every task, and its status leaves "running" within a moment)."""
        if not isinstance(exc, CancelledError):
            return
        deadline = time.monotonic() + LOST_GRACE_S
        while self._client.status == "running" and time.monotonic() < deadline:
            time.sleep(0.05)
        if self._client.status != "running":
            raise SchedulerLost(f"lost the dask scheduler at {self.scheduler} mid-run (the client "
                                f"is {self._client.status})") from exc

    def abort(self) -> None:
        """Cancel the tasks not finished (best effort: the scheduler may be gone)."""
        if self._client.status == "running":
            self._executor.shutdown(wait=False)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._client.close(timeout=SCHEDULER_TIMEOUT_S)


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


def _probe(scheduler: str) -> None:
    """Ask a network scheduler who it is, within :data:`SCHEDULER_TIMEOUT_S` in all (dask's
    own handshake waits for ever on a listener that accepts and never answers)."""
    from distributed.comm import connect, parse_address

    if parse_address(scheduler)[0] not in ("tcp", "tls", "ws", "wss"):
        return

    async def identity() -> Any:
        comm = await connect(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        answer = asyncio.run(asyncio.wait_for(identity(), SCHEDULER_TIMEOUT_S))
    except (OSError, TimeoutError, asyncio.TimeoutError) as exc:
        raise ProcessError(f"no dask scheduler answered at {scheduler} within "
                           f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__}{': ' if str(exc) else ''}"
                           f"{exc}): is the address right and the scheduler running?") from exc
    except Exception as exc:  # anything else answering there (an HTTP server...) garbles the protocol
        raise ProcessError(f"what answers at {scheduler} is not a dask scheduler "
                           f"({type(exc).__name__}: {exc})") from exc
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise ProcessError(f"what answers at {scheduler} is not a dask scheduler ({str(answer)[:80]})")


def _quiet_distributed() -> None:
    """distributed logs its connection troubles with tracebacks on stderr: this command says
    in one line what went wrong instead."""
    for name in ["distributed", *logging.root.manager.loggerDict]:
        if name.split(".")[0] == "distributed":  # its loggers have levels of their own
            logging.getLogger(name).setLevel(logging.CRITICAL)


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

    At most ``executor.window`` calls are submitted ahead of the results taken.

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

    Raises
    ------
    SchedulerLost
        The cluster's scheduler went away (no task can finish any more).
    """
    window = getattr(executor, "window", 1)
    queue = iter(enumerate(arguments))
    pending: dict[Future, int] = {}
    disable = None if progress is None else not progress
    with tqdm(total=len(arguments), desc=description, unit="rec", disable=disable) as bar:
        while True:
            for index, args in queue:
                pending[executor.submit(func, *args)] = index
                if len(pending) >= window:
                    break
            if not pending:
                return
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                index = pending.pop(future)
                bar.update(1)
                try:
                    result = future.result()
                except Exception as exc:
                    if isinstance(executor, ClusterExecutor):
                        executor.check(exc)
                    if on_error is None:
                        raise
                    result = on_error(index, exc)
                yield index, result
