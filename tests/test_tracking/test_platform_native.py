"""Which granule-fit code runs: ``tracking.NATIVE``, the one-line warning of the NumPy fallback,
and the compiled module built for the stable ABI (one wheel for Python 3.11 and later)."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig

import pytest

import tracking
from tracking import granule

#: a Python session in which tracking._edgefit cannot be imported (an install without a compiler)
WITHOUT_EXTENSION = "import sys; sys.modules['tracking._edgefit'] = None\n"


def _python(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if k != "WETIMPACT_NUMPY_LOOPS_TOLD"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**environ, **env}, check=True)


def test_the_flag_says_which_code_this_install_runs() -> None:
    assert isinstance(tracking.NATIVE, bool)
    assert tracking.NATIVE == (granule._native is not None)


def test_the_numpy_fallback_says_so_in_one_line_once_and_the_flag_is_false() -> None:
    done = _python(WITHOUT_EXTENSION + (
        "import subprocess, tracking, tracking.granule as g\n"
        "import importlib; importlib.reload(g)\n"  # a second import in this process: silent
        "print(tracking.NATIVE, g._native)\n"
        # a worker process started afresh (spawn): silent too
        "subprocess.run([sys.executable, '-c', "
        "\"import sys; sys.modules['tracking._edgefit'] = None; import tracking.granule\"], check=True)\n"
    ))
    assert done.stdout.split() == ["False", "None"]
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert "tracking._edgefit was not built" in lines[0] and "NumPy" in lines[0]


def test_the_compiled_loops_import_without_a_word() -> None:
    if not tracking.NATIVE:
        pytest.skip("tracking._edgefit was not built")
    done = _python("import tracking, tracking.granule; print(tracking.NATIVE)")
    assert done.stdout.split() == ["True"] and done.stderr == ""


@pytest.mark.skipif(sys.implementation.name != "cpython" or bool(sysconfig.get_config_var("Py_GIL_DISABLED")),
                    reason="the stable ABI is CPython's, and not yet the free-threaded build's")
def test_the_extension_is_built_for_the_stable_abi() -> None:
    if not tracking.NATIVE:
        pytest.skip("tracking._edgefit was not built")
    name = os.path.basename(tracking._edgefit.__file__)
    # tracking._edgefit.abi3.so on Linux and macOS; Windows names every extension .pyd
    assert name.endswith(".pyd") if sys.platform == "win32" else ".abi3." in name, name
