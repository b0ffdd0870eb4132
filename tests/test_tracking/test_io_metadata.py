"""Metadata order (arguments > sidecar > experiment.json > header), provenance, conditions,
and the refusal of a container's playback fps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from io_files import make_frames, write_json, write_mraw, write_video

from tracking.io import MetaValue, Recording, RecordingError, open_recording

SHAPE = (32, 40)


@pytest.fixture
def mraw(tmp_path: Path) -> Path:
    """A 12-bit MRAW whose .cihx says 30 kfps and 20 us exposure."""
    folder = tmp_path / "h250um_eta4.5"
    folder.mkdir()
    return write_mraw(folder / "drop_01", make_frames(4, SHAPE, bits=12), 4, SHAPE, 12,
                      record_rate=30000)


def test_header_alone(mraw: Path) -> None:
    rec = open_recording(mraw)
    assert (rec.fps, rec.fps_source) == (30000, "header")
    assert rec.metadata["fps"].origin == str(mraw)
    assert rec.mm_per_px is None
    assert rec.conditions == {}  # camera facts (camera name, start frame) are no conditions


def test_every_level_wins_over_the_next(mraw: Path) -> None:
    write_json(mraw.parent / "experiment.json",
               {"fps": 5000, "mm_per_px": 0.03, "viscosity_mPas": 4.5, "condition": "A"})
    rec = open_recording(mraw)
    assert (rec.fps, rec.fps_source, rec.mm_per_px) == (5000, "experiment", 0.03)

    write_json(mraw.with_suffix(".json"), {"fps": 4000, "layer_thickness_mm": 0.25})
    rec = open_recording(mraw)
    assert (rec.fps, rec.fps_source) == (4000, "sidecar")
    assert rec.metadata["mm_per_px"] == MetaValue(0.03, "experiment", str(mraw.parent / "experiment.json"))
    assert rec.conditions == {"viscosity_mPas": 4.5, "condition": "A", "layer_thickness_mm": 0.25}

    rec = open_recording(mraw, fps=2000, mm_per_px=0.02, overrides={"condition": "B"})
    assert (rec.fps, rec.fps_source, rec.mm_per_px) == (2000, "cli", 0.02)
    assert rec.metadata["mm_per_px"].source == "cli"
    assert rec.conditions["condition"] == "B"
    assert rec.metadata["exposure_s"] == MetaValue(pytest.approx(20e-6), "header", str(mraw))


def test_conditions_leave_out_recording_facts_and_hints(mraw: Path) -> None:
    write_json(mraw.with_suffix(".json"), {
        "fps": 4000, "mm_per_px": 0.025, "exposure_s": 1e-4, "wall_row_px": 400,
        "granule_diameter_mm": 1.75, "surface_tension_mN_m": 43.6, "seed": 7,
    })
    rec = open_recording(mraw)
    assert rec.conditions == {"granule_diameter_mm": 1.75, "surface_tension_mN_m": 43.6, "seed": 7}
    assert rec.metadata["wall_row_px"].value == 400.0


def test_playback_fps_of_a_video_is_refused(tmp_path: Path) -> None:
    path = write_video(tmp_path / "drop.avi", make_frames(5, SHAPE), "MJPG", fps=30)
    with pytest.raises(RecordingError) as caught:
        open_recording(path)
    message = str(caught.value)
    for part in ["drop.avi", "playback rate of 30 fps", "--fps", "drop.json", "experiment.json"]:
        assert part in message
    rec = open_recording(path, fps=4000)
    assert (rec.fps, rec.fps_source) == (4000, "cli")
    assert "container_fps" not in rec.metadata
    assert rec.frames.header["container_fps"] == 30


def test_video_fps_from_sidecar(tmp_path: Path) -> None:
    path = write_video(tmp_path / "drop.avi", make_frames(5, SHAPE), "MJPG", fps=30)
    write_json(path.with_suffix(".json"), {"fps": 4000.0, "mm_per_px": 0.025})
    rec = open_recording(path)
    assert (rec.fps, rec.fps_source, rec.mm_per_px) == (4000, "sidecar", 0.025)
    np.testing.assert_allclose(rec.times_s, np.arange(5) / 4000)


def test_image_folder_sidecar_sits_beside_the_folder(tmp_path: Path) -> None:
    from io_files import write_image_folder

    folder = write_image_folder(tmp_path / "drop_03", make_frames(3, SHAPE))
    with pytest.raises(RecordingError, match="drop_03.json"):
        open_recording(folder)
    write_json(tmp_path / "drop_03.json", {"fps": 4000})
    assert open_recording(folder).fps_source == "sidecar"


def test_from_array() -> None:
    frames = make_frames(6, SHAPE, bits=12)
    rec = Recording.from_array(frames, fps=4000, mm_per_px=0.025,
                               metadata={"layer_thickness_mm": 0.2}, bit_depth=12)
    assert rec.path is None and rec.n_frames == 6 and rec.frames.bit_depth == 12
    assert (rec.fps, rec.fps_source, rec.mm_per_px) == (4000, "cli", 0.025)
    assert rec.conditions == {"layer_thickness_mm": 0.2}
    np.testing.assert_array_equal(rec.frames[2], frames[2])
    with pytest.raises(RecordingError, match="fps must be > 0"):
        Recording.from_array(frames, fps=0)


def test_metadata_is_read_only(mraw: Path) -> None:
    rec = open_recording(mraw)
    with pytest.raises(TypeError):
        rec.metadata["fps"] = MetaValue(1.0, "cli")  # type: ignore[index]


def test_null_in_a_sidecar_falls_through(mraw: Path) -> None:
    write_json(mraw.parent / "experiment.json", {"mm_per_px": 0.03})
    write_json(mraw.with_suffix(".json"), {"fps": None, "mm_per_px": None, "condition": "A"})
    rec = open_recording(mraw)
    assert (rec.fps_source, rec.metadata["mm_per_px"].source) == ("header", "experiment")


def test_cih_without_its_mraw(tmp_path: Path) -> None:
    write_mraw(tmp_path / "rec", make_frames(2, SHAPE, bits=8), 2, SHAPE, 8, header="cih")
    (tmp_path / "rec.mraw").unlink()
    with pytest.raises(RecordingError, match=r"rec\.cih: no frame file rec\.mraw beside the header"):
        open_recording(tmp_path / "rec.cih")
