"""The two figures of every drop: its v(x) curve with both fits (paper Fig 7) and a strip of key
frames with what the tracker found drawn on them.

Both are drawn with OpenCV straight into pixels (:mod:`restitution.drop.chart`,
:func:`tracking.diagnostics.overlay`), at the cost of a few milliseconds a drop instead of the
~200 ms two matplotlib figures took (more than tracking the drop). The strip reuses the frames
the tracker read (:mod:`restitution.drop.frame_keeper`) and is a JPEG (camera frames: a tenth of the
PNG's size and encoding time). Files go into ``figures/drops/<shard>/``, 256 sub-folders chosen
by a hash of the video name, so no folder holds more than a few dozen files even at 10,000
recordings. Every file is written atomically.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
import pandas as pd

from restitution.drop.chart import BLACK, BLUE, CYAN, GREY, LIGHT_GREY, RED, LineChart
from restitution.drop.fit import FlightFit, ImpactFit
from restitution.drop.kinematics import Kinematics
from restitution.outputs import atomic_write
from tracking.diagnostics import label, overlay, overlay_items, overlay_key

if TYPE_CHECKING:
    from tracking.io import FrameSource
    from tracking.track import TrackMeta

#: file-name endings of a drop's figures, by kind
FIGURE_SUFFIXES = {"vx": "_vx.png", "overlay": "_overlay.jpg"}
#: JPEG quality of the key-frame strip (4:4:4 chroma, so the 1 px coloured lines stay sharp)
JPEG_QUALITY = 90


def drop_figures_dir(out_dir: Path, video: str) -> Path:
    """The folder of ``video``'s figures: ``figures/drops/<2 hex digits of its name's SHA-1>/``."""
    shard = hashlib.sha1(video.encode("utf-8")).hexdigest()[:2]
    return Path(out_dir) / "figures" / "drops" / shard


def drop_figure_paths(out_dir: Path, video: str) -> dict[str, Path]:
    """Where ``video``'s figures go, by kind (``vx``, ``overlay``)."""
    folder = drop_figures_dir(out_dir, video)
    return {kind: folder / f"{video}{suffix}" for kind, suffix in FIGURE_SUFFIXES.items()}


def save_drop_figures(out_dir: Path, video: str, frames: FrameSource, track: pd.DataFrame, meta: TrackMeta,
                      kin: Kinematics, fit: ImpactFit) -> list[Path]:
    """Write both figures of one drop (see :func:`save_velocity_curve`, :func:`save_overlay`).

    Returns
    -------
    list of Path
        The v(x) curve and the key-frame strip.
    """
    paths = drop_figure_paths(out_dir, video)
    return [save_velocity_curve(kin, fit, paths["vx"], title=video),
            save_overlay(frames, track, meta, fit, paths["overlay"], mm_per_px=kin.scale.m_per_px * 1e3)]


def _fit_curve(fit: FlightFit, t_from: float, t_to: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(t_from, t_to, 60)
    return fit.position(t) * 1e3, fit.velocity(t)


def save_velocity_curve(kin: Kinematics, fit: ImpactFit, path: Path, *, title: str = "") -> Path:
    """The drop's velocity-displacement curve with both fits, in the style of the paper's Fig 7.

    Parameters
    ----------
    kin : Kinematics
        The drop (smoothed ``v_m_s`` against ``x_m``).
    fit : ImpactFit
        Its fits; drawn over their windows and extended to contact / rupture.
    path : Path
        PNG to write (640 x 420 px).
    title : str
        Figure title (the video name).

    Returns
    -------
    Path
    """
    table = kin.table
    x_mm, v = table["x_m"].to_numpy(float) * 1e3, table["v_m_s"].to_numpy(float)
    curves = []
    if fit.approach is not None and np.isfinite(fit.t_contact_s):
        curves.append((*_fit_curve(fit.approach, fit.approach.t_s[0], fit.t_contact_s), BLUE,
                       f"approach fit, v = {fit.v_m_s:.3f} m/s"))
    if fit.rebound is not None and np.isfinite(fit.t_rupture_s):
        curves.append((*_fit_curve(fit.rebound, fit.t_rupture_s, fit.rebound.t_s[-1]), RED,
                       f"rebound fit, |v_R| = {fit.v_r_m_s:.3f} m/s"))
    wall_mm = kin.layer_thickness_m * 1e3 if not kin.dry and np.isfinite(kin.layer_thickness_m) else np.nan
    xs = np.concatenate([x_mm, [0.0, wall_mm], *[c[0] for c in curves]])
    ys = np.concatenate([v, [0.0], *[c[1] for c in curves]])
    chart = LineChart(LineChart.padded(xs), LineChart.padded(ys))
    chart.hline(0.0, LIGHT_GREY)
    chart.line(x_mm, v, GREY, marker=True, label="measured (smoothed)")
    for x_fit, v_fit, colour, text in curves:
        chart.line(x_fit, v_fit, colour, thickness=2, label=text)
    chart.vline(0.0, CYAN, label="film surface (x = 0)")
    if np.isfinite(wall_mm):
        chart.vline(wall_mm, BLACK, label="wall (x = h_s)")
    status = "stuck" if fit.stuck else f"e_n = {fit.e_n:.3f} +/- {fit.e_n_err:.3f}"
    chart.axes("displacement x (mm)", "velocity v (m/s, downward > 0)",
               f"{title}  {status}" if fit.success else f"{title}  failed: {fit.message}")
    chart.legend()
    data = chart.png()
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def key_frames(track: pd.DataFrame, fit: ImpactFit) -> list[int]:
    """Positions in ``track`` of the frames worth seeing: approach, contact, deepest, rupture, rebound."""
    seen = np.flatnonzero(track["quality"].to_numpy() != "lost")
    if seen.size == 0:
        return []
    labels = track.index.to_numpy()[seen]
    t = track["t_s"].to_numpy(float)[seen]
    picks = [int(labels[0])]
    for instant in (fit.t_contact_s, fit.t_rupture_s):
        if np.isfinite(instant):
            picks.append(int(labels[np.argmin(np.abs(t - instant))]))
    picks.append(int(labels[np.nanargmax(track["row_px"].to_numpy(float)[seen])]))  # the deepest
    if "bridge" in track.columns:
        bridged = labels[track["bridge"].to_numpy()[seen].astype(bool)]
        if bridged.size:
            picks.append(int(bridged[-1]))  # the last frame with a neck
    if fit.rebound is not None:
        picks.append(int(labels[np.argmin(np.abs(t - fit.rebound.t_s[-1]))]))
    return sorted(set(picks))


def save_overlay(frames: FrameSource, track: pd.DataFrame, meta: TrackMeta, fit: ImpactFit, path: Path,
                 *, mm_per_px: float | None = None) -> Path:
    """A strip of key frames with the tracked outline, neck, surface and wall lines drawn on them.

    Each tile is :func:`tracking.diagnostics.overlay` of one key frame (:func:`key_frames`),
    labelled with its frame number and time from frame 0 (ms), a white line between two; under
    the strip the key of the colours drawn (:func:`tracking.diagnostics.overlay_items`) and a
    scale bar (:func:`tracking.diagnostics.overlay_key`).

    Parameters
    ----------
    frames : tracking.io.FrameSource
        The recording's frames (best a :class:`restitution.drop.frame_keeper.KeptFrames`: no frame
        is decoded again).
    track : pandas.DataFrame
        Its Track table.
    meta : tracking.track.TrackMeta
        Surface and wall lines.
    fit : ImpactFit
        Picks the contact and rupture frames.
    path : Path
        JPEG to write.
    mm_per_px : float, optional
        Scale for the scale bar.

    Returns
    -------
    Path
    """
    picked = track.loc[key_frames(track, fit)]
    rows, cols = frames.shape
    key = overlay_key(cols * max(len(picked), 1), mm_per_px, overlay_items(picked, meta))
    strip = np.zeros((rows + key.shape[0], key.shape[1], 3), np.uint8)  # tiles, then the key under them
    strip[rows:] = key
    # each tile's Track row as a mapping (what overlay reads of it; a Series per row is ~0.1 ms)
    for k, row in enumerate(picked.to_dict("records")):
        tile = strip[:rows, k * cols:(k + 1) * cols]
        tile[:] = overlay(frames[int(row["frame"])], row, meta)
        label(tile, f"f{int(row['frame'])}  t = {1e3 * float(row['t_s']):.2f} ms")
        if k:
            tile[:, 0] = 255  # a white line between two frames
    ok, data = cv2.imencode(".jpg", strip, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY,
                                            cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444])
    if not ok:
        raise OSError(f"cannot encode the overlay image {path}")
    return atomic_write(path, lambda tmp: tmp.write_bytes(data.tobytes()))
