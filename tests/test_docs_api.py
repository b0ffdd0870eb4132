"""docs/api.md runs as written: every ```python cell, in order, in one namespace (as a
notebook would), from the project root where sample_videos/ is.

The cells print what they compute; here the namespace they leave is checked against what the
page says each step gives, so a renamed export or a changed return type fails this test.
"""

from __future__ import annotations

import importlib
import math
import pkgutil
import re
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "api.md"


def _cells(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_page_has_cells() -> None:
    assert len(_cells(PAGE.read_text())) >= 5


def test_every_cell_runs_and_gives_what_the_page_says(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # tempfile.mkdtemp in the page writes here
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    namespace: dict = {}
    for number, cell in enumerate(_cells(PAGE.read_text()), start=1):
        try:
            exec(compile(cell, f"docs/api.md cell {number}", "exec"), namespace)
        except Exception as exc:  # the cell's own traceback names the page and the cell
            raise AssertionError(f"docs/api.md cell {number} fails: {exc!r}") from exc
    assert namespace["fit"].success and 0.0 < namespace["fit"].e_n < 1.0
    assert namespace["result"].n_processed == 3 and not namespace["result"].failures
    assert (Path(namespace["out"]) / "report.html").is_file()
    assert len(namespace["drops"]) == 3 and set(namespace["drops"]["status"]) == {"ok"}
    assert 0.0 < namespace["r"].e_n < 1.0 and math.isfinite(namespace["h_st"])
    assert list(namespace["table"]["layer_thickness_m"]) == [0.0, 100e-6, 200e-6, 400e-6]


@pytest.mark.parametrize("package", ["tracking", "simulate", "restitution"])
def test_no_top_level_function_shares_a_submodule_name(package: str) -> None:
    # `import simulate.sweep` binds the module to simulate.sweep: a lazily exported function of
    # that name would be the function or the module depending on what was imported before.
    module = importlib.import_module(package)
    submodules = {info.name for info in pkgutil.iter_modules(module.__path__)}
    clashes = [name for name in module.__all__
               if name in submodules and not isinstance(getattr(module, name), types.ModuleType)]
    assert not clashes
