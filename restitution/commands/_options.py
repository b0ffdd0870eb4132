"""Number types shared by the sub-commands' options, so every command words a bad value alike."""

from __future__ import annotations

import math
from typing import Any

import click


class FiniteFloatRange(click.FloatRange):
    """:class:`click.FloatRange` that also refuses ``nan`` and ``inf`` (click accepts them: nan
    compares false with every bound, inf passes a lower one)."""

    name = "float"  # "'abc' is not a valid float."

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{number} is not a finite number.", param, ctx)
        return number


#: A finite number > 0 (rates, scales, physical properties).
POSITIVE = FiniteFloatRange(min=0.0, min_open=True)
#: A finite number >= 0 (film thickness, spreads).
NON_NEGATIVE = FiniteFloatRange(min=0.0)
