"""The model parameter file: a JSON document holding one :class:`ImpactParams` (SI).

Written by ``wetimpact compare --fit`` (``fitted_params.json``) and printed by ``wetimpact
simulate --json``; read back by ``--params`` of simulate, compare and run. The document is

    {"format": "wetimpact-params-1", "params": {<ImpactParams.flat() name>: SI value, ...}}

and may carry more keys (a fit summary, a simulation result), which the reader ignores.
Names left out of ``params`` keep the paper's defaults.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from simulate.errors import ParamFileError
from simulate.params import ImpactParams

#: version tag of the parameter file
PARAMS_FILE_FORMAT = "wetimpact-params-1"


def params_document(params: ImpactParams) -> dict[str, Any]:
    """The parameter-file document of ``params``: its format tag and flat SI values.

    Parameters
    ----------
    params : ImpactParams

    Returns
    -------
    dict
        ``{"format": PARAMS_FILE_FORMAT, "params": params.flat()}``; JSON-able (the
        disabled forces as a sorted list).
    """
    return {"format": PARAMS_FILE_FORMAT, "params": params.flat()}


def load_params_file(path: str | Path) -> ImpactParams:
    """Read a parameter file (see the module docstring; hand-written ones too).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    ImpactParams
        The paper's defaults with the file's values in their place.

    Raises
    ------
    ParamFileError
        A :class:`ValueError` naming the file and the problem (unreadable, wrong format, bad
        parameter).
    """
    path = Path(path)
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParamFileError(f"{path}: not a readable JSON parameter file ({exc})") from exc
    if not isinstance(content, dict) or content.get("format") != PARAMS_FILE_FORMAT \
            or not isinstance(content.get("params"), dict):
        raise ParamFileError(f"{path}: not a wetimpact parameter file (needs \"format\": "
                             f"\"{PARAMS_FILE_FORMAT}\" and a \"params\" mapping)")
    flat = dict(content["params"])
    if "disabled_forces" in flat:
        flat["disabled_forces"] = frozenset(flat["disabled_forces"] or ())
    try:
        return ImpactParams.paper_default().replace(**flat)
    except (TypeError, ValueError) as exc:
        raise ParamFileError(f"{path}: {exc}") from exc
