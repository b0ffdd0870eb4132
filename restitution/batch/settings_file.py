"""``--settings FILE``: the tracker's, the fit's and the view's settings from a TOML file.

    [track]                 # tracking.track.TrackSettings
    edge_search_px = 20
    lost_s = 2.5e-3
    wall_row_px = 372.0

    [fit]                   # restitution.drop.fit.FitSettings (SI)
    surface_margin_m = 3e-5
    approach_window_s = 4e-3

    [view]                  # tracking.io.View: region of interest, turn, flip (or wall_side)
    roi_px = [0, 400, 420, 640]
    wall_side = "bottom"

Every key is checked: an unknown one names the section and the closest known field, a bad
value the field and the rule it breaks.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from pathlib import Path
from typing import Any

from restitution.errors import RestitutionError
from restitution.drop.fit import FitSettings
from tracking.io.view import View
from tracking.track import TrackSettings

_SECTIONS = {"track": TrackSettings, "fit": FitSettings}
_VIEW_KEYS = ("roi_px", "rotate_deg", "flip", "wall_side")


class SettingsFileError(RestitutionError):
    """A settings file that cannot be read or holds an unknown key or a bad value."""


def read_settings(path: Path) -> tuple[TrackSettings, FitSettings, View | None]:
    """The settings a TOML file gives (defaults for what it leaves out).

    Parameters
    ----------
    path : Path
        The settings file.

    Returns
    -------
    (TrackSettings, FitSettings, View or None)
        The view is None when the file has no ``[view]`` section (each recording's own metadata
        then decides its view).

    Raises
    ------
    SettingsFileError
        Unreadable file, invalid TOML, an unknown section or key (with the closest known one),
        or a value its settings class refuses.
    """
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SettingsFileError(f"{path}: cannot read the settings file: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SettingsFileError(f"{path}: invalid TOML: {exc}") from exc
    unknown = sorted(set(data) - set(_SECTIONS) - {"view"})
    if unknown:
        raise SettingsFileError(f"{path}: unknown section [{unknown[0]}]: the sections are [track], [fit] and [view]")
    built = []
    for name, cls in _SECTIONS.items():
        values = _section(path, name, data.get(name, {}), [f.name for f in dataclasses.fields(cls)])
        try:
            built.append(cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}))
        except (TypeError, ValueError) as exc:
            raise SettingsFileError(f"{path}: [{name}] {exc}") from exc
    view = None
    if "view" in data:
        values = _section(path, "view", data["view"], list(_VIEW_KEYS))
        try:
            view = View.from_metadata(values)
        except (TypeError, ValueError) as exc:
            raise SettingsFileError(f"{path}: [view] {exc}") from exc
    return built[0], built[1], view


def _section(path: Path, name: str, values: Any, fields: list[str]) -> dict[str, Any]:
    """A section's table, every key one of ``fields``."""
    if not isinstance(values, dict):
        raise SettingsFileError(f"{path}: [{name}] must be a table of settings")
    for key in values:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(fields)}"
            raise SettingsFileError(f"{path}: [{name}] has no setting {key!r}{hint}")
    return dict(values)
