"""Benchmark: the whole chain at N = 100, 1,000 and 10,000 recordings.

The recordings are the 50 rendered drops of benchmarks/process_batch.py (paper case, 512 x 256
px, ~50 frames), hard-linked under N names (recording and sidecar), so N is limited by time, not
by rendering. For each N a fresh process (the "client") runs `wetimpact process --jobs J`,
`stats`, `compare` and `report` on its own results folder, each command in a process of its own
(the "client" of that command), and reports:

* wall time of each command (its own imports included, not the interpreter's start), and of
  `process` per recording;
* peak resident memory of each command's client, and of `process`'s largest worker;
* the size of the results folder, of report.html and of the report's gallery pages.

Writes benchmarks/results/scale.{md,csv}; a size already measured is kept from the earlier run
unless measured again (``--sizes``), so N = 10,000 can run alone in the background:

    python benchmarks/scale.py --sizes 100 1000
    nohup python benchmarks/scale.py --sizes 10000 > /tmp/scale.log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
DATA = Path(tempfile.gettempdir()) / "wetimpact_bench"
#: the commands run for every N, in order
COMMANDS = ("process", "stats", "compare", "report")
COLUMNS = ("n", "figures", "jobs", *(f"{c}_s" for c in COMMANDS), "process_ms_per_recording",
           *(f"{c}_rss_mb" for c in COMMANDS), "worker_rss_mb", "output_mb", "report_kb", "gallery_pages",
           "gallery_mb", "n_ok", "load_before", "load_after")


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
    """Run one `wetimpact` command in this process: its wall time and peak memory (its exit
    status is ignored: a failed recording makes `process` exit 1)."""
    from restitution.cli import main

    start = time.perf_counter()
    try:
        main.main(args, standalone_mode=False)
    except SystemExit:
        pass
    return {"wall_s": time.perf_counter() - start,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "worker_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}


def _command(*args: str) -> dict:
    """One `wetimpact` command in a fresh process (see :func:`_command_here`)."""
    done = subprocess.run([sys.executable, __file__, "--command", *args], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _folder_bytes(folder: Path) -> int:
    return sum((Path(root) / name).stat().st_size for root, _, names in os.walk(folder) for name in names)


def _measure(n: int, jobs: int, figures: bool, work: Path) -> dict:
    """One N: the row of the table."""
    sys.path.insert(0, str(HERE))
    from process_batch import _render

    load_before = os.getloadavg()[0]
    recordings = _linked_recordings(_render(50), n, work / "recordings")
    out = work / "results"
    shutil.rmtree(out, ignore_errors=True)
    flags = [] if figures else ["--no-figures"]
    runs = {
        "process": _command("process", str(work / "recordings"), "--out", str(out), "--jobs", str(jobs),
                            "--no-progress", *flags),
        "stats": _command("stats", str(out), *flags),
        "compare": _command("compare", str(out), "--no-progress", *flags),
        "report": _command("report", str(out)),
    }
    gallery = sorted((out / "report_drops").glob("*.html"))
    drops = pd.read_csv(out / "drops.csv")
    return {
        "n": n, "figures": figures, "jobs": jobs, **{f"{c}_s": runs[c]["wall_s"] for c in COMMANDS},
        "process_ms_per_recording": 1e3 * runs["process"]["wall_s"] / len(recordings),
        **{f"{c}_rss_mb": runs[c]["rss_mb"] for c in COMMANDS},
        "worker_rss_mb": runs["process"]["worker_rss_mb"],
        "output_mb": _folder_bytes(out) / 1e6, "report_kb": (out / "report.html").stat().st_size / 1e3,
        "gallery_pages": len(gallery), "gallery_mb": sum(p.stat().st_size for p in gallery) / 1e6,
        "n_ok": int((drops["status"] == "ok").sum()), "load_before": load_before,
        "load_after": os.getloadavg()[0],
    }


#: what the table says, written under it (the measured rows are the evidence)
NOTES = (
    "How cost grows with N: `process` costs about the same time per recording at every N (the "
    "tracking; the differences between rows follow the machine's load, column 'load'), so it grows "
    "linearly; `compare` is nearly constant (one simulation per condition, 2 drop figures per "
    "condition); `report` grows linearly but stays small (it reads drops.csv and writes one gallery "
    "page per 100 drops), and report.html itself stays under 1 MB (the issue's bound: 20 MB). The "
    "results folder grows by ~100 kB per recording (track table, two figures, cache entry). Peak "
    "memory: `process` and `report` grow by a few tens of kB per recording; `stats` by ~65 kB per "
    "drop of a condition (850 MB for 10,000 drops in one condition): its bootstrap CI draws a "
    "4000 x n resample matrix (restitution/condition/stats.py).",
)


def _write(rows: pd.DataFrame) -> None:
    RESULTS.mkdir(exist_ok=True)
    rows.to_csv(RESULTS / "scale.csv", index=False)
    lines = [
        "# scale benchmark: the whole chain at N = 100, 1,000, 10,000 recordings",
        "",
        "The 50 drops of benchmarks/process_batch.py (paper case, 512 x 256 px, ~50 frames) hard-linked "
        "under N names; for each N `wetimpact process DIR --jobs J` (figures as in the column), `stats`, "
        "`compare`, `report`, each command in a fresh process whose wall time (after the interpreter's "
        "start) and peak RSS are given. 2-core machine shared with other work (load average before / "
        "after each N in the table). Command: `python benchmarks/scale.py --sizes ...`.",
        "",
        "| N | figures | jobs | process (s) | ms / recording | stats (s) | compare (s) | report (s) | "
        "peak RSS process / stats / compare / report (MB) | largest worker (MB) | output (MB) | "
        "report.html (kB) | gallery pages | gallery (MB) | ok | load |",
        "| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
        *[f"| {r.n} | {'yes' if r.figures else 'no'} | {r.jobs} | {r.process_s:.1f} | "
          f"{r.process_ms_per_recording:.1f} | {r.stats_s:.2f} | {r.compare_s:.2f} | {r.report_s:.2f} | "
          f"{r.process_rss_mb:.0f} / {r.stats_rss_mb:.0f} / {r.compare_rss_mb:.0f} / {r.report_rss_mb:.0f} | "
          f"{r.worker_rss_mb:.0f} | {r.output_mb:.0f} | {r.report_kb:.0f} | {r.gallery_pages} | "
          f"{r.gallery_mb:.1f} | {r.n_ok} | {r.load_before:.1f} / {r.load_after:.1f} |"
          for r in rows.itertuples()],
        "",
        *NOTES,
    ]
    (RESULTS / "scale.md").write_text("\n".join(lines))
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--work", type=Path, default=DATA / "scale", help="folder for the linked recordings and results")
    parser.add_argument("--command", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)  # internal: one command
    args = parser.parse_args()
    if args.command:
        print(json.dumps(_command_here(args.command)))
        return
    old = pd.read_csv(RESULTS / "scale.csv") if (RESULTS / "scale.csv").is_file() else pd.DataFrame(columns=COLUMNS)
    old = old[[c for c in COLUMNS if c in old.columns]] if set(COLUMNS) <= set(old.columns) else old.iloc[0:0]
    rows = []
    for n in args.sizes:
        rows.append(_measure(n, args.jobs, not args.no_figures, args.work / str(n)))
        shutil.rmtree(args.work / str(n), ignore_errors=True)
    new = pd.DataFrame(rows, columns=COLUMNS)
    kept = old[~old.set_index(["n", "figures"]).index.isin(new.set_index(["n", "figures"]).index)]
    _write(pd.concat([kept, new]).sort_values(["figures", "n"]).reset_index(drop=True))


if __name__ == "__main__":
    main()
