"""`wetimpact simulate`: the paper's force balance for one impact, sweeps and h_st.

Every model parameter is an option in lab units (um, mm, mPa s, mN/m, m/s, degrees; the
table of :mod:`restitution.commands._model_options`); the simulator works in SI
(:mod:`simulate`). The model options may be given before or after `sweep` / `sticking`.
Library errors become click errors.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from restitution.commands._model_options import (
    Changes,
    explicit_changes,
    model_options,
    parse_vary,
    resolve_params,
    vary_option,
)
from restitution.commands._options import (
    FiniteFloatRange,
    jobs_option,
    out_dir_option,
    progress_option,
    stack,
)
from simulate.params import ImpactParams


@dataclass(frozen=True)
class _Given:
    """What the group passes to its sub-commands: the model options given before them.

    ``changes`` are the model options given explicitly on the command line (by option, as
    flat SI changes); they override a parameter file, also one given to a sub-command, and
    the sub-command's own options override them.
    """

    changes: Changes
    params_file: Path | None
    as_json: bool

    def params(self, ctx: click.Context, params_file: Path | None, as_json: bool,
               options: dict[str, Any]) -> tuple[ImpactParams, bool]:
        """The parameters of a sub-command invoked with ``options``, and whether to print JSON."""
        changes = {**self.changes, **explicit_changes(ctx, options)}
        return resolve_params(changes, params_file or self.params_file), as_json or self.as_json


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
@model_options
@click.pass_context
def simulate(ctx: click.Context, as_json: bool, params_file: Path | None,
             **options: Any) -> None:
    """Simulate one impact with the paper's force balance (Eq 1-11), or sweep / find h_st.

    \b
    Examples:
      wetimpact simulate --layer-um 200 --viscosity-mpas 4.5 --velocity-m-s 2.36
      wetimpact simulate --layer-um 0 --alpha-d 0.23 --json        # dry: e_n 0.738
      wetimpact simulate --layer-um 300 --json > p.json && wetimpact simulate --params p.json
      wetimpact simulate sweep --vary layer-um=0:1000:101 --out sweep/ -j 4
      wetimpact simulate sticking --velocity-m-s 1.0 --vary viscosity-mpas=1,4.5,10,30 --out hst/
      wetimpact simulate --params results/fitted_params.json --layer-um 500
    The model options may stand before or after `sweep` / `sticking` (after wins); they set
    the fixed parameters of the sweep. With --params FILE the parameters come from the file
    and only the options given on the command line override them (the defaults shown are the
    paper's, used without a file).
    """
    changes = explicit_changes(ctx, options)
    params = resolve_params(changes, params_file)  # a bad value fails before a sub-command
    ctx.obj = _Given(changes, params_file, as_json)
    if ctx.invoked_subcommand is not None:
        return
    from restitution.outputs import jsonable
    from simulate.integrate import simulate_impact
    from simulate.param_file import params_document

    result = simulate_impact(params)
    if as_json:
        payload = {**params_document(result.params), "result": result.summary(),
                   "energy": result.energy.to_dict(orient="records"),
                   "energy_balance": result.energy_balance.to_dict(orient="records")}
        click.echo(json.dumps(jsonable(payload), indent=2, default=str))
    else:
        _print_human(result)
    if not result.success:
        raise click.ClickException(result.message)


#: the options of both sweeps after their own: workers, progress, and the model's
_sweep_options = stack(jobs_option("Impacts simulated", default=2, old=("--processes",)),
                       progress_option, model_options)


@simulate.command("sweep")
@vary_option("repeat for a grid, e.g. layer-um=0:1000:101")
@out_dir_option("sweep.csv with SI columns, Fig 11/12-style PNGs when layer-um varies")
@_sweep_options
@click.pass_context
def sweep_command(ctx: click.Context, vary: tuple[str, ...], out_dir: Path, jobs: int,
                  progress: bool | None, params_file: Path | None, as_json: bool,
                  **options: Any) -> None:
    """Run a parameter sweep; write sweep.csv (SI columns) and Fig 11/12-style PNGs.

    The parameters not swept are the model options (before or after `sweep`) over --params
    FILE (this one's, else the group's) over the paper's defaults.

    \b
    Examples:
      wetimpact simulate sweep --vary layer-um=0:1000:101 --out sweep/
      wetimpact simulate sweep --vary layer-um=0:1000:51 --vary viscosity-mpas=1,4.5,10 --out grid/ -j 4
    """
    from simulate.sweep import sweep
    from simulate.sweep_plots import plot_energy_vs_layer, plot_restitution_vs_layer

    params, as_json = ctx.obj.params(ctx, params_file, as_json, options)
    grid = parse_vary(vary, params)
    try:
        table = sweep(params, grid, processes=jobs, progress=progress)
    except ValueError as err:
        raise click.ClickException(str(err)) from err
    out_dir.mkdir(parents=True, exist_ok=True)
    table.to_csv(out_dir / "sweep.csv", index=False)
    written = [out_dir / "sweep.csv"]
    if "layer_thickness_m" in grid:
        written.append(plot_restitution_vs_layer(table, out_dir / "fig11_e_n_vs_layer.png"))
        written.append(plot_energy_vs_layer(table, out_dir / "fig12_energy_vs_layer.png"))
    if as_json:
        click.echo(json.dumps({"rows": len(table), "files": [str(p) for p in written]}))
    else:
        n_stuck = int(table["stuck"].sum())
        click.echo(f"{len(table)} impacts ({n_stuck} stuck); e_n from {table['e_n'].min():.4f} "
                   f"to {table['e_n'].max():.4f}")
        for path in written:
            click.echo(f"wrote {path}")


@simulate.command("sticking")
@vary_option("any NAME but layer-um, e.g. viscosity-mpas=1,4.5,10,30")
@out_dir_option("sticking.csv, a Fig 9-style PNG when viscosity-mpas varies", required=False)
@click.option("--max-layer-um", type=FiniteFloatRange(min=0.0, max=1e5, min_open=True),
              default=5000.0, show_default=True, help="Thickest film tried in um.")
@click.option("--tol-um", type=FiniteFloatRange(min=0.0, min_open=True), default=0.1,
              show_default=True, help="Bisection tolerance on h_st in um.")
@_sweep_options
@click.pass_context
def sticking_command(ctx: click.Context, vary: tuple[str, ...], out_dir: Path | None,
                     max_layer_um: float, tol_um: float, jobs: int, progress: bool | None,
                     params_file: Path | None, as_json: bool, **options: Any) -> None:
    """Sticking thickness h_st (thinnest film the granule sticks on), paper Fig 9.

    The fixed parameters are the model options (before or after `sticking`) over --params
    FILE (this one's, else the group's) over the paper's defaults.

    \b
    Examples:
      wetimpact simulate sticking --vary viscosity-mpas=1,4.5,10,30 --out hst/
      wetimpact simulate sticking --velocity-m-s 1 --vary viscosity-mpas=30 --tol-um 1 --json
    """
    from restitution.outputs import jsonable
    from simulate.sweep import sticking_curve
    from simulate.sweep_plots import plot_sticking_thickness

    params, as_json = ctx.obj.params(ctx, params_file, as_json, options)
    grid = parse_vary(vary, params)
    if "layer_thickness_m" in grid:
        raise click.BadParameter("the layer thickness is what is solved for; vary something "
                                 "else", param_hint="--vary")
    if tol_um > max_layer_um:
        raise click.BadParameter(f"{tol_um:g} um: must be at most --max-layer-um "
                                 f"({max_layer_um:g} um)", param_hint="--tol-um")
    try:
        table = sticking_curve(params, grid, high_m=max_layer_um * 1e-6,
                               xtol_m=tol_um * 1e-6, processes=jobs, progress=progress)
    except ValueError as err:
        raise click.ClickException(str(err)) from err
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        table.to_csv(out_dir / "sticking.csv", index=False)
        if "viscosity_pa_s" in grid:
            plot_sticking_thickness(table, out_dir / "fig9_sticking_thickness.png")
    if as_json:
        click.echo(json.dumps(jsonable(table.to_dict(orient="records"))))
        return
    for row in table.to_dict(orient="records"):
        h_st = row.pop("sticking_thickness_m")
        label = ", ".join(f"{k}={v:g}" for k, v in row.items())
        shown = "no sticking up to the thickest film" if math.isinf(h_st) else f"{h_st * 1e6:.2f} µm"
        click.echo(f"{label}: h_st = {shown}")
