"""Benchmark: the whole chain at N = 100, 1,000 and 10,000 recordings.

The recordings are the 50 rendered drops of benchmarks/process_batch.py (paper case, 512 x 256
px, ~50 frames), hard-linked under N names (recording and sidecar), so N is limited by time, not
by rendering. For each N a fresh process (the "client") runs `wetimpact process --jobs J`,
`stats`, `compare` and `report` on its own results folder, each command in a process of its own
(the "client" of that command), and reports:

* wall time of each command (its own imports included, not the interpreter's start), and of
  `process` per recording;
* peak resident memory of each command's client, and of `process`'s largest worker;
* the size of the results folder, of report.html and of the report's gallery pages, and the most
  files any one folder of the results holds (which folders are sharded);
* the machine's 1-minute load average before, during (mean and largest, sampled every 5 s) and
  after the N.

Writes benchmarks/results/scale.{md,csv}; a size already measured is kept from the earlier run
unless measured again (``--sizes``), so N = 10,000 can run alone in the background:

    python benchmarks/scale.py --sizes 100 1000
    nohup python benchmarks/scale.py --sizes 10000 > /tmp/scale.log 2>&1 &

Each command imports the code afresh, so a checkout edited during the run would be measured half
old, half new; to measure one commit, run a copy of it (the compiled extensions copied beside
their sources) and copy benchmarks/results/scale.* back:

    git archive HEAD | tar -x -C /tmp/tree && cp tracking/*.so /tmp/tree/tracking/
    cd /tmp/tree && PYTHONPATH=. python benchmarks/scale.py --commit "$(git -C ~- rev-parse --short HEAD)" ...
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
DATA = Path(tempfile.gettempdir()) / "wetimpact_bench"
#: the commands run for every N, in order
COMMANDS = ("process", "stats", "compare", "report")
COLUMNS = ("n", "figures", "jobs", *(f"{c}_s" for c in COMMANDS), "process_ms_per_recording",
           *(f"{c}_rss_mb" for c in COMMANDS), "worker_rss_mb", "output_mb", "report_kb", "gallery_pages",
           "gallery_mb", "max_folder_files", "max_folder", "n_ok", "commit", "load_before", "load_mean", "load_max",
           "load_after")
#: seconds between two samples of the load average during a size's run
LOAD_SAMPLE_S = 5.0


def _linked_recordings(sources: list[Path], n: int, folder: Path) -> list[Path]:
    """``n`` recordings in ``folder``: hard links to ``sources`` (and their sidecars) in turn."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    made = []
    for i in range(n):
        source = sources[i % len(sources)]
        target = folder / f"rec_{i:05d}{source.suffix}"
        os.link(source, target)
        os.link(source.with_suffix(".json"), target.with_suffix(".json"))
        made.append(target)
    return made


def _command_here(args: list[str]) -> dict:
    """Run one `wetimpact` command in this process: its wall time, peak memory and exit status
    (a failed recording makes `process` exit 1)."""
    from restitution.cli import main

    start = time.perf_counter()
    try:
        status = main.main(args, standalone_mode=False) or 0
    except SystemExit as exc:
        status = exc.code or 0
    return {"wall_s": time.perf_counter() - start, "status": status,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "worker_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}


def _command(*args: str) -> dict:
    """One `wetimpact` command in a fresh process (see :func:`_command_here`); any but `process`
    must succeed (`process` exits 1 when a recording failed, which the table counts)."""
    done = subprocess.run([sys.executable, __file__, "--command", *args], check=False, capture_output=True, text=True)
    run = json.loads(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else {}
    if not run or (run["status"] and args[0] != "process"):
        raise RuntimeError(f"wetimpact {' '.join(args)} failed:\n{done.stderr}")
    return run


def _folder_bytes(folder: Path) -> int:
    return sum((Path(root) / name).stat().st_size for root, _, names in os.walk(folder) for name in names)


def _fullest_folder(folder: Path) -> tuple[int, str]:
    """The most files (not folders) one folder below ``folder`` holds, and that folder (relative)."""
    count, name = max((len(names), Path(root)) for root, _, names in os.walk(folder))
    return count, name.relative_to(folder).as_posix()


@contextlib.contextmanager
def _load_samples() -> Iterator[list[float]]:
    """The 1-minute load average every :data:`LOAD_SAMPLE_S` s while in its ``with`` block."""
    samples: list[float] = []
    stop = threading.Event()

    def sample() -> None:
        while not stop.wait(LOAD_SAMPLE_S):
            samples.append(os.getloadavg()[0])

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        yield samples
    finally:
        stop.set()
        thread.join()


def _checkout_commit() -> str:
    """This checkout's commit, with ``+`` when tracked files differ from it; ``?`` outside git."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(HERE), *args], check=False, capture_output=True, text=True).stdout.strip()

    commit = git("rev-parse", "--short", "HEAD")
    return commit + ("+" if git("status", "--porcelain", "--untracked-files=no") else "") if commit else "?"


def _measure(n: int, jobs: int, figures: bool, work: Path, commit: str) -> dict:
    """One N: the row of the table (``commit``: the code measured)."""
    sys.path.insert(0, str(HERE))
    from process_batch import _render

    load_before = os.getloadavg()[0]
    recordings = _linked_recordings(_render(50), n, work / "recordings")
    out = work / "results"
    shutil.rmtree(out, ignore_errors=True)
    flags = [] if figures else ["--no-figures"]
    with _load_samples() as load:
        runs = {
            "process": _command("process", str(work / "recordings"), "--out", str(out), "--jobs", str(jobs),
                                "--no-progress", *flags),
            "stats": _command("stats", str(out), *flags),
            "compare": _command("compare", str(out), "--no-progress", *flags),
            "report": _command("report", str(out)),
        }
    gallery = sorted((out / "report_drops").glob("*.html"))
    drops = pd.read_csv(out / "drops.csv")
    most_files, fullest = _fullest_folder(out)
    during = load or [os.getloadavg()[0]]
    return {
        "n": n, "figures": figures, "jobs": jobs, **{f"{c}_s": runs[c]["wall_s"] for c in COMMANDS},
        "process_ms_per_recording": 1e3 * runs["process"]["wall_s"] / len(recordings),
        **{f"{c}_rss_mb": runs[c]["rss_mb"] for c in COMMANDS},
        "worker_rss_mb": runs["process"]["worker_rss_mb"],
        "output_mb": _folder_bytes(out) / 1e6, "report_kb": (out / "report.html").stat().st_size / 1e3,
        "gallery_pages": len(gallery), "gallery_mb": sum(p.stat().st_size for p in gallery) / 1e6,
        "max_folder_files": most_files, "max_folder": fullest, "n_ok": int((drops["status"] == "ok").sum()), "commit": commit,
        "load_before": load_before, "load_mean": sum(during) / len(during), "load_max": max(during),
        "load_after": os.getloadavg()[0],
    }


#: the quantities of the growth table: column, what it is, its unit, the unit of its change per
#: added recording and that unit in the column's
GROWTH = (
    ("process_s", "process (s)", "ms", 1e3), ("process_ms_per_recording", "process, ms / recording", "", 0.0),
    ("stats_s", "stats (s)", "ms", 1e3), ("compare_s", "compare (s)", "ms", 1e3),
    ("report_s", "report (s)", "ms", 1e3),
    *((f"{c}_rss_mb", f"peak RSS {c} (MB)", "kB", 1e3) for c in COMMANDS),
    ("worker_rss_mb", "peak RSS largest worker (MB)", "kB", 1e3), ("output_mb", "output (MB)", "kB", 1e3),
    ("report_kb", "report.html (kB)", "kB", 1.0), ("gallery_mb", "gallery pages (MB)", "kB", 1e3),
)

#: what the table says, written under it (the measured rows are the evidence)
NOTES = (
    "How cost grows with N (p: the slope on log-log axes, 1 linear, 0 constant):",
    "",
    ("* time: `process` is linear in N but for its start (imports, the worker pool: a few seconds, "
     "which is part of why 100 recordings cost more per recording than 10,000); beyond that its ms "
     "per recording follows the machine's load (column 'load': other engineers' tests and builds "
     "shared the 2 cores, a mean load of 5.6-6.1 in these runs), not N. `stats`, `compare` and "
     "`report` are a start of a few seconds (imports; one simulation per condition in `compare`) "
     "plus well under a millisecond per drop (reading drops.csv; the gallery pages)."),
    ("* memory: every command's peak RSS is its start (Python, NumPy, pandas, OpenCV, matplotlib: "
     "150-205 MB) plus a part linear in the drops, so it grows far slower than N (p well below 1) "
     "but does grow, by a few kB a drop: `process`'s client keeps per recording only its row's "
     "place in the row journal on disk, its files and folder, and lays drops.csv out 2000 rows at "
     "a time (restitution/batch/runner.py; the run before the journal, at 590ce9b, grew by 17 kB "
     "a recording), what holds the rest is not measured here; `report` holds drops.csv and each "
     "drop's figure paths (40 MB of Python objects at 10,000 drops, tracemalloc), `stats` and "
     "`compare` hold drops.csv. The bootstrap of `stats` is drawn in blocks of 4 MB "
     "(restitution/condition/stats.py; its single 4000 x n draw took 64 kB a drop: one call on "
     "10,000 values peaked at 714 MB RSS, in blocks at 107 MB, from 103 MB before it). The "
     "largest worker grows by about 1 kB a recording."),
    ("* output: linear (track table, two figures and a cache entry per recording). report.html "
     "does not grow with N (at most 500 failed and 500 warned recordings listed, run.json's lists "
     "cut at 20 items, no per-drop content; it had grown by 55 bytes a recording with run.json's "
     "list of recordings, to 827 kB at 10,000 at 590ce9b); the gallery pages, 100 drops a page, "
     "grow by about 1 kB a drop."),
    ("* folders: figures/drops/ is sharded into 256 folders by a hash of the video name; tracks/ "
     "and cache/ are not and hold one file per recording (column 'fullest folder')."),
)


def _number(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 1e3 else f"{value:.0f}"


def _growth_table(rows: pd.DataFrame) -> list[str]:
    """How each cost grows with N (the rows with figures): its value per N, and between the two
    largest N its change per added recording and its exponent p (cost ~ N^p; none where the cost
    is 0 at one of them)."""
    rows = rows[rows["figures"].astype(bool)].sort_values("n")
    if len(rows) < 2:
        return []
    low, high = rows.iloc[-2], rows.iloc[-1]
    lines = [(f"How each cost grows with N (recordings with figures; the change per added recording and the "
             f"exponent p, cost ~ N^p, between N = {low.n} and N = {high.n}):"), "",
             "| quantity | " + " | ".join(f"N = {n}" for n in rows["n"]) + " | change per added recording | p |",
             "| --- | " + "---: | " * len(rows) + "---: | ---: |"]
    for column, name, unit, scale in GROWTH:
        slope = f"{scale * (high[column] - low[column]) / (high.n - low.n):+.3g} {unit}" if unit else ""
        exponent = (f"{math.log(high[column] / low[column]) / math.log(high.n / low.n):.2f}"
                    if low[column] > 0 and high[column] > 0 else "")
        lines.append(f"| {name} | " + " | ".join(_number(v) for v in rows[column]) + f" | {slope} | {exponent} |")
    return lines


def _write(rows: pd.DataFrame) -> None:
    RESULTS.mkdir(exist_ok=True)
    rows.to_csv(RESULTS / "scale.csv", index=False)
    lines = [
        "# scale benchmark: the whole chain at N = 100, 1,000, 10,000 recordings",
        "",
        ("The 50 drops of benchmarks/process_batch.py (paper case, 512 x 256 px, ~50 frames) hard-linked "
        "under N names; for each N `wetimpact process DIR --jobs J` (figures as in the column), `stats`, "
        "`compare`, `report`, each command in a fresh process whose wall time (after the interpreter's "
        "start) and peak RSS are given. 2-core machine shared with other work: the 1-minute load "
        "average before / mean (largest) during / after each N is in the table. "
        "Command: `python benchmarks/scale.py --sizes ...`."),
        "",
        ("| N | figures | jobs | process (s) | ms / recording | stats (s) | compare (s) | report (s) | "
        "peak RSS process / stats / compare / report (MB) | largest worker (MB) | output (MB) | "
        "report.html (kB) | gallery pages | gallery (MB) | fullest folder (files) | ok | commit | load |"),
        ("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- "
        "| ---: | --- | --- |"),
        *[f"| {r.n} | {'yes' if r.figures else 'no'} | {r.jobs} | {r.process_s:.1f} | "
          f"{r.process_ms_per_recording:.1f} | {r.stats_s:.2f} | {r.compare_s:.2f} | {r.report_s:.2f} | "
          f"{r.process_rss_mb:.0f} / {r.stats_rss_mb:.0f} / {r.compare_rss_mb:.0f} / {r.report_rss_mb:.0f} | "
          f"{r.worker_rss_mb:.0f} | {r.output_mb:.0f} | {r.report_kb:.0f} | {r.gallery_pages} | "
          f"{r.gallery_mb:.1f} | {r.max_folder}/ ({int(r.max_folder_files)}) | {r.n_ok} | {r.commit} | "
          f"{r.load_before:.1f} / {r.load_mean:.1f} ({r.load_max:.1f}) / {r.load_after:.1f} |"
          for r in rows.itertuples()],
        "",
        *_growth_table(rows),
        "",
        *NOTES,
    ]
    (RESULTS / "scale.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--work", type=Path, default=DATA / "scale", help="folder for the linked recordings and results")
    parser.add_argument("--commit", help="the commit of the code measured, for a copy outside git (git archive); "
                        "default: this checkout's")
    parser.add_argument("--table-only", action="store_true", help="rewrite scale.md from scale.csv, measuring nothing")
    parser.add_argument("--command", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)  # internal: one command
    args = parser.parse_args()
    if args.command:
        print(json.dumps(_command_here(args.command)))
        return
    if args.table_only:
        _write(pd.read_csv(RESULTS / "scale.csv"))
        return
    old = pd.read_csv(RESULTS / "scale.csv") if (RESULTS / "scale.csv").is_file() else pd.DataFrame(columns=COLUMNS)
    old = old[[c for c in COLUMNS if c in old.columns]] if set(COLUMNS) <= set(old.columns) else old.iloc[0:0]
    rows = []
    for n in args.sizes:
        rows.append(_measure(n, args.jobs, not args.no_figures, args.work / str(n), args.commit or _checkout_commit()))
        shutil.rmtree(args.work / str(n), ignore_errors=True)
    new = pd.DataFrame(rows, columns=COLUMNS)
    kept = old[~old.set_index(["n", "figures"]).index.isin(new.set_index(["n", "figures"]).index)]
    _write(pd.concat([kept, new]).sort_values(["figures", "n"]).reset_index(drop=True))


if __name__ == "__main__":
    main()
