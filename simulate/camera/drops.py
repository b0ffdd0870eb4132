"""The synthetic high-speed camera: simulated impacts rendered as backlit 4000 fps recordings.

There are no real recordings of this experiment, so the tracker's accuracy is measured on
these: every frame comes with its ground truth (docs/CONTRACTS.md section 3)::

    from simulate.camera import CameraSettings, DropScatter, render_drop, write_drop, render_batch
    drop = render_drop(params, CameraSettings(), seed=0)      # simulate + render one drop
    drop.frames, drop.truth, drop.summary, drop.sidecar
    write_drop(drop, "out/drop_000", fmt="avi")   # + drop_000.json, .truth.json, .truth.csv
    render_batch(params, 50, "out/", DropScatter(), fmt="avi", seed=1)   # a condition

The parts: :mod:`simulate.camera.settings` (camera and scatter settings),
:mod:`simulate.camera.timeline` (free fall + simulation + flight),
:mod:`simulate.camera.compose` (frames and truth of one motion),
:mod:`simulate.camera.render` (scene, optics, sensor), :mod:`simulate.camera.writers`
(AVI, TIFF, MRAW). See docs/camera.md for what the numbers mean and what still looks unreal.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from simulate._pool import ProcessPool
from simulate.camera.compose import TRUTH_COLUMNS, DropSpec, RenderedDrop, render_motion
from simulate.camera.settings import CameraSettings, DropScatter
from simulate.camera.writers import SUFFIXES, write_avi, write_avi_ffmpeg, write_mraw, write_tiff
from simulate.errors import SimulationError
from simulate.params import ImpactParams

__all__ = [
    "CameraSettings",
    "DropScatter",
    "RenderedDrop",
    "TRUTH_COLUMNS",
    "condition_label",
    "draw_scatter",
    "render_batch",
    "render_drop",
    "sidecar_for",
    "write_drop",
]

#: summary keys written to ``<stem>.truth.json`` (docs/CONTRACTS.md section 3, plus the tilt;
#: surface and wall rows are those of the lines at the image's centre column)
SUMMARY_KEYS = ("fps", "mm_per_px", "radius_px", "surface_row_px", "wall_row_px", "t_surface_s",
                "t_wall_s", "t_rupture_s", "v_impact_m_s", "v_rebound_m_s", "e_n", "stuck",
                "rupture_height_m", "layer_thickness_m", "viscosity_pa_s", "seed", "tilt_rad")


def condition_label(params: ImpactParams) -> str:
    """A folder-friendly name of a condition, e.g. ``h200um_eta4.5mPas_v2.36`` or ``dry_v2.36``."""
    velocity = f"v{params.impact_velocity_m_s:.3g}"
    if params.layer.dry:
        return f"dry_{velocity}"
    return (f"h{params.layer.thickness_m * 1e6:.4g}um_eta{params.liquid.viscosity_pa_s * 1e3:.4g}"
            f"mPas_{velocity}")


def sidecar_for(params: ImpactParams, camera: CameraSettings) -> dict[str, Any]:
    """The metadata a lab writes beside a recording of this condition (lab units).

    Keys of docs/CONTRACTS.md section 2: fps, mm_per_px, exposure_s, the granule, the film
    and the liquid, and a free ``condition`` label.
    """
    def lab(value: float) -> float:
        return float(f"{value:.10g}")  # 0.2, not 0.19999999999999998, as a person writes it

    sidecar: dict[str, Any] = {
        "fps": camera.fps,
        "mm_per_px": camera.mm_per_px,
        "exposure_s": lab(camera.exposure_s),
        "granule_diameter_mm": lab(params.granule.diameter_m * 1e3),
        "granule_density_kg_m3": params.granule.density_kg_m3,
        "layer_thickness_mm": lab(params.layer.thickness_m * 1e3),
        "condition": condition_label(params),
    }
    if not params.layer.dry:
        sidecar.update({
            "viscosity_mPas": lab(params.liquid.viscosity_pa_s * 1e3),
            "surface_tension_mN_m": lab(params.liquid.surface_tension_n_m * 1e3),
            "liquid_density_kg_m3": params.liquid.density_kg_m3,
        })
    return sidecar


@dataclasses.dataclass(frozen=True)
class ScatteredDrop:
    """One drop's draw from a :class:`DropScatter`: true parameters and horizontal motion."""

    params: ImpactParams
    col_offset_m: float
    horizontal_velocity_m_s: float


def draw_scatter(params: ImpactParams, scatter: DropScatter,
                 rng: np.random.Generator) -> ScatteredDrop:
    """Draw one drop's deviations from the nominal condition.

    Parameters
    ----------
    params : ImpactParams
        The nominal condition.
    scatter : DropScatter
        Standard deviations of the scatter.
    rng : numpy.random.Generator
        Source of the draws (always seven draws, so drop k of a seed is reproducible).

    Returns
    -------
    ScatteredDrop
        True parameters of the drop (impact speed, film thickness, damping alpha_d or the
        dry restitution it is derived from, rupture height or withdrawal constant, granule
        diameter) and its horizontal offset and velocity.
    """
    z = rng.standard_normal(7)
    changes: dict[str, Any] = {
        "impact_velocity_m_s": max(params.impact_velocity_m_s
                                   + scatter.impact_velocity_m_s * z[0], 0.05),
        "granule_diameter_m": max(params.granule.diameter_m
                                  + scatter.granule_diameter_m * z[6], 0.1e-3),
    }
    if not params.layer.dry:
        changes["layer_thickness_m"] = max(params.layer.thickness_m
                                           + scatter.layer_thickness_m * z[1], 1e-6)
    contact = params.contact
    if contact.damping_alpha is not None:
        changes["contact_damping_alpha"] = max(
            contact.damping_alpha * (1 + scatter.alpha_d * z[2]), 0.0)
    else:
        changes["contact_dry_restitution"] = float(np.clip(
            contact.dry_restitution * (1 - scatter.alpha_d * z[2]), 0.05, 1.0))
    factor = max(1 + scatter.rupture_height * z[3], 0.2)
    if params.rupture.rule == "given":
        changes["rupture_height_m"] = params.rupture.height_m * factor
    elif params.rupture.rule == "film_withdrawal":
        changes["rupture_withdrawal_constant"] = params.rupture.withdrawal_constant * factor
    return ScatteredDrop(params=params.replace(**changes),
                         col_offset_m=scatter.col_offset_m * z[4],
                         horizontal_velocity_m_s=scatter.horizontal_velocity_m_s * z[5])


def render_drop(params: ImpactParams, camera: CameraSettings = CameraSettings(), seed: int = 0,
                *, nominal: ImpactParams | None = None, col_offset_m: float = 0.0,
                horizontal_velocity_m_s: float = 0.0, rig_seed: int | None = None,
                progress: Callable[[], Any] | None = None) -> RenderedDrop:
    """Simulate one impact and render it as a recording with ground truth.

    Parameters
    ----------
    params : ImpactParams
        The true parameters of this drop (SI).
    camera : CameraSettings
        The camera.
    seed : int
        Seed of the drop's random draws (trigger phase, flicker phase, sensor noise).
    nominal : ImpactParams, optional
        The condition the lab *thinks* it ran (for the sidecar); default ``params``.
    col_offset_m, horizontal_velocity_m_s : float
        Horizontal offset (m) and velocity (m/s) of the granule.
    rig_seed : int, optional
        Seed of the dust and wall texture (shared by a batch); default ``seed``.
    progress : callable, optional
        Called after each rendered frame.

    Returns
    -------
    RenderedDrop
        ``frames`` (n, rows, cols), ``truth`` (per frame), ``summary`` (keys
        :data:`SUMMARY_KEYS`, times from frame 0), ``sidecar`` (of ``nominal``).

    Raises
    ------
    SimulationError
        When the simulation does not succeed.
    ValueError
        When the camera cannot show the drop (e.g. too few rows for the approach frames).
    """
    from simulate.integrate import simulate_impact

    result = simulate_impact(params)
    if not result.success:
        raise SimulationError(f"simulation of {condition_label(params)} failed: {result.message}")
    spec = DropSpec(radius_m=params.granule.radius_m, layer_thickness_m=params.layer.thickness_m,
                    v_impact_m_s=params.impact_velocity_m_s, col_offset_m=col_offset_m,
                    horizontal_velocity_m_s=horizontal_velocity_m_s,
                    gravity_m_s2=params.gravity_m_s2,
                    surface_tension_n_m=params.liquid.surface_tension_n_m,
                    liquid_density_kg_m3=params.liquid.density_kg_m3,
                    viscosity_pa_s=params.liquid.viscosity_pa_s)
    drop = render_motion(result, spec, camera, seed=seed,
                         rig_seed=seed if rig_seed is None else rig_seed, progress=progress)
    summary = dict(drop.summary)
    summary.update({
        "v_impact_m_s": float(result.v_impact_m_s),
        "v_rebound_m_s": float(result.v_rebound_m_s),
        "e_n": float(result.e_n),
        "stuck": bool(result.stuck),
        "rupture_height_m": float(result.rupture_height_m),
        "layer_thickness_m": params.layer.thickness_m,
        "viscosity_pa_s": params.liquid.viscosity_pa_s,
    })
    summary = {key: summary[key] for key in SUMMARY_KEYS}
    sidecar = sidecar_for(nominal if nominal is not None else params, camera)
    return dataclasses.replace(drop, summary=summary, sidecar=sidecar)


def _json_ready(mapping: dict[str, Any]) -> dict[str, Any]:
    """Plain JSON values: NaN -> null, numpy scalars -> Python scalars."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, (np.generic,)):
            value = value.item()
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        out[key] = value
    return out


def _write_json(path: Path, mapping: dict[str, Any]) -> None:
    path.write_text(json.dumps(_json_ready(mapping), indent=2) + "\n")


def _check_format(fmt: str) -> None:
    if fmt not in SUFFIXES:
        raise ValueError(f"fmt = {fmt!r}: must be one of {sorted(SUFFIXES)}")


def write_drop(drop: RenderedDrop, stem_path: str | Path, fmt: str = "avi") -> Path:
    """Write a rendered drop: the recording, its sidecar and its ground truth.

    Files: ``<stem>.avi|.tif|.mraw`` (+ ``.cihx``), ``<stem>.json`` (sidecar: fps, scale,
    condition), ``<stem>.truth.json`` (summary; NaN as null), ``<stem>.truth.csv`` (per frame).

    Parameters
    ----------
    drop : RenderedDrop
        What :func:`render_drop` returned.
    stem_path : str or Path
        Path without suffix; the folder must exist.
    fmt : {"avi", "avi-ffmpeg", "tiff", "mraw"}
        Recording format (AVI needs 8-bit frames; ``avi`` is OpenCV's MJPEG writer,
        ``avi-ffmpeg`` the FFmpeg command line's).

    Returns
    -------
    Path
        The recording file.
    """
    _check_format(fmt)
    stem = Path(stem_path)
    if not stem.parent.is_dir():
        raise ValueError(f"{stem.parent}: output folder does not exist")
    path = stem.with_name(stem.name + SUFFIXES[fmt])
    camera = drop.camera
    if fmt == "avi":
        write_avi(drop.frames, path)
    elif fmt == "avi-ffmpeg":
        write_avi_ffmpeg(drop.frames, path)
    elif fmt == "tiff":
        write_tiff(drop.frames, path, fps=camera.fps, mm_per_px=camera.mm_per_px)
    else:
        write_mraw(drop.frames, path, fps=camera.fps, exposure_s=camera.exposure_s,
                   bit_depth=camera.bit_depth)
    _write_json(stem.with_name(stem.name + ".json"), drop.sidecar)
    _write_json(stem.with_name(stem.name + ".truth.json"), drop.summary)
    drop.truth.to_csv(stem.with_name(stem.name + ".truth.csv"), index=False)
    return path


def render_batch(params: ImpactParams, n_drops: int, out_dir: str | Path,
                 scatter: DropScatter = DropScatter(), camera: CameraSettings = CameraSettings(),
                 fmt: str = "avi", seed: int = 0,
                 progress: Callable[[int], Any] | None = None, jobs: int = 1) -> list[Path]:
    """Render ``n_drops`` drops of one condition with scatter into a folder for ``process``.

    Writes ``drop_000.<ext>`` ... with sidecars and truth files (see :func:`write_drop`),
    ``experiment.json`` (the nominal condition, defaults for every drop) and
    ``batch.truth.csv`` (one row per drop: the summary keys plus the drawn offsets).

    Parameters
    ----------
    params : ImpactParams
        Nominal condition.
    n_drops : int
        Number of drops, >= 1.
    out_dir : str or Path
        Output folder (created if missing).
    scatter : DropScatter
        Drop-to-drop scatter; ``DropScatter(**{f: 0 ...})`` renders identical physics.
    camera : CameraSettings
        The camera (shared by all drops, as are the dust and wall texture).
    fmt : {"avi", "avi-ffmpeg", "tiff", "mraw"}
        Recording format (see :func:`write_drop`).
    seed : int
        Seed of the batch; drop k uses ``SeedSequence([seed, k])``, so any drop can be
        re-rendered alone.
    progress : callable, optional
        Called with 1 after each drop is written (e.g. a tqdm ``update``).
    jobs : int
        Drops rendered in parallel (local processes); the files do not depend on it.

    Returns
    -------
    list of Path
        The recordings, in drop order.
    """
    if not (isinstance(n_drops, int) and n_drops >= 1):
        raise ValueError(f"n_drops = {n_drops!r}: must be an integer >= 1")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs = {jobs!r}: must be an integer >= 1")
    _check_format(fmt)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "experiment.json", sidecar_for(params, camera))
    tasks = [(params, scatter, camera, fmt, seed, k, out) for k in range(n_drops)]
    if jobs == 1:
        rows = []
        for task in tasks:
            rows.append(_render_and_write(task))
            if progress is not None:
                progress(1)
    else:
        with ProcessPool(jobs) as pool:
            futures = [pool.submit(_render_and_write, task) for task in tasks]
            for future in as_completed(futures):
                future.result()  # re-raise a worker's error at once
                if progress is not None:
                    progress(1)
            rows = [future.result() for future in futures]
    pd.DataFrame(rows).to_csv(out / "batch.truth.csv", index=False)
    return [out / row["recording"] for row in rows]


def _render_and_write(task: tuple) -> dict[str, Any]:
    """Render and write drop k of a batch; returns its row of ``batch.truth.csv``."""
    params, scatter, camera, fmt, seed, k, out = task
    sequence = np.random.SeedSequence([seed, k])
    draw_seed, render_seed = (int(s) for s in sequence.generate_state(2))
    drawn = draw_scatter(params, scatter, np.random.default_rng(draw_seed))
    drop = render_drop(drawn.params, camera, seed=render_seed, nominal=params,
                       col_offset_m=drawn.col_offset_m,
                       horizontal_velocity_m_s=drawn.horizontal_velocity_m_s, rig_seed=seed)
    path = write_drop(drop, out / f"drop_{k:03d}", fmt)
    return {"recording": path.name, **drop.summary, "col_offset_m": drawn.col_offset_m,
            "horizontal_velocity_m_s": drawn.horizontal_velocity_m_s}
