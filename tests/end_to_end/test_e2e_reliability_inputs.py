"""Hostile folders and bookkeeping through `wetimpact process` (issue 12 items 5, 7, 12, 13):
link loops and folders without permission, files blocking output folders, one file under
three spellings, edits that keep size and mtime, two runs into one DIR, stderr noise."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile
from click.testing import CliRunner
from test_e2e_reliability_signals import start_process, wait_for_results
from test_e2e_reliability_values import recording_copies
from test_e2e_review_bad_inputs import tracked  # noqa: F401  (a fixture)

from restitution.cli import main
from restitution.outputs import input_key

CLI = [sys.executable, "-c", "from restitution.cli import main; main()"]


def unprivileged() -> list[str]:
    """A command prefix under which file permissions apply (root ignores them otherwise)."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: permissions cannot be tested")
    return ["setpriv", "--bounding-set", "-dac_override,-dac_read_search", "--"]


def test_a_link_loop_and_a_folder_without_permission_do_not_stop_the_batch(
        project_root: Path, tmp_path: Path) -> None:
    # "Too many levels of symbolic links" / "Permission denied" aborted it before any work
    root = tmp_path / "rec"
    recording_copies(project_root, root / "loop1", 1)
    (root / "loop1" / "selfloop").symlink_to(".")
    recording_copies(project_root, root / "locked", 1)
    (root / "locked").chmod(0)
    try:
        done = subprocess.run([*unprivileged(), *CLI, "process", str(root), "--out", str(tmp_path / "out"),
                               "--no-progress", "--no-figures"], capture_output=True, text=True, timeout=300)
    finally:
        (root / "locked").chmod(0o755)
    assert done.returncode == 0, done.stderr
    assert "1 recording: 1 ok" in done.stdout
    assert f"warning: skipped {root / 'loop1' / 'selfloop'}: a symbolic link loop" in done.stderr
    assert f"warning: skipped {root / 'locked'}: Permission denied" in done.stderr
    assert pd.read_csv(tmp_path / "out" / "drops.csv")["video"].tolist() == ["drop_000"]


@pytest.mark.parametrize("blocker", ["tracks", "figures", "figures/drops", "cache"])
def test_a_file_blocking_an_output_folder_is_named_before_any_tracking(
        blocker: str, project_root: Path, tmp_path: Path, tracked: list[Path]) -> None:
    # was: every row "the worker processing it failed (NotADirectoryError...)", or (cache) an
    # abort after all the tracking
    recording_copies(project_root, tmp_path / "rec", 1)
    out = tmp_path / "out"
    (out / blocker).parent.mkdir(parents=True, exist_ok=True)
    (out / blocker).write_text("in the way")
    outcome = CliRunner().invoke(main, ["process", str(tmp_path / "rec"), "--out", str(out), "--no-progress"])
    assert outcome.exit_code == 1 and "Traceback" not in outcome.output
    assert f"{out / blocker} is a file where the run writes a folder" in outcome.output
    assert tracked == []


def test_a_folder_named_like_a_table_is_named_before_any_tracking(
        project_root: Path, tmp_path: Path, tracked: list[Path]) -> None:
    recording_copies(project_root, tmp_path / "rec", 1)
    (tmp_path / "out" / "drops.csv").mkdir(parents=True)
    outcome = CliRunner().invoke(main, ["process", str(tmp_path / "rec"), "--out", str(tmp_path / "out")])
    assert outcome.exit_code == 1 and "drops.csv is a folder" in outcome.output and tracked == []


def test_one_file_under_three_spellings_is_one_row(project_root: Path, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    recording_copies(project_root, tmp_path, 1)
    (tmp_path / "x").mkdir()
    monkeypatch.chdir(tmp_path)
    outcome = CliRunner().invoke(main, ["process", "drop_000.avi", str(tmp_path / "drop_000.avi"),
                                        "x/../drop_000.avi", "--out", "out", "--no-progress", "--no-figures"])
    assert outcome.exit_code == 0, outcome.output
    assert pd.read_csv(tmp_path / "out" / "drops.csv")["video"].tolist() == ["drop_000"]


def _restore_times(path: Path, stat: os.stat_result) -> None:
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def test_an_edit_that_keeps_size_and_mtime_changes_the_cache_key(project_root: Path, tmp_path: Path) -> None:
    (video,) = recording_copies(project_root, tmp_path, 1)
    before, stat = input_key(video, {}), video.stat()
    data = bytearray(video.read_bytes())
    data[100] ^= 0xFF  # in the AVI header block, size unchanged
    video.write_bytes(bytes(data))
    _restore_times(video, stat)
    assert video.stat().st_size == stat.st_size and video.stat().st_mtime_ns == stat.st_mtime_ns
    assert input_key(video, {}) != before


def test_two_swapped_frames_of_an_image_folder_change_the_cache_key(tmp_path: Path) -> None:
    folder = tmp_path / "drop"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for i in range(4):  # uncompressed: every frame file has the same size
        tifffile.imwrite(folder / f"frame_{i}.tif", rng.integers(0, 255, (64, 64), dtype=np.uint8))
    before = input_key(folder, {})
    a, b = folder / "frame_1.tif", folder / "frame_2.tif"
    stats = a.stat(), b.stat()
    a.rename(folder / "swap.tif")
    b.rename(a)
    (folder / "swap.tif").rename(b)
    _restore_times(a, stats[0])
    _restore_times(b, stats[1])
    assert input_key(folder, {}) != before


def test_a_second_run_into_the_same_folder_is_refused_while_the_first_runs(
        project_root: Path, tmp_path: Path) -> None:
    # two runs, one with --no-figures, left drops.csv listing figures that no longer existed
    recording_copies(project_root, tmp_path / "rec", 8)
    out = tmp_path / "out"
    first = start_process(tmp_path / "rec", out)
    try:
        wait_for_results(out, 1, first)
        second = CliRunner().invoke(main, ["process", str(tmp_path / "rec"), "--out", str(out),
                                           "--no-figures", "--no-progress"])
    finally:
        first.communicate(timeout=300)
    assert first.returncode == 0
    assert second.exit_code == 1
    assert f"another wetimpact run (pid {first.pid}) is writing into {out}" in second.output
    drops = pd.read_csv(out / "drops.csv")
    assert all((out / f).is_file() for column in ("figure_vx_file", "figure_overlay_file") for f in drops[column])


def _hostile_folder(project_root: Path, folder: Path) -> None:
    """Two good MJPEG recordings and one of each kind of broken file."""
    from tracking.io import open_recording

    recording_copies(project_root, folder, 2)
    frames = np.random.default_rng(0).integers(0, 4095, (6, 32, 40), dtype=np.uint16)
    tifffile.imwrite(folder / "trunc.tif", frames)
    (folder / "trunc.tif").write_bytes((folder / "trunc.tif").read_bytes()[:3000])
    tifffile.imwrite(folder / "cut.tif", frames)
    (folder / "cut.tif").write_bytes((folder / "cut.tif").read_bytes()[:8])
    (folder / "zero.avi").write_bytes(b"")
    (folder / "text.tif").write_text("not an image")
    (folder / "random.cine").write_bytes(np.random.default_rng(1).bytes(5000))
    header = struct.pack("<2sHHHiIiIIIIQ", b"CI", 44, 0, 1, 0, 1, 0, 0xFFFFFFFF, 44, 84, 1000, 0)
    (folder / "huge.cine").write_bytes(header + bytes(2000))
    with open_recording(folder / "drop_000.avi") as rec:  # a 2-frame MJPEG cut from a good one
        import cv2

        writer = cv2.VideoWriter(str(folder / "two.avi"), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"),
                                 30, rec.frames.shape[::-1], [cv2.VIDEOWRITER_PROP_IS_COLOR, 0])
        for i in range(2):
            writer.write(rec.frames[i])
        writer.release()
    (folder / "two.json").write_text('{"fps": 4000}')


def test_a_hostile_batch_leaves_only_its_own_lines_on_stderr(project_root: Path, tmp_path: Path) -> None:
    # OpenCV's "unsupported picture format: yuvj420p", RuntimeWarnings and tifffile ERROR lines
    # hid the real messages
    _hostile_folder(project_root, tmp_path / "rec")
    done = subprocess.run([*CLI, "process", str(tmp_path / "rec"), "--out", str(tmp_path / "out"),
                           "--jobs", "2", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1
    lines = done.stderr.splitlines()
    assert lines[0] == "Error: 7 of 9 recordings failed:"
    assert all(line.startswith("  ") for line in lines[1:]), done.stderr
    assert len(lines) == 8
    drops = pd.read_csv(tmp_path / "out" / "drops.csv").set_index("video")
    assert (drops.loc[["drop_000", "drop_001"], "status"] == "ok").all()
    assert "truncated" in drops.loc["trunc", "error"] and "truncated" in drops.loc["cut", "error"]
    assert "the file holds" in drops.loc["huge", "error"]
