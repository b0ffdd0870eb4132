"""``wetimpact render --out DIR``: synthetic recordings of one condition, ready for ``process``."""

from __future__ import annotations

from pathlib import Path

import click

from restitution.commands._model_options import PHYSICAL, si_values
from restitution.commands._options import (
    NON_NEGATIVE,
    POSITIVE,
    jobs_option,
    out_dir_option,
    progress_option,
    renamed_option,
    stack,
)

#: the model options of one rendered condition (the others keep the paper's values)
CONDITION = ("layer-um", "viscosity-mpas", "surface-tension-mn-m", "velocity-m-s",
             "rupture-height-mm", "alpha-d")


@click.command(short_help="Synthetic recordings of one condition, with ground truth.")
@out_dir_option("drop_000.avi ..., sidecars, ground truth, experiment.json")
@click.option("-n", "--drops", type=click.IntRange(min=1), default=50, show_default=True,
              help="Number of drops of this condition.")
@stack(*(PHYSICAL[name].decorator() for name in CONDITION))
@click.option("--format", "fmt", type=click.Choice(["avi", "avi-ffmpeg", "tiff", "mraw"]),
              default="avi", show_default=True,
              help="Recording format: MJPEG AVI (8-bit, container says 30 fps) written by "
                   "OpenCV or by the FFmpeg command line (avi-ffmpeg), multi-page TIFF or "
                   "Photron MRAW + .cihx.")
@click.option("--bit-depth", type=click.Choice(["8", "12", "16"]), default="8",
              show_default=True, help="Sensor bit depth (12 and 16 need --format tiff or mraw).")
@click.option("--fps", type=POSITIVE, default=4000.0, show_default=True,
              help="Recording frame rate in Hz (written to the sidecars, never to the AVI).")
@click.option("--mm-per-px", type=POSITIVE, default=0.025, show_default=True,
              help="Image scale in mm per pixel.")
@click.option("--rows", type=click.IntRange(min=64), default=512, show_default=True,
              help="Frame height in px (the wall is at the bottom).")
@click.option("--cols", type=click.IntRange(min=64), default=256, show_default=True,
              help="Frame width in px.")
@click.option("--exposure-us", type=POSITIVE, default=50.0, show_default=True,
              help="Shutter time in us (sets the motion blur).")
@click.option("--approach-frames", type=click.IntRange(min=2), default=15, show_default=True,
              help="Frames of free fall before the film surface (lower it for fast impacts).")
@click.option("--pinch-off/--no-pinch-off", default=True, show_default=True,
              help="Draw the bridge neck thinning to zero before rupture (capillary pinch-off "
                   "laws); without it the simulated bridge snaps while still thick.")
@click.option("--scatter/--no-scatter", default=True, show_default=True,
              help="Drop-to-drop scatter of velocity, position, film thickness, alpha_d and "
                   "rupture height (sizes: --velocity-sd-m-s, --layer-sd-um, --alpha-d-rel-sd, "
                   "--rupture-rel-sd).")
@renamed_option("--velocity-sd-m-s", old=["--velocity-sd"], type=NON_NEGATIVE, default=0.03,
                show_default=True, help="Standard deviation of the impact velocity in m/s.")
@click.option("--layer-sd-um", type=NON_NEGATIVE, default=5.0, show_default=True,
              help="Standard deviation of the true film thickness in um.")
@click.option("--alpha-d-rel-sd", type=NON_NEGATIVE, default=0.08, show_default=True,
              help="Relative standard deviation of alpha_d.")
@click.option("--rupture-rel-sd", type=NON_NEGATIVE, default=0.1, show_default=True,
              help="Relative standard deviation of the rupture height.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the batch; the same seed renders the same recordings.")
@jobs_option("Drops rendered (the files do not depend on it)")
@progress_option
def render(out_dir: Path, drops: int, fmt: str, bit_depth: str, fps: float, mm_per_px: float,
           rows: int, cols: int, exposure_us: float, approach_frames: int, pinch_off: bool,
           scatter: bool, velocity_sd_m_s: float, layer_sd_um: float, alpha_d_rel_sd: float,
           rupture_rel_sd: float, seed: int, jobs: int, progress: bool | None,
           **condition: float) -> None:
    """Render synthetic backlit high-speed recordings of one impact condition into DIR.

    Each drop is simulated with the paper's force balance (`wetimpact simulate`), with its
    own scatter, and filmed by a synthetic camera: illumination gradient, blur, motion blur,
    shot and read noise, 100 Hz lamp flicker, dust. DIR then holds drop_NNN.<ext> with a
    sidecar drop_NNN.json (fps, scale, condition), the ground truth drop_NNN.truth.json /
    .truth.csv, experiment.json (the nominal condition) and batch.truth.csv (one row per
    drop), ready for `wetimpact process DIR --out RESULTS`.

    \b
    Examples:
      wetimpact render --out rec/h200 --layer-um 200 --viscosity-mpas 4.5 --velocity-m-s 2.36
      wetimpact render --out rec/dry --layer-um 0 --drops 10 --format mraw --bit-depth 12
    """
    from tqdm import tqdm

    from simulate.camera import CameraSettings, DropScatter, render_batch
    from simulate.errors import SimulationError
    from simulate.params import ImpactParams

    try:
        params = ImpactParams.paper_default().replace(**si_values(CONDITION, condition))
        camera = CameraSettings(fps=fps, mm_per_px=mm_per_px, rows=rows, cols=cols,
                                col_centre_px=(cols - 1) / 2 + 0.3, exposure_s=exposure_us * 1e-6,
                                bit_depth=int(bit_depth), approach_frames=approach_frames,
                                pinch_off=pinch_off)
        spread = (DropScatter(impact_velocity_m_s=velocity_sd_m_s,
                              layer_thickness_m=layer_sd_um * 1e-6,
                              alpha_d=alpha_d_rel_sd, rupture_height=rupture_rel_sd)
                  if scatter else DropScatter.none())
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from exc
    if fmt.startswith("avi") and camera.bit_depth != 8:
        raise click.BadParameter("an MJPEG AVI holds 8-bit frames: use --format tiff or mraw "
                                 f"with --bit-depth {camera.bit_depth}", param_hint="--bit-depth")
    earlier = sorted(out_dir.glob("drop_[0-9]*")) if out_dir.is_dir() else []
    if earlier:
        raise click.ClickException(
            f"{out_dir} already holds rendered drops ({earlier[0].name}, ...): render into an empty "
            "folder or remove them first (`process` would mix the two batches)")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.ClickException(f"cannot create the output folder {out_dir}: {exc.strerror or exc}") from exc
    with tqdm(total=drops, unit="drop", desc="render",
              disable=None if progress is None else not progress) as bar:
        try:
            paths = render_batch(params, drops, out_dir, spread, camera, fmt=fmt, seed=seed,
                                 progress=bar.update, jobs=jobs)
        except (ValueError, SimulationError, OSError) as exc:
            raise click.ClickException(str(exc)) from exc
    import pandas as pd

    truth = pd.read_csv(out_dir / "batch.truth.csv")
    click.echo(f"{len(paths)} recording{'s' if len(paths) != 1 else ''} in {out_dir}: "
               f"true e_n {truth['e_n'].mean():.3f} "
               f"+- {truth['e_n'].std(ddof=1) if len(truth) > 1 else 0.0:.3f}, "
               f"{int(truth['stuck'].sum())} stuck (ground truth: {out_dir / 'batch.truth.csv'})")
