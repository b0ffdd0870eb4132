"""Least-squares estimates of the model parameters the paper leaves open.

The paper fixes the material and the liquid but not a few modelling choices: the cut-off gap
of the lubrication force (Eq 9 diverges at zero gap; physically the surface roughness), the
dynamic contact angles of Eq (2), and the constant of a film-withdrawal rupture rule. Given
measured conditions, :func:`fit_model` finds the values of the parameters the user picks that
make the simulated e_n (and the simulated rupture height, when the rupture rule predicts one)
agree best with the measurement, weighted by the measurement's uncertainty.

Residual of condition i: ``(e_sim_i - e_mean_i) / sigma_i`` with ``sigma_i`` the standard error
of the measured mean, taken from the 95 % confidence interval of stats.csv as
``(ci_high - ci_low) / (2 * 1.96)`` and floored at :data:`MIN_SIGMA_E_N` (also the value
used when the CI is unknown, e.g. a condition of one drop). When the rupture
rule is not a given height, a second residual per condition compares the rupture heights
(measured standard error of the mean, floored at :data:`MIN_SIGMA_RUPTURE_MM`).

Uncertainties come from the Jacobian at the optimum: ``cov = inv(J^T J) * max(1, chi2/dof)``,
i.e. the statistical uncertainty, inflated by the reduced chi-square when the model does not
fit within the measurement errors (it never shrinks them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from restitution import tables
from restitution.condition.compare import Simulator, params_for_condition
from restitution.errors import CompareError
from restitution.outputs import write_json
from simulate.choices import checked_choices
from simulate.integrate import simulate_impact
from simulate.param_file import params_document
from simulate.params import ImpactParams

#: z value of the 95 % two-sided interval used to turn stats.csv's CI into a standard error
Z_95 = 1.959964

#: floor of the e_n standard error: a condition whose drops all stuck has a zero-width CI
MIN_SIGMA_E_N = 0.005

#: floor of the rupture-height standard error, mm (about half a pixel at 0.025 mm/px)
MIN_SIGMA_RUPTURE_MM = 0.0125

@dataclass(frozen=True)
class FitParameter:
    """One open model parameter that can be fitted.

    Attributes
    ----------
    name : str
        Name the user picks it by (``--fit NAME``).
    field : str
        Flat :class:`ImpactParams` field (SI).
    unit : str
        Lab unit for tables and messages.
    to_si : float
        Factor from the lab unit to SI.
    lower, upper : float
        Bounds, SI.
    log : bool
        Fit ``log10`` of the value (for a positive quantity spanning decades).
    """

    name: str
    field: str
    unit: str
    to_si: float
    lower: float
    upper: float
    log: bool = False

    def to_fit_space(self, value_si: float) -> float:
        return math.log10(value_si) if self.log else value_si

    def from_fit_space(self, value: float) -> float:
        return 10.0**value if self.log else value


#: the parameters the paper leaves open, by the name the user picks them with
FITTABLE: dict[str, FitParameter] = {
    p.name: p for p in (
        FitParameter("cutoff_gap", "layer_lubrication_cutoff_m", "um", 1e-6, 1e-8, 1e-4,
                     log=True),
        FitParameter("contact_angle_advancing", "liquid_advancing_angle_rad", "deg",
                     math.pi / 180, 0.5 * math.pi, math.pi),
        FitParameter("contact_angle_receding", "liquid_receding_angle_rad", "deg",
                     math.pi / 180, 0.0, 0.4999 * math.pi),
        FitParameter("rupture_constant", "rupture_withdrawal_constant", "1", 1.0, 0.05, 20.0),
    )
}


@dataclass(frozen=True)
class ModelFit:
    """The outcome of :func:`fit_model`.

    Attributes
    ----------
    names : tuple of str
        Fitted parameter names (keys of :data:`FITTABLE`).
    values, stderr : dict[str, float]
        Best value and one-sigma uncertainty per parameter, SI.
    start : dict[str, float]
        Starting values (the base parameters), SI.
    params : ImpactParams
        The base parameters with the fitted values put in.
    chi2_before, chi2_after : float
        Sum of squared weighted residuals at the start and at the optimum.
    rms_e_n_before, rms_e_n_after : float
        Root-mean-square of (measured mean - simulated e_n) over the conditions.
    n_residuals : int
        Number of residuals (conditions, plus rupture heights when predicted).
    success : bool
    message : str
    nfev : int
        Simulator runs per condition spent (least-squares function evaluations).
    """

    names: tuple[str, ...]
    values: dict[str, float]
    stderr: dict[str, float]
    start: dict[str, float]
    params: ImpactParams
    chi2_before: float
    chi2_after: float
    rms_e_n_before: float
    rms_e_n_after: float
    n_residuals: int
    success: bool
    message: str
    nfev: int

    def summary_table(self) -> pd.DataFrame:
        """One row per fitted parameter in lab units: ``parameter, unit, start, value, stderr``."""
        rows = []
        for name in self.names:
            p = FITTABLE[name]
            rows.append({"parameter": name, "unit": p.unit, "start": self.start[name] / p.to_si,
                         "value": self.values[name] / p.to_si,
                         "stderr": self.stderr[name] / p.to_si})
        return pd.DataFrame(rows)

    def as_dict(self) -> dict:
        """JSON-able summary (lab units) for compare.json and the parameter file."""
        return {
            "fitted": {row["parameter"]: {k: row[k] for k in ("unit", "start", "value", "stderr")}
                       for row in self.summary_table().to_dict("records")},
            "chi2_before": self.chi2_before, "chi2_after": self.chi2_after,
            "rms_e_n_before": self.rms_e_n_before, "rms_e_n_after": self.rms_e_n_after,
            "n_residuals": self.n_residuals, "success": self.success,
            "message": self.message, "nfev": self.nfev,
        }


def validate_fit_names(names: Sequence[str]) -> tuple[str, ...]:
    """Check the user's choice of parameters to fit.

    Raises
    ------
    ValueError
        For an unknown or repeated name, naming the allowed ones.
    """
    return checked_choices(names, FITTABLE, what="fit parameter", unknown="cannot fit")


def fit_model(measured: pd.DataFrame, base: ImpactParams, names: Sequence[str], *,
              condition_columns: Sequence[str], use_measured_rupture: bool = True,
              simulator: Simulator = simulate_impact,
              progress: Callable[[int], None] | None = None) -> ModelFit:
    """Fit the chosen open parameters to measured per-condition results by least squares.

    Parameters
    ----------
    measured : pandas.DataFrame
        One row per condition with the condition columns, ``v_impact_m_s``, ``e_n_mean``,
        ``e_n_ci_low``, ``e_n_ci_high`` and optionally ``rupture_height_mm`` and
        ``rupture_height_mm_sem`` (as built by :func:`restitution.condition.compare.compare_conditions`
        inputs).
    base : ImpactParams
        Starting point and every parameter not fitted.
    names : sequence of str
        Parameters to fit (keys of :data:`FITTABLE`).
    condition_columns : sequence of str
        Columns identifying a condition (lab units, see ``CONDITION_TO_PARAM``).
    use_measured_rupture : bool
        Feed measured rupture heights into a given-height rupture rule (as in compare).
    simulator : callable, optional
        ``ImpactParams -> SimulationResult``.
    progress : callable, optional
        Called with 1 after each least-squares function evaluation.

    Returns
    -------
    ModelFit
    """
    names = validate_fit_names(names)
    if "layer_thickness_mm" in measured:
        # a condition without a film thickness cannot be simulated (compare leaves it out too)
        measured = measured[measured["layer_thickness_mm"].notna()]
    if measured.empty:
        raise CompareError("no measured condition to fit")
    if "rupture_constant" in names and base.rupture.rule != "film_withdrawal":
        raise ValueError(
            "rupture_constant acts only with the film_withdrawal rupture rule, but the model's "
            f"rule is {base.rupture.rule!r}: give --params with \"rupture_rule\": "
            "\"film_withdrawal\"")
    specs = [FITTABLE[n] for n in names]
    base_flat = base.flat()
    start_si = {p.name: float(base_flat[p.field]) for p in specs}
    for p in specs:
        if not p.lower <= start_si[p.name] <= p.upper:
            raise ValueError(f"start value of {p.name} ({start_si[p.name] / p.to_si:g} {p.unit}) "
                             f"is outside the fit bounds [{p.lower / p.to_si:g}, "
                             f"{p.upper / p.to_si:g}] {p.unit}")
    sigma_e = np.fmax((measured["e_n_ci_high"] - measured["e_n_ci_low"]).to_numpy(float)
                      / (2 * Z_95), MIN_SIGMA_E_N)
    e_meas = measured["e_n_mean"].to_numpy(float)
    h_meas = measured.get("rupture_height_mm", pd.Series(np.nan, index=measured.index)).to_numpy(float)
    h_sem = measured.get("rupture_height_mm_sem", pd.Series(np.nan, index=measured.index)).to_numpy(float)
    sigma_h = np.maximum(np.nan_to_num(h_sem, nan=MIN_SIGMA_RUPTURE_MM), MIN_SIGMA_RUPTURE_MM)
    conditions = measured.to_dict("records")

    def trial_params(z: np.ndarray) -> ImpactParams:
        return base.replace(**{p.field: p.from_fit_space(v) for p, v in zip(specs, z)})

    def residuals(z: np.ndarray) -> np.ndarray:
        trial = trial_params(z)
        e_sim, h_sim, predicts_height = [], [], False
        for row in conditions:
            params = params_for_condition(
                {c: row[c] for c in condition_columns}, trial,
                v_impact_m_s=row["v_impact_m_s"], rupture_height_mm=row.get("rupture_height_mm", math.nan),
                use_measured_rupture=use_measured_rupture,
            )
            predicts_height = params.rupture.rule != "given" or not use_measured_rupture
            result = simulator(params)
            e_sim.append(result.e_n)
            h_sim.append(result.rupture_height_m * 1e3)
        if progress is not None:
            progress(1)
        r = (np.asarray(e_sim) - e_meas) / sigma_e
        if predicts_height:
            r_h = (np.asarray(h_sim) - h_meas) / sigma_h
            r = np.concatenate([r, np.where(np.isfinite(r_h), r_h, 0.0)])
        return r

    z0 = np.array([p.to_fit_space(start_si[p.name]) for p in specs])
    lower = np.array([p.to_fit_space(p.lower) for p in specs])
    upper = np.array([p.to_fit_space(p.upper) for p in specs])
    r0 = residuals(z0)
    solution = least_squares(residuals, z0, bounds=(lower, upper), diff_step=1e-3,
                             x_scale="jac", max_nfev=60 * len(specs))
    z = solution.x
    values = {p.name: float(p.from_fit_space(v)) for p, v in zip(specs, z)}
    stderr = _stderr(solution.jac, solution.fun, specs, z)
    n_cond = len(conditions)
    at_bound = []
    for p, v in zip(specs, z):
        lo, hi = p.to_fit_space(p.lower), p.to_fit_space(p.upper)
        if min(v - lo, hi - v) <= 1e-6 * (hi - lo):
            at_bound.append(p.name)
    notes = ("" if all(map(math.isfinite, stderr.values())) else
             "; not all parameters are identifiable from these data")
    if at_bound:
        notes += f"; at a bound of its range (uncertainty not meaningful): {', '.join(at_bound)}"
    return ModelFit(
        names=names, values=values, stderr=stderr, start=start_si, params=trial_params(z),
        chi2_before=float(r0 @ r0), chi2_after=float(solution.fun @ solution.fun),
        rms_e_n_before=float(np.sqrt(np.mean((r0[:n_cond] * sigma_e) ** 2))),
        rms_e_n_after=float(np.sqrt(np.mean((solution.fun[:n_cond] * sigma_e) ** 2))),
        n_residuals=int(solution.fun.size), success=bool(solution.success),
        message=str(solution.message) + notes,
        nfev=int(solution.nfev),
    )


def _stderr(jac: np.ndarray, fun: np.ndarray, specs: Sequence[FitParameter],
            z: np.ndarray) -> dict[str, float]:
    """One-sigma uncertainties (SI) from the Jacobian in fit space; NaN if not identifiable."""
    jtj = jac.T @ jac
    dof = fun.size - len(specs)
    inflation = max(1.0, float(fun @ fun) / dof) if dof > 0 else 1.0
    if np.linalg.matrix_rank(jtj) < len(specs):
        return {p.name: math.nan for p in specs}
    cov = np.linalg.inv(jtj) * inflation
    out = {}
    for i, p in enumerate(specs):
        sigma_z = math.sqrt(cov[i, i])
        out[p.name] = p.from_fit_space(z[i]) * math.log(10) * sigma_z if p.log else sigma_z
    return out


def write_fitted_params(path: str | Path, fit: ModelFit) -> Path:
    """Write the fitted parameter set as a JSON file that ``wetimpact simulate`` can load.

    Parameters
    ----------
    path : str or Path
        Output file.
    fit : ModelFit
        The fit.

    Returns
    -------
    Path
    """
    return write_json(Path(path), {**params_document(fit.params), "fit": fit.as_dict()})


# ---------------------------------------------------------------------------------------
# Models side by side (``wetimpact compare --models``): each model of simulate.models with
# its open parameters fitted to the measured conditions, ranked by weighted residual, AIC
# and leave-one-condition-out prediction error.

#: columns of compare_models.csv (:data:`restitution.tables.COMPARE_MODELS`)
MODEL_RANK_COLUMNS = tables.COMPARE_MODELS.names()


def measured_sigma(measured: pd.DataFrame) -> np.ndarray:
    """Standard error of each condition's mean e_n (from its 95 % CI, floored)."""
    return np.fmax((measured["e_n_ci_high"] - measured["e_n_ci_low"]).to_numpy(float)
                   / (2 * Z_95), MIN_SIGMA_E_N)


def model_conditions(measured: pd.DataFrame, base: ImpactParams, condition_columns: Sequence[str],
                     use_measured_rupture: bool = True) -> list:
    """The conditions of :mod:`simulate.models` for each measured condition (as compare)."""
    from simulate.models import Conditions

    out = []
    for row in measured.to_dict("records"):
        params = params_for_condition(
            {c: row[c] for c in condition_columns}, base, v_impact_m_s=row["v_impact_m_s"],
            rupture_height_mm=row.get("rupture_height_mm", math.nan),
            use_measured_rupture=use_measured_rupture)
        out.append(Conditions.from_params(params))
    return out


def fit_restitution_model(model, conditions: Sequence, e_mean: np.ndarray, sigma: np.ndarray,
                          names: Sequence[str] | None = None):
    """Weighted least squares of a model's open parameters (``names``; default its open ones).

    Returns the fitted model and the optimizer's result (``fun``: weighted residuals).
    Parameters flagged ``log`` are fitted in log10; bounds are the parameters' ranges.
    """
    names = tuple(model.open_parameters if names is None else names)
    specs = [model.parameter(n) for n in names]

    def space(p, v):
        return math.log10(v) if p.log else v

    def unspace(p, z):
        return 10.0**z if p.log else z

    def trial(z: np.ndarray):
        return model.with_values(**{p.name: min(max(unspace(p, v), p.lower), p.upper)
                                    for p, v in zip(specs, z)})

    def residuals(z: np.ndarray) -> np.ndarray:
        e = np.asarray(trial(z).predict(conditions), float)
        return np.where(np.isfinite(e), (e - e_mean) / sigma, 1e3)

    if not specs:
        r = residuals(np.zeros(0))
        return model, _Solved(r, True, "nothing to fit", 1)
    z0 = np.array([space(p, model.values[p.name]) for p in specs])
    lower = np.array([space(p, p.lower if not p.log else max(p.lower, 1e-300)) for p in specs])
    upper = np.array([space(p, p.upper) for p in specs])
    z0 = np.clip(z0, lower + 1e-9 * (upper - lower), upper - 1e-9 * (upper - lower))
    solution = least_squares(residuals, z0, bounds=(lower, upper), diff_step=1e-3,
                             x_scale="jac", max_nfev=60 * len(specs))
    return trial(solution.x), _Solved(solution.fun, bool(solution.success),
                                      str(solution.message), int(solution.nfev))


@dataclass(frozen=True)
class _Solved:
    fun: np.ndarray
    success: bool
    message: str
    nfev: int


def rank_models(measured: pd.DataFrame, models: Sequence, base: ImpactParams, *,
                condition_columns: Sequence[str], use_measured_rupture: bool = True,
                progress: Callable[[int], None] | None = None
                ) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """Fit every model to the measured conditions and rank them.

    For each model: its open parameters fitted by weighted least squares (residual
    (e_model - e_mean) / sigma, sigma as in :func:`fit_model`); chi2, the weighted rms
    sqrt(chi2 / n), the plain rms e_n residual, AIC = chi2 + 2 k (Gaussian errors of known
    sigma, k fitted parameters), and the leave-one-condition-out prediction error: each
    condition predicted by the model fitted to the others (rms of e_pred - e_mean, plain and
    weighted). Ranked by the leave-one-out weighted rms (ties: AIC).

    Returns
    -------
    ranking : pandas.DataFrame
        One row per model, :data:`MODEL_RANK_COLUMNS`.
    predictions : pandas.DataFrame
        One row per model and condition: the condition columns, then
        :data:`restitution.tables.COMPARE_MODEL_PREDICTIONS` (``model``, ``v_impact_m_s``, ``e_n_mean``,
        ``sigma``, ``e_n_fit`` with all conditions fitted, ``e_n_loco`` left out of the fit).
    fitted : dict
        model name -> the fitted model.
    """
    if "layer_thickness_mm" in measured:
        measured = measured[measured["layer_thickness_mm"].notna()]
    if measured.empty:
        raise CompareError("no measured condition to fit")
    measured = measured.reset_index(drop=True)
    conditions = model_conditions(measured, base, condition_columns, use_measured_rupture)
    e_mean = measured["e_n_mean"].to_numpy(float)
    sigma = measured_sigma(measured)
    n = len(conditions)
    rows, preds, fitted_models = [], [], {}
    for model in models:
        fitted, solved = fit_restitution_model(model, conditions, e_mean, sigma)
        fitted_models[model.name] = fitted
        e_fit = np.asarray(fitted.predict(conditions), float)
        loco = np.full(n, math.nan)
        for i in range(n):
            keep = [j for j in range(n) if j != i]
            if not keep:
                break
            one, _ = fit_restitution_model(model, [conditions[j] for j in keep], e_mean[keep],
                                           sigma[keep])
            loco[i] = float(one.predict(conditions[i]))
            if progress is not None:
                progress(1)
        k = len(model.open_parameters)
        chi2 = float(np.sum(((e_fit - e_mean) / sigma) ** 2))
        loco_res = loco - e_mean
        rows.append({
            "model": model.name, "title": model.title, "n_conditions": n, "n_fitted": k,
            "fitted": "; ".join(f"{p} = {fitted.values[p] * fitted.parameter(p).scale:.4g} "
                                f"{fitted.parameter(p).unit}" for p in model.open_parameters),
            "chi2": chi2, "weighted_rms": math.sqrt(chi2 / n),
            "rms_e_n": float(np.sqrt(np.mean((e_fit - e_mean) ** 2))),
            "aic": chi2 + 2 * k,
            "loco_rms_e_n": float(np.sqrt(np.nanmean(loco_res**2))) if n > 1 else math.nan,
            "loco_weighted_rms": float(np.sqrt(np.nanmean((loco_res / sigma) ** 2)))
            if n > 1 else math.nan,
            "success": solved.success, "message": solved.message})
        for i, row in enumerate(measured.to_dict("records")):
            preds.append({"model": model.name, **{c: row[c] for c in condition_columns},
                          "v_impact_m_s": row["v_impact_m_s"], "e_n_mean": e_mean[i],
                          "sigma": sigma[i], "e_n_fit": e_fit[i], "e_n_loco": loco[i]})
    ranking = pd.DataFrame(rows)
    key = ranking["loco_weighted_rms"].fillna(ranking["weighted_rms"])
    order = np.lexsort((ranking["aic"].to_numpy(), key.to_numpy()))
    ranking = ranking.iloc[order].reset_index(drop=True)
    ranking.insert(0, "rank", np.arange(1, len(ranking) + 1))
    predictions = pd.DataFrame(preds, columns=tables.COMPARE_MODEL_PREDICTIONS.layout(condition_columns))
    return ranking[list(MODEL_RANK_COLUMNS)], predictions, fitted_models


def plot_models(measured: pd.DataFrame, fitted: dict, base: ImpactParams, path: str | Path, *,
                condition_columns: Sequence[str], n_points: int = 40) -> Path:
    """All fitted models over the measured Fig 11 points: e_n vs layer thickness per liquid.

    The measured means with their 95 % CI; each model's curve at the liquid's mean measured
    impact speed (its rupture height: the model's own).
    """
    import matplotlib
    from matplotlib.figure import Figure

    from simulate import plot_style as style
    from simulate.models import Conditions

    group_cols = [c for c in condition_columns if c != "layer_thickness_mm"]
    groups = list(measured.groupby(group_cols, dropna=False, sort=True)) if group_cols \
        else [((), measured)]
    fig = Figure(figsize=(7.0, 4.6))  # the object API: no pyplot state, the caller's backend untouched
    ax = fig.subplots()
    styles = {"paper": "-", "stokes": "--", "master": ":", "dem": "-."}
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    h_max = max(float(measured["layer_thickness_mm"].max()), 0.1) * 1.2
    grid = np.linspace(0.0, h_max, n_points)
    for gi, (key, g) in enumerate(groups):
        color = colors[gi % len(colors)]
        label = ", ".join(f"{c} {v:g}" if isinstance(v, (int, float)) else f"{c} {v}"
                          for c, v in zip(group_cols, key if isinstance(key, tuple) else (key,))
                          ) or "measured"
        lo = g["e_n_mean"] - g["e_n_ci_low"]
        hi = g["e_n_ci_high"] - g["e_n_mean"]
        ax.errorbar(g["layer_thickness_mm"], g["e_n_mean"], yerr=[lo, hi], fmt="o",
                    color=color, capsize=3, label=f"measured ({label})")
        row = g.iloc[0].to_dict()
        params = params_for_condition({c: row[c] for c in group_cols}, base,
                                      v_impact_m_s=float(g["v_impact_m_s"].mean()),
                                      use_measured_rupture=False)
        start = Conditions.from_params(params)
        for name, model in fitted.items():
            curve = model.predict([start.with_values(layer_thickness_m=h * 1e-3,
                                                     rupture_height_m=math.nan) for h in grid])
            ax.plot(grid, curve, styles.get(name, "-"), color=color, lw=1.2,
                    label=name if gi == 0 else None)
    ax.set_xlabel("layer thickness h_s (mm)")
    ax.set_ylabel("e_n")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("models fitted to the measured conditions (line style: model)", fontsize=9)
    return style.save_figure(fig, path, dpi=120, tight=True)
