"""The two compiled parts of wetimpact: tracking._edgefit, the granule fit's inner loops, and
simulate._dopri, the simulator's Dormand-Prince step loop and accelerations.

Everything else is configured in pyproject.toml. The extensions are optional: without a C
compiler the install still succeeds; tracking/granule.py then runs its NumPy twins (slower, the
same results to rounding; it says so once on import, and ``tracking.NATIVE`` is False) and
simulate/stepper.py and simulate/fused_rhs.py their Python code (slower, bit-identical results;
``simulate.NATIVE`` is False).

The C files use only CPython's limited API of 3.11 (the buffer protocol, no NumPy headers), so
on CPython the extension is built for the stable ABI and the wheel is tagged ``cp311-abi3``:
one wheel per platform serves Python 3.11 and every later version. A free-threaded CPython
has no stable ABI yet: there it is an ordinary version-specific build.
"""

import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# Keep a * b + c as two roundings (no fused multiply-add), as NumPy and Python compute it.
FLAGS = [] if sys.platform == "win32" else ["-ffp-contract=off"]

#: Py_LIMITED_API value of the oldest Python served (requires-python >= 3.11)
LIMITED_API = 0x030B0000
ABI3 = sys.implementation.name == "cpython" and not sysconfig.get_config_var("Py_GIL_DISABLED")

#: the compiled parts: (module, C source), each optional and built alike
EXTENSIONS = [
    ("tracking._edgefit", "tracking/_edgefit.c"),
    ("simulate._dopri", "simulate/_dopri.c"),
]



class BuildExt(build_ext):
    """build_ext that, building in place (an editable install), removes builds of the same
    extension for another ABI left beside it: a version-specific ``_edgefit.cpython-311-*.so``
    from before the abi3 build would be imported in its place, stale."""

    def run(self) -> None:
        super().run()
        if not self.inplace:
            return
        for ext in self.extensions:
            built = Path(self.get_ext_fullpath(ext.name)).resolve()
            for other in built.parent.glob(built.name.split(".")[0] + ".*"):
                if other.suffix in (".so", ".pyd") and other.resolve() != built:
                    other.unlink()


setup(
    cmdclass={"build_ext": BuildExt},
    ext_modules=[
        Extension(
            name,
            [source],
            optional=True,
            extra_compile_args=FLAGS,
            py_limited_api=ABI3,
            define_macros=[("Py_LIMITED_API", hex(LIMITED_API))] if ABI3 else [],
        )
        for name, source in EXTENSIONS
    ],
    options={"bdist_wheel": {"py_limited_api": "cp311"}} if ABI3 else {},
)
