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
from simulate.params import FORCE_NAMES, ImpactParams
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
    code, out = _run("--layer-um", "250", "--viscosity-mpas", "10", "--velocity-m-s", "1.5",
                     "--diameter-mm", "2", "--surface-tension-mn-m", "60", "--cutoff-um", "5",
                     "--receding-deg", "45", "--rupture-height-mm", "1.5", "--max-time-ms", "50",
                     "--density-kg-m3", "1200", "--liquid-density-kg-m3", "1100",
                     "--gravity-m-s2", "9.5", "--json")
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
    assert p["granule_density_kg_m3"] == 1200 and p["liquid_density_kg_m3"] == 1100
    assert p["gravity_m_s2"] == 9.5


def test_human_output_and_bad_value_is_a_clean_error() -> None:
    code, out = _run("--layer-um", "200")
    assert code == 0 and out.startswith("e_n = ") and "energy (µJ; Eq 11)" in out


@pytest.mark.parametrize("args, option", [
    # the model refuses the value: a run that failed (exit 1), naming the option
    (("--advancing-deg", "60"), "--advancing-deg"),
    (("--dry-e", "1.5"), "--dry-e"),
    (("--max-steps", "3"), "--max-steps"),
    (("--layer-um", "200", "sweep", "--vary", "viscosity-mpas=1,nan", "--out", "unused"),
     "--vary"),
    (("sweep", "--vary", "layer-um=0", "--out", "unused", "--receding-deg", "95"),
     "--receding-deg"),
])
def test_a_value_the_model_refuses_is_a_one_line_error_naming_the_option(
        args: tuple[str, ...], option: str) -> None:
    result = CliRunner().invoke(main, ["simulate", *args])
    assert result.exit_code == 1
    assert isinstance(result.exception, SystemExit)  # a click error, not a crash
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {option} "), result.output
    assert "Traceback" not in result.output


@pytest.mark.parametrize("args, option", [
    # no number of its kind: a usage error (exit 2) before anything runs
    (("--viscosity-mpas", "-1"), "--viscosity-mpas"),
    (("--viscosity-mpas", "nan"), "--viscosity-mpas"),
    (("--diameter-mm", "0"), "--diameter-mm"),
    (("--velocity-m-s", "inf"), "--velocity-m-s"),
    (("--velocity", "inf"), "--velocity-m-s"),  # the old spelling: the new name in the error
    (("--rtol", "nan"), "--rtol"),
    (("--disable", "friction"), "--disable"),
    (("sticking", "--vary", "viscosity-mpas=30", "--tol-um", "nan"), "--tol-um"),
    (("sticking", "--vary", "viscosity-mpas=30", "--max-layer-um", "-5"), "--max-layer-um"),
    (("sticking", "--vary", "viscosity-mpas=30", "--tol-um", "20", "--max-layer-um", "10"),
     "--tol-um"),
    (("sweep", "--vary", "layer-um=0", "--out", "unused", "-j", "0"), "--jobs"),
])
def test_a_value_of_the_wrong_kind_is_one_usage_error_naming_the_option(
        args: tuple[str, ...], option: str) -> None:
    result = CliRunner().invoke(main, ["simulate", *args])
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and option in errors[0], result.output
    assert "Traceback" not in result.output


def test_disable_takes_exactly_the_simulators_force_names() -> None:
    text = CliRunner().invoke(main, ["simulate", "--help"], terminal_width=200).output
    block = text.split("--disable", 1)[1].split("\n  --", 1)[0]
    assert all(name in block for name in FORCE_NAMES)
    for name in FORCE_NAMES:  # every listed name is accepted and reaches the parameters
        code, out = _run("--disable", name, "--max-time-ms", "5", "--json")
        assert json.loads(out)["params"]["disabled_forces"] == [name], out


def test_sweep_writes_csv_and_figures(tmp_path: Path) -> None:
    code, out = _run("sweep", "--vary", "layer-um=0:400:5", "--out", str(tmp_path), "-j", "1")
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
                     "--out", str(tmp_path), "--jobs", "1")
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
                     "--vary", "layer-um=100,300", "--out", str(tmp_path / "sw"), "-j", "1")
    assert code == 0, out
    table = pd.read_csv(tmp_path / "sw" / "sweep.csv")
    expected = [simulate_impact(FILE_PARAMS.replace(viscosity_pa_s=20e-3,
                                                    layer_thickness_m=h)).e_n
                for h in (100e-6, 300e-6)]
    # the CSV round-trips floats to ~1e-15; the grid point and the fixed values are the file's
    assert list(table["e_n"]) == pytest.approx(expected, rel=1e-12)
    result = CliRunner().invoke(main, ["simulate", "--params", str(path), "--json", "sticking",
                                       "--vary", "viscosity-mpas=30", "--tol-um", "1", "-j", "1"])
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
    (None, "does not exist"),
    ("[]", "not a wetimpact parameter file"),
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
        assert result.exit_code == 2 and isinstance(result.exception, SystemExit)
        errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
        assert len(errors) == 1 and errors[0].startswith("Error: Invalid value for ")
        assert "--params" in errors[0] and str(path) in errors[0], result.output
        assert problem in errors[0] and "Traceback" not in result.output


def test_the_json_of_one_run_is_a_parameter_file_for_the_next(tmp_path: Path) -> None:
    code, out = _run("--layer-um", "300", "--viscosity-mpas", "12", "--youngs-gpa", "10",
                     "--dry-e", "0.7", "--disable", "buoyancy", "--json")
    assert code == 0, out
    first = json.loads(out)
    path = tmp_path / "run.json"
    path.write_text(out, encoding="utf-8")
    code, again = _run("--params", str(path), "--json")
    assert code == 0, again
    second = json.loads(again)
    assert second["params"] == first["params"]
    assert second["result"]["e_n"] == first["result"]["e_n"]
    # the file's values, not the paper's defaults (a reader that ignored the file would pass
    # the two checks above only if the defaults gave the same e_n)
    assert first["result"]["e_n"] != simulate_impact(ImpactParams.paper_default()).e_n
    assert second["params"]["contact_stiffness_n_m1_5"] is None


def _sweep_table(tmp_path: Path, name: str, *args: str) -> pd.DataFrame:
    out = tmp_path / name
    result = CliRunner().invoke(main, ["simulate", *[a.format(out=out) for a in args]])
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "sweep.csv")


def test_model_options_may_come_before_or_after_the_sweep(tmp_path: Path) -> None:
    sweep = ("sweep", "--vary", "viscosity-mpas=1,10", "--out", "{out}", "-j", "1")
    model = ("--layer-um", "100", "--velocity-m-s", "1.5")
    before = _sweep_table(tmp_path, "before", *model, *sweep)
    after = _sweep_table(tmp_path, "after", *sweep, *model)
    # given after the sub-command too, the later value wins
    overridden = _sweep_table(tmp_path, "overridden", "--layer-um", "40", *sweep, *model)
    pd.testing.assert_frame_equal(before, after)
    pd.testing.assert_frame_equal(before, overridden)
    expected = [simulate_impact(ImpactParams.paper_default().replace(
        layer_thickness_m=100e-6, impact_velocity_m_s=1.5, viscosity_pa_s=eta)).e_n
        for eta in (1e-3, 10e-3)]
    assert list(before["e_n"]) == pytest.approx(expected, rel=1e-12)  # the options took effect


def test_one_parameter_set_twice_across_the_sub_command_is_refused() -> None:
    result = CliRunner().invoke(main, ["simulate", "--alpha-d", "0.2", "sticking", "--vary",
                                       "viscosity-mpas=30", "--dry-e", "0.7"])
    assert result.exit_code == 2 and "give --alpha-d or --dry-e, not both" in result.output


def test_old_option_spellings_still_work_with_a_one_line_notice(tmp_path: Path) -> None:
    new = ("--velocity-m-s", "1.5", "--rupture-height-mm", "1.5", "--density-kg-m3", "1200",
           "--liquid-density-kg-m3", "1100", "--gravity-m-s2", "9.5", "--json")
    old = ("--velocity", "1.5", "--rupture-mm", "1.5", "--density", "1200",
           "--liquid-density", "1100", "--gravity", "9.5", "--json")
    current = CliRunner().invoke(main, ["simulate", *new])
    former = CliRunner().invoke(main, ["simulate", *old])
    assert current.exit_code == former.exit_code == 0, former.output
    assert json.loads(former.stdout) == json.loads(current.stdout)
    assert current.stderr == ""
    notices = former.stderr.splitlines()
    assert notices == [f"warning: {o} is deprecated, use {n} (same value)"
                       for o, n in zip(old[:-1:2], new[:-1:2])]
    help_text = CliRunner().invoke(main, ["simulate", "--help"]).output
    assert "--rupture-mm" not in help_text and "--velocity " not in help_text


def test_old_sweep_spellings_still_work(tmp_path: Path) -> None:
    current = _sweep_table(tmp_path, "new", "sweep", "--vary", "velocity-m-s=1,2", "--out",
                           "{out}", "-j", "1")
    result = CliRunner().invoke(main, ["simulate", "sweep", "--vary", "velocity=1,2", "--out",
                                       str(tmp_path / "old"), "--processes", "1"])
    assert result.exit_code == 0, result.output
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "old" / "sweep.csv"), current)
    assert "--processes is deprecated, use --jobs" in result.stderr
    assert "--vary velocity= is deprecated, use --vary velocity-m-s=" in result.stderr


def test_an_option_and_its_old_spelling_together_are_refused() -> None:
    result = CliRunner().invoke(main, ["simulate", "--velocity", "1", "--velocity-m-s", "2"])
    assert result.exit_code == 2
    assert "--velocity and --velocity-m-s are one option" in result.output
