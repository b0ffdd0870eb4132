"""Make the synthetic-camera figures of docs/camera.md (run from the repository root).

    python docs/img/camera_figures.py [--realdata ../shared/realdata]

Writes docs/img/camera_frames.png (approach, in the film, bridge, after rupture for a thin
and a thick film), and, when the real data folder is there, docs/img/camera_vs_real.png:
the real backlit 2.5 mm sphere of the pyMRAW sample (MIT, (c) 2024 LADISK) beside a
synthetic granule, with their intensity profiles through the centre.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from simulate.camera import CameraSettings, render_drop  # noqa: E402
from simulate.params import ImpactParams  # noqa: E402

HERE = Path(__file__).resolve().parent


def _moments(truth, summary) -> dict[str, int]:
    """Frame numbers of the four moments shown."""
    fps = summary["fps"]
    phase = truth["phase"]
    approach = int(truth.index[phase == "approach"][-4])
    in_film = int(truth.index[phase.isin(["penetration", "wall_contact"])][-1]) if phase.isin(
        ["penetration", "wall_contact"]).any() else int(summary["t_surface_s"] * fps) + 1
    bridge = truth.index[truth["bridge"]]
    rupture = int(np.ceil(summary["t_rupture_s"] * fps))
    return {"approach": approach, "in the film": in_film,
            "bridge": int(bridge[len(bridge) // 2]), "just after rupture": rupture}


def frames_figure(out: Path) -> None:
    cases = {"200 um film, 4.5 mPa s": 200e-6, "500 um film, 4.5 mPa s": 500e-6}
    fig, axes = plt.subplots(2, 4, figsize=(10, 6.4))
    for row, (label, layer) in enumerate(cases.items()):
        drop = render_drop(ImpactParams.paper_default().replace(layer_thickness_m=layer),
                           CameraSettings(pinch_off=True), seed=3)  # as `wetimpact render`
        for col, (moment, i) in enumerate(_moments(drop.truth, drop.summary).items()):
            t = drop.truth.iloc[i]
            r0 = int(min(t.row_px - 60, drop.summary["wall_row_px"] - 150))
            ax = axes[row, col]
            ax.imshow(drop.frames[i, r0:r0 + 180, 40:216], cmap="gray", vmin=0, vmax=255)
            ax.set_title(f"{moment}\nframe {i}, t = {t.t_s * 1e3:.2f} ms", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
        axes[row, 0].set_ylabel(label, fontsize=9)
    fig.suptitle("Synthetic 4000 fps backlit recording (8-bit, 0.025 mm/px, 50 us shutter)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _mraw_frame(path: Path, index: int) -> np.ndarray:
    """One frame of the 384x384 12-bit packed pyMRAW sample (unpacked here, read-only)."""
    size = 384 * 384 * 3 // 2
    raw = np.fromfile(path, dtype=np.uint8, count=size, offset=index * size)
    b = raw.reshape(-1, 3).astype(np.uint16)
    pixels = np.empty((b.shape[0], 2), dtype=np.uint16)
    pixels[:, 0] = (b[:, 0] << 4) | (b[:, 1] >> 4)
    pixels[:, 1] = ((b[:, 1] & 0xF) << 8) | b[:, 2]
    return pixels.reshape(384, 384)


def real_figure(realdata: Path, out: Path) -> None:
    real = _mraw_frame(realdata / "pymraw-ball-30kfps" / "ball_12bit.mraw", 7).astype(float)
    real_row, real_col = 127, 175
    drop = render_drop(ImpactParams.paper_default().replace(layer_thickness_m=0.0),
                       CameraSettings(bit_depth=12), seed=3)
    i = 8
    synth = drop.frames[i].astype(float)
    row, col = int(round(drop.truth.row_px[i])), int(round(drop.truth.col_px[i]))
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    axes[0].imshow(real[real_row - 80:real_row + 80, real_col - 80:real_col + 80], cmap="gray",
                   vmin=0, vmax=4095)
    axes[0].set_title("real: pyMRAW ball, 30 kfps, 12-bit\n(MIT, (c) 2024 LADISK)", fontsize=8)
    axes[1].imshow(synth[row - 45:row + 45, col - 45:col + 45], cmap="gray", vmin=0, vmax=4095)
    axes[1].set_title(f"synthetic: frame {i}, 12-bit", fontsize=8)
    for ax in axes[:2]:
        ax.set_xticks([])
        ax.set_yticks([])
    background_real = 4095.0  # saturated in the real recording
    background_synth = np.median(synth[row, :20])
    x_real = (np.arange(real.shape[1]) - real_col) / 63.4
    x_synth = (np.arange(synth.shape[1]) - drop.truth.col_px[i]) / drop.truth.radius_px[i]
    axes[2].plot(x_real, real[real_row] / background_real, label="real (background clipped)")
    axes[2].plot(x_synth, synth[row] / background_synth, label="synthetic")
    axes[2].set_xlim(-1.6, 1.6)
    axes[2].set_xlabel("column from centre / radius")
    axes[2].set_ylabel("intensity / background")
    axes[2].legend(fontsize=7)
    axes[2].set_title("profile through the centre", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realdata", type=Path, default=Path("../shared/realdata"))
    args = parser.parse_args()
    frames_figure(HERE / "camera_frames.png")
    if (args.realdata / "pymraw-ball-30kfps").is_dir():
        real_figure(args.realdata, HERE / "camera_vs_real.png")


if __name__ == "__main__":
    main()
