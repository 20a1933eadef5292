"""Results: one xarray DataTree per study (or solve), NetCDF on disk, metric tables.

Layout (DESIGN.md, Results): the root dataset holds one variable per metric
with dims (strategy, cycle, scenario) plus one dim per swept parameter; the
group ``/timeseries/<cycle>`` holds the evaluated time series with dims
(strategy, scenario[, sweeps], time).  Inputs and versions are root
attributes so a result file explains itself.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

#: Metric variables of the root dataset: units and long names.
METRIC_VARIABLES: dict[str, tuple[str, str]] = {
    "fuel_g": ("g", "fuel mass incl. transition fuel"),
    "fuel_l_per_100km": ("L/100km", "fuel volume per distance"),
    "equivalent_fuel_g": ("g", "fuel corrected for the final-SoC deviation from the target"),
    "soc_initial": ("1", "SoC at the start"),
    "soc_final": ("1", "SoC at the end (evaluated)"),
    "delta_soc0_pct": ("%", "final SoC minus the reference strategy's (thesis Δξ0 sign: < 0 = more electric energy used)"),
    "electric_energy_kwh": ("kWh", "net electrochemical energy taken from the battery"),
    "ice_starts": ("1", "engine starts"),
    "gear_shifts": ("1", "changes between engaged gears"),
    "erad_starts": ("1", "ERAD engagements"),
    "costate": ("1", "costate (equivalence factor) of the strategy, mean over segments"),
    "solve_time_s": ("s", "wall time of the strategy's solve"),
    "status": ("", "ok / failed / infeasible / target_missed"),
    "message": ("", "explanation of a non-ok status"),
}
STRING_METRICS = ("status", "message")


@dataclass
class RunResult:
    """One evaluated (or failed) run of a strategy on a cycle and scenario."""

    strategy: str
    cycle: str
    scenario: str
    status: str
    message: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    timeseries: xr.Dataset | None = None
    solve_time_s: float = float("nan")
    sweep: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


def _unique(values: Sequence) -> list:
    out: list = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def build_tree(results: Sequence[RunResult], *, reference_strategy: str | None = None,
               attrs: dict[str, Any] | None = None) -> xr.DataTree:
    """Assemble run results into the DataTree of DESIGN.md.

    ``delta_soc0_pct`` is computed against ``reference_strategy`` (default:
    the first strategy) for the same cycle, scenario and sweep point.
    """
    if not results:
        raise ValueError("no results to assemble")
    strategies = _unique([r.strategy for r in results])
    cycles = _unique([r.cycle for r in results])
    scenarios = _unique([r.scenario for r in results])
    sweep_names = _unique([k for r in results for k in r.sweep])
    sweep_values = {k: _unique([r.sweep.get(k) for r in results]) for k in sweep_names}
    dims = ["strategy", "cycle", "scenario", *sweep_names]
    coords = {"strategy": strategies, "cycle": cycles, "scenario": scenarios, **sweep_values}
    shape = tuple(len(coords[d]) for d in dims)
    ref = reference_strategy or strategies[0]

    def key(r: RunResult) -> tuple:
        return (strategies.index(r.strategy), cycles.index(r.cycle), scenarios.index(r.scenario),
                *(sweep_values[k].index(r.sweep.get(k)) for k in sweep_names))

    arrays = {name: np.full(shape, np.nan) for name in METRIC_VARIABLES if name not in STRING_METRICS}
    strings = {name: np.full(shape, "missing", dtype=object) for name in STRING_METRICS}
    strings["message"][...] = "not run"
    for r in results:
        k = key(r)
        for name in arrays:
            if name == "solve_time_s":
                arrays[name][k] = r.solve_time_s
            elif name in r.metrics:
                arrays[name][k] = r.metrics[name]
        strings["status"][k] = r.status
        strings["message"][k] = r.message
    # Δξ0 against the reference strategy (thesis sign convention, forward form)
    ref_i = strategies.index(ref)
    arrays["delta_soc0_pct"] = 100.0 * (arrays["soc_final"] - arrays["soc_final"][ref_i:ref_i + 1])

    root = xr.Dataset(coords=coords)
    for name, arr in {**arrays, **strings}.items():
        units, long_name = METRIC_VARIABLES[name]
        values = arr.astype(str) if name in STRING_METRICS else arr
        root[name] = (dims, values, {"units": units, "long_name": long_name})
    root.attrs.update({"reference_strategy": ref, **(attrs or {})})

    children: dict[str, xr.Dataset] = {}
    for cyc in cycles:
        runs = [r for r in results if r.cycle == cyc and r.timeseries is not None]
        if not runs:
            continue
        n_time = max(r.timeseries.sizes["time"] for r in runs)
        template = max(runs, key=lambda r: r.timeseries.sizes["time"]).timeseries
        ts_dims = ["strategy", "scenario", *sweep_names, "time"]
        ts_shape = (len(strategies), len(scenarios), *(len(sweep_values[k]) for k in sweep_names), n_time)
        ds = xr.Dataset(coords={"strategy": strategies, "scenario": scenarios,
                                **sweep_values, "time_s": ("time", template["time_s"].values,
                                                           dict(template["time_s"].attrs))})
        names = _unique([v for r in runs for v in r.timeseries.data_vars])
        for var in names:
            buf = np.full(ts_shape, np.nan)
            attrs_v: dict = {}
            for r in runs:
                if var not in r.timeseries:
                    continue
                k = (strategies.index(r.strategy), scenarios.index(r.scenario),
                     *(sweep_values[s].index(r.sweep.get(s)) for s in sweep_names))
                vals = np.asarray(r.timeseries[var].values, dtype=float)
                buf[k + (slice(0, vals.size),)] = vals
                attrs_v = dict(r.timeseries[var].attrs)
            ds[var] = (ts_dims, buf, attrs_v)
        ds.attrs.update({k: v for k, v in template.attrs.items() if k in ("dt_s", "battery_capacity_ah",
                                                                          "coulombic_efficiency")})
        children[f"timeseries/{cyc}"] = ds
    for k in ("dt_s", "battery_capacity_ah", "coulombic_efficiency"):
        for ds in children.values():
            if k in ds.attrs and k not in root.attrs:
                root.attrs[k] = ds.attrs[k]
    return xr.DataTree.from_dict({"/": root, **children})


def write_results(tree: xr.DataTree, path: str | os.PathLike) -> Path:
    """Write ``tree`` to NetCDF atomically: a failure leaves no half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        tree.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def open_results(path: str | os.PathLike) -> xr.DataTree:
    """Read a results file written by :func:`write_results`."""
    with xr.open_datatree(path, engine="netcdf4") as tree:
        return tree.load()


def metrics_table(results: Sequence[RunResult]) -> str:
    """Plain-text table of the main metrics of each run (units in the header)."""
    cols = [("strategy", "strategy", "{}"), ("cycle", "cycle", "{}"), ("scenario", "scenario", "{}"),
            ("status", "status", "{}"), ("fuel_g", "fuel [g]", "{:.1f}"),
            ("fuel_l_per_100km", "fuel [L/100km]", "{:.2f}"),
            ("equivalent_fuel_g", "equiv. fuel [g]", "{:.1f}"),
            ("soc_initial", "SoC0 [-]", "{:.4f}"), ("soc_final", "SoCf [-]", "{:.4f}"),
            ("electric_energy_kwh", "E_batt [kWh]", "{:.3f}"),
            ("ice_starts", "ICE starts", "{:.0f}"), ("gear_shifts", "gear shifts", "{:.0f}"),
            ("erad_starts", "ERAD starts", "{:.0f}"), ("solve_time_s", "solve [s]", "{:.2f}")]
    rows = []
    for r in results:
        row = []
        for key_, _, fmt in cols:
            if key_ in ("strategy", "cycle", "scenario", "status"):
                row.append(str(getattr(r, key_)))
            elif key_ == "solve_time_s":
                row.append(fmt.format(r.solve_time_s))
            else:
                v = r.metrics.get(key_, float("nan"))
                row.append(fmt.format(v) if np.isfinite(v) else "-")
        rows.append(row)
    header = [c[1] for c in cols]
    widths = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.rjust(w) if j > 3 else c.ljust(w) for j, (c, w) in enumerate(zip(r, widths)))
              for r in rows]
    for r in results:
        if r.message and r.status != "ok":
            lines.append(f"{r.strategy}/{r.cycle}/{r.scenario}: {r.message}")
    return "\n".join(lines)
