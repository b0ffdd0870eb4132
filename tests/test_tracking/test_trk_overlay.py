"""The overlay's key names what the frames show and nothing else: no film-surface line on a
dry wall, no neck or partial outline where none was drawn."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd

from tracking.diagnostics import OVERLAY_COLOURS, overlay, overlay_items, overlay_key


def _meta(*, dry: bool) -> SimpleNamespace:
    return SimpleNamespace(wall_row_px=80.0, surface_row_px=80.0 if dry else 70.0, tilt_rad=0.0, dry=dry)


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
