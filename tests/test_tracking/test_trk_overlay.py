"""The overlay's key names what the frames show and nothing else: no film-surface line on a
dry wall, no neck or partial outline where none was drawn; the lines drawn are the record's."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tracking.diagnostics import OVERLAY_COLOURS, overlay, overlay_items, overlay_key
from tracking.track import TrackMeta


def _meta(*, dry: bool, tilt_rad: float = 0.0, col_ref_px: float = 100.0) -> TrackMeta:
    return TrackMeta(wall_row_px=80.0, surface_row_px=80.0 if dry else 70.0, tilt_rad=tilt_rad, col_ref_px=col_ref_px,
                     dry=dry, rupture_frame=None, rupture_t_s=math.nan, rupture_t_err_s=math.nan, radius_free_px=20.0,
                     radius_free_err_px=0.1, n_frames=3, n_decoded=3, elapsed_s=0.0)


def _rows(quality: list[str], neck: list[float]) -> pd.DataFrame:
    return pd.DataFrame({"frame": range(len(quality)), "quality": quality, "row_px": 40.0, "col_px": 100.0,
                         "radius_px": 20.0, "bridge": [math.isfinite(n) for n in neck], "neck_px": neck,
                         "neck_row_px": [75.0 if math.isfinite(n) else math.nan for n in neck]})


def _has(img: np.ndarray, colour: tuple[int, int, int]) -> bool:
    return bool((np.abs(img.astype(int) - colour).sum(axis=2) < 60).any())


def test_a_dry_wall_has_no_film_surface_line_and_its_key_none_either() -> None:
    rows = _rows(["ok", "ok"], [math.nan, math.nan])
    assert overlay_items(rows, _meta(dry=True)) == ["wall", "outline, centre"]
    frame = np.full((100, 201), 128, np.uint8)
    img = overlay(frame, rows.iloc[0], _meta(dry=True))
    assert _has(img, OVERLAY_COLOURS["wall"]) and not _has(img, OVERLAY_COLOURS["film surface"])
    key = overlay_key(768, 0.025, overlay_items(rows, _meta(dry=True)))
    assert not _has(key, OVERLAY_COLOURS["film surface"]) and not _has(key, OVERLAY_COLOURS["bridge neck"])
    assert _has(key, OVERLAY_COLOURS["wall"])
    assert (key.max(axis=2) < 40).sum(axis=1).max() >= 80  # the 2 mm scale bar is still there


def test_a_wet_drop_with_a_neck_and_a_partial_fit_names_all_five() -> None:
    rows = _rows(["ok", "partial", "ok"], [math.nan, 6.0, math.nan])
    assert overlay_items(rows, _meta(dry=False)) == list(OVERLAY_COLOURS)
    img = overlay(np.full((100, 201), 128, np.uint8), rows.iloc[1], _meta(dry=False))
    for name in ("wall", "film surface", "partial outline", "bridge neck"):
        assert _has(img, OVERLAY_COLOURS[name]), name
    # a lost frame draws no outline: nothing to name
    assert overlay_items(_rows(["lost"], [math.nan]), _meta(dry=False)) == ["wall", "film surface"]


def _line_rows(img: np.ndarray, colour: tuple[int, int, int], col: int) -> np.ndarray:
    return np.flatnonzero((np.abs(img[:, col].astype(int) - colour).sum(axis=1) < 200))


def test_the_lines_are_the_records_lines_whatever_its_reference_column() -> None:
    """The surface line is the record's (TrackMeta.surface_row_at), the wall parallel to it: rows
    given at column 40 stay at column 40 (the frame's middle column is 100)."""
    meta = _meta(dry=False, tilt_rad=0.05, col_ref_px=40.0)
    img = overlay(np.full((120, 201), 128, np.uint8), _rows(["lost"], [math.nan]).iloc[0], meta)
    for col in (5, 40, 100, 195):
        surface = _line_rows(img, OVERLAY_COLOURS["film surface"], col)
        wall = _line_rows(img, OVERLAY_COLOURS["wall"], col)
        assert surface.size and abs(surface.mean() - meta.surface_row_at(col)) < 0.8, (col, surface)
        assert wall.size and abs(wall.mean() - (meta.surface_row_at(col) + 10.0)) < 0.8, (col, wall)
