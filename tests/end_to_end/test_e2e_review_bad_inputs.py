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


def _bad_batch(folder: Path, good: Path, mraw: Path | None = None) -> dict[str, str]:
    """Broken recordings beside a good one; returns video name -> expected words of its error."""
    data = good.read_bytes()
    sidecar = good.with_suffix(".json").read_text()
    broken = {
        "zero": (b"", sidecar, "file is empty"),
        "truncated": (data[: len(data) // 2], sidecar, "file is truncated"),
        "text": (b"just some text\n", sidecar, "not an AVI file"),
        "bad_json": (data, '{"fps": 4000,', "invalid JSON at line"),
        "fps_zero": (data, '{"fps": 0}', "fps must be > 0"),
        "fps_text": (data, '{"fps": "abc"}', "fps must be a number"),
        "no_fps": (data, "{}", "playback rate"),
    }
    for name, (content, meta, _) in broken.items():
        (folder / f"{name}.avi").write_bytes(content)
        (folder / f"{name}.json").write_text(meta)
    expected = {name: words for name, (_, _, words) in broken.items()}
    if mraw is not None:  # a Photron file cut short, header intact
        from simulate.camera.writers import write_mraw
        from tracking.io import open_recording

        with open_recording(good) as rec:
            frames = rec.frames[:]
        write_mraw(frames, mraw, fps=4000.0, exposure_s=5e-5, bit_depth=8)
        mraw.write_bytes(mraw.read_bytes()[: frames[0].size * (len(frames) // 2)])
        mraw.with_suffix(".json").write_text(sidecar)
        expected[mraw.stem] = "file is truncated"
    return expected


def test_one_real_process_run_over_every_kind_of_broken_recording(good_recording: Path,
                                                                 tmp_path: Path) -> None:
    import subprocess
    import sys

    expected = _bad_batch(good_recording.parent, good_recording,
                          mraw=good_recording.parent / "cut_short.mraw")
    out = tmp_path / "results"
    # a real process: a traceback or FFmpeg's own stderr chatter would show up here
    done = subprocess.run(
        [sys.executable, "-c", "from restitution.cli import main; main()", "process",
         str(good_recording.parent), "--out", str(out), "--no-figures"],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout
    assert " @ 0x" not in done.stderr  # e.g. "[mjpeg @ 0x55d0] overread 8"
    assert f"{len(expected)} of {len(expected) + 1} recordings failed" in done.stderr
    drops = pd.read_csv(out / "drops.csv").set_index("video")
    assert drops.loc["drop_000", "status"] == "ok" and 0.6 < drops.loc["drop_000", "e_n"] < 0.9
    for name, words in expected.items():
        assert drops.loc[name, "status"] == "error"
        assert words in drops.loc[name, "error"], (name, drops.loc[name, "error"])
        line = next(line for line in done.stderr.splitlines() if line.startswith(f"  {name}: "))
        assert f"{name}." in line and words in line  # the summary names the file and the problem


def test_render_into_a_folder_that_cannot_be_created_names_it(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    outcome = _invoke("render", "--out", blocker / "synthetic", "--drops", "1", "--no-progress")
    _assert_clean_error(outcome, f"cannot create the output folder {blocker / 'synthetic'}")


@pytest.mark.parametrize(("option", "content", "words"), [
    ("--params", None, "does not exist"),
    ("--params", "{not json", "not a readable JSON parameter file"),
    ("--fit", None, "cannot fit bogus"),
])
def test_run_rejects_bad_compare_options_before_tracking(good_recording: Path, tmp_path: Path,
                                                         tracked: list[Path], option: str,
                                                         content: str | None, words: str) -> None:
    params = tmp_path / "params.json"
    if content is not None:
        params.write_text(content)
    value = "bogus" if option == "--fit" else str(params)
    outcome = _invoke("run", good_recording, "--out", tmp_path / "results", option, value, "--no-progress")
    assert outcome.exit_code == 2 and "Traceback" not in outcome.output
    assert option in outcome.output and words in outcome.output, outcome.output
    assert tracked == []  # was: every recording tracked first, then compare failed
    assert not (tmp_path / "results" / "drops.csv").exists()


def test_report_to_an_unwritable_place_names_the_page(tmp_path: Path) -> None:
    results = tmp_path / "results"
    results.mkdir()
    (results / "drops.csv").write_text("video,status,error,e_n\nd1,ok,,0.5\n")
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    outcome = _invoke("report", results, "-o", blocker / "report.html")
    _assert_clean_error(outcome, f"cannot write the report {blocker / 'report.html'}")


def test_recordings_the_tracker_or_the_fit_cannot_use_are_named_with_the_reason(
        good_recording: Path) -> None:
    import cv2
    import numpy as np

    from tracking.io import open_recording

    folder = good_recording.parent
    with open_recording(good_recording) as rec:
        frames = rec.frames[0:10]  # free fall only: the granule never reaches the wall
    rows, cols = frames.shape[1:]
    for name, clip in (("blank", np.full((20, rows, cols), 200, np.uint8)), ("approach_only", frames)):
        writer = cv2.VideoWriter(str(folder / f"{name}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30,
                                 (cols, rows), isColor=False)
        for frame in clip:
            writer.write(frame)
        writer.release()
        (folder / f"{name}.json").write_text('{"fps": 4000, "mm_per_px": 0.025}')
    outcome = _invoke("process", folder, "--out", folder.parent / "results", "--no-progress", "--no-figures")
    _assert_clean_error(outcome, "2 of 3 recordings failed")
    for name, words in (("blank", "no wall found"), ("approach_only", "never reaches")):
        line = next(line for line in outcome.output.splitlines() if line.startswith(f"  {name}: "))
        assert str(folder / f"{name}.avi") in line and words in line, line  # file and problem


def test_a_given_scale_that_contradicts_the_granule_diameter_is_warned_about(
        good_recording: Path, tmp_path: Path) -> None:
    # the sidecar says 0.025 mm/px and 1.75 mm; twice the scale makes the granule 3.5 mm
    wrong = _invoke("process", good_recording, "--out", tmp_path / "wrong", "--mm-per-px", "0.05",
                    "--no-progress", "--no-figures")
    assert wrong.exit_code == 0, wrong.output
    assert "warning: drop_000: the granule measures 3." in wrong.output
    assert "granule_diameter_mm is 1.75: check mm_per_px" in wrong.output
    drops = pd.read_csv(tmp_path / "wrong" / "drops.csv")
    # 5 %: the drawn diameter scatters by 0.03 mm (2 %) around 1.75 mm, plus the tracker's radius error
    assert drops.loc[0, "granule_diameter_image_mm"] == pytest.approx(3.5, rel=0.05)
    right = _invoke("process", good_recording, "--out", tmp_path / "right", "--no-progress", "--no-figures")
    assert right.exit_code == 0 and "warning" not in right.output


@pytest.mark.parametrize("command", ["process", "run", "stats", "compare", "report"])
@pytest.mark.parametrize("case", ["missing", "empty", "no_recordings"])
def test_every_command_on_a_path_with_nothing_usable(tmp_path: Path, command: str, case: str) -> None:
    path = tmp_path / "data"
    if case != "missing":
        path.mkdir()
    if case == "no_recordings":
        (path / "notes.txt").write_text("lab notes, no video")
        (path / "drop_01.json").write_text('{"fps": 4000}')
    if command in ("process", "run"):
        outcome = _invoke(command, path, "--out", tmp_path / "results", "--no-progress")
        words = "no such file or folder" if case == "missing" else "no recordings found"
    else:
        outcome = _invoke(command, path, *(["--no-progress"] if command == "compare" else []))
        words = "does not exist" if (command, case) == ("report", "missing") else "drops.csv"
    _assert_clean_error(outcome, str(path), words)
    assert len(outcome.output.strip().splitlines()) <= 3  # a message, not a wall of text


def test_results_folder_inside_the_input_folder_is_not_read_back_as_recordings(
        good_recording: Path) -> None:
    folder = good_recording.parent
    for out in (folder / "results", folder / "results", folder / "other_results"):
        outcome = _invoke("process", folder, "--out", out, "--no-progress")
        # was: the second run took results/figures/drops/*.png for an image-folder recording
        assert outcome.exit_code == 0, outcome.output
        assert outcome.output.startswith("1 recording: 1 ok"), outcome.output


def test_run_without_condition_metadata_still_reports_the_measurements(good_recording: Path,
                                                                        tmp_path: Path) -> None:
    # a sidecar with fps and scale but no layer_thickness_mm: compare has nothing to simulate
    good_recording.with_suffix(".json").write_text('{"fps": 4000, "mm_per_px": 0.025}')
    out = tmp_path / "results"
    outcome = _invoke("run", good_recording.parent, "--out", out, "--no-progress", "--drop-figures", "0")
    _assert_clean_error(outcome, f"compare failed: {out}: ", "layer_thickness_mm")
    assert (out / "stats.csv").is_file()
    assert (out / "report.html").is_file()  # was: run stopped at compare, no report at all
    assert pd.read_csv(out / "drops.csv")["status"].tolist() == ["ok"]


def test_a_worker_process_that_dies_becomes_error_rows_not_a_traceback(
        good_recording: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import multiprocessing
    import os

    import tracking.track

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the crash is injected by a patch that only forked workers inherit")
    shutil.copy(good_recording, good_recording.with_name("crash.avi"))
    shutil.copy(good_recording.with_suffix(".json"), good_recording.with_name("crash.json"))
    real = tracking.track.track_recording

    def crash_on_one(rec, **kwargs):
        if rec.path.stem == "crash":
            os._exit(1)  # like a segfault in a native library: the worker vanishes
        return real(rec, **kwargs)

    monkeypatch.setattr("tracking.track.track_recording", crash_on_one)
    out = tmp_path / "results"
    outcome = _invoke("process", good_recording.parent, "--out", out, "-j", "2", "--no-progress",
                      "--no-figures")
    _assert_clean_error(outcome, "crash: ", "the worker processing it failed", "--jobs 1")
    drops = pd.read_csv(out / "drops.csv").set_index("video")
    assert sorted(drops.index) == ["crash", "drop_000"]  # every recording has its row
    assert drops.loc["crash", "status"] == "error"


def test_a_malformed_scheduler_address_is_one_line_and_quick(good_recording: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    pytest.importorskip("distributed")
    done = subprocess.run(
        [sys.executable, "-c", "from restitution.cli import main; main()", "process",
         str(good_recording), "--out", str(tmp_path / "results"), "--scheduler", "foo"],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 1
    # was: the right message, then a 20 s wait and dask's Client.__del__ traceback at exit
    assert done.stderr.strip() == ("Error: --scheduler 'foo' is not a scheduler address like "
                                   "tcp://host:8786 (missing port number in address 'foo')")
