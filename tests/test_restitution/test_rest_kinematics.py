"""The px -> SI boundary: the paper's displacement convention and the scale calibration."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from rest_synthetic import make_drop

from restitution.errors import KinematicsError
from restitution.drop.kinematics import calibrate_scale, smoothed_velocity, to_physical
from tracking.track import TrackMeta


def _meta(**kw) -> TrackMeta:
    base = dict(wall_row_px=480.0, surface_row_px=472.0, tilt_rad=0.0, col_ref_px=127.5, dry=False, rupture_frame=None,
                rupture_t_s=np.nan, rupture_t_err_s=np.nan, radius_free_px=35.0, radius_free_err_px=0.1,
                n_frames=3, n_decoded=3, elapsed_s=0.0)
    base.update(kw)
    return TrackMeta(**base)


def _track(rows: list[float]) -> pd.DataFrame:
    n = len(rows)
    return pd.DataFrame({"frame": range(n), "t_s": np.arange(n) / 4000.0, "row_px": rows,
                         "radius_px": 35.0, "row_err_px": 0.1, "quality": "ok"})


def test_x_is_zero_when_the_lowest_point_touches_the_surface_and_h_s_at_the_wall() -> None:
    # surface at row 472, radius 35: the lowest point touches the surface when the centre is at 437.
    kin = to_physical(_track([400.0, 437.0, 445.0]), _meta(), mm_per_px=0.025)
    assert kin.table["x_m"].to_numpy() == pytest.approx([-37 * 25e-6, 0.0, 8 * 25e-6], abs=1e-12)
    assert kin.layer_thickness_m == pytest.approx(8 * 25e-6)  # wall 8 px below the surface
    assert kin.radius_m == pytest.approx(35 * 25e-6)


def test_downward_motion_has_positive_velocity() -> None:
    t = np.arange(20) / 4000.0
    x = 2.0 * t + 0.5 * 9.81 * t**2
    v = smoothed_velocity(t, x)
    # a local quadratic is exact on a parabola: only rounding error remains
    assert v == pytest.approx(2.0 + 9.81 * t, abs=1e-9)


def test_scale_from_diameter_and_its_error() -> None:
    scale = calibrate_scale(_meta(radius_free_px=35.0, radius_free_err_px=0.07), granule_diameter_mm=1.75)
    assert scale.source == "diameter"
    assert scale.m_per_px == pytest.approx(1.75e-3 / 70.0)
    assert scale.m_per_px_err == pytest.approx(scale.m_per_px * 0.07 / 35.0)
    given = calibrate_scale(_meta(), mm_per_px=0.02, granule_diameter_mm=1.75)
    assert (given.source, given.m_per_px) == ("given", pytest.approx(2e-5))


@pytest.mark.parametrize("kwargs, message", [
    ({}, "no image scale"),
    ({"mm_per_px": -1.0}, "mm_per_px must be a positive"),
    ({"granule_diameter_mm": 0.0}, "granule_diameter_mm must be a positive"),
])
def test_bad_scale_input_is_named(kwargs: dict, message: str) -> None:
    with pytest.raises(KinematicsError, match=message):
        calibrate_scale(_meta(), **kwargs)


def test_lost_frames_are_dropped_and_missing_columns_named() -> None:
    track, meta, _ = make_drop(seed=1)
    kin = to_physical(track, meta, mm_per_px=0.025)
    assert len(kin.table) == int((track["quality"] != "lost").sum())
    assert kin.table["x_m"].notna().all()
    with pytest.raises(KinematicsError, match="row_px"):
        to_physical(track.drop(columns="row_px"), meta, mm_per_px=0.025)


def test_a_tilted_surface_is_evaluated_at_the_granule_column() -> None:
    # surface row 472 at the middle column 127.5 of a 256-px frame, rising 1 px per 100 px
    # to the right; a granule 100 px right of the middle touches it 1 px higher up
    tilt = float(np.arctan(-0.01))
    track = _track([436.0]).assign(col_px=227.5)
    level = to_physical(track, _meta(), mm_per_px=0.025)
    tilted = to_physical(track, _meta(tilt_rad=tilt), mm_per_px=0.025)
    assert level.table["x_m"].iloc[0] == pytest.approx(-1 * 25e-6)
    assert tilted.table["x_m"].iloc[0] == pytest.approx(0.0, abs=1e-12)
    # the same line given at another reference column
    shifted = _meta(tilt_rad=tilt, col_ref_px=27.5, surface_row_px=473.0)
    assert to_physical(track, shifted, mm_per_px=0.025).table["x_m"].iloc[0] == pytest.approx(0.0, abs=1e-12)
