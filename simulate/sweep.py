"""Parameter sweeps over any flat parameter, on several processes, and the sticking thickness.

* :func:`sweep` runs the Cartesian product of parameter values (flat names of
  :meth:`simulate.params.ImpactParams.replace`) and returns one table row per impact.
* :func:`sticking_thickness` finds h_st, the thinnest film on which the granule sticks, by a
  scan and bisection on the stuck flag (paper Fig 9); :func:`sticking_switches` lists every
  switch between rebound and stuck; :func:`sticking_curve` does h_st for several
  viscosities / velocities at once.

Work is spread over ``processes`` worker processes (default 2, the machine's cores) in
chunks, on a :class:`simulate._pool.ProcessPool` (the platform's start method). The first
``SERIAL_S`` seconds of work are done in this process: a sweep that ends by then (a
100-point thickness sweep takes ~0.25 s) never pays for starting the pool, and a long one
loses at most that span's share of the second core.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import as_completed
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from simulate._pool import ProcessPool
from simulate.integrate import simulate_impact
from simulate.params import ImpactParams
from simulate.results import SimulationResult

#: seconds of work done in this process before a pool is started for the rest (the pool's
#: start-up and the workers' imports cost about as much)
SERIAL_S = 0.3

#: summary columns of a sweep row (SI), besides the swept parameters and energy parts
ROW_KEYS = ("e_n", "stuck", "v_impact_m_s", "v_rebound_m_s", "t_wall_contact_s",
            "t_rupture_s", "rupture_height_m", "energy_residual_j", "kinetic_impact_j",
            "kinetic_rebound_j", "potential_gain_j", "dissipated_total_j", "status", "nsteps",
            "nfev")


def result_row(result: SimulationResult) -> dict[str, Any]:
    """One table row: summary values plus ``dissipated_<force>_j`` summed over the intervals."""
    row = {k: getattr(result, k) for k in ROW_KEYS}
    for force, value in result.dissipated_by_force().items():
        row[f"dissipated_{force}_j"] = value
    return row


def _run_one(params: ImpactParams) -> dict[str, Any]:
    return result_row(simulate_impact(params))


def _run_chunk(chunk: list[ImpactParams]) -> list[dict[str, Any]]:
    return [_run_one(p) for p in chunk]


def map_impacts(func: Callable[[list[Any]], list[Any]], items: Sequence[Any], *,
                processes: int = 2, progress: bool | None = False, desc: str = "impacts",
                serial_s: float | None = None) -> list[Any]:
    """Apply a chunk function to items on ``processes`` workers, keeping the order.

    Parameters
    ----------
    func : callable
        Takes a list of items and returns a list of results of the same length (must be a
        module-level function so that it can be sent to a worker).
    items : sequence
    processes : int
        Worker processes (>= 1); 1: everything in this process.
    progress : bool or None
        Show a tqdm progress bar; None: only when stderr is a terminal.
    desc : str
        Progress-bar label.
    serial_s : float, optional
        Items are done one by one in this process until this many seconds have passed; the
        rest (two items or more) go to the pool. 0: all to the pool. Default :data:`SERIAL_S`.
    """
    if processes < 1:
        raise ValueError(f"parameter `processes` = {processes!r} must be >= 1")
    items = list(items)
    disable = None if progress is None else not progress  # tqdm: None = only on a terminal
    serial_s = SERIAL_S if serial_s is None else serial_s
    out: list[Any] = []
    with tqdm(total=len(items), desc=desc, disable=disable, unit="item") as bar:
        start = time.perf_counter()
        while len(out) < len(items) and (processes == 1 or len(items) - len(out) < 2
                                         or time.perf_counter() - start < serial_s):
            out.extend(func([items[len(out)]]))
            bar.update(1)
        if len(out) < len(items):
            out.extend(_on_pool(func, items[len(out):], processes, bar))
    return out


def _on_pool(func: Callable[[list[Any]], list[Any]], items: list[Any], processes: int,
             bar: tqdm) -> list[Any]:
    """``func`` over ``items`` in chunks on a pool of ``processes``, in order."""
    n_chunks = min(len(items), processes * 8)
    bounds = np.linspace(0, len(items), n_chunks + 1).astype(int)
    chunks = [items[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
    results: list[list[Any]] = [[] for _ in chunks]
    with ProcessPool(processes) as pool:
        futures = {pool.submit(func, chunk): i for i, chunk in enumerate(chunks)}
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            bar.update(len(chunks[i]))
    return list(itertools.chain.from_iterable(results))


def sweep(base: ImpactParams, grid: Mapping[str, Sequence[Any]], *, processes: int = 2,
          progress: bool | None = False) -> pd.DataFrame:
    """Simulate every combination of the given parameter values.

    Parameters
    ----------
    base : ImpactParams
        Parameters not swept.
    grid : mapping of flat parameter name -> values
        E.g. ``{"layer_thickness_m": np.linspace(0, 1e-3, 100)}``; several names give the
        Cartesian product.
    processes : int
        Worker processes.
    progress : bool or None
        Show a progress bar; None: only when stderr is a terminal.

    Returns
    -------
    DataFrame
        One row per impact: the swept parameters, then :data:`ROW_KEYS` and
        ``dissipated_<force>_j`` columns (J, summed over the intervals; NaN where a force
        did not act).
    """
    if not grid:
        raise ValueError("parameter `grid` must name at least one parameter to sweep")
    names = list(grid)
    combos = list(itertools.product(*(list(grid[n]) for n in names)))
    params = [base.replace(**dict(zip(names, combo, strict=True))) for combo in combos]
    rows = map_impacts(_run_chunk, params, processes=processes, progress=progress)
    table = pd.DataFrame(rows)
    for i, name in enumerate(names):
        table.insert(i, name, [c[i] for c in combos])
    return table


def _stuck_at(base: ImpactParams, thickness_m: float) -> bool:
    return simulate_impact(base.replace(layer_thickness_m=float(thickness_m))).stuck


def sticking_switches(base: ImpactParams, *, high_m: float = 5e-3, xtol_m: float = 0.1e-6,
                      n_scan: int = 40) -> list[tuple[float, bool]]:
    """Every thickness in (0, ``high_m``] where the outcome switches between rebound and stuck.

    A log-spaced scan of ``n_scan`` thicknesses from 10 µm (and the dry wall) finds the
    brackets where the stuck flag changes; bisection narrows each to ``xtol_m``. A window of
    thicknesses narrower than the scan's spacing (ratio (high_m / 10 µm)^(1/(n_scan - 1)),
    1.17 at the defaults) can be missed.

    Returns
    -------
    list of (float, bool)
        (thickness (m), stuck beyond it), in increasing thickness. One entry (True) is the
        usual picture: thicker films stick. More entries mean the outcome is not monotonic
        in h_s: windows of sticking with rebounds above them (a model whose e_n(h_s) rises
        somewhere, e.g. the bridge growing weaker as the wetted angle grows).
    """
    if not (high_m > 0 and xtol_m > 0) or n_scan < 2:
        raise ValueError("parameters `high_m` and `xtol_m` must be > 0 and `n_scan` >= 2")
    scan = np.concatenate(([0.0], np.geomspace(min(10e-6, high_m), high_m, n_scan)))
    stuck = [_stuck_at(base, h) for h in scan]
    switches = []
    for lo, hi, s_lo, s_hi in zip(scan[:-1], scan[1:], stuck[:-1], stuck[1:], strict=True):
        if s_lo == s_hi:
            continue
        lo, hi = float(lo), float(hi)
        while hi - lo > xtol_m:
            mid = 0.5 * (lo + hi)
            if _stuck_at(base, mid) == s_lo:
                lo = mid
            else:
                hi = mid
        switches.append((0.5 * (lo + hi), s_hi))
    return switches


def sticking_thickness(base: ImpactParams, *, high_m: float = 5e-3, xtol_m: float = 0.1e-6,
                       n_scan: int = 40) -> float:
    """Sticking thickness h_st: the thinnest film on which the granule sticks (m).

    The first rebound-to-stuck switch of :func:`sticking_switches` (which lists all of
    them: where e_n(h_s) is not monotonic, thicker films can rebound again).

    Parameters
    ----------
    base : ImpactParams
        Everything but the film thickness.
    high_m : float
        Thickest film tried (m).
    xtol_m : float
        Bracket width at the end (m).
    n_scan : int
        Thicknesses in the coarse scan.

    Returns
    -------
    float
        h_st (m); 0 if it sticks even on a dry wall, inf if it rebounds from every film up
        to ``high_m``.
    """
    if _stuck_at(base, 0.0):
        return 0.0
    for thickness, stuck in sticking_switches(base, high_m=high_m, xtol_m=xtol_m,
                                              n_scan=n_scan):
        if stuck:
            return thickness
    return math.inf


def _sticking_chunk(chunk: list[tuple[ImpactParams, float, float]]) -> list[float]:
    return [sticking_thickness(p, high_m=hi, xtol_m=tol) for p, hi, tol in chunk]


def sticking_curve(base: ImpactParams, grid: Mapping[str, Sequence[Any]], *,
                   high_m: float = 5e-3, xtol_m: float = 0.1e-6, processes: int = 2,
                   progress: bool | None = False) -> pd.DataFrame:
    """h_st for every combination of parameter values (e.g. viscosity x velocity, Fig 9).

    Returns
    -------
    DataFrame
        The swept parameters and ``sticking_thickness_m``.
    """
    names = list(grid)
    combos = list(itertools.product(*(list(grid[n]) for n in names)))
    items = [(base.replace(**dict(zip(names, c, strict=True))), high_m, xtol_m) for c in combos]
    values = map_impacts(_sticking_chunk, items, processes=processes, progress=progress,
                         desc="sticking thickness")
    table = pd.DataFrame({n: [c[i] for c in combos] for i, n in enumerate(names)})
    table["sticking_thickness_m"] = values
    return table
