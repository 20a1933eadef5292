"""The comparison policy, in one place: how runs are priced and compared.

- equivalent fuel: every run of a study re-priced with one equivalence
  factor per cycle, scenario and sweep point (the reference strategy's
  costate, else the vehicle's default), through the judge's own formula
  (:func:`emsbench.model.evaluator.equivalent_fuel_g`);
- Δξ0: final SoC minus the reference's, in % SoC (thesis sign convention);
- the gap to the global optimum: equivalent fuel above the optimum's fuel;
- ratios to the reference (:func:`comparison_frame`, the tidy table behind
  ``table.md`` and ``table.csv``).

Tables and figures render what this module computes; nothing here draws.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from emsbench.model.evaluator import equivalent_fuel_g

RATIO_METRICS = ("fuel_g", "equivalent_fuel_g", "ice_starts", "gear_shifts", "erad_starts")
_BASE_DIMS = ("strategy", "cycle", "scenario")


def _sweep_key(sweep: dict) -> str:
    return json.dumps(sweep, sort_keys=True, default=str)


def reprice_equivalent_fuel(results: Sequence, reference: str, vehicle_at: Callable[[dict], Any]) -> None:
    """Recompute ``equivalent_fuel_g`` and ``equivalence_factor`` of every result in place.

    ``results`` are :class:`~emsbench.results.RunResult`; ``vehicle_at(sweep)``
    gives the vehicle of a sweep point.  The factor is the ``reference``
    strategy's costate on the same cycle, scenario and sweep point, or the
    vehicle's documented default where the reference has none.
    """
    ref = {(r.cycle, r.scenario, _sweep_key(r.sweep)): r for r in results if r.strategy == reference}
    for r in results:
        fuel, soc_f, target = (r.metrics.get(k) for k in ("fuel_g", "soc_final", "soc_target"))
        if fuel is None or soc_f is None or target is None:
            continue
        vehicle = vehicle_at(r.sweep)
        rr = ref.get((r.cycle, r.scenario, _sweep_key(r.sweep)))
        lam = rr.metrics.get("costate", math.nan) if rr is not None else math.nan
        if not (lam is not None and math.isfinite(lam)):
            lam = vehicle.equivalence_factor
        r.metrics["equivalence_factor"] = float(lam)
        r.metrics["equivalent_fuel_g"] = equivalent_fuel_g(fuel, soc_f, target, vehicle, lam)


def delta_soc0_pct(soc_final: np.ndarray, ref_index: int) -> np.ndarray:
    """Δξ0 [%]: final SoC minus the reference's along the first (strategy) axis (thesis 7.1-7.6)."""
    return 100.0 * (soc_final - soc_final[ref_index:ref_index + 1])


def gap_to_optimum_pct(arrays: dict[str, np.ndarray], usable: np.ndarray, opt_index: int) -> np.ndarray:
    """Equivalent fuel above the global optimum's fuel [%], per (strategy, ...) entry.

    The optimum's figure is its fuel, with no credit for SoC left above the
    target (it ends above only where using the charge would not save fuel);
    NaN where either run is not usable or the optimum's figure is not
    positive (a route driven on electricity alone).
    """
    sl = slice(opt_index, opt_index + 1)
    above = arrays["soc_final"][sl] >= arrays["soc_target"][sl] - 1e-9
    opt = np.where(above, arrays["fuel_g"][sl], arrays["equivalent_fuel_g"][sl])
    opt = np.where(usable[sl] & (opt > 0), opt, np.nan)  # no relative gap to a zero or negative optimum
    with np.errstate(invalid="ignore", divide="ignore"):
        gap = 100.0 * (arrays["equivalent_fuel_g"] - opt) / opt
    return np.where(usable, gap, np.nan)


def root_dataset(tree) -> xr.Dataset:
    """The root dataset of a results tree (or the dataset itself)."""
    return tree.to_dataset() if isinstance(tree, xr.DataTree) else tree


def _ratio(a: xr.DataArray, b: xr.DataArray) -> xr.DataArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        r = a / b
    return xr.where((a == 0) & (b == 0), np.nan, r)


def sweep_dims(tree) -> list[str]:
    """The dimensions of the root metrics besides strategy, cycle and scenario."""
    ds = root_dataset(tree)
    return [d for d in ds["fuel_g"].dims if d not in _BASE_DIMS]


def comparison_frame(tree, reference: str | None = None,
                     costate_reference: str | None = None) -> pd.DataFrame:
    """The tidy comparison table: absolute metrics and ratios to the reference strategy.

    Parameters
    ----------
    tree
        A results tree (or its root dataset).
    reference
        Strategy the ratios are relative to (default: the file's
        ``reference_strategy``).
    costate_reference
        Strategy the ``costate_ratio`` is relative to (default: the file's
        ``costate_reference``, else the reference).

    Returns
    -------
    pandas.DataFrame
        Rows ordered cycle, scenario, sweep point, strategy.
    """
    ds = root_dataset(tree)
    ref = reference or ds.attrs.get("reference_strategy") or str(ds["strategy"].values[0])
    cref = costate_reference or ds.attrs.get("costate_reference") or ref
    r = ds.sel(strategy=ref)
    out = xr.Dataset(coords={k: v for k, v in ds.coords.items()})
    out["status"] = ds["status"]
    for name in RATIO_METRICS:
        out[name] = ds[name]
        out[f"{name.removesuffix('_g')}_ratio"] = _ratio(ds[name], r[name])
    out["delta_soc0_pct"] = ds["delta_soc0_pct"]
    if "gap_to_optimum_pct" in ds:
        out["gap_to_optimum_pct"] = ds["gap_to_optimum_pct"]
    out["costate"] = ds["costate"]
    out["costate_ratio"] = _ratio(ds["costate"], ds["costate"].sel(strategy=cref))
    use = 100.0 * (ds["soc_initial"] - ds["soc_final"])
    out["soc_use_pct"] = use
    out["delta_soc_use_pct"] = use.sel(strategy=ref) - use
    for name in ("fuel_l_per_100km", "soc_initial", "soc_final", "electric_energy_kwh",
                 "equivalence_factor", "solve_time_s", "message"):
        if name in ds:
            out[name] = ds[name]
    order = ["cycle", "scenario", *sweep_dims(ds), "strategy"]
    frame = out.to_dataframe(dim_order=order).reset_index()
    lead = order + [c for c in frame.columns if c in ds.coords and c not in order]
    frame = frame[lead + [c for c in frame.columns if c not in lead]]
    if "message" in frame:  # combinations the study did not ask for (e.g. a scenario limited to some cycles)
        frame = frame[~((frame["status"] == "missing") & (frame["message"] == "not run"))]
    return frame.reset_index(drop=True)


