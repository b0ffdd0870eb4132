"""`wetimpact simulate`: the paper's force balance for one impact, sweeps and h_st.

Every model parameter is an option in lab units (µm, mm, mPa s, mN/m, m/s, degrees); the
simulator works in SI (:mod:`simulate`). Library errors become click errors.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click
from click.core import ParameterSource

#: lab-unit option -> (flat ImpactParams name, factor to SI, help)
LAB_OPTIONS: dict[str, tuple[str, float, str]] = {
    "layer-um": ("layer_thickness_m", 1e-6, "film thickness h_s (µm); 0 = dry wall"),
    "viscosity-mpas": ("viscosity_pa_s", 1e-3, "liquid viscosity η (mPa s)"),
    "velocity": ("impact_velocity_m_s", 1.0, "impact speed at the film surface (m/s)"),
    "surface-tension-mn-m": ("surface_tension_n_m", 1e-3, "surface tension γ (mN/m)"),
    "liquid-density": ("liquid_density_kg_m3", 1.0, "liquid density (kg/m^3)"),
    "diameter-mm": ("granule_diameter_m", 1e-3, "granule diameter d_p (mm)"),
    "density": ("granule_density_kg_m3", 1.0, "granule density (kg/m^3)"),
    "stiffness-mn-m15": ("stiffness_n_m1_5", 1e6, "Hertz constant k'_el (MN/m^1.5)"),
    "alpha-d": ("damping_alpha", 1.0, "Tsuji damping α_d"),
    "cutoff-um": ("lubrication_cutoff_m", 1e-6, "lubrication cut-off gap = roughness (µm)"),
    "advancing-deg": ("advancing_angle_rad", math.pi / 180.0,
                      "advancing contact angle on the way in (deg, 90-180)"),
    "receding-deg": ("receding_angle_rad", math.pi / 180.0,
                     "receding contact angle on the way out (deg, 0-90)"),
    "rupture-mm": ("rupture_height_m", 1e-3, "rupture height h_br,max for rule 'given' (mm)"),
    "withdrawal-constant": ("withdrawal_constant", 1.0, "constant c of rule 'film_withdrawal'"),
    "gravity": ("gravity_m_s2", 1.0, "gravitational acceleration (m/s^2); 0 = off"),
}


def _defaults() -> dict[str, float]:
    from simulate.params import ImpactParams

    p = ImpactParams.paper_default()
    return {opt: round(p.value_of(name) / factor, 10)
            for opt, (name, factor, _) in LAB_OPTIONS.items()}


#: the other model options -> the flat SI changes an explicitly given value makes
OTHER_OPTIONS: dict[str, Callable[[Any], dict[str, Any]]] = {
    "dry_e": lambda e: {"damping_alpha": None, "dry_restitution": e},
    "youngs_gpa": lambda e: {"stiffness_n_m1_5": None, "youngs_modulus_pa": e * 1e9},
    "poisson": lambda nu: {"poisson_ratio": nu},
    "end_rule": lambda rule: {"end_rule": rule},
    "rupture_rule": lambda rule: {"rupture_rule": rule},
    "rtol": lambda rtol: {"rtol": rtol},
    "max_steps": lambda n: {"max_steps": n},
    "max_time_ms": lambda ms: {"max_time_s": ms * 1e-3},
    "rest_fraction": lambda f: {"rest_fraction": f},
    "disable": lambda names: {"disabled_forces": frozenset(names)},
}


@dataclass
class _Context:
    """What the group passes to its sub-commands.

    ``changes`` are the model options given explicitly on the command line (by option, as
    flat SI changes); they override a parameter file, also one given to a sub-command.
    """

    params: Any
    as_json: bool
    changes: dict[str, tuple[str, dict[str, Any]]]


def _params_file_option(func: Any) -> Any:
    return click.option(
        "--params", "params_file", type=click.Path(dir_okay=False, path_type=Path),
        default=None, metavar="FILE",
        help="start from a parameter file written by `wetimpact compare --fit` "
             "(fitted_params.json); options given on the command line override its "
             "values")(func)


def _batch_options(func: Any) -> Any:
    """The options `sweep` and `sticking` share: worker processes, a parameter file, progress."""
    func = click.option("--progress/--no-progress", default=None,
                        help="Progress bar on stderr (default: only when stderr is a terminal)."
                        )(func)
    func = _params_file_option(func)
    return click.option("--processes", type=click.IntRange(1, 64), default=2,
                        show_default=True, help="worker processes")(func)


def _model_options(func: Any) -> Any:
    func = click.option("--disable", multiple=True, metavar="FORCE",
                        help="leave a force out (gravity, buoyancy, surface_tension, drag, "
                             "contact, lubrication, capillary_pressure, liquid_gravity); "
                             "repeatable")(func)
    func = click.option("--rest-fraction", type=float, default=1e-3, show_default=True,
                        help="at rest (stuck) in the film below this fraction of the impact "
                             "speed")(func)
    func = click.option("--max-time-ms", type=float, default=2000.0, show_default=True,
                        help="longest simulated span (ms); not ruptured by then = stuck")(func)
    func = click.option("--max-steps", type=int, default=20000, show_default=True,
                        help="bound on integrator steps over the impact")(func)
    func = click.option("--rtol", type=float, default=1e-9, show_default=True,
                        help="integrator relative tolerance")(func)
    func = click.option("--rupture-rule",
                        type=click.Choice(["given", "film_withdrawal", "lian", "willett"]),
                        default="given", show_default=True, help="bridge rupture rule")(func)
    func = click.option("--end-rule", type=click.Choice(["force_zero", "zero_overlap"]),
                        default="force_zero", show_default=True,
                        help="contact ends when its force or its overlap reaches zero")(func)
    func = click.option("--poisson", type=float, default=0.161, show_default=True,
                        help="Poisson ratio, used with --youngs-gpa")(func)
    func = click.option("--youngs-gpa", type=float, default=None,
                        help="derive k'_el from Young's modulus (GPa) and --poisson instead")(func)
    func = click.option("--dry-e", type=float, default=None,
                        help="derive α_d from this dry restitution coefficient instead")(func)
    defaults = _defaults()
    for opt, (_, _, text) in reversed(list(LAB_OPTIONS.items())):
        func = click.option(f"--{opt}", type=float, default=defaults[opt], show_default=True,
                            help=text)(func)
    return _params_file_option(func)


def _explicit_changes(ctx: click.Context,
                      options: dict[str, Any]) -> dict[str, tuple[str, dict[str, Any]]]:
    """The model options given on the command line: option -> (value as typed, SI changes)."""
    given = {name for name in options
             if ctx.get_parameter_source(name) not in (None, ParameterSource.DEFAULT)}
    if {"alpha_d", "dry_e"} <= given:
        raise click.ClickException("give --alpha-d or --dry-e, not both")
    if {"stiffness_mn_m15", "youngs_gpa"} <= given:
        raise click.ClickException("give --stiffness-mn-m15 or --youngs-gpa, not both")
    changes: dict[str, tuple[str, dict[str, Any]]] = {}
    for opt, (name, factor, _) in LAB_OPTIONS.items():
        key = opt.replace("-", "_")
        if key in given:
            changes[f"--{opt}"] = (f"{options[key]:g}", {name: options[key] * factor})
    for key, to_si in OTHER_OPTIONS.items():
        if key in given:
            value = options[key]
            shown = ",".join(value) if key == "disable" else f"{value}"
            changes[f"--{key.replace('_', '-')}"] = (shown, to_si(value))
    return changes


def _load_params_file(path: Path) -> Any:
    from simulate.param_file import load_params_file

    try:
        return load_params_file(path)
    except ValueError as err:
        raise click.ClickException(f"--params {err}") from err


def _apply_changes(base: Any, changes: dict[str, tuple[str, dict[str, Any]]]) -> Any:
    """``base`` with the explicit options applied; a bad value names its option."""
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


def _resolve_params(changes: dict[str, tuple[str, dict[str, Any]]],
                    params_file: Path | None) -> Any:
    """Parameter file (or the paper's defaults) overridden by the explicit options."""
    from simulate.params import ImpactParams

    base = ImpactParams.paper_default() if params_file is None else _load_params_file(
        params_file)
    return _apply_changes(base, changes)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _fmt(value: float, scale: float, unit: str, digits: int = 4) -> str:
    return "—" if not math.isfinite(value) else f"{value * scale:.{digits}g} {unit}"


def _print_human(result: Any) -> None:
    s = result.summary()
    click.echo(f"e_n = {s['e_n']:.5f}   ({'stuck' if s['stuck'] else 'rebound'}; "
               f"status {s['status']}: {s['message']})")
    click.echo(f"  impact speed        {_fmt(s['v_impact_m_s'], 1, 'm/s')}")
    click.echo(f"  rebound speed       {_fmt(s['v_rebound_m_s'], 1, 'm/s')}")
    click.echo(f"  wall contact        {_fmt(s['t_wall_contact_s'], 1e3, 'ms')}  "
               f"release {_fmt(s['t_wall_release_s'], 1e3, 'ms')}  "
               f"max overlap {_fmt(s['max_overlap_m'], 1e6, 'µm')}")
    click.echo(f"  film surface again  {_fmt(s['t_emerge_s'], 1e3, 'ms')}")
    click.echo(f"  bridge rupture      {_fmt(s['t_rupture_s'], 1e3, 'ms')}  "
               f"height {_fmt(s['rupture_height_m'], 1e3, 'mm')} (rule {s['rupture_rule'] or '—'}; "
               f"bridge attracts up to {_fmt(s['attraction_limit_m'], 1e3, 'mm')})")
    click.echo("energy (µJ; Eq 11): "
               f"E_kin {s['kinetic_impact_j'] * 1e6:.4f} = E_kin,R {s['kinetic_rebound_j'] * 1e6:.4f}"
               f" + E_diss {s['dissipated_total_j'] * 1e6:.4f} + ΔE_mgh "
               f"{s['potential_gain_j'] * 1e6:.4f}   (residual "
               f"{s['energy_residual_j'] / s['kinetic_impact_j']:.1e} E_kin)")
    table = result.energy
    for phase, group in table.groupby("phase", sort=False):
        parts = ", ".join(f"{r.force} {r.dissipated_j * 1e6:.4f}" for r in group.itertuples())
        click.echo(f"  {phase:<12} dissipated: {parts}")
    click.echo(f"solver: {s['nsteps']} steps, {s['nrejected']} rejected, {s['nfev']} evaluations")


@click.group("simulate", invoke_without_command=True,
             short_help="The paper's force balance: one impact, sweeps, h_st.")
@_model_options
@click.option("--json", "as_json", is_flag=True, help="print the result as JSON")
@click.pass_context
def simulate(ctx: click.Context, as_json: bool, params_file: Path | None,
             **options: Any) -> None:
    """Simulate one impact with the paper's force balance (Eq 1-11), or sweep / find h_st.

    \b
    Examples:
      wetimpact simulate --layer-um 200 --viscosity-mpas 4.5 --velocity 2.36
      wetimpact simulate --layer-um 0 --alpha-d 0.23 --json        # dry: e_n 0.738
      wetimpact simulate sweep --vary layer-um=0:1000:101 --out sweep/
      wetimpact simulate --velocity 1.0 sticking --vary viscosity-mpas=1,4.5,10,30 --out hst/
      wetimpact simulate --params results/fitted_params.json --layer-um 500
    The model options before a sub-command set the fixed parameters of the sweep. With
    --params FILE the parameters come from the file and only the options given on the
    command line override them (the defaults shown are the paper's, used without a file).
    """
    changes = _explicit_changes(ctx, options)
    params = _resolve_params(changes, params_file)
    ctx.obj = _Context(params, as_json, changes)
    if ctx.invoked_subcommand is not None:
        return
    from simulate.integrate import simulate_impact

    result = simulate_impact(params)
    if as_json:
        payload = {"result": result.summary(), "params": result.params.flat(),
                   "energy": result.energy.to_dict(orient="records"),
                   "energy_balance": result.energy_balance.to_dict(orient="records")}
        click.echo(json.dumps(_jsonable(payload), indent=2, default=str))
    else:
        _print_human(result)
    if not result.success:
        raise click.ClickException(result.message)


def _parse_vary(items: tuple[str, ...], base: Any) -> dict[str, list[float]]:
    """``NAME=START:STOP:N`` (linear) or ``NAME=a,b,c`` in lab units -> SI grid.

    Every value is checked against ``base`` (ImpactParams): a bad one names its --vary.
    """
    import numpy as np

    grid: dict[str, list[float]] = {}
    for item in items:
        name, sep, spec = item.partition("=")
        if not sep or name not in LAB_OPTIONS:
            raise click.BadParameter(f"{item!r}: expected NAME=START:STOP:N or NAME=a,b,c with "
                                     f"NAME one of {', '.join(LAB_OPTIONS)}", param_hint="--vary")
        flat, factor, _ = LAB_OPTIONS[name]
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
        grid[flat] = [float(v) * factor for v in values]
        for value in grid[flat]:
            try:
                base.replace(**{flat: value})
            except ValueError as err:
                raise click.ClickException(f"--vary {item}: {err}") from err
    if not grid:
        raise click.BadParameter("give at least one --vary", param_hint="--vary")
    return grid


@simulate.command("sweep")
@click.option("--vary", multiple=True, required=True, metavar="NAME=SPEC",
              help="parameter to sweep in lab units: NAME=START:STOP:N or NAME=a,b,c "
                   "(e.g. layer-um=0:1000:101); repeat for a grid. NAME: "
                   + ", ".join(LAB_OPTIONS))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              required=True, help="output folder (sweep.csv and figures)")
@_batch_options
@click.pass_obj
def sweep_command(ctx: _Context, vary: tuple[str, ...], out_dir: Path, processes: int,
                  params_file: Path | None, progress: bool | None) -> None:
    """Run a parameter sweep; write sweep.csv (SI columns) and Fig 11/12-style PNGs.

    The parameters not swept are the group's (the options before `sweep`); --params FILE
    here replaces the group's file, the options given before `sweep` still override it.
    """
    from simulate.sweep import sweep
    from simulate.sweep_plots import plot_energy_vs_layer, plot_restitution_vs_layer

    params = ctx.params if params_file is None else _resolve_params(ctx.changes, params_file)
    grid = _parse_vary(vary, params)
    try:
        table = sweep(params, grid, processes=processes, progress=progress)
    except ValueError as err:
        raise click.ClickException(str(err)) from err
    out_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(out_dir / "sweep.csv", index=False)
    written = [out_dir / "sweep.csv"]
    if "layer_thickness_m" in grid:
        written.append(plot_restitution_vs_layer(table, out_dir / "fig11_e_n_vs_layer.png"))
        written.append(plot_energy_vs_layer(table, out_dir / "fig12_energy_vs_layer.png"))
    if ctx.as_json:
        click.echo(json.dumps({"rows": len(table), "files": [str(p) for p in written]}))
    else:
        n_stuck = int(table["stuck"].sum())
        click.echo(f"{len(table)} impacts ({n_stuck} stuck); e_n from {table['e_n'].min():.4f} "
                   f"to {table['e_n'].max():.4f}")
        for path in written:
            click.echo(f"wrote {path}")


@simulate.command("sticking")
@click.option("--vary", multiple=True, required=True, metavar="NAME=SPEC",
              help="parameters to vary (lab units) as in `sweep --vary`, e.g. "
                   "viscosity-mpas=1,4.5,10,30; NAME: any but layer-um")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="output folder (sticking.csv and a Fig 9-style PNG)")
@click.option("--max-layer-um", type=float, default=5000.0, show_default=True,
              help="thickest film tried (µm)")
@click.option("--tol-um", type=float, default=0.1, show_default=True,
              help="bisection tolerance on h_st (µm)")
@_batch_options
@click.pass_obj
def sticking_command(ctx: _Context, vary: tuple[str, ...], out_dir: Path | None,
                     max_layer_um: float, tol_um: float, processes: int,
                     params_file: Path | None, progress: bool | None) -> None:
    """Sticking thickness h_st (thinnest film the granule sticks on), paper Fig 9.

    The fixed parameters are the group's (the options before `sticking`); --params FILE
    here replaces the group's file, the options given before `sticking` still override it.
    """
    from simulate.sweep import sticking_curve
    from simulate.sweep_plots import plot_sticking_thickness

    params = ctx.params if params_file is None else _resolve_params(ctx.changes, params_file)
    grid = _parse_vary(vary, params)
    if "layer_thickness_m" in grid:
        raise click.BadParameter("the layer thickness is what is solved for; vary something "
                                 "else", param_hint="--vary")
    # the thickest film ImpactParams accepts is 0.1 m
    for option, value, high in (("--max-layer-um", max_layer_um, 1e5),
                                ("--tol-um", tol_um, max_layer_um)):
        if not (math.isfinite(value) and 0.0 < value <= high):
            raise click.ClickException(f"{option} {value:g}: must be a finite number in "
                                       f"(0, {high:g}]")
    try:
        table = sticking_curve(params, grid, high_m=max_layer_um * 1e-6,
                               xtol_m=tol_um * 1e-6, processes=processes, progress=progress)
    except ValueError as err:
        raise click.ClickException(str(err)) from err
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        table.to_csv(out_dir / "sticking.csv", index=False)
        if "viscosity_pa_s" in grid:
            plot_sticking_thickness(table, out_dir / "fig9_sticking_thickness.png")
    if ctx.as_json:
        click.echo(json.dumps(_jsonable(table.to_dict(orient="records"))))
        return
    for row in table.to_dict(orient="records"):
        h_st = row.pop("sticking_thickness_m")
        label = ", ".join(f"{k}={v:g}" for k, v in row.items())
        shown = "no sticking up to the thickest film" if math.isinf(h_st) else f"{h_st * 1e6:.2f} µm"
        click.echo(f"{label}: h_st = {shown}")
