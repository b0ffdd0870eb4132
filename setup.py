"""The one compiled part of wetimpact: tracking._edgefit, the granule fit's inner loops.

Everything else is configured in pyproject.toml. The extension is optional: without a C
compiler the install still succeeds and tracking/granule.py runs its NumPy twins (slower, the
same results to rounding).
"""

import sys

from setuptools import Extension, setup

# Keep a * b + c as two roundings (no fused multiply-add), as NumPy computes it.
FLAGS = [] if sys.platform == "win32" else ["-ffp-contract=off"]

setup(ext_modules=[Extension("tracking._edgefit", ["tracking/_edgefit.c"], optional=True, extra_compile_args=FLAGS)])
