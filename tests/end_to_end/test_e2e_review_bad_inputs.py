"""A first-time user's bad input through the CLI: one clear line naming the file, exit 1.

Each test feeds one class of bad input to the real commands (real recordings from
sample_videos, the real tracker) and checks the message, the exit status and that no
traceback reaches the user.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main


def _invoke(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args])


def _assert_clean_error(outcome, *needles: str) -> None:
    assert outcome.exit_code == 1, outcome.output
    assert "Traceback" not in outcome.output
    for needle in needles:
        assert needle in outcome.output, outcome.output


@pytest.fixture()
def good_recording(project_root: Path, tmp_path: Path) -> Path:
    """One bundled dry recording with its sidecar, copied into a fresh folder."""
    folder = tmp_path / "recordings"
    folder.mkdir()
    source = project_root / "sample_videos" / "dry_v2.36"
    for name in ("drop_000.avi", "drop_000.json"):
        shutil.copy(source / name, folder / name)
    return folder / "drop_000.avi"


@pytest.fixture()
def tracked(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """Records every recording handed to the tracker (the real tracker still runs)."""
    import tracking.track

    calls: list[Path] = []
    real = tracking.track.track_recording

    def spy(rec, **kwargs):
        calls.append(rec.path)
        return real(rec, **kwargs)

    monkeypatch.setattr("tracking.track.track_recording", spy)
    return calls


def test_output_folder_that_cannot_be_created_fails_before_any_tracking(
        good_recording: Path, tmp_path: Path, tracked: list[Path]) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    outcome = _invoke("process", good_recording, "--out", blocker / "results", "--no-progress")
    _assert_clean_error(outcome, "cannot create the output folder", str(blocker / "results"))
    assert tracked == []


def test_output_folder_that_cannot_be_written_fails_before_any_tracking(
        good_recording: Path, tracked: list[Path]) -> None:
    # /proc/self is a folder nobody (root included) can create files in
    unwritable = Path("/proc/self")
    if not unwritable.is_dir():
        pytest.skip("needs Linux /proc")
    outcome = _invoke("process", good_recording, "--out", unwritable, "--no-progress")
    _assert_clean_error(outcome, "cannot write into the output folder /proc/self")
    assert tracked == []  # before the fix every recording was tracked, then drops.csv failed


@pytest.fixture()
def all_failed(tmp_path: Path) -> Path:
    """A results folder whose only recording (a zero-byte .avi) failed."""
    folder = tmp_path / "zero"
    folder.mkdir()
    (folder / "drop.avi").write_bytes(b"")
    (folder / "drop.json").write_text('{"fps": 4000, "layer_thickness_mm": 0.2}')
    out = tmp_path / "results"
    outcome = _invoke("process", folder, "--out", out, "--no-progress")
    _assert_clean_error(outcome, "drop.avi: file is empty")
    return out


@pytest.mark.parametrize("command", ["stats", "compare"])
def test_stats_and_compare_of_only_failed_drops_say_so_and_why(all_failed: Path, command: str) -> None:
    outcome = _invoke(command, all_failed, *(["--no-progress"] if command == "compare" else []))
    _assert_clean_error(outcome, str(all_failed / "drops.csv"), "no drop has status 'ok'",
                        "drop.avi: file is empty")
    assert not (all_failed / "stats.csv").exists()  # was: a stats.csv of NaNs and exit 0


def test_run_with_only_failed_recordings_stops_after_process_with_the_reason(tmp_path: Path) -> None:
    folder = tmp_path / "recordings"
    folder.mkdir()
    (folder / "drop.avi").write_text("hello, I am a text file\n")
    (folder / "drop.json").write_text('{"fps": 4000}')
    out = tmp_path / "results"
    outcome = _invoke("run", folder, "--out", out, "--no-progress")
    _assert_clean_error(outcome, "no recording could be processed", "drop.avi: not an AVI file")
    assert outcome.output.rstrip().endswith("(wrong extension?)")  # the reason is the last word
    assert not (out / "stats.csv").exists() and not (out / "report.html").exists()
    assert pd.read_csv(out / "drops.csv")["status"].tolist() == ["error"]
