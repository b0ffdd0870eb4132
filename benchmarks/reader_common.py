"""Shared bits of the reader benchmarks: the test-suite writers on sys.path, markdown tables."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
# The writers of tests/test_tracking/io_files.py are written from the format specs, not from the
# readers; the benchmarks reuse them instead of keeping a second copy.
sys.path.insert(0, str(HERE.parent / "tests" / "test_tracking"))


def markdown_table(table: pd.DataFrame) -> str:
    """A GitHub markdown table of a DataFrame (no tabulate dependency)."""
    header = "| " + " | ".join(str(c) for c in table.columns) + " |"
    rule = "| " + " | ".join("---" for _ in table.columns) + " |"
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([header, rule, *body])
