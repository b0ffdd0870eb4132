"""The scene-variation matrix of the synthetic camera: each nuisance alone and in combinations.

A tracker tuned on one look of one camera fails on the next lab's recordings. The matrix
renders the same physics through named nuisances, each a set of overrides of the base case
(``wetimpact render``'s camera and condition: 200 um film, 4.5 mPa s, 2.36 m/s, pinch-off,
drop-to-drop scatter):

* ``camera``: :class:`~simulate.camera.settings.CameraSettings` fields (look, optics, sensor,
  overlays, static objects),
* ``drop``: :meth:`ImpactParams.replace <simulate.params.ImpactParams.replace>` fields (speed,
  granule size, film),
* ``view``: :class:`ViewPlan` fields (how the granule enters the view, how long it is
  filmed),
* ``fmt``: the recording format.

Every case's frame follows its granule (:func:`fit_view`): the rows hold the free fall, the
rupture height and some flight, the columns a few radii, the record is capped a few ms after
the impact. So the cases stay small: the whole matrix renders in about a minute on one core.
Truth files are exactly those of ``wetimpact render`` (:func:`simulate.camera.render_batch`).

Use::

    python -m simulate.camera.matrix OUT [--drops 2] [--only NAME ...] [--seed 0] [--list]

writes ``OUT/<case>/drop_000.<ext>`` with sidecars and truth, ``experiment.json``,
``batch.truth.csv``, and ``OUT/matrix.csv`` (one row per case: its nuisances, format and
camera geometry). All cases use the same seed, so the drops' physics (their true e_n) is the
same in every case that changes only the camera.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from simulate.camera import render_batch
from simulate.camera.settings import CameraSettings, DropScatter
from simulate.camera.writers import SUFFIXES
from simulate.params import ImpactParams

#: the condition of every case before its overrides (as ``wetimpact render`` defaults)
BASE_PARAMS = ImpactParams.paper_default().replace(layer_thickness_m=200e-6,
                                                   rupture_height_m=2e-3,
                                                   contact_damping_alpha=0.23)
#: the camera of every case before its overrides and its fitted geometry
BASE_CAMERA = CameraSettings(pinch_off=True)
ENTRIES = ("whole", "border", "above", "late")


@dataclass(frozen=True)
class ViewPlan:
    """How a case's frame and record follow its granule (see :func:`fit_view`).

    Parameters
    ----------
    entry : {"whole", "border", "above", "late"}
        Where the granule is in frame 0: wholly in view (``approach_frames``), its centre
        just below the top border (part of it in view), just above the view (frame 0
        empty), or ``late_frames`` frames' fall above the view.
    free_fall_frames : int
        Frames of free fall with the granule wholly in view before the film surface, at
        least; the rows above the film are sized for them.
    free_fall_s : float
        The same as a time (s): the larger of the two rules at the case's fps.
    late_frames : int
        Empty frames before a late entry (about: the fall is slower further up).
    after_s : float
        Rest recorded (s) after a stuck granule's impact ends, at least ``free_fall_frames``
        frames and at most ``max_after_frames``. A rebounding granule is filmed until it
        leaves the view or falls back, at most ``max_after_frames`` frames after the impact.
    max_after_frames : int
        Cap of the frames after the impact (a fast camera reaches it first).
    rows, cols : int or None
        Frame size; None: sized to the granule and its path.
    ruler : bool
        A ruler beside the fall path (the frame is widened for it).
    """

    entry: str = "whole"
    free_fall_frames: int = 8
    free_fall_s: float = 2e-3
    late_frames: int = 30
    after_s: float = 4e-3
    max_after_frames: int = 60
    rows: int | None = None
    cols: int | None = None
    ruler: bool = False

    def __post_init__(self) -> None:
        if self.entry not in ENTRIES:
            raise ValueError(f"ViewPlan.entry = {self.entry!r}: must be one of {ENTRIES}")
        for name in ("free_fall_frames", "late_frames", "max_after_frames"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"ViewPlan.{name} = {value!r}: must be a positive integer")
        for name in ("free_fall_s", "after_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"ViewPlan.{name} = {getattr(self, name)!r}: must be >= 0")


@dataclass(frozen=True)
class Nuisance:
    """One named variation of the scene: overrides of the base case.

    Attributes
    ----------
    name : str
        Folder-friendly name.
    what : str
        One line saying what it shows.
    camera, drop, view : mapping
        Overrides of :class:`CameraSettings`, of ``ImpactParams.replace`` and of
        :class:`ViewPlan`.
    fmt : str or None
        Recording format (None: the base's MJPEG AVI written by OpenCV).
    """

    name: str
    what: str
    camera: Mapping[str, Any] = field(default_factory=dict)
    drop: Mapping[str, Any] = field(default_factory=dict)
    view: Mapping[str, Any] = field(default_factory=dict)
    fmt: str | None = None


def _faint(contrast: float) -> dict[str, Any]:
    """Overrides of a granule ``contrast`` darker than the backlight (look kept in proportion)."""
    faint = BASE_CAMERA.with_granule_contrast(contrast)
    return {name: getattr(faint, name)
            for name in ("granule_transmission", "limb_glow", "specular_core")}


NUISANCES: dict[str, Nuisance] = {n.name: n for n in (
    Nuisance("baseline", "the base camera and condition, frame fitted to the drop"),
    Nuisance("entry_border", "frame 0 shows part of the granule: centre just inside the top "
             "border", view={"entry": "border"}),
    Nuisance("entry_above", "frame 0 is empty: the granule enters through the top border",
             view={"entry": "above"}),
    Nuisance("entry_late", "about 30 empty frames before the granule enters",
             view={"entry": "late"}),
    Nuisance("fps_1000", "1000 fps (94 px of fall per frame)", camera={"fps": 1000.0}),
    Nuisance("fps_20000", "20000 fps, shutter open the whole frame (50 us)",
             camera={"fps": 20000.0}),
    Nuisance("speed_0p3", "0.3 m/s: the granule sticks in the film",
             drop={"impact_velocity_m_s": 0.3}),
    Nuisance("speed_5", "5 m/s (10 px of motion blur)", drop={"impact_velocity_m_s": 5.0}),
    Nuisance("scale_50um", "0.05 mm/px: a granule of radius 17.5 px", camera={"mm_per_px": 0.05}),
    Nuisance("scale_5um", "0.005 mm/px, a 1.5 mm granule of radius 150 px at 20000 fps "
             "with a 10 us shutter, rupture at 1 mm",
             camera={"mm_per_px": 0.005, "fps": 20000.0, "exposure_s": 10e-6},
             drop={"granule_diameter_m": 1.5e-3, "rupture_height_m": 1e-3},
             view={"free_fall_frames": 6, "free_fall_s": 0.0, "max_after_frames": 30}),
    Nuisance("radius_10px", "a 0.5 mm granule (radius 10 px) on a 50 um film",
             drop={"granule_diameter_m": 0.5e-3, "layer_thickness_m": 50e-6}),
    Nuisance("contrast_10pct", "granule only 10 % darker than the backlight",
             camera=_faint(0.10)),
    Nuisance("contrast_20pct", "granule 20 % darker than the backlight", camera=_faint(0.20)),
    Nuisance("noise_high", "a quarter of the full well (4000 e-) and 60 e- read noise",
             camera={"full_well_e": 4000.0, "read_noise_e": 60.0}),
    Nuisance("gradient_strong", "35 % illumination gradient and 35 % vignetting",
             camera={"gradient": 0.35, "vignetting": 0.35}),
    Nuisance("flicker_strong", "10 % lamp flicker at 100 Hz", camera={"flicker_amplitude": 0.10}),
    Nuisance("dust_heavy", "40 dust specks on the optics", camera={"dust_specks": 40}),
    Nuisance("text_scale_bar", "burned-in text (top left) and a 1 mm scale bar (top right)",
             camera={"overlay_text": "4000 fps 1/20000 s", "scale_bar_mm": 1.0}),
    Nuisance("ruler", "a translucent ruler with mm ticks beside the fall path",
             view={"ruler": True}),
    Nuisance("lobed_2pct", "outline lobed by 2 % of R (and 1 % three-lobed)",
             camera={"asphericity": 0.02}),
    Nuisance("spin_texture", "a rough surface texture spinning at 150 rev/s",
             camera={"surface_texture": 0.25, "spin_hz": 150.0}),
    Nuisance("liquid_cap", "a liquid cap of 0.15 R stays under the granule after rupture",
             camera={"liquid_cap": 0.15}),
    Nuisance("satellite_large", "a satellite droplet of 0.2 R after rupture",
             camera={"satellite_fraction": 0.2}),
    Nuisance("mirror_strong", "the granule's mirror image in the film at 70 % contrast",
             camera={"mirror_strength": 0.7}),
    Nuisance("mjpeg_ffmpeg", "MJPEG AVI written by the FFmpeg command line (4:2:2, q 5)",
             fmt="avi-ffmpeg"),
    Nuisance("bit12_mraw", "12-bit Photron MRAW", camera={"bit_depth": 12}, fmt="mraw"),
    Nuisance("bit16_tiff", "16-bit TIFF stack", camera={"bit_depth": 16}, fmt="tiff"),
    Nuisance("odd_size", "509 x 251 px frames (no stride divides them), TIFF",
             view={"rows": 509, "cols": 251}, fmt="tiff"),
    Nuisance("wall_3px", "the wall only 3 px above the bottom edge", camera={"wall_band_px": 3.0}),
    Nuisance("holder", "a 10 px wall plate with a dark holder below it",
             camera={"wall_band_px": 40.0, "wall_thickness_px": 10.0, "holder_width_px": 50.0}),
)}

#: combinations: name -> the nuisances it joins
COMBINATIONS: dict[str, tuple[str, ...]] = {
    "combo_border_faint_noisy": ("entry_border", "contrast_20pct", "noise_high"),
    "combo_clutter": ("text_scale_bar", "ruler", "dust_heavy", "holder", "gradient_strong"),
    "combo_fast_coarse": ("speed_5", "scale_50um", "fps_20000"),
    "combo_granule_looks": ("lobed_2pct", "spin_texture", "liquid_cap", "satellite_large",
                            "mirror_strong"),
    "combo_late_ffmpeg_flicker": ("entry_late", "mjpeg_ffmpeg", "flicker_strong"),
    "combo_slow_16bit_odd": ("speed_0p3", "bit16_tiff", "odd_size"),
}


@dataclass(frozen=True)
class MatrixCase:
    """One case of the matrix, ready to render.

    Attributes
    ----------
    name : str
        Folder name.
    nuisances : tuple of str
        The nuisances it joins (one for a single nuisance).
    what : str
        What it shows.
    params : ImpactParams
        Its nominal condition.
    camera : CameraSettings
        Its camera, geometry fitted (:func:`fit_view`).
    fmt : str
        Recording format.
    """

    name: str
    nuisances: tuple[str, ...]
    what: str
    params: ImpactParams
    camera: CameraSettings
    fmt: str


def combine(name: str, parts: Sequence[Nuisance]) -> Nuisance:
    """One nuisance made of several: their overrides joined.

    Raises
    ------
    ValueError
        When two parts set the same field (or the format) to different values.
    """
    joined: dict[str, dict[str, Any]] = {"camera": {}, "drop": {}, "view": {}}
    fmt: str | None = None
    for part in parts:
        for kind, overrides in (("camera", part.camera), ("drop", part.drop),
                                ("view", part.view)):
            for key, value in overrides.items():
                if key in joined[kind] and joined[kind][key] != value:
                    raise ValueError(f"combination {name}: {part.name} sets {kind} {key} = "
                                     f"{value!r}, another part {joined[kind][key]!r}")
                joined[kind][key] = value
        if part.fmt is not None:
            if fmt is not None and fmt != part.fmt:
                raise ValueError(f"combination {name}: formats {fmt!r} and {part.fmt!r}")
            fmt = part.fmt
    return Nuisance(name, " + ".join(part.what for part in parts), fmt=fmt, **joined)


def fit_view(params: ImpactParams, camera: CameraSettings,
             plan: ViewPlan = ViewPlan()) -> CameraSettings:
    """The camera with its frame size, entry and record length fitted to a drop.

    Rows: the wall band, the film, and above it the larger of the free fall in view
    (``free_fall_frames`` or ``free_fall_s``, whichever is longer, plus the granule) and the
    rupture height plus 4 R (flight after rupture), plus 0.3 R + 10 px. Columns: 3.2 R +
    48 px, centred on the fall path, widened on the right for a ruler (its near edge 1.5 R +
    8 px beside the path, 8 px from the frame edge). Both are rounded up to even sizes unless
    the plan gives them. Record: the frames before the film contact, then a rebound until the
    granule leaves the view or falls back (the camera's own stop) or ``after_s`` of rest,
    within ``max_after_frames`` frames after the simulated impact ends.

    Parameters
    ----------
    params : ImpactParams
        The nominal condition (simulated once to know when the impact ends).
    camera : CameraSettings
        The camera whose look, scale and rate the case chose.
    plan : ViewPlan
        Entry, free-fall frames and record length.

    Returns
    -------
    CameraSettings
        ``camera`` with rows, cols, col_centre_px, approach_frames or start_row_px,
        max_frames and (with a ruler) ruler_col_px set.
    """
    from simulate.integrate import simulate_impact

    result = simulate_impact(params)
    m, fps = camera.m_per_px, camera.fps
    radius = params.granule.radius_m / m
    v, g = params.impact_velocity_m_s, params.gravity_m_s2
    free = max(plan.free_fall_frames, math.ceil(plan.free_fall_s * fps - 1e-9))
    t_free = free / fps
    fall = (v * t_free - 0.5 * g * t_free**2) / m
    rupture = result.rupture_height_m / m if math.isfinite(result.rupture_height_m) else 0.0
    above = max(fall + 2 * radius, rupture + 4 * radius) + 0.3 * radius + 10.0
    film = params.layer.thickness_m / m
    rows = plan.rows or _even(above + film + camera.wall_band_px)
    left = 1.6 * radius + 24.0
    right = max(left, 1.5 * radius + camera.ruler_width_px + 16.0) if plan.ruler else left
    cols = plan.cols or _even(left + right)
    centre = (plan.cols - 1) / 2 + 0.3 if plan.cols else left + 0.3
    changes: dict[str, Any] = {"rows": rows, "cols": cols, "col_centre_px": centre}
    if plan.ruler:
        changes["ruler_col_px"] = centre + 1.5 * radius + 8.0 + camera.ruler_width_px / 2
    travel = v / fps / m  # px per frame at the film
    contact_row = rows - 0.5 - camera.wall_band_px - film - radius
    start = {"whole": None, "border": 0.25 * radius, "above": -radius - 0.5,
             "late": -radius - plan.late_frames * travel}[plan.entry]
    if start is None:
        before = free
        changes["approach_frames"] = free
    else:
        x = (start - contact_row) * m
        t_start = (-v + math.sqrt(max(v * v + 2 * g * x, 0.0))) / g if g > 0 else x / v
        before = math.ceil(-t_start * fps) + 1
        changes["start_row_px"] = start
    after = (min(max(math.ceil(plan.after_s * fps), plan.free_fall_frames),
                 plan.max_after_frames) if result.stuck else plan.max_after_frames)
    changes["max_frames"] = before + math.ceil(result.t_end_s * fps) + after
    return camera.replace(**changes)


def _even(size_px: float) -> int:
    """The even number of pixels at or above ``size_px`` (OpenCV's MJPEG writer crops odd sizes)."""
    return 2 * math.ceil(size_px / 2 - 1e-9)


def build_case(nuisance: Nuisance, parts: tuple[str, ...] | None = None) -> MatrixCase:
    """The renderable case of a nuisance: base condition and camera with its overrides."""
    params = BASE_PARAMS.replace(**nuisance.drop)
    camera = fit_view(params, BASE_CAMERA.replace(**nuisance.camera), ViewPlan(**nuisance.view))
    return MatrixCase(name=nuisance.name, nuisances=parts or (nuisance.name,),
                      what=nuisance.what, params=params, camera=camera,
                      fmt=nuisance.fmt or "avi")


def case_names() -> list[str]:
    """Names of all cases: every nuisance alone, then the combinations."""
    return list(NUISANCES) + list(COMBINATIONS)


def matrix_cases(only: Sequence[str] | None = None) -> Iterator[MatrixCase]:
    """The cases of the matrix, in :func:`case_names` order.

    Parameters
    ----------
    only : sequence of str, optional
        Names of the cases to yield (default: all).

    Raises
    ------
    ValueError
        For a name that is no case.
    """
    names = case_names()
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise ValueError(f"unknown matrix case(s) {unknown}: choose from {names}")
    for name in names:
        if only and name not in only:
            continue
        if name in NUISANCES:
            yield build_case(NUISANCES[name])
        else:
            parts = COMBINATIONS[name]
            yield build_case(combine(name, [NUISANCES[p] for p in parts]), parts)


def _case_row(case: MatrixCase, drops: int) -> dict[str, Any]:
    c = case.camera
    return {"case": case.name, "nuisances": "+".join(case.nuisances), "drops": drops,
            "fmt": case.fmt, "fps": c.fps, "mm_per_px": c.mm_per_px, "rows": c.rows,
            "cols": c.cols, "bit_depth": c.bit_depth,
            "radius_px": case.params.granule.radius_m / c.m_per_px,
            "v_impact_m_s": case.params.impact_velocity_m_s,
            "layer_thickness_m": case.params.layer.thickness_m, "what": case.what}


def render_matrix(out_dir: str | Path, drops: int = 2, only: Sequence[str] | None = None,
                  seed: int = 0, scatter: DropScatter = DropScatter(),
                  progress: Callable[[MatrixCase], Any] | None = None) -> list[Path]:
    """Render the matrix: one folder per case, as ``wetimpact render`` writes one condition.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created); ``<case>/`` holds the drops, ``matrix.csv`` lists the cases.
    drops : int
        Drops per case, >= 1.
    only : sequence of str, optional
        Cases to render (default: all of :func:`case_names`).
    seed : int
        Seed of every case's batch (the same drops' physics in each case).
    scatter : DropScatter
        Drop-to-drop scatter (default: that of ``wetimpact render``).
    progress : callable, optional
        Called with each case before it is rendered.

    Returns
    -------
    list of Path
        The case folders.

    Raises
    ------
    ValueError
        For an unknown case, or a case folder that already holds rendered drops.
    """
    out = Path(out_dir)
    cases = list(matrix_cases(only))
    for case in cases:
        if any((out / case.name).glob("drop_[0-9]*")):
            raise ValueError(f"{out / case.name} already holds rendered drops: render the "
                             "matrix into an empty folder")
    out.mkdir(parents=True, exist_ok=True)
    folders = []
    for case in cases:
        if progress is not None:
            progress(case)
        folder = out / case.name
        render_batch(case.params, drops, folder, scatter, case.camera, fmt=case.fmt, seed=seed)
        folders.append(folder)
    pd.DataFrame([_case_row(case, drops) for case in cases]).to_csv(out / "matrix.csv",
                                                                    index=False)
    return folders


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m simulate.camera.matrix OUT [--drops N] [--only NAME ...]``."""
    parser = argparse.ArgumentParser(
        prog="python -m simulate.camera.matrix",
        description="Render the synthetic camera's scene-variation matrix (each nuisance "
                    "alone and in combinations) into OUT/<case>/, with truth files.")
    parser.add_argument("out", type=Path, nargs="?", help="output folder")
    parser.add_argument("--drops", type=int, default=2, help="drops per case (default 2)")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="render only these cases")
    parser.add_argument("--seed", type=int, default=0, help="seed of every case (default 0)")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    args = parser.parse_args(argv)
    if args.list:
        for case in matrix_cases(args.only):
            print(f"{case.name:28s} {case.fmt:10s} {case.camera.cols}x{case.camera.rows} "
                  f"{case.camera.fps:g} fps  {case.what}")
        return 0
    if args.out is None:
        parser.error("OUT is required (or --list)")
    if args.drops < 1:
        parser.error("--drops must be >= 1")
    try:
        folders = render_matrix(args.out, args.drops, args.only, args.seed,
                                progress=lambda case: print(f"rendering {case.name}",
                                                            file=sys.stderr, flush=True))
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"{len(folders)} cases x {args.drops} drops in {args.out} (matrix.csv lists them)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
