"""Progress bars: on a terminal by default, never spamming a log or a pipe unless asked for."""

from __future__ import annotations

import shutil
from pathlib import Path

from click.testing import CliRunner

from restitution.cli import main


def _process(project_root: Path, tmp_path: Path, *flags: str) -> str:
    folder = tmp_path / "recordings"
    folder.mkdir(exist_ok=True)
    for name in ("drop_000.avi", "drop_000.json"):
        shutil.copy(project_root / "sample_videos" / "dry_v2.36" / name, folder / name)
    out = tmp_path / f"results{len(flags)}"
    outcome = CliRunner().invoke(main, ["process", str(folder), "--out", str(out), "--no-figures", *flags])
    assert outcome.exit_code == 0, outcome.output
    return outcome.output


def test_no_progress_bar_when_stderr_is_not_a_terminal(project_root: Path, tmp_path: Path) -> None:
    # CliRunner's stderr is not a TTY, like a log file or a pipe
    output = _process(project_root, tmp_path)
    assert "rec/s" not in output and "\r" not in output  # no tqdm line
    assert "1 recording: 1 ok" in output


def test_progress_flag_forces_the_bar(project_root: Path, tmp_path: Path) -> None:
    output = _process(project_root, tmp_path, "--progress")
    assert "recordings: 100%" in output and "rec/s" in output
