"""`process --scheduler` on a real cluster started as separate processes (`dask scheduler`,
`dask worker` in another folder, free localhost ports), and on schedulers that are not there
(issue 12 item 6, issue 14): relative paths, a worker that cannot see the files, another
version on a worker, a silent listener, an HTTP server, a scheduler killed mid-run."""

from __future__ import annotations

import http.server
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from test_e2e_reliability_signals import wait_for_results
from test_e2e_reliability_values import recording_copies

distributed = pytest.importorskip("distributed")

#: the connect timeout given to the commands here (the default is 10 s)
TIMEOUT_S = 2
#: columns that differ between two runs of the same inputs
RUN_COLUMNS = ["elapsed_s"]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wetimpact(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**__import__("os").environ, "WETIMPACT_SCHEDULER_TIMEOUT_S": str(TIMEOUT_S)}
    return subprocess.run([sys.executable, "-c", "from restitution.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)


class Cluster:
    """A `dask scheduler` and its `dask worker` processes, started in ``folder``."""

    def __init__(self, folder: Path, workers: int, worker_prefix: list[str] | None = None,
                 worker_args: list[str] | None = None) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.address = f"tcp://127.0.0.1:{free_port()}"
        dask = [sys.executable, "-m", "dask"]
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": folder}
        self.scheduler = subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port",
                                           self.address.rsplit(":", 1)[1], "--no-dashboard",
                                           "--dashboard-address", ":0"], **quiet)  # its HTTP server: any port
        self.workers = [subprocess.Popen([*(worker_prefix or []), *dask, "worker", self.address,
                                          "--nthreads", "1", "--no-dashboard", "--no-nanny",
                                          *(worker_args or [])], **quiet) for _ in range(workers)]
        with distributed.Client(self.address, timeout=60, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=60)

    def close(self) -> None:
        for proc in (*self.workers, self.scheduler):
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    running = Cluster(tmp_path_factory.mktemp("cluster_cwd"), workers=2)
    yield running
    running.close()


def test_process_on_a_real_cluster_from_another_folder_equals_the_jobs_run(
        cluster: Cluster, project_root: Path, tmp_path: Path) -> None:
    # relative paths failed 3 of 3 ("no such file or folder"): the workers run elsewhere
    here = tmp_path / "lab"
    recording_copies(project_root, here / "rec", 4)
    on_cluster = wetimpact("process", "rec", "--out", "res", "--scheduler", cluster.address,
                           "--no-progress", cwd=here)
    assert on_cluster.returncode == 0, on_cluster.stderr
    assert on_cluster.stderr == ""
    local = wetimpact("process", "rec", "--out", "res_jobs", "--jobs", "2", "--no-progress", cwd=here)
    assert local.returncode == 0, local.stderr
    remote = pd.read_csv(here / "res" / "drops.csv").drop(columns=RUN_COLUMNS)
    jobs = pd.read_csv(here / "res_jobs" / "drops.csv").drop(columns=RUN_COLUMNS)
    pd.testing.assert_frame_equal(remote, jobs)
    assert (remote["status"] == "ok").all()
    assert all((here / "res" / f).is_file() for f in remote["track_file"])


def test_the_workers_run_one_thread_per_numerical_library(cluster: Cluster) -> None:
    import operator
    import os

    import cv2
    import threadpoolctl

    from restitution.batch.executor import ClusterExecutor, run_tasks

    executor = ClusterExecutor(cluster.address, [])
    try:  # a task on each worker first: the limits are set before a worker's first task
        assert sorted(r for _, r in run_tasks(operator.mul, [(i, 2) for i in range(8)],
                                               executor=executor)) == list(range(0, 16, 2))
    finally:
        executor.shutdown()
    with distributed.Client(cluster.address, timeout=30, set_as_default=False) as client:
        opencv = client.run(cv2.getNumThreads)
        blas = client.run(threadpoolctl.threadpool_info)
        numexpr = client.run(os.getenv, "NUMEXPR_NUM_THREADS")
    assert len(opencv) == 2 and set(opencv.values()) == {1}
    assert all(lib["num_threads"] == 1 for libs in blas.values() for lib in libs)
    assert set(numexpr.values()) == {"1"}


def _process_one_on(cluster: Cluster, project_root: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """`process` of one recording in tmp_path/rec on ``cluster``, which is closed after."""
    recording_copies(project_root, tmp_path / "rec", 1)
    try:
        return wetimpact("process", str(tmp_path / "rec"), "--out", str(tmp_path / "res"),
                         "--scheduler", cluster.address, "--no-progress")
    finally:
        cluster.close()


def test_a_worker_that_cannot_see_the_recordings_is_named(project_root: Path, tmp_path: Path) -> None:
    if shutil.which("unshare") is None or subprocess.run(
            ["unshare", "-m", "true"], capture_output=True).returncode != 0:
        pytest.skip("needs `unshare -m` to give a worker a view without the test's files")
    hidden = ["unshare", "-m", "sh", "-c", f'mount -t tmpfs none "{tmp_path}" && exec "$0" "$@"']
    outcome = _process_one_on(Cluster(tmp_path / "cwd_elsewhere", workers=1, worker_prefix=hidden),
                              project_root, tmp_path)
    assert outcome.returncode == 1
    assert "cannot see" in outcome.stderr and "the same absolute paths" in outcome.stderr
    assert "Traceback" not in outcome.stderr and len(outcome.stderr.strip().splitlines()) == 1


def test_a_worker_of_another_version_is_refused(project_root: Path, tmp_path: Path) -> None:
    preload = tmp_path / "other_version.py"
    preload.write_text("import restitution.batch.executor\n"
                       "restitution.batch.executor.package_version = lambda: '0.0.0+other'\n")
    outcome = _process_one_on(Cluster(tmp_path / "cwd", workers=1, worker_args=["--preload", str(preload)]),
                              project_root, tmp_path)
    assert outcome.returncode == 1
    assert "runs wetimpact 0.0.0+other" in outcome.stderr and "same version" in outcome.stderr


@pytest.fixture()
def silent_listener() -> Iterator[str]:
    """A TCP listener that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted: list[socket.socket] = []
    thread = threading.Thread(target=lambda: [accepted.append(server.accept()[0]) for _ in range(8)],
                              daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    for sock in (*accepted, server):
        sock.close()


@pytest.fixture()
def http_server() -> Iterator[str]:
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize("where", ["silent_listener", "http_server", "nobody"])
def test_a_scheduler_that_is_not_there_ends_in_bounded_time_with_one_line(
        where: str, request: pytest.FixtureRequest, project_root: Path, tmp_path: Path) -> None:
    # both hung for ever
    address = f"tcp://127.0.0.1:{free_port()}" if where == "nobody" else request.getfixturevalue(where)
    recording_copies(project_root, tmp_path / "rec", 1)
    started = time.monotonic()
    outcome = wetimpact("process", str(tmp_path / "rec"), "--out", str(tmp_path / "res"),
                        "--scheduler", address, "--no-progress", timeout=60)
    took = time.monotonic() - started
    assert outcome.returncode == 1
    # A bound, not a speed: the timeout plus the start-up of a fresh `wetimpact` process and its
    # imports, which take several seconds on a loaded 2-core machine (12 s seen under load 5).
    assert took < TIMEOUT_S + 25, f"took {took:.1f} s"
    lines = outcome.stderr.strip().splitlines()
    assert len(lines) == 1 and address in lines[0] and "Traceback" not in outcome.stderr, outcome.stderr
    assert not (tmp_path / "res" / "drops.csv").exists()


def test_a_scheduler_killed_mid_run_is_said_once_and_the_finished_are_kept(
        project_root: Path, tmp_path: Path) -> None:
    recording_copies(project_root, tmp_path / "rec", 6)
    doomed = Cluster(tmp_path / "cwd", workers=1)
    out = tmp_path / "res"
    command = [sys.executable, "-c", "from restitution.cli import main; main()", "process",
               str(tmp_path / "rec"), "--out", str(out), "--scheduler", doomed.address,
               "--no-progress", "--no-figures"]
    env = {**__import__("os").environ, "WETIMPACT_SCHEDULER_TIMEOUT_S": str(TIMEOUT_S)}
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        wait_for_results(out, 1, proc)
        doomed.scheduler.kill()
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        doomed.close()
    assert proc.returncode == 1
    assert "lost the dask scheduler" in stderr and "Traceback" not in stderr
    assert "a native crash" not in stderr and "re-run to finish" in stderr
    finished = pd.read_csv(out / "drops.csv")
    assert 1 <= len(finished) < 6 and (finished["status"] == "ok").all()
    again = wetimpact("process", str(tmp_path / "rec"), "--out", str(out), "--no-progress",
                      "--no-figures", "-j", "2")
    assert again.returncode == 0 and f"{len(finished)} unchanged and skipped" in again.stdout


def _pool_thread_counts() -> tuple[int, int, str]:
    import os

    import cv2
    from threadpoolctl import threadpool_info

    return (cv2.getNumThreads(), max((lib["num_threads"] for lib in threadpool_info()), default=1),
            os.getenv("NUMEXPR_NUM_THREADS", ""))


def test_jobs_workers_run_one_thread_per_numerical_library_and_the_parent_gets_its_own_back() -> None:
    import cv2

    from restitution.batch.executor import open_executor, run_tasks

    before = cv2.getNumThreads()
    with open_executor(jobs=2) as executor:
        counts = [r for _, r in run_tasks(_pool_thread_counts, [()] * 4, executor=executor)]
    assert counts == [(1, 1, "1")] * 4
    assert cv2.getNumThreads() == before


def test_no_more_than_a_window_of_tasks_is_submitted_ahead() -> None:
    # all 10,000 futures were submitted at once
    from concurrent.futures import ThreadPoolExecutor

    from restitution.batch.executor import run_tasks

    class Watched(ThreadPoolExecutor):
        window = 4

        def __init__(self) -> None:
            super().__init__(max_workers=2)
            self.ahead = self.most = 0

        def submit(self, fn, /, *args, **kwargs):
            self.ahead += 1
            self.most = max(self.most, self.ahead)
            return super().submit(fn, *args, **kwargs)

    with Watched() as executor:
        results = []
        for _, result in run_tasks(time.sleep, [(0.01,)] * 40, executor=executor):
            executor.ahead -= 1
            results.append(result)
    assert len(results) == 40 and executor.most == 4
