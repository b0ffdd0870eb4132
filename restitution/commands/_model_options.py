"""The model's parameters as options in lab units: one name, unit, type, default and SI
conversion per quantity, for every command that sets them (simulate and its sweeps, render).

Defaults are read from :meth:`simulate.params.ImpactParams.paper_default`, never written out;
an option's value reaches the simulator through :meth:`ModelOption.si` only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click
from click.core import ParameterSource

from restitution.commands._options import (
    FINITE,
    NON_NEGATIVE,
    POSITIVE,
    Decorator,
    deprecation_notice,
    load_params_option,
    params_option,
    renamed_option,
    stack,
)
from simulate.params import CONTACT_END_RULES, FORCE_NAMES, RUPTURE_RULES, ImpactParams

PAPER = ImpactParams.paper_default()


@dataclass(frozen=True)
class ModelOption:
    """One model parameter as a command-line option.

    Attributes
    ----------
    name : str
        The option without its dashes, unit last (``velocity-m-s``); also the NAME of
        ``simulate sweep --vary NAME=...``.
    field : str
        The flat :class:`ImpactParams` name it sets (SI).
    text : str
        Help text, with the unit.
    type : click.ParamType
        What the command line accepts (the model checks the rest).
    to_si : float or None
        Factor from the option's unit to SI; None: the value is passed as it is.
    old : tuple of str
        Former names, still accepted with a notice.
    """

    name: str
    field: str
    text: str
    type: click.ParamType
    to_si: float | None = 1.0
    old: tuple[str, ...] = ()

    @property
    def option(self) -> str:
        """``--<name>``."""
        return f"--{self.name}"

    @property
    def key(self) -> str:
        """The Python name click gives the value."""
        return self.name.replace("-", "_")

    def si(self, value: Any) -> Any:
        """``value`` in the option's unit -> the SI value of :attr:`field`."""
        return value if self.to_si is None else value * self.to_si

    def default(self, params: ImpactParams = PAPER) -> Any:
        """The value ``params`` has, in the option's unit (10 significant digits)."""
        value = params.value_of(self.field)
        return value if self.to_si is None else float(f"{value / self.to_si:.10g}")

    def decorator(self) -> Decorator:
        """The click option, default from the paper's parameters."""
        return renamed_option(self.option, old=[f"--{o}" for o in self.old], type=self.type,
                              default=self.default(), show_default=True, help=self.text)


def _physical(*options: ModelOption) -> dict[str, ModelOption]:
    return {o.name: o for o in options}


#: the physical quantities (also what ``--vary`` sweeps), by name
PHYSICAL: dict[str, ModelOption] = _physical(
    ModelOption("layer-um", "layer_thickness_m", "Film thickness h_s in um; 0 = a dry wall.",
                NON_NEGATIVE, 1e-6),
    ModelOption("viscosity-mpas", "viscosity_pa_s", "Liquid viscosity in mPa s.", POSITIVE, 1e-3),
    ModelOption("velocity-m-s", "impact_velocity_m_s",
                "Impact speed at the film surface in m/s.", POSITIVE, old=("velocity",)),
    ModelOption("surface-tension-mn-m", "surface_tension_n_m", "Liquid surface tension in mN/m.",
                NON_NEGATIVE, 1e-3),
    ModelOption("liquid-density-kg-m3", "liquid_density_kg_m3", "Liquid density in kg/m^3.",
                POSITIVE, old=("liquid-density",)),
    ModelOption("diameter-mm", "granule_diameter_m", "Granule diameter d_p in mm.", POSITIVE, 1e-3),
    ModelOption("density-kg-m3", "granule_density_kg_m3", "Granule density in kg/m^3.", POSITIVE,
                old=("density",)),
    ModelOption("stiffness-mn-m15", "stiffness_n_m1_5",
                "Hertz constant k'_el of the wall contact in MN/m^1.5.", POSITIVE, 1e6),
    ModelOption("alpha-d", "damping_alpha",
                "Tsuji damping coefficient alpha_d of the wall contact (dimensionless).",
                NON_NEGATIVE),
    ModelOption("cutoff-um", "lubrication_cutoff_m",
                "Lubrication cut-off gap h_r (the surface roughness) in um.", POSITIVE, 1e-6),
    ModelOption("advancing-deg", "advancing_angle_rad",
                "Advancing contact angle on the way in, in degrees (90-180).", FINITE,
                math.pi / 180.0),
    ModelOption("receding-deg", "receding_angle_rad",
                "Receding contact angle on the way out, in degrees (0-90).", FINITE,
                math.pi / 180.0),
    ModelOption("rupture-height-mm", "rupture_height_m",
                "Rupture height h_br,max in mm: the granule's lowest point above the film when "
                "the bridge ruptures (rupture rule 'given').", POSITIVE, 1e-3,
                old=("rupture-mm",)),
    ModelOption("withdrawal-constant", "withdrawal_constant",
                "Constant c of the rupture rule 'film_withdrawal' (dimensionless).", POSITIVE),
    ModelOption("gravity-m-s2", "gravity_m_s2", "Gravitational acceleration in m/s^2; 0 = off.",
                NON_NEGATIVE, old=("gravity",)),
)

#: the model's rules and the integrator's settings
RULES_AND_NUMERICS: dict[str, ModelOption] = _physical(
    ModelOption("poisson", "poisson_ratio", "Poisson ratio, used with --youngs-gpa.", FINITE),
    ModelOption("end-rule", "end_rule", "The contact ends when its force or its overlap reaches "
                "zero.", click.Choice(CONTACT_END_RULES), None),
    ModelOption("rupture-rule", "rupture_rule", "When the liquid bridge ruptures.",
                click.Choice(RUPTURE_RULES), None),
    ModelOption("rtol", "rtol", "Integrator relative tolerance.", POSITIVE),
    ModelOption("max-steps", "max_steps", "Bound on integrator steps over the impact.",
                click.INT, None),
    ModelOption("max-time-ms", "max_time_s",
                "Longest simulated span in ms; not ruptured by then = stuck.", POSITIVE, 1e-3),
    ModelOption("rest-fraction", "rest_fraction",
                "At rest (stuck) in the film below this fraction of the impact speed.", POSITIVE),
)

#: options that set several parameters at once -> the flat SI changes of a value given
DERIVED: dict[str, Callable[[Any], dict[str, Any]]] = {
    "dry_e": lambda e: {"damping_alpha": None, "dry_restitution": e},
    "youngs_gpa": lambda e: {"stiffness_n_m1_5": None, "youngs_modulus_pa": e * 1e9},
    "disable": lambda names: {"disabled_forces": frozenset(names)},
}

#: pairs of options that set the same parameter in two ways
EXCLUSIVE = (("alpha_d", "dry_e"), ("stiffness_mn_m15", "youngs_gpa"))

#: flag option -> the option's explicit value and its SI changes
Changes = dict[str, tuple[str, dict[str, Any]]]


def model_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Every model parameter as an option, then --params FILE and --json."""
    return stack(
        *(o.decorator() for o in PHYSICAL.values()),
        click.option("--dry-e", type=POSITIVE, default=None,
                     help="Derive alpha_d from this dry restitution coefficient instead "
                          "[default: not used, --alpha-d is]."),
        click.option("--youngs-gpa", type=POSITIVE, default=None,
                     help="Derive k'_el from Young's modulus in GPa and --poisson instead "
                          "[default: not used, --stiffness-mn-m15 is]."),
        *(o.decorator() for o in RULES_AND_NUMERICS.values()),
        click.option("--disable", multiple=True, type=click.Choice(FORCE_NAMES), metavar="FORCE",
                     help=f"Leave this force out of the model (repeatable): "
                          f"{', '.join(FORCE_NAMES)} [default: none]."),
        params_option("to start from; the options given on the command line override its "
                      "values, the defaults shown do not"),
        click.option("--json", "as_json", is_flag=True,
                     help="Print the result as JSON (a single impact's JSON is a parameter "
                          "file for --params)."),
    )(command)


def explicit_changes(ctx: click.Context, options: Mapping[str, Any]) -> Changes:
    """The model options given on the command line of ``ctx``: option -> (value, SI changes)."""
    given = {key for key in options
             if ctx.get_parameter_source(key) not in (None, ParameterSource.DEFAULT)}
    changes: Changes = {}
    for option in (*PHYSICAL.values(), *RULES_AND_NUMERICS.values()):
        if option.key in given:
            value = options[option.key]
            shown = f"{value:g}" if isinstance(value, float) else str(value)
            changes[option.option] = (shown, {option.field: option.si(value)})
    for key, to_si in DERIVED.items():
        if key in given:
            value = options[key]
            shown = ",".join(value) if key == "disable" else f"{value:g}"
            changes[f"--{key.replace('_', '-')}"] = (shown, to_si(value))
    return changes


def resolve_params(changes: Changes, params_file: Path | None) -> ImpactParams:
    """The parameter file (or the paper's defaults) overridden by the explicit options.

    Raises
    ------
    click.UsageError
        Two options that set one parameter, or a bad parameter file.
    click.ClickException
        A value the model refuses, naming its option.
    """
    for one, other in EXCLUSIVE:
        first, second = (f"--{k.replace('_', '-')}" for k in (one, other))
        if first in changes and second in changes:
            raise click.UsageError(f"give {first} or {second}, not both")
    base = PAPER if params_file is None else load_params_option(params_file)
    merged: dict[str, Any] = {}
    for _, flat in changes.values():
        merged.update(flat)
    try:
        return base.replace(**merged)
    except ValueError as err:
        for option, (shown, flat) in changes.items():
            try:
                base.replace(**flat)
            except ValueError as own:
                raise click.ClickException(f"{option} {shown}: {own}") from own
        raise click.ClickException(str(err)) from err


def si_values(names: Iterable[str], options: Mapping[str, Any]) -> dict[str, Any]:
    """The flat SI parameters of the physical options ``names`` as the command received them."""
    return {PHYSICAL[n].field: PHYSICAL[n].si(options[PHYSICAL[n].key]) for n in names}


def vary_option(text: str) -> Decorator:
    """``--vary NAME=SPEC`` (repeatable) of the sweeps; ``text`` gives an example."""
    return click.option("--vary", multiple=True, required=True, metavar="NAME=SPEC",
                        help=f"Parameter to vary, in its option's unit: NAME=START:STOP:N "
                             f"(linear) or NAME=a,b,c; {text}. NAME: {', '.join(PHYSICAL)}.")


def parse_vary(items: tuple[str, ...], base: ImpactParams) -> dict[str, list[float]]:
    """``NAME=START:STOP:N`` (linear) or ``NAME=a,b,c`` in the option's unit -> SI grid.

    Every value is checked against ``base``: a bad one names its --vary. A former option
    name is accepted, with the notice.
    """
    import numpy as np

    former = {old: o for o in PHYSICAL.values() for old in o.old}
    grid: dict[str, list[float]] = {}
    for item in items:
        name, sep, spec = item.partition("=")
        if name in former:
            deprecation_notice(f"--vary {name}=", f"--vary {former[name].name}=")
            name = former[name].name
        if not sep or name not in PHYSICAL:
            raise click.BadParameter(f"{item!r}: expected NAME=START:STOP:N or NAME=a,b,c with "
                                     f"NAME one of {', '.join(PHYSICAL)}", param_hint="--vary")
        option = PHYSICAL[name]
        try:
            if ":" in spec:
                start, stop, n = spec.split(":")
                values = np.linspace(float(start), float(stop), int(n))
            else:
                values = np.array([float(v) for v in spec.split(",")])
        except ValueError as err:
            raise click.BadParameter(f"{item!r}: {err}", param_hint="--vary") from err
        if values.size == 0:
            raise click.BadParameter(f"{item!r}: no values", param_hint="--vary")
        grid[option.field] = [option.si(float(v)) for v in values]
        for value in grid[option.field]:
            try:
                base.replace(**{option.field: value})
            except ValueError as err:
                raise click.ClickException(f"--vary {item}: {err}") from err
    if not grid:
        raise click.BadParameter("give at least one --vary", param_hint="--vary")
    return grid
