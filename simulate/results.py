"""The record of one simulated impact: :class:`SimulationResult` (frozen, SI).

Times are from the instant the granule's lowest point reaches the film surface (t = 0,
x = 0; for a dry wall that is wall contact). x is the paper's downward displacement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from simulate.bridge import BridgeGeometry, neck_radius_series
from simulate.energy import SegmentRecord, balance_table, energy_table, ledger
from simulate.params import ImpactParams
from simulate.phases import PHASES, ImpactSetup
from simulate.stepper import dense_increment

STATUS_MESSAGES = {
    0: "rebound",
    1: "the granule stuck",
    -1: "integration failed",
}


@dataclass(frozen=True)
class PhaseSpan:
    """One of the paper's intervals as it happened.

    Parameters
    ----------
    phase : str
        "penetration", "contact", "emergence" or "bridge".
    t_start_s, t_end_s : float
        Start and end (s).
    exit_event : str
        The event that ended it ("wall_contact", "release", "surface", "rupture", "rest",
        "apex", "time_limit", ...).
    """

    phase: str
    t_start_s: float
    t_end_s: float
    exit_event: str


@dataclass(frozen=True)
class DenseTrajectory:
    """Piecewise quartic x(t), v(t) over all steps of all segments (internal storage).

    Step i covers [t_start[i], t_start[i] + sigma_end[i] h[i]] with
    x = x0 + h Σ_j qx[i, j] σ^(j+1), σ = (t - t_start[i]) / h[i]; likewise v.
    """

    t_start: np.ndarray
    h: np.ndarray
    sigma_end: np.ndarray
    x0: np.ndarray
    v0: np.ndarray
    qx: np.ndarray
    qv: np.ndarray
    phase_index: np.ndarray
    t_end: float

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """x and v at times t (rows x_m, v_m_s), NaN outside [0, t_end]."""
        t = np.asarray(t, dtype=float)
        flat = np.atleast_1d(t).ravel()
        out = np.full((2, flat.size), np.nan)
        if self.t_start.size == 0:
            return out.reshape((2,) + t.shape)
        span = max(self.t_end, 1e-300)
        inside = (flat >= -1e-12 * span) & (flat <= self.t_end * (1.0 + 1e-12) + 1e-300)
        idx = np.clip(np.searchsorted(self.t_start, flat[inside], side="right") - 1, 0,
                      self.t_start.size - 1)
        sigma = (flat[inside] - self.t_start[idx]) / self.h[idx]
        sigma = np.clip(sigma, 0.0, self.sigma_end[idx])
        out[0, inside] = self.x0[idx] + self.h[idx] * dense_increment(self.qx[idx], sigma)
        out[1, inside] = self.v0[idx] + self.h[idx] * dense_increment(self.qv[idx], sigma)
        return out.reshape((2,) + t.shape)

    def phase_at(self, t: np.ndarray) -> np.ndarray:
        """Index into :data:`simulate.phases.PHASES` of the interval at each time."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.t_start, t, side="right") - 1, 0,
                      max(self.t_start.size - 1, 0))
        return self.phase_index[idx] if self.t_start.size else np.zeros(t.shape, dtype=int)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of :func:`simulate.integrate.simulate_impact`.

    Attributes
    ----------
    params : ImpactParams
        The inputs.
    e_n : float
        Normal restitution coefficient |v_R| / v, Eq (10): v at x = 0, v_R at bridge rupture
        (x = -h_br,max); for a dry wall v_R is taken back at x = 0. 0 when stuck.
    stuck : bool
        True when the granule never reached rupture (came to rest in the film, fell back
        in the bridge, or did not rupture within ``numerics.max_time_s``).
    v_impact_m_s : float
        Impact speed at x = 0 (m/s).
    v_rebound_m_s : float
        Rebound speed (upward, >= 0) at rupture (m/s); 0 when stuck.
    t_wall_contact_s, t_wall_release_s, t_emerge_s, t_rupture_s : float
        Wall contact, end of contact, return to the film surface (x = 0 going up), bridge
        rupture (s); NaN if it did not happen.
    rupture_height_m : float
        Height of the lowest point above the film at rupture, -x (m); NaN if none.
    rupture_rule : str
        The rupture rule that set the height ("given", "film_withdrawal", "lian",
        "willett"), or "" when there was no rupture.
    attraction_limit_m : float
        Height up to which the toroidal bridge attracts (m); beyond it the bridge stretches
        without force until rupture. inf if it always attracts, NaN on a dry wall.
    t_end_s : float
        End of the simulated span (s).
    max_overlap_m : float
        Largest contact displacement x_c (m); NaN without contact (computed on access).
    phases : tuple of PhaseSpan
        The intervals as they happened.
    t_events : dict
        Event name -> time (s) of every segment exit.
    work_j : dict
        (phase, force) -> work of the force in that interval (J); as a table: ``energy``.
    balance_rows : tuple of dict
        Per-interval energy balance; as a table: ``energy_balance``.
    energy_residual_j : float
        Residual of the whole impact (J).
    kinetic_impact_j, kinetic_rebound_j, potential_gain_j, dissipated_total_j : float
        The terms of Eq (11): E_kin, E_kin,R, ΔE_mgh,br (rise of the granule's potential
        energy, = -work of gravity) and E_diss,tot = E_kin - E_kin,R - ΔE_mgh,br (J).

    The energy ledger, the dense solution and ``max_overlap_m`` are computed on first access
    (a fit that needs only e_n does not pay for them).
    status : int
        0 rebound, 1 stuck, -1 failure. ``success`` is status >= 0.
    message : str
    nfev, nsteps, nrejected : int
        Solver statistics over all segments.
    """

    params: ImpactParams
    e_n: float
    stuck: bool
    v_impact_m_s: float
    v_rebound_m_s: float
    t_wall_contact_s: float
    t_wall_release_s: float
    t_emerge_s: float
    t_rupture_s: float
    rupture_height_m: float
    rupture_rule: str
    attraction_limit_m: float
    t_end_s: float
    phases: tuple[PhaseSpan, ...]
    t_events: dict[str, float]
    kinetic_impact_j: float
    kinetic_rebound_j: float
    status: int
    message: str
    nfev: int
    nsteps: int
    nrejected: int
    setup: ImpactSetup = field(repr=False)
    records: tuple[SegmentRecord, ...] = field(repr=False)

    @classmethod
    def from_fields(cls, **fields: Any) -> SimulationResult:
        """The result with every field given, without the frozen ``__init__``.

        The dataclass' frozen ``__init__`` sets its 24 fields one ``object.__setattr__`` at a
        time (~5 µs, 5 % of a dry impact at rtol 1e-4); the integrator fills the instance's
        ``__dict__`` at once. Every field must be given (checked).
        """
        if fields.keys() != _RESULT_FIELDS:
            raise TypeError(f"SimulationResult.from_fields needs exactly the fields "
                            f"{sorted(_RESULT_FIELDS)}; got {sorted(fields)}")
        result = object.__new__(cls)
        result.__dict__.update(fields)
        return result

    @classmethod
    def summarised_later(cls, outcome: str, failure: str, **fields: Any) -> SimulationResult:
        """The result with every field but the :data:`SUMMARY_FIELDS` given (checked); those
        are derived from the records on first access (:func:`summary_fields`, from the run's
        ``outcome`` and ``failure`` text): e_n alone does not pay for them (a third of the
        work of the result of a dry impact at rtol 1e-4)."""
        if fields.keys() != _EAGER_FIELDS:
            raise TypeError(f"SimulationResult.summarised_later needs exactly the fields "
                            f"{sorted(_EAGER_FIELDS)}; got {sorted(fields)}")
        result = object.__new__(cls)
        fields["_summary_of"] = (outcome, failure)
        result.__dict__.update(fields)
        return result

    def __getattr__(self, name: str) -> Any:
        # only called for an attribute not in the instance's dict: a summary field not derived
        # yet (summarised_later); the dict is filled in place (frozen: no __setattr__)
        state = self.__dict__
        if name not in SUMMARY_FIELDS or "_summary_of" not in state:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        outcome, failure = state["_summary_of"]
        state.update(summary_fields(state["setup"], state["records"], outcome, failure))
        del state["_summary_of"]
        return state[name]

    @cached_property
    def _ledger(self) -> tuple[dict[tuple[str, str], float], list[dict[str, float | str]]]:
        return ledger(self.setup, self.records)

    @property
    def work_j(self) -> dict[tuple[str, str], float]:
        """(phase, force) -> work of that force in that interval (J)."""
        return self._ledger[0]

    @property
    def balance_rows(self) -> tuple[dict[str, float | str], ...]:
        """Per-interval energy balance rows (see ``energy_balance``)."""
        return tuple(self._ledger[1])

    @property
    def energy_residual_j(self) -> float:
        """ΔE_kin - Σ work over the whole impact (J)."""
        rows = self._ledger[1]
        return float(rows[-1]["residual_j"]) if rows else 0.0

    @property
    def total_work_j(self) -> float:
        """Σ |W| over every force and interval (J): the scale the ledger's residual is
        judged against (it can exceed E_kin by orders when a stuck granule is held by
        capillarity and the forces do large work in and out)."""
        return float(sum(abs(w) for w in self.work_j.values()))

    @property
    def potential_gain_j(self) -> float:
        """ΔE_mgh,br of Eq (11): -work of gravity (J)."""
        return -sum(w for (_, f), w in self.work_j.items() if f == "gravity")

    @property
    def dissipated_total_j(self) -> float:
        """E_diss,tot = E_kin - E_kin,R - ΔE_mgh,br (J)."""
        return self.kinetic_impact_j - self.kinetic_rebound_j - self.potential_gain_j

    @cached_property
    def dense(self) -> DenseTrajectory:
        """The piecewise quartic solution over all steps."""
        return dense_trajectory(self.records)

    @cached_property
    def max_overlap_m(self) -> float:
        """Largest contact displacement x_c (m); NaN without contact."""
        return max_overlap(self.records)

    @property
    def bridge_geometry(self) -> BridgeGeometry | None:
        """The toroidal bridge of interval IV (None on a dry wall)."""
        return self.setup.bridge

    @property
    def energy(self) -> pd.DataFrame:
        """Work of each force in each interval: ``phase, force, work_j, dissipated_j`` (J).

        work_j < 0: energy taken from the granule; dissipated_j = -work_j.
        """
        return energy_table(self.work_j)

    @property
    def energy_balance(self) -> pd.DataFrame:
        """Per interval and ``"total"``: ``phase, t_start_s, t_end_s, kinetic_start_j,
        kinetic_end_j, work_j, residual_j`` with residual = ΔE_kin - Σ work (J)."""
        return balance_table(self.balance_rows)

    def dissipated_by_force(self) -> dict[str, float]:
        """Energy taken by each force over the whole impact (J), -Σ_intervals work."""
        out: dict[str, float] = {}
        for (_, force), w in self.work_j.items():
            out[force] = out.get(force, 0.0) - w
        return out

    @property
    def success(self) -> bool:
        """True unless the integration failed."""
        return self.status >= 0

    def sol(self, t: Any) -> np.ndarray:
        """Dense solution: rows x_m, v_m_s at times t (s), shape (2, n); NaN outside [0, t_end_s]."""
        return self.dense.evaluate(np.atleast_1d(np.asarray(t, dtype=float)))

    @property
    def trajectory(self) -> pd.DataFrame:
        """Step points of the solution: columns ``t_s, x_m, v_m_s, phase``."""
        d = self.dense
        t = np.append(d.t_start, d.t_end)
        xv = self.sol(t)
        phase = np.append(d.phase_index, d.phase_index[-1:]) if d.phase_index.size else \
            np.zeros(1, dtype=int)
        return pd.DataFrame({"t_s": t, "x_m": xv[0], "v_m_s": xv[1],
                             "phase": np.asarray(PHASES, dtype=object)[phase]})

    def neck_radius_m(self, t: Any) -> np.ndarray:
        """Neck radius of the bridge at times t (m); NaN where there is no bridge.

        The toroidal meniscus radius R2 up to the attraction limit; past it (a stretched
        bridge without force) it narrows linearly to zero at the rupture height, a drawing
        aid rather than a model.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.full(t.shape, np.nan)
        if self.bridge_geometry is None or math.isnan(self.t_emerge_s):
            return out
        in_bridge = (t >= self.t_emerge_s) & (t <= self.t_end_s) & (
            self.dense.phase_at(t) == PHASES.index("bridge"))
        if np.any(in_bridge):
            height = np.maximum(-self.sol(t[in_bridge])[0], 0.0)
            limit, top = self.attraction_limit_m, self.setup.rupture_height_m
            toroidal = np.minimum(height, limit)
            neck = neck_radius_series(self.bridge_geometry, toroidal)
            stretched = height > limit
            if np.any(stretched):
                scale = np.clip((top - height[stretched]) / max(top - limit, 1e-300), 0.0, 1.0)
                neck[stretched] = neck[stretched] * scale
            out[in_bridge] = neck
        return out

    def summary(self) -> dict[str, Any]:
        """The scalar outcomes as a plain dict (SI; for tables and JSON)."""
        keys = ("e_n", "stuck", "v_impact_m_s", "v_rebound_m_s", "t_wall_contact_s",
                "t_wall_release_s", "t_emerge_s", "t_rupture_s", "rupture_height_m",
                "rupture_rule", "attraction_limit_m", "t_end_s", "max_overlap_m", "energy_residual_j",
                "kinetic_impact_j", "kinetic_rebound_j", "potential_gain_j",
                "dissipated_total_j", "status", "message", "nfev", "nsteps", "nrejected")
        out = {k: getattr(self, k) for k in keys}
        out["success"] = self.success
        for k, v in out.items():
            if isinstance(v, (np.floating, np.integer, np.bool_)):
                out[k] = v.item()
        return out


_RESULT_FIELDS = frozenset(f.name for f in fields(SimulationResult))
#: the fields that summarise the segments: event times, intervals, solver statistics, message
SUMMARY_FIELDS = frozenset((
    "t_wall_contact_s", "t_wall_release_s", "t_emerge_s", "t_rupture_s", "t_end_s", "phases",
    "t_events", "message", "nfev", "nsteps", "nrejected"))
_EAGER_FIELDS = _RESULT_FIELDS - SUMMARY_FIELDS


def summary_fields(setup: ImpactSetup, records: tuple[SegmentRecord, ...], outcome: str,
                   failure: str) -> dict[str, Any]:
    """The :data:`SUMMARY_FIELDS` of a run from its segment records.

    Parameters
    ----------
    setup : ImpactSetup
        The impact's constants.
    records : tuple of SegmentRecord
        The segments as integrated, in order.
    outcome : str
        "rebound" or "stuck".
    failure : str
        The failure text, "" if none.

    Returns
    -------
    dict
        Field name -> value.
    """
    stuck = outcome == "stuck"
    status = -1 if failure else (1 if stuck else 0)
    t_events: dict[str, float] = {}
    pieces: list[list] = []  # [phase, start, end, event] per interval, PhaseSpan at the end
    nfev = nsteps = nrejected = 0
    for rec in records:
        run = rec.run
        event = run.event or run.status
        t_end = run.t_origin + run.tau_end
        if event not in t_events:
            t_events[event] = t_end
        phase = rec.spec.phase
        if pieces and pieces[-1][0] == phase:
            pieces[-1][2:] = (t_end, event)
        else:
            pieces.append([phase, run.t_origin, t_end, event])
        nfev += run.nfev
        nsteps += run.nsteps
        nrejected += run.nrejected
    last = records[-1]
    dry = setup.dry
    if stuck:
        detail = f"{last.run.event or last.run.status} in {last.spec.name}"
    else:
        detail = "the granule left the dry wall" if dry else "the bridge ruptured"
    return {
        "t_wall_contact_s": t_events.get("wall_contact", 0.0 if dry else math.nan),
        "t_wall_release_s": t_events.get("release", math.nan),
        "t_emerge_s": math.nan if dry else t_events.get("surface", math.nan),
        "t_rupture_s": math.nan if stuck or dry else t_events.get("rupture", math.nan),
        "t_end_s": last.run.t_end, "phases": tuple(PhaseSpan(*piece) for piece in pieces),
        "t_events": t_events, "message": failure or f"{STATUS_MESSAGES[status]} ({detail})",
        "nfev": nfev, "nsteps": nsteps, "nrejected": nrejected}


def dense_trajectory(records: tuple[SegmentRecord, ...]) -> DenseTrajectory:
    """Concatenate the segments' steps into one piecewise quartic solution in global x."""
    parts = {k: [] for k in ("t", "h", "se", "x0", "v0", "qx", "qv", "ph")}
    for rec in records:
        run = rec.run
        n = len(run.h)
        if n == 0:
            continue
        h = np.asarray(run.h)
        se = np.ones(n)
        se[-1] = run.sigma_last
        parts["t"].append(run.t_origin + np.asarray(run.tau_start))
        parts["h"].append(h)
        parts["se"].append(se)
        parts["x0"].append(np.asarray(run.y0) + rec.origin_m)
        parts["v0"].append(np.asarray(run.v0))
        parts["qx"].append(np.asarray(run.qy))
        parts["qv"].append(np.asarray(run.qv))
        parts["ph"].append(np.full(n, PHASES.index(rec.spec.phase)))
    if not parts["t"]:
        empty = np.zeros(0)
        return DenseTrajectory(empty, empty, empty, empty, empty, np.zeros((0, 4)),
                               np.zeros((0, 4)), np.zeros(0, dtype=int), 0.0)
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return DenseTrajectory(cat["t"], cat["h"], cat["se"], cat["x0"], cat["v0"], cat["qx"],
                           cat["qv"], cat["ph"], records[-1].run.t_end)


def max_overlap(records: tuple[SegmentRecord, ...]) -> float:
    """Largest overlap x_c in contact, located where v changes sign on the dense output."""
    best = math.nan
    for rec in records:
        if rec.spec.phase != "contact":
            continue
        run = rec.run
        qv_all, qy_all = run.qv, run.qy
        for i in range(len(run.h)):
            h, q, y0, v0 = run.h[i], qv_all[i], run.y0[i], run.v0[i]
            v_at = (lambda s: v0 + h * s * (q[0] + s * (q[1] + s * (q[2] + s * q[3]))))
            if v_at(0.0) > 0.0 >= v_at(1.0):
                s_max = brentq(v_at, 0.0, 1.0, xtol=1e-14)
                qy = qy_all[i]
                best = y0 + h * s_max * (qy[0] + s_max * (qy[1] + s_max * (qy[2] + s_max * qy[3])))
                break
    return best
