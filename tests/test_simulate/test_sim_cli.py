"""`wetimpact simulate`, `simulate sweep` and `simulate sticking` through click."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from restitution.cli import main
from simulate.integrate import simulate_impact
from simulate.param_file import PARAMS_FILE_FORMAT
from simulate.params import ImpactParams
from simulate.sweep import sticking_thickness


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


@pytest.mark.parametrize("args, option", [
    (("--viscosity-mpas", "-1"), "--viscosity-mpas"),
    (("--viscosity-mpas", "nan"), "--viscosity-mpas"),
    (("--diameter-mm", "0"), "--diameter-mm"),
    (("--velocity", "inf"), "--velocity"),
    (("--rtol", "nan"), "--rtol"),
    (("--dry-e", "1.5"), "--dry-e"),
    (("--layer-um", "200", "sweep", "--vary", "viscosity-mpas=1,nan", "--out", "unused"),
     "--vary"),
    (("sticking", "--vary", "viscosity-mpas=30", "--tol-um", "nan"), "--tol-um"),
    (("sticking", "--vary", "viscosity-mpas=30", "--max-layer-um", "-5"), "--max-layer-um"),
])
def test_bad_option_value_is_a_one_line_error_naming_the_option(
        args: tuple[str, ...], option: str) -> None:
    result = CliRunner().invoke(main, ["simulate", *args])
    assert result.exit_code == 1
    assert isinstance(result.exception, SystemExit)  # a click error, not a crash
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {option} "), result.output
    assert "Traceback" not in result.output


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


def _params_file(path: Path, params: ImpactParams) -> Path:
    """A parameter file as `wetimpact compare --fit` writes it (docs/CONTRACTS.md 6)."""
    path.write_text(json.dumps({"format": PARAMS_FILE_FORMAT, "params": params.flat(),
                                "fit": {"parameters": ["cutoff_gap"]}}), encoding="utf-8")
    return path


FILE_PARAMS = ImpactParams.paper_default().replace(
    layer_thickness_m=350e-6, viscosity_pa_s=12e-3, lubrication_cutoff_m=5e-6,
    receding_angle_rad=0.6, damping_alpha=None, dry_restitution=0.7,
    rupture_height_m=1.7e-3, disabled_forces=frozenset({"buoyancy"}))


def test_params_file_round_trips(tmp_path: Path) -> None:
    path = _params_file(tmp_path / "fitted_params.json", FILE_PARAMS)
    code, out = _run("--params", str(path), "--json")
    assert code == 0, out
    payload = json.loads(out)
    # every parameter as in the file (JSON turns the force set into a sorted list)
    assert payload["params"] == json.loads(json.dumps(FILE_PARAMS.flat()))
    assert payload["result"]["e_n"] == simulate_impact(FILE_PARAMS).e_n  # same model, same run


def test_explicit_option_overrides_the_params_file(tmp_path: Path) -> None:
    path = _params_file(tmp_path / "fitted_params.json", FILE_PARAMS)
    code, out = _run("--params", str(path), "--viscosity-mpas", "20", "--alpha-d", "0.3",
                     "--json")
    assert code == 0, out
    p = json.loads(out)["params"]
    assert p["liquid_viscosity_pa_s"] == pytest.approx(20e-3, rel=1e-12)
    assert p["contact_damping_alpha"] == 0.3
    # options left at their defaults do not reset the file's values
    assert p["layer_thickness_m"] == 350e-6 and p["layer_lubrication_cutoff_m"] == 5e-6
    assert p["rupture_height_m"] == 1.7e-3 and p["disabled_forces"] == ["buoyancy"]


def test_params_file_on_sweep_and_sticking(tmp_path: Path) -> None:
    path = _params_file(tmp_path / "fitted_params.json", FILE_PARAMS)
    code, out = _run("--viscosity-mpas", "20", "sweep", "--params", str(path),
                     "--vary", "layer-um=100,300", "--out", str(tmp_path / "sw"),
                     "--processes", "1")
    assert code == 0, out
    table = pd.read_csv(tmp_path / "sw" / "sweep.csv")
    expected = [simulate_impact(FILE_PARAMS.replace(viscosity_pa_s=20e-3,
                                                    layer_thickness_m=h)).e_n
                for h in (100e-6, 300e-6)]
    # the CSV round-trips floats to ~1e-15; the grid point and the fixed values are the file's
    assert list(table["e_n"]) == pytest.approx(expected, rel=1e-12)
    result = CliRunner().invoke(main, ["simulate", "--params", str(path), "--json", "sticking",
                                       "--vary", "viscosity-mpas=30", "--tol-um", "1",
                                       "--processes", "1"])
    assert result.exit_code == 0, result.output
    h_st = json.loads(result.stdout)[0]["sticking_thickness_m"]  # stderr has the progress bar
    assert h_st == sticking_thickness(FILE_PARAMS.replace(viscosity_pa_s=30e-3),
                                      high_m=5e-3, xtol_m=1e-6)


@pytest.mark.parametrize("content, problem", [
    ("{not json", "not a readable JSON parameter file"),
    ('{"format": "other", "params": {}}', "not a wetimpact parameter file"),
    ('{"format": "wetimpact-params-1", "params": {"viscosity_pa_s": -1}}',
     "liquid.viscosity_pa_s"),
    ('{"format": "wetimpact-params-1", "params": {"colour": 3}}', "unknown parameter `colour`"),
    (None, "No such file"),
])
def test_broken_params_file_is_a_clean_error(tmp_path: Path, content: str | None,
                                             problem: str) -> None:
    path = tmp_path / "fitted_params.json"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    for args in (("--params", str(path)),
                 ("sweep", "--params", str(path), "--vary", "layer-um=0", "--out",
                  str(tmp_path / "sw"))):
        result = CliRunner().invoke(main, ["simulate", *args])
        assert result.exit_code == 1 and isinstance(result.exception, SystemExit)
        assert result.output.startswith(f"Error: --params {path}: ")
        assert problem in result.output and "Traceback" not in result.output
