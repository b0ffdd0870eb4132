"""One colour and label scheme for every matplotlib figure: the simulator's sweeps
(:mod:`simulate.sweep_plots`) and the measured-vs-simulated and statistics figures of
``restitution.condition`` use it alike, so a liquid, a force or a quantity looks and reads the
same in every figure of a report.

- A quantity is named by its paper symbol in lab units: ``h_s`` in µm, ``η`` in mPa·s, ``γ``
  in mN/m, ``v`` in m/s, whatever the unit of the table column it comes from (SI in the
  simulator's tables, mm or mPa·s in the results tables). :func:`axis_label`,
  :func:`quantity_text` and :func:`series_label` write them.
- Colour says which liquid (or, in a figure over the viscosity, which film): the
  colour-blind-safe Okabe-Ito palette in order of the sorted keys (:func:`series_colours`),
  so the same set of liquids gets the same colours in every figure of a results folder. A
  dry wall is black.
- Marker says what a point is: a measured mean with its 95 % CI (``o``), a condition where
  every drop stuck (``v``, drawn at e_n = 0), the dry wall (``s``), the simulation at the
  measured condition (``x``); lines are simulated curves.
- Each force has one colour and one label (the paper's energy symbol first) in every energy
  figure (:data:`FORCES`).

Plain text only (``h_s``, ``e_n``, no mathtext): labels are the same in a figure, a table
header and the report's prose.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable, Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from simulate.atomic_file import atomic_write

#: quantity columns -> (symbol, lab unit, factor from the column's unit to the lab unit)
QUANTITIES: dict[str, tuple[str, str, float]] = {
    "layer_thickness_m": ("h_s", "µm", 1e6),
    "layer_thickness_mm": ("h_s", "µm", 1e3),
    "viscosity_pa_s": ("η", "mPa·s", 1e3),
    "viscosity_mPas": ("η", "mPa·s", 1.0),
    "surface_tension_n_m": ("γ", "mN/m", 1e3),
    "surface_tension_mN_m": ("γ", "mN/m", 1.0),
    "impact_velocity_m_s": ("v", "m/s", 1.0),
    "v_impact_m_s": ("v", "m/s", 1.0),
    "v_impact_mean_m_s": ("v", "m/s", 1.0),
    "liquid_density_kg_m3": ("ρ_l", "kg/m³", 1.0),
    "granule_diameter_m": ("d_p", "mm", 1e3),
    "granule_diameter_mm": ("d_p", "mm", 1.0),
    "granule_density_kg_m3": ("ρ_p", "kg/m³", 1.0),
    "contact_damping_alpha": ("α_d", "", 1.0),
}

#: what a symbol stands for, for axis labels
QUANTITY_NAMES = {"h_s": "layer thickness", "η": "viscosity", "γ": "surface tension",
                  "v": "impact velocity", "ρ_l": "liquid density", "d_p": "granule diameter",
                  "ρ_p": "granule density", "α_d": "contact damping"}

#: axis label of the restitution coefficient
E_N_LABEL = "restitution coefficient e_n"

#: Okabe & Ito's colour-blind-safe palette without its yellow (too pale on white), in order
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#7F3C8D")

#: colour and marker of a dry wall (no liquid)
DRY_COLOUR, DRY_MARKER = "black", "s"
#: marker of a condition where every drop stuck (drawn at e_n = 0)
STUCK_MARKER = "v"
#: marker of a measured mean (with its 95 % CI bars)
MEASURED_MARKER = "o"
#: marker of the simulation at a measured condition
SIMULATED_MARKER = "x"
#: colour of measured points and of the simulation in a figure of one drop
MEASURED_COLOUR, SIMULATED_COLOUR = "black", "#D55E00"

#: legend and title font sizes, points (legible at the report's 34 em figure width)
LEGEND_SIZE, TITLE_SIZE = 8, 9

#: force name -> (legend label, colour), for the energy figures (Fig 12); "gravity" and
#: "potential_gain" are the same energy, the rise of the granule's potential energy
FORCES: dict[str, tuple[str, str]] = {
    "lubrication": ("E_vis: lubrication", "#0072B2"),
    "contact_damping": ("E_c,d: contact damping", "#D55E00"),
    "drag": ("E_D: drag", "#009E73"),
    "surface_tension": ("E_t: surface tension", "#CC79A7"),
    "capillary_pressure": ("E_cap: capillary pressure", "#E69F00"),
    "bridge_viscous": ("E_vis,br: viscous bridge", "#56B4E9"),
    "contact_elastic": ("E_c,el: elastic, not returned", "#7F3C8D"),
    "buoyancy": ("E_b: buoyancy", "#8C564B"),
    "liquid_gravity": ("E_l,g: carried liquid", "#BCBD22"),
    "gravity": ("ΔE_mgh: potential energy gained", "#7F7F7F"),
    "potential_gain": ("ΔE_mgh: potential energy gained", "#7F7F7F"),
}


def force_style(name: str) -> tuple[str, str]:
    """Legend label and colour of force ``name`` (a name not in :data:`FORCES`: its words, grey)."""
    return FORCES.get(name, (name.replace("_", " "), "#999999"))


def lab_value(column: str, value: float) -> float:
    """``value`` of ``column`` in the lab unit of :data:`QUANTITIES` (unknown columns unchanged)."""
    return value * QUANTITIES[column][2] if column in QUANTITIES else value


def axis_label(column: str) -> str:
    """Axis label of a quantity column, e.g. ``layer thickness h_s (µm)``; a column not in
    :data:`QUANTITIES` is labelled by its name."""
    if column not in QUANTITIES:
        return column
    symbol, unit, _ = QUANTITIES[column]
    return f"{QUANTITY_NAMES.get(symbol, symbol)} {symbol}" + (f" ({unit})" if unit else "")


def quantity_text(column: str, value: object) -> str:
    """One quantity as legend text: ``h_s = 200 µm``, ``η not given`` (NaN), ``name = value``
    for columns not in :data:`QUANTITIES`."""
    symbol, unit, factor = QUANTITIES.get(column, (column, "", 1.0))
    if isinstance(value, float) and math.isnan(value):
        return f"{symbol} not given"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{symbol} = {_number(value * factor)} {unit}".rstrip()
    return f"{symbol} = {value}"


def is_dry(values: Mapping[str, object]) -> bool:
    """Whether a condition's layer thickness (in any unit of :data:`QUANTITIES`) is zero."""
    return any(values.get(c) == 0 for c in ("layer_thickness_mm", "layer_thickness_m"))


def series_label(values: Mapping[str, object]) -> str:
    """Legend text of one condition or series: ``h_s = 200 µm, η = 4.5 mPa·s``; ``dry wall``
    when the layer thickness is zero (its liquid fields mean nothing then)."""
    if is_dry(values):
        return "dry wall"
    return ", ".join(quantity_text(c, v) for c, v in values.items())


def series_colours(keys: Iterable[Hashable]) -> dict[Hashable, str]:
    """A colour for each distinct key, in sorted order through :data:`PALETTE` (repeating
    after seven); keys that do not sort (NaN in a tuple, mixed types) keep their order.

    Parameters
    ----------
    keys : iterable of hashable
        E.g. the (viscosity, surface tension) of every wet condition of a figure; give the
        same set in two figures and each key gets the same colour in both.

    Returns
    -------
    dict
    """
    distinct = list(dict.fromkeys(keys))
    try:
        distinct.sort(key=_sort_key)
    except TypeError:
        pass
    return {key: PALETTE[i % len(PALETTE)] for i, key in enumerate(distinct)}


def _sort_key(key: Hashable) -> tuple:
    """NaN sorts last (it compares with nothing)."""
    parts = key if isinstance(key, tuple) else (key,)
    return tuple((isinstance(p, float) and math.isnan(p), 0.0 if isinstance(p, float) and math.isnan(p) else p)
                 for p in parts)


def _number(value: float) -> str:
    """A lab-unit value as typed: up to 4 significant digits, no trailing zeros."""
    return f"{value:.4g}"


def save_figure(fig: Figure, path: str | Path, *, dpi: float, tight: bool = False, fast: bool = False) -> Path:
    """Write a figure as a PNG, atomically (the one figure writer of the project).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Made with the object API (no pyplot state): it gets its own Agg canvas here.
    path : str or Path
        Destination; its folder is created when missing.
    dpi : float
        Resolution, dots per inch.
    tight : bool
        Crop to the drawn artists (``bbox_inches="tight"``) instead of the figure's size.
    fast : bool
        Least PNG compression (for the many small figures of a batch).

    Returns
    -------
    Path
    """
    FigureCanvasAgg(fig)
    options: dict = {"dpi": dpi, "format": "png"}
    if tight:
        options["bbox_inches"] = "tight"
    if fast:
        options["pil_kwargs"] = {"compress_level": 1}
    return atomic_write(Path(path), lambda tmp: fig.savefig(tmp, **options))
