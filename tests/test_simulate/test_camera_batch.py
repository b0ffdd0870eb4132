"""render_batch and `wetimpact render`: scatter, determinism, the files a batch leaves behind."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile
from click.testing import CliRunner

pytest.importorskip("simulate.integrate")

from restitution.cli import main  # noqa: E402
from simulate.camera import (  # noqa: E402
    CameraSettings,
    DropScatter,
    draw_scatter,
    render_batch,
    render_drop,
)
from simulate.params import ImpactParams  # noqa: E402

NARROW = CameraSettings(cols=128, col_centre_px=63.7)
WET = ImpactParams.paper_default().replace(layer_thickness_m=200e-6)


def test_scatter_draws_are_seeded_and_sized() -> None:
    scatter = DropScatter()
    draws = [draw_scatter(WET, scatter, np.random.default_rng(k)) for k in range(400)]
    velocity = np.array([d.params.impact_velocity_m_s for d in draws])
    layer = np.array([d.params.layer.thickness_m for d in draws])
    alpha = np.array([d.params.contact.damping_alpha for d in draws])
    # 400 draws: the sample standard deviation is within 10 % of the set one (3.5 sigma)
    assert velocity.std() == pytest.approx(scatter.impact_velocity_m_s, rel=0.1)
    assert layer.std() == pytest.approx(scatter.layer_thickness_m, rel=0.1)
    assert alpha.std() == pytest.approx(0.23 * scatter.alpha_d, rel=0.1)
    again = draw_scatter(WET, scatter, np.random.default_rng(7))
    assert again == draws[7]
    still = draw_scatter(WET, DropScatter.none(), np.random.default_rng(3))
    assert still.params == WET and still.col_offset_m == 0.0


def test_dry_scatter_changes_e_n_through_alpha_d() -> None:
    dry = ImpactParams.paper_default().replace(layer_thickness_m=0.0)
    rng = np.random.default_rng(0)
    e_n = [render_drop(draw_scatter(dry, DropScatter(), rng).params,
                       NARROW.replace(max_frames=25), seed=k).summary["e_n"] for k in range(4)]
    assert len(set(np.round(e_n, 6))) == 4
    assert all(0.6 < e < 0.85 for e in e_n)  # around the dry 0.738


def test_batch_folder_is_ready_for_process(tmp_path: Path) -> None:
    paths = render_batch(WET, 2, tmp_path / "h200", DropScatter(), NARROW, fmt="avi", seed=9)
    folder = tmp_path / "h200"
    assert [p.name for p in paths] == ["drop_000.avi", "drop_001.avi"]
    experiment = json.loads((folder / "experiment.json").read_text())
    assert experiment["fps"] == 4000.0 and experiment["layer_thickness_mm"] == 0.2
    assert experiment["condition"] == "h200um_eta4.5mPas_v2.36"
    truth = pd.read_csv(folder / "batch.truth.csv")
    assert list(truth.recording) == ["drop_000.avi", "drop_001.avi"]
    assert truth.v_impact_m_s.nunique() == 2  # scattered
    # the sidecar keeps the nominal film; the truth knows the drawn one
    sidecar = json.loads((folder / "drop_001.json").read_text())
    assert sidecar["layer_thickness_mm"] == 0.2
    assert truth.layer_thickness_m[1] != pytest.approx(200e-6, abs=1e-9)
    # drop k is reproducible on its own, and parallel workers write the same files
    again = render_batch(WET, 2, tmp_path / "again", DropScatter(), NARROW, fmt="avi", seed=9,
                         jobs=2)
    assert [p.read_bytes() for p in again] == [p.read_bytes() for p in paths]


def _render_one_dry_drop(out: Path, fmt: str, bit_depth: str):
    """``wetimpact render`` of one narrow dry drop; the click result."""
    return CliRunner().invoke(main, ["render", "--out", str(out), "--drops", "1",
                                     "--layer-um", "0", "--cols", "128", "--format", fmt,
                                     "--bit-depth", bit_depth, "--no-progress"])


def test_render_command_writes_a_batch_and_rejects_bad_options(tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "dry"
    result = _render_one_dry_drop(out, "mraw", "12")
    assert result.exit_code == 0, result.output
    assert (out / "drop_000.mraw").is_file() and (out / "drop_000.cihx").is_file()
    assert "true e_n 0.7" in result.output
    bad = runner.invoke(main, ["render", "--out", str(out), "--viscosity-mpas", "-1"])
    assert bad.exit_code == 2 and "--viscosity-mpas" in bad.output
    again = runner.invoke(main, ["render", "--out", str(out), "--drops", "1", "--no-progress"])
    assert again.exit_code == 1 and "already holds rendered drops (drop_000" in again.output
    too_fast = runner.invoke(main, ["render", "--out", str(tmp_path / "fast"), "--velocity-m-s", "4.5",
                                    "--drops", "1", "--no-progress"])
    assert too_fast.exit_code == 1 and "approach frames" in too_fast.output
    assert too_fast.exception is None or isinstance(too_fast.exception, SystemExit)


def test_render_command_writes_16bit_and_refuses_it_in_an_avi(tmp_path: Path) -> None:
    result = _render_one_dry_drop(tmp_path / "deep", "tiff", "16")
    assert result.exit_code == 0, result.output
    frames = tifffile.imread(tmp_path / "deep" / "drop_000.tif")
    assert frames.dtype == np.uint16 and frames.max() > 4095
    for fmt in ("avi", "avi-ffmpeg"):
        bad = _render_one_dry_drop(tmp_path / fmt, fmt, "16")
        assert bad.exit_code == 2 and "--bit-depth 16" in bad.output


def test_granule_diameter_scatters_but_the_sidecar_keeps_the_nominal() -> None:
    draws = [draw_scatter(WET, DropScatter(), np.random.default_rng(k)) for k in range(200)]
    diameters = np.array([d.params.granule.diameter_m for d in draws])
    # 200 draws: sample sd within 15 % of the set 0.03 mm (3 sigma)
    assert diameters.std() == pytest.approx(0.03e-3, rel=0.15)
    drop = render_drop(draws[0].params, NARROW.replace(max_frames=20), seed=0, nominal=WET)
    assert drop.summary["radius_px"] == pytest.approx(draws[0].params.granule.radius_m / 25e-6)
    assert drop.sidecar["granule_diameter_mm"] == 1.75
