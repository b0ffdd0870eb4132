"""find_recordings: what the batch command sees in a folder tree."""

from __future__ import annotations

from pathlib import Path

import pytest
from io_files import make_frames, write_image_folder, write_json, write_mraw, write_tiff, write_video

from tracking.io import RecordingError, find_recordings

SHAPE = (16, 20)


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """recordings/{dry,wet}/... as a lab (or the synthetic camera) leaves them."""
    root = tmp_path / "recordings"
    dry, wet, stacks = root / "dry", root / "wet_250um", root / "stacks"
    for folder in (dry, wet, stacks):
        folder.mkdir(parents=True)
    write_json(root / "experiment.json", {"fps": 4000})
    for i in (1, 2):
        path = write_video(dry / f"drop_{i:02d}.avi", make_frames(3, SHAPE), "MJPG")
        write_json(path.with_suffix(".json"), {"fps": 4000})
        (dry / f"drop_{i:02d}.truth.json").write_text("{}")
        (dry / f"drop_{i:02d}.truth.csv").write_text("frame\n")
    write_mraw(wet / "drop_01", make_frames(3, SHAPE, bits=12), 3, SHAPE, 12)
    write_image_folder(wet / "drop_02", make_frames(3, SHAPE))
    (wet / "notes.txt").write_text("lab notes")
    for i in (1, 2):  # multi-page stacks with numbered names: two recordings, not one folder
        write_tiff(stacks / f"drop_{i}.tif", make_frames(3, SHAPE, bits=16))
    (root / ".hidden").mkdir()
    write_video(root / ".hidden" / "old.avi", make_frames(3, SHAPE), "MJPG")
    return root


def test_tree(tree: Path) -> None:
    found = find_recordings([tree])
    assert [p.relative_to(tree).as_posix() for p in found] == [
        "dry/drop_01.avi",
        "dry/drop_02.avi",
        "stacks/drop_1.tif",
        "stacks/drop_2.tif",
        "wet_250um/drop_01.mraw",
        "wet_250um/drop_02",
    ]


def test_explicit_files_skip_metadata_and_dedupe(tree: Path) -> None:
    dry = tree / "dry"
    found = find_recordings([dry / "drop_01.avi", dry / "drop_01.json", dry / "drop_01.avi", dry])
    assert found == [dry / "drop_01.avi", dry / "drop_02.avi"]


def test_image_folder_given_directly(tree: Path) -> None:
    folder = tree / "wet_250um" / "drop_02"
    assert find_recordings([folder]) == [folder]


def test_nothing_found(tmp_path: Path) -> None:
    (tmp_path / "readme.md").write_text("x")
    with pytest.raises(RecordingError, match="no recordings found"):
        find_recordings([tmp_path])


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="no such file or folder"):
        find_recordings([tmp_path / "absent"])


def test_damaged_first_image_keeps_the_folder_one_recording(tmp_path: Path) -> None:
    folder = write_image_folder(tmp_path / "drop", make_frames(3, SHAPE), ".tif")
    (folder / "img_0.tif").write_bytes(b"")
    assert find_recordings([tmp_path]) == [folder]


def test_photron_header_stands_for_its_mraw_and_an_orphan_header_is_not_lost(tmp_path: Path) -> None:
    from tracking.io import open_recording

    mraw = write_mraw(tmp_path / "drop_01", make_frames(3, SHAPE), 3, SHAPE, 8)
    header = mraw.with_suffix(".cihx")
    assert find_recordings([tmp_path]) == [mraw]  # folder: one recording, not two
    assert find_recordings([header]) == [mraw]  # a header given by name: its frames
    assert find_recordings([header, mraw]) == [mraw]
    mraw.unlink()  # the frame file was not copied: the batch must say so, not "no recordings"
    assert find_recordings([tmp_path]) == [header]
    with pytest.raises(RecordingError, match="no frame file drop_01.mraw"):
        open_recording(header, fps=4000)


def test_results_folders_inside_the_input_are_not_searched(tree: Path) -> None:
    before = find_recordings([tree])
    results = tree / "dry" / "results"  # `wetimpact process recordings --out recordings/dry/results`
    write_image_folder(results / "figures" / "drops", make_frames(3, SHAPE))
    (results / "drops.csv").write_text("video,status\n")
    (results / "run.json").write_text("{}")
    assert find_recordings([tree]) == before
    (results / "run.json").unlink()  # without both markers it is an ordinary folder
    assert results / "figures" / "drops" in find_recordings([tree])
