"""`wetimpact simulate`, `simulate sweep` and `simulate sticking` through click."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main


def _run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["simulate", *args])
    return result.exit_code, result.output


def test_dry_json_gives_the_papers_dry_restitution() -> None:
    code, out = _run("--layer-um", "0", "--alpha-d", "0.23", "--json")
    assert code == 0
    payload = json.loads(out)
    # DESIGN.md: dry reference e_n 0.738 (force-zero rule), to 1e-4
    assert payload["result"]["e_n"] == pytest.approx(0.73819, abs=1e-4)
    assert payload["params"]["layer_thickness_m"] == 0.0
    assert payload["result"]["t_rupture_s"] is None  # NaN is written as null


def test_lab_units_reach_the_simulator_in_si() -> None:
    code, out = _run("--layer-um", "250", "--viscosity-mpas", "10", "--velocity", "1.5",
                     "--diameter-mm", "2", "--surface-tension-mn-m", "60", "--cutoff-um", "5",
                     "--receding-deg", "45", "--rupture-mm", "1.5", "--max-time-ms", "50",
                     "--json")
    assert code == 0
    p = json.loads(out)["params"]
    assert p["layer_thickness_m"] == pytest.approx(250e-6, rel=1e-12)
    assert p["liquid_viscosity_pa_s"] == pytest.approx(10e-3, rel=1e-12)
    assert p["impact_velocity_m_s"] == 1.5
    assert p["granule_diameter_m"] == pytest.approx(2e-3, rel=1e-12)
    assert p["liquid_surface_tension_n_m"] == pytest.approx(60e-3, rel=1e-12)
    assert p["layer_lubrication_cutoff_m"] == pytest.approx(5e-6, rel=1e-12)
    assert p["liquid_receding_angle_rad"] == pytest.approx(0.785398163, rel=1e-9)
    assert p["rupture_height_m"] == pytest.approx(1.5e-3, rel=1e-12)
    assert p["numerics_max_time_s"] == pytest.approx(0.05, rel=1e-12)


def test_human_output_and_bad_value_is_a_clean_error() -> None:
    code, out = _run("--layer-um", "200")
    assert code == 0 and out.startswith("e_n = ") and "energy (µJ; Eq 11)" in out
    code, out = _run("--viscosity-mpas", "-1")
    assert code == 1 and "Error: parameter `liquid.viscosity_pa_s`" in out
    assert "Traceback" not in out


def test_sweep_writes_csv_and_figures(tmp_path: Path) -> None:
    code, out = _run("sweep", "--vary", "layer-um=0:400:5", "--out", str(tmp_path),
                     "--processes", "1")
    assert code == 0, out
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert list(table["layer_thickness_m"] * 1e6) == pytest.approx([0, 100, 200, 300, 400])
    assert table["e_n"].is_monotonic_decreasing
    for name in ("fig11_e_n_vs_layer.png", "fig12_energy_vs_layer.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_sweep_rejects_unknown_parameter(tmp_path: Path) -> None:
    code, out = _run("sweep", "--vary", "colour=1,2", "--out", str(tmp_path))
    assert code == 2 and "NAME one of" in out


def test_sticking_reports_thickness(tmp_path: Path) -> None:
    code, out = _run("sticking", "--vary", "viscosity-mpas=30,100", "--tol-um", "1",
                     "--out", str(tmp_path), "--processes", "1")
    assert code == 0, out
    table = pd.read_csv(tmp_path / "sticking.csv")
    assert table["sticking_thickness_m"].is_monotonic_decreasing
    assert (tmp_path / "fig9_sticking_thickness.png").exists()
