"""Restitution models side by side, as data (issue 13).

Each model is a :class:`simulate.models.base.RestitutionModel`: a name, its parameters
(open = fitted to measurements by default, or fixed), references, a validity range and
``predict(conditions) -> e_n``.

========  ==============================================================================
name      model
========  ==============================================================================
paper     the paper's full force balance (:class:`simulate.models.paper.PaperModel`)
stokes    e/e_dry = 1 - St_c/St (:class:`simulate.models.lubrication.StokesLubricationModel`)
master    e = e_dry exp(-β/St) (:class:`simulate.models.lubrication.MasterCurveModel`)
dem       capillary + viscous bridge DEM law (:class:`simulate.models.bridge_dem.BridgeDemModel`)
========  ==============================================================================
"""

from __future__ import annotations

from simulate.choices import checked_choices
from simulate.models.base import Conditions, ModelParameter, RestitutionModel
from simulate.models.bridge_dem import BridgeDemModel
from simulate.models.lubrication import MasterCurveModel, StokesLubricationModel
from simulate.models.paper import PaperModel

MODELS: dict[str, type[RestitutionModel]] = {
    m.name: m for m in (PaperModel, StokesLubricationModel, MasterCurveModel, BridgeDemModel)}


def get_model(name: str, **kwargs: object) -> RestitutionModel:
    """A model by name, with its defaults (``kwargs``: parameter values, ``base`` for paper)."""
    try:
        cls = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)}") from None
    return cls(**kwargs)  # type: ignore[arg-type]


def parse_model_names(text: str) -> tuple[str, ...]:
    """``"paper,stokes"`` -> ("paper", "stokes"); unknown or repeated names raise ValueError."""
    return checked_choices((n.strip() for n in text.split(",") if n.strip()), MODELS, what="model")


__all__ = ["MODELS", "BridgeDemModel", "Conditions", "MasterCurveModel", "ModelParameter",
           "PaperModel", "RestitutionModel", "StokesLubricationModel", "get_model",
           "parse_model_names"]
