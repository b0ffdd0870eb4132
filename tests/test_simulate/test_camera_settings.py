"""Bad camera, scatter and drop settings fail at construction, naming the field."""

from __future__ import annotations

import pytest

from simulate.camera.compose import DropSpec
from simulate.camera.settings import CameraSettings, DropScatter


@pytest.mark.parametrize("changes, field", [
    ({"bit_depth": 10}, "bit_depth"),
    ({"exposure_s": 300e-6}, "exposure_s"),          # longer than 1/4000 s
    ({"fps": 0.0}, "fps"),
    ({"rows": 0}, "rows"),
    ({"tilt_rad": 0.5}, "tilt_rad"),
    ({"asphericity": 0.2}, "asphericity"),
    ({"background_level": 2.5}, "background_level"),
    ({"col_centre_px": 400.0}, "col_centre_px"),
    ({"specular_core_offset": (0.9, 0.0)}, "specular_core_offset"),
    ({"film_transmission": 1.5}, "film_transmission"),
    ({"bit_depth": 14}, "bit_depth"),
    ({"wall_thickness_px": 40.0}, "wall_thickness_px"),         # thicker than the band
    ({"holder_width_px": 20.0}, "holder_width_px"),             # no plate to stand under
    ({"overlay_corner": "middle"}, "overlay_corner"),
    ({"overlay_text": "two\nlines"}, "overlay_text"),
    ({"overlay_text": "a", "scale_bar_mm": 1.0, "scale_bar_corner": "top_left"},
     "scale_bar_corner"),
    ({"ruler_col_px": 300.0}, "ruler_col_px"),
    ({"ruler_tick_mm": 0.0}, "ruler_tick_mm"),
    ({"liquid_cap": -0.1}, "liquid_cap"),
    ({"surface_texture": -1.0}, "surface_texture"),
    ({"spin_hz": float("nan")}, "spin_hz"),
    ({"start_row_px": float("inf")}, "start_row_px"),
])
def test_bad_camera_settings_name_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"CameraSettings.{field}"):
        CameraSettings(**changes)


def test_replace_validates_again() -> None:
    camera = CameraSettings()
    assert camera.replace(bit_depth=12).full_scale == 4095
    with pytest.raises(ValueError, match="blur_step_px"):
        camera.replace(blur_step_px=-1.0)


def test_bad_scatter_and_drop_spec_name_the_field() -> None:
    with pytest.raises(ValueError, match="DropScatter.impact_velocity_m_s"):
        DropScatter(impact_velocity_m_s=-0.1)
    assert all(value == 0.0 for value in vars(DropScatter.none()).values())
    with pytest.raises(ValueError, match="DropSpec.radius_m"):
        DropSpec(radius_m=0.0, layer_thickness_m=0.0, v_impact_m_s=1.0)
    with pytest.raises(ValueError, match="DropSpec.viscosity_pa_s"):
        DropSpec(radius_m=1e-3, layer_thickness_m=0.0, v_impact_m_s=1.0, viscosity_pa_s=0.0)
