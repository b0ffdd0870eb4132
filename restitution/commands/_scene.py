"""The scene options every command that tracks shares: region of interest, turn, flip, the
wall-row hint and a settings file."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:
    from restitution.drop.fit import FitSettings
    from tracking.io.view import View
    from tracking.track import TrackSettings


def _roi(value: str | None) -> tuple[int, int, int, int] | None:
    if value is None:
        return None
    parts = value.replace(",", ":").split(":")
    try:
        numbers = tuple(int(p) for p in parts)
    except ValueError:
        numbers = ()
    if len(numbers) != 4:
        raise click.BadParameter(f"{value!r}: give ROW0:ROW1:COL0:COL1 in pixels, e.g. 0:400:420:640",
                                 param_hint="--roi")
    return numbers  # type: ignore[return-value]


def scene_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Add --roi, --rotate, --wall-side, --flip, --wall-row and --settings to a command."""
    options = [
        click.option("--roi", metavar="R0:R1:C0:C1", default=None,
                     help="Region of interest of the camera frame, rows R0:R1 and columns C0:C1 "
                          "(pixels, end excluded), cut before anything else [default: the "
                          "recording's roi_px, else the whole frame]."),
        click.option("--rotate", type=click.Choice(["0", "90", "180", "270"]), default=None,
                     help="Turn the frame clockwise by this many degrees so that the wall is at "
                          "the bottom [default: the recording's rotate_deg / wall_side, else 0]."),
        click.option("--wall-side", type=click.Choice(["bottom", "left", "top", "right"]), default=None,
                     help="Where the wall is in the camera frame (the turn that brings it to the "
                          "bottom; instead of --rotate) [default: the recording's wall_side, else bottom]."),
        click.option("--flip", type=click.Choice(["none", "horizontal", "vertical"]), default=None,
                     help="Mirror the frame after the turn [default: the recording's flip, else none]."),
        click.option("--wall-row", type=float, default=None,
                     help="Row of the wall's top edge in the view, px: only an edge within 10 rows "
                          "is the wall; the level line there when none is seen [default: found]."),
        click.option("--settings", "settings_file", type=click.Path(exists=True, dir_okay=False, path_type=Path),
                     default=None,
                     help="TOML file with [track], [fit] and [view] settings (docs/own_experiment.md) "
                          "[default: the built-in settings; the options above override the file]."),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def scene_settings(roi: str | None, rotate: str | None, wall_side: str | None, flip: str | None,
                   wall_row: float | None, settings_file: Path | None
                   ) -> tuple[TrackSettings, FitSettings, View | None]:
    """The tracker's, the fit's and the view's settings from the options (they override the file).

    Raises
    ------
    click.BadParameter, click.ClickException
        A bad option value or settings file, with the reason.
    """
    from restitution.drop.fit import FitSettings
    from restitution.batch.settings_file import SettingsFileError, read_settings
    from tracking.io.view import ROTATION_FOR_WALL, View
    from tracking.track import TrackSettings

    track, fit, view = TrackSettings(), FitSettings(), None
    if settings_file is not None:
        try:
            track, fit, view = read_settings(settings_file)
        except SettingsFileError as exc:
            raise click.ClickException(str(exc)) from exc
    if rotate is not None and wall_side is not None:
        raise click.BadParameter("give --rotate or --wall-side, not both", param_hint="--wall-side")
    turn = int(rotate) if rotate is not None else (ROTATION_FOR_WALL[wall_side] if wall_side else None)
    region = _roi(roi)
    if region is not None or turn is not None or flip is not None:
        base = view or View()
        try:
            view = View(roi_px=region if region is not None else base.roi_px,
                        rotate_deg=turn if turn is not None else base.rotate_deg,
                        flip=flip or base.flip)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--roi") from exc
    if wall_row is not None:
        try:
            track = dataclasses.replace(track, wall_row_px=wall_row)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--wall-row") from exc
    return track, fit, view
