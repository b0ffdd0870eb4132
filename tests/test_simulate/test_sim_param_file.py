"""simulate.param_file: the parameter file round-trips, a bad one is a ParamFileError naming it,
and reading one needs nothing of restitution."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from simulate.errors import ParamFileError
from simulate.param_file import PARAMS_FILE_FORMAT, load_params_file, params_document
from simulate.params import ImpactParams


def test_a_document_written_as_json_reads_back_equal(tmp_path: Path) -> None:
    params = ImpactParams.paper_default().replace(
        layer_thickness_m=350e-6, stiffness_n_m1_5=None, youngs_modulus_pa=10e9,
        damping_alpha=None, dry_restitution=0.7, disabled_forces=frozenset({"drag", "buoyancy"}))
    path = tmp_path / "p.json"
    path.write_text(json.dumps({**params_document(params), "note": "ignored"}), encoding="utf-8")
    assert json.loads(path.read_text())["format"] == PARAMS_FILE_FORMAT
    assert load_params_file(path) == params


def test_names_left_out_keep_the_papers_defaults(tmp_path: Path) -> None:
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"format": PARAMS_FILE_FORMAT, "params": {"viscosity_pa_s": 0.02}}))
    assert load_params_file(path) == ImpactParams.paper_default().replace(viscosity_pa_s=0.02)


@pytest.mark.parametrize("content, problem", [
    (None, "not a readable JSON parameter file"),
    ("[1, 2]", "not a wetimpact parameter file"),
    ('{"format": "wetimpact-params-1", "params": {"gravity_m_s2": -1}}', "gravity_m_s2"),
])
def test_a_bad_file_is_a_value_error_naming_the_file(tmp_path: Path, content: str | None,
                                                     problem: str) -> None:
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(ParamFileError) as caught:
        load_params_file(path)
    assert isinstance(caught.value, ValueError)
    assert str(caught.value).startswith(f"{path}: ") and problem in str(caught.value)


def test_reading_a_parameter_file_imports_nothing_of_restitution() -> None:
    code = ("import sys, simulate.param_file; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('restitution', 'tracking')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
