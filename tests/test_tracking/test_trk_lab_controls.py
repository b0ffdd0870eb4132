"""Scene controls a lab steers the tracker with (issue 11): the wall-row hint and the view."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tifffile
from indep_render import DropSpec, render_drop

from restitution.drop.fit import fit_impact
from restitution.drop.kinematics import to_physical
from tracking.io import Recording, View, open_recording
from tracking.scene import Background, find_scene_lines
from tracking.track import TrackSettings, track_recording


def _background(rows: list[tuple[int, int, float]], shape=(200, 64)) -> Background:
    image = np.full(shape, 200.0, np.float32)
    for start, stop, level in rows:
        image[start:stop] = level
    return Background(image, 1.0, 8)


def test_the_wall_hint_picks_the_wall_over_a_darker_shelf_below_it():
    # A dark shelf from row 170 and the wall's band 140-150 above it: without the hint the
    # lowest step is taken for the wall.
    bg = _background([(140, 150, 40.0), (170, 200, 10.0)])
    assert find_scene_lines(bg).wall_row_px == pytest.approx(169.5, abs=0.6)
    assert find_scene_lines(bg, wall_hint_px=141.0).wall_row_px == pytest.approx(139.5, abs=0.6)


def test_the_wall_hint_is_the_wall_where_the_background_shows_none():
    lines = find_scene_lines(_background([]), wall_hint_px=180.0)
    assert lines.wall_row_px == lines.surface_row_px == 180.0 and lines.dry


def test_the_metadata_hint_reaches_the_tracker(tmp_path):
    paths = render_drop(DropSpec(seed=2, layer_thickness_mm=0.0, e_n=0.7), tmp_path, "tiff")
    truth = json.loads(paths.truth_json.read_text())
    frames = tifffile.imread(paths.recording)
    frames[:, int(truth["wall_row_px"]) + 1:] = frames.max()  # a see-through wall: no band at all
    rec = Recording.from_array(frames, fps=truth["fps"], metadata={"wall_row_px": truth["wall_row_px"]})
    _, meta = track_recording(rec)
    assert meta.wall_row_px == pytest.approx(truth["wall_row_px"])


@pytest.mark.parametrize("side", ["right", "left", "top"])
def test_a_recording_made_with_the_wall_elsewhere_is_measured_through_its_view(tmp_path, side):
    paths = render_drop(DropSpec(seed=5), tmp_path, "tiff")
    truth = json.loads(paths.truth_json.read_text())
    camera = tifffile.imread(paths.recording)
    # The same drop as a camera turned the other way would film it (its wall on `side`).
    turn = {"right": 1, "left": -1, "top": 2}[side]
    turned = np.ascontiguousarray(np.rot90(camera, turn, axes=(1, 2)))
    rec = Recording.from_array(turned, fps=truth["fps"], metadata={"wall_side": side})
    view = rec.view
    track, meta = track_recording(rec.with_view(view))
    fit = fit_impact(to_physical(track, meta, mm_per_px=truth["mm_per_px"]))
    assert fit.success and abs(fit.e_n - truth["e_n"]) <= 0.005
