"""The results tree: one xarray DataTree per study (or solve), its provenance attributes, metric tables.

Layout (docs/developer/design.md, Results): the root dataset holds one variable per metric
with dims (strategy, cycle, scenario) plus one dim per swept parameter; the
group ``/timeseries/<cycle>`` holds the evaluated time series with dims
(strategy, scenario[, sweeps], time).  Inputs and versions are root
attributes so a result file explains itself.  Reading and writing it is :mod:`emsbench.results.netcdf`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
import yaml

from emsbench import __version__
from emsbench.results.compare import delta_soc0_pct, gap_to_optimum_pct
from emsbench.vehicle.params import SPECIES
from emsbench.results.encoding import (
    mark_discrete,
    stored_integer_dtype,
)
from emsbench.strategy import USABLE_STATUSES
from emsbench.text import format_table
from emsbench.vehicle.modes import erad_sync_curve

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
    "equivalence_factor": ("1", "equivalence factor that prices the SoC deviation in equivalent_fuel_g"),
    "soc_target": ("1", "final-SoC target of the scenario"),
    "distance_km": ("km", "distance driven"),
    "solve_time_s": ("s", "wall time of the strategy's solve"),
    "status": ("", "ok / failed / infeasible / target_missed"),
    "message": ("", "explanation of a non-ok status"),
}
STRING_METRICS = ("status", "message")
#: Root variables present only in some results: when a global-optimum strategy is among them.
OPTIONAL_METRIC_VARIABLES: dict[str, tuple[str, str]] = {
    "gap_to_optimum_pct": ("%", "equivalent fuel above the global optimum's fuel on the same cycle, scenario and "
                           "sweep point (< 0 within the SoC grid's resolution)"),
    # when a run's vehicle models its battery's wear (battery.wear)
    "capacity_loss_pct": ("%", "the cells' capacity loss over the run (battery.wear)"),
    "ah_throughput_ah": ("A h", "the battery's charge throughput, charge and discharge"),
    "equivalent_full_cycles": ("1", "Ah throughput over twice the capacity"),
    # when the study has an objective (prices): in its currency (the study's objective.currency)
    "fuel_cost": ("currency", "the fuel burnt times the objective's fuel price"),
    "electricity_cost": ("currency", "the electrochemical energy taken from the battery times the electricity price"),
    "wear_cost": ("currency", "the capacity loss over the end-of-life loss times the battery pack's price"),
    "nox_cost": ("currency", "the tailpipe NOx times the objective's NOx price"),
    "total_cost": ("currency", "fuel, electricity, wear and NOx cost"),
    # when a scenario models the engine's warm-up (soak, engine.thermal)
    "cold_fuel_g": ("g", "the cold engine's fuel above its warm fuel map's (engine.thermal)"),
    "engine_temp_final_c": ("degC", "the engine block's temperature at the end"),
    "engine_temp_max_c": ("degC", "the engine block's highest temperature"),
    # and a battery whose cells have a temperature (battery.thermal)
    "battery_temp_initial_c": ("degC", "the cells' temperature at the start (battery.thermal)"),
    "battery_temp_final_c": ("degC", "the cells' temperature at the end"),
    "battery_temp_min_c": ("degC", "the cells' lowest temperature"),
    "battery_temp_max_c": ("degC", "the cells' highest temperature"),
    # and a route with a test procedure's bags (FTP-75)
    **{f"bag{b}_fuel_g": ("g", f"fuel of bag {b} of the test procedure") for b in (1, 2, 3)},
    **{f"bag{b}_distance_km": ("km", f"distance of bag {b} of the test procedure") for b in (1, 2, 3)},
    "ftp_weighted_l_per_100km": ("L/100km", "FTP-75's city fuel consumption, bags weighted 0.43, 1, 0.57 "
                                 "(40 CFR 86.144-94)"),
    # and an engine with emission maps and a catalyst (engine.emissions)
    **{f"{sp}_engine_out_g": ("g", f"engine-out {sp} (engine.emissions)") for sp in SPECIES},
    **{f"{sp}_tailpipe_g": ("g", f"tailpipe {sp}: engine-out x (1 - the catalyst's conversion)") for sp in SPECIES},
    **{f"{sp}_tailpipe_gpkm": ("g/km", f"tailpipe {sp} per distance") for sp in SPECIES},
    "catalyst_temp_max_c": ("degC", "the catalyst's highest temperature"),
    **{f"bag{b}_{sp}_tailpipe_g": ("g", f"tailpipe {sp} of bag {b} of the test procedure") for b in (1, 2, 3)
       for sp in SPECIES},
    **{f"ftp_weighted_{sp}_tailpipe_gpkm": ("g/km", f"FTP-75's weighted tailpipe {sp} (40 CFR 86.144-94)")
       for sp in SPECIES},
}
#: the optional metrics a run reports itself (the others the results compute)
RUN_OPTIONAL_METRICS = ("capacity_loss_pct", "ah_throughput_ah", "equivalent_full_cycles", "fuel_cost",
                        "electricity_cost", "wear_cost", "nox_cost", "total_cost", "cold_fuel_g", "engine_temp_final_c",
                        "engine_temp_max_c", "battery_temp_initial_c", "battery_temp_final_c", "battery_temp_min_c",
                        "battery_temp_max_c", *(f"bag{b}_{q}" for b in (1, 2, 3) for q in ("fuel_g", "distance_km")),
                        "ftp_weighted_l_per_100km",
                        *(f"{sp}_{q}" for sp in SPECIES for q in ("engine_out_g", "tailpipe_g", "tailpipe_gpkm")),
                        "catalyst_temp_max_c", *(f"bag{b}_{sp}_tailpipe_g" for b in (1, 2, 3) for sp in SPECIES),
                        *(f"ftp_weighted_{sp}_tailpipe_gpkm" for sp in SPECIES))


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


def netcdf_name_problem(name: str) -> str | None:
    """Why `name` cannot name a NetCDF group (a cycle's ``/timeseries/<cycle>``), or None if it can.

    NetCDF's rules: the first character a letter, a digit, '_' or any non-ASCII
    character; no '/', no control character, no trailing space.  Checked up
    front by ``validate``/``run``/``solve``, so no run is computed for a file
    that cannot be written.
    """
    if not name:
        return "is empty"
    first = name[0]
    if first.isascii() and not (first.isalnum() or first == "_"):
        return f"starts with {first!r} (a NetCDF name starts with a letter, a digit or '_')"
    if "/" in name:
        return "contains '/'"
    bad = next((c for c in name if ord(c) < 32 or ord(c) == 127), None)
    if bad is not None:
        return f"contains the control character {bad!r}"
    if name != name.rstrip():
        return "ends with a space"
    return None


def _unique(values: Sequence) -> list:
    out: list = []
    seen: set = set()
    for v in values:
        try:
            if v in seen:
                continue
            seen.add(v)
        except TypeError:  # unhashable (a list swept as a value): the slow path
            if v in out:
                continue
        out.append(v)
    return out


class _IndexOf(dict):
    """Position of each coordinate value, per dimension: a dict look-up (a study may sweep thousands of points)."""

    def __init__(self, coords: dict[str, list]) -> None:
        super().__init__({dim: _Positions(values) for dim, values in coords.items()})


class _Positions:
    def __init__(self, values: list) -> None:
        self.values = values
        self.hashed: dict = {}
        for i, v in enumerate(values):
            try:
                self.hashed.setdefault(v, i)
            except TypeError:
                pass

    def __getitem__(self, value) -> int:
        try:
            return self.hashed[value]
        except (KeyError, TypeError):
            return self.values.index(value)


def build_tree(results: Sequence[RunResult], *, reference_strategy: str | None = None,
               attrs: dict[str, Any] | None = None, timeseries: bool = True,
               internals: bool = False, optimum: str | None = None) -> xr.DataTree:
    """Assemble run results into the DataTree of docs/developer/design.md, Results.

    ``delta_soc0_pct`` is computed against ``reference_strategy`` (default:
    the first strategy) for the same cycle, scenario and sweep point.

    Parameters
    ----------
    results
        The runs; their ``strategy``, ``cycle``, ``scenario`` and ``sweep``
        keys become the coordinates.
    reference_strategy
        Strategy that ``delta_soc0_pct`` is relative to.
    attrs
        Root attributes (inputs, versions).
    timeseries
        Write the groups ``/timeseries/<cycle>``.
    internals
        Also write the strategies' internals (:func:`internals_datasets`):
        ``/internals/<cycle>`` from ``RunResult.info`` and ``/ledger`` from
        its energy ledger.
    optimum
        Label of the strategy that is the global optimum (one whose class
        declares ``global_optimum``; the caller knows the classes).  With it
        the root gets ``gap_to_optimum_pct`` for every strategy, and the
        attribute ``optimum_strategy``.
    """
    if not results:
        raise ValueError("no results to assemble")
    strategies = _unique([r.strategy for r in results])
    cycles = _unique([r.cycle for r in results])
    scenarios = _unique([r.scenario for r in results])
    sweep_names = _unique([k for r in results for k in r.sweep])
    sweep_values = {k: _unique([r.sweep.get(k) for r in results]) for k in sweep_names}
    coords = {"strategy": strategies, "cycle": cycles, "scenario": scenarios, **sweep_values}
    index = _IndexOf(coords)
    ref = reference_strategy or strategies[0]
    root = _root_dataset(results, coords, sweep_names, index, ref, optimum)
    root.attrs.update({"reference_strategy": ref, **(attrs or {})})
    if "gap_to_optimum_pct" in root:
        root.attrs["optimum_strategy"] = optimum
    children: dict[str, xr.Dataset] = {}
    for cyc in cycles if timeseries else ():
        ds = _timeseries_dataset([r for r in results if r.cycle == cyc and r.timeseries is not None],
                                 strategies, scenarios, sweep_names, sweep_values, index)
        if ds is not None:
            children[f"timeseries/{cyc}"] = ds
    for k in ("dt_s", "battery_capacity_ah", "coulombic_efficiency"):
        for ds in children.values():
            if k in ds.attrs and k not in root.attrs:
                root.attrs[k] = ds.attrs[k]
    if internals:
        children.update(internals_datasets(results, strategies, scenarios, sweep_values))
    return xr.DataTree.from_dict({"/": root, **children})


def _root_dataset(results: Sequence[RunResult], coords: dict[str, list], sweep_names: list, index: _IndexOf,
                  ref: str, optimum: str | None) -> xr.Dataset:
    """The metrics of every run, dims (strategy, cycle, scenario, *sweeps), with Δξ0 and the optimality gap."""
    strategies = coords["strategy"]
    dims = ["strategy", "cycle", "scenario", *sweep_names]
    shape = tuple(len(coords[d]) for d in dims)

    def key(r: RunResult) -> tuple:
        return (index["strategy"][r.strategy], index["cycle"][r.cycle], index["scenario"][r.scenario],
                *(index[k][r.sweep.get(k)] for k in sweep_names))

    arrays = {name: np.full(shape, np.nan) for name in METRIC_VARIABLES if name not in STRING_METRICS}
    arrays.update({name: np.full(shape, np.nan) for name in RUN_OPTIONAL_METRICS
                   if any(name in r.metrics for r in results)})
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
    # Δξ0 against the reference strategy, and the distance from the global optimum (results.compare)
    ref_i = strategies.index(ref)
    arrays["delta_soc0_pct"] = delta_soc0_pct(arrays["soc_final"], ref_i)
    if optimum is not None and optimum in strategies:
        usable = np.isin(strings["status"], USABLE_STATUSES)
        arrays["gap_to_optimum_pct"] = gap_to_optimum_pct(arrays, usable, strategies.index(optimum))

    root = xr.Dataset(coords=coords)
    for name, arr in {**arrays, **strings}.items():
        units, long_name = {**METRIC_VARIABLES, **OPTIONAL_METRIC_VARIABLES}[name]
        values = arr.astype(str) if name in STRING_METRICS else arr
        root[name] = (dims, values, {"units": units, "long_name": long_name})
    return root


def _timeseries_dataset(runs: list[RunResult], strategies: list, scenarios: list, sweep_names: list,
                        sweep_values: dict[str, list], index: _IndexOf) -> xr.Dataset | None:
    """The group ``/timeseries/<cycle>`` of one cycle's runs (None without any), dims (strategy, scenario,
    *sweeps, time)."""
    if not runs:
        return None
    n_time = max(r.timeseries.sizes["time"] for r in runs)
    template = max(runs, key=lambda r: r.timeseries.sizes["time"]).timeseries
    ts_dims = ["strategy", "scenario", *sweep_names, "time"]
    ts_shape = (len(strategies), len(scenarios), *(len(sweep_values[k]) for k in sweep_names), n_time)
    ds = xr.Dataset(coords={"strategy": strategies, "scenario": scenarios,
                            **sweep_values, "time_s": ("time", template["time_s"].values,
                                                       dict(template["time_s"].attrs))})
    names = _unique([v for r in runs for v in r.timeseries.data_vars])
    where = {id(r): (index["strategy"][r.strategy], index["scenario"][r.scenario],
                     *(index[s][r.sweep.get(s)] for s in sweep_names)) for r in runs}
    for var in names:
        buf = np.full(ts_shape, np.nan)
        attrs_v: dict = {}
        discrete = []  # an integer or boolean signal: stored as a small integer (results.encoding)
        for r in runs:
            if var not in r.timeseries:
                continue
            k = where[id(r)]
            raw = np.asarray(r.timeseries.variables[var].values)
            discrete.append(raw if raw.dtype.kind in "biu" else None)
            vals = raw.astype(float)
            buf[k + (slice(0, vals.size),)] = vals
            attrs_v = dict(r.timeseries[var].attrs)
        ds[var] = (ts_dims, buf, attrs_v)
        if discrete and all(d is not None for d in discrete):
            mark_discrete(ds[var].variable, stored_integer_dtype(np.concatenate(discrete)))
    ds.attrs.update({k: v for k, v in template.attrs.items() if k in ("dt_s", "battery_capacity_ah",
                                                                      "coulombic_efficiency")})
    return ds


def _info_arrays(info: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Split a run's ``info`` into 1-D numeric arrays and numeric scalars (the rest is skipped)."""
    arrays: dict[str, np.ndarray] = {}
    scalars: dict[str, float] = {}
    for key, value in info.items():
        if key == "ledger" or isinstance(value, (str, bytes, dict)) or value is None:
            continue
        arr = np.asarray(value)
        if arr.dtype.kind not in "biuf":
            continue
        if arr.ndim == 0:
            scalars[key] = float(arr)
        elif arr.ndim == 1:
            arrays[key] = arr.astype(float)
    return arrays, scalars


def internals_datasets(results: Sequence[RunResult], strategies: Sequence[str],
                       scenarios: Sequence[str], sweep_values: dict[str, list]
                       ) -> dict[str, xr.Dataset]:
    """The groups ``/internals/<cycle>`` and ``/ledger`` of a results tree.

    ``/internals/<cycle>`` holds what strategies report in ``Decisions.info``
    (bisection history, split times, segment costates, ...): a numeric
    scalar becomes a variable with dims (strategy, scenario[, sweeps]); a
    1-D array one with the extra dim ``<key>_index``, NaN-padded to the
    longest run.  ``/ledger`` holds the evaluator's energy ledger [J] with
    the dims of the root metrics.
    """
    sweep_names = list(sweep_values)
    sweep_shape = tuple(len(sweep_values[k]) for k in sweep_names)
    base_dims = ["strategy", "scenario", *sweep_names]
    base_coords = {"strategy": list(strategies), "scenario": list(scenarios), **sweep_values}

    index = _IndexOf({"strategy": list(strategies), "scenario": list(scenarios), **sweep_values})

    def pos(r: RunResult) -> tuple:
        return (index["strategy"][r.strategy], index["scenario"][r.scenario],
                *(index[k][r.sweep.get(k)] for k in sweep_names))

    out: dict[str, xr.Dataset] = {}
    cycles = _unique([r.cycle for r in results])
    for cyc in cycles:
        runs = [r for r in results if r.cycle == cyc and r.info]
        split = [(r, *_info_arrays(r.info)) for r in runs]
        array_keys = _unique([k for _, a, _ in split for k in a])
        scalar_keys = _unique([k for _, _, sc in split for k in sc if k not in array_keys])
        if not array_keys and not scalar_keys:
            continue
        ds = xr.Dataset(coords=base_coords)
        shape = (len(strategies), len(scenarios), *sweep_shape)
        for key in array_keys:
            n = max(a[key].size for _, a, _ in split if key in a)
            buf = np.full(shape + (n,), np.nan)
            for r, a, _ in split:
                if key in a:
                    buf[pos(r) + (slice(0, a[key].size),)] = a[key]
            ds[key] = ([*base_dims, f"{key}_index"], buf,
                       {"units": "", "long_name": f"strategy internal '{key}' (NaN-padded)"})
        for key in scalar_keys:
            buf = np.full(shape, np.nan)
            for r, _, sc in split:
                if key in sc:
                    buf[pos(r)] = sc[key]
            ds[key] = (base_dims, buf, {"units": "", "long_name": f"strategy internal '{key}'"})
        out[f"internals/{cyc}"] = ds

    ledgers = [r for r in results if isinstance(r.info.get("ledger"), dict)]
    if ledgers:
        cyc_list = _unique([r.cycle for r in results])
        dims = ["strategy", "cycle", "scenario", *sweep_names]
        shape = (len(strategies), len(cyc_list), len(scenarios), *sweep_shape)
        terms = _unique([k for r in ledgers for k in r.info["ledger"]])
        cyc_index = {c: i for i, c in enumerate(cyc_list)}
        ds = xr.Dataset(coords={"strategy": list(strategies), "cycle": cyc_list,
                                "scenario": list(scenarios), **sweep_values})
        for term in terms:
            buf = np.full(shape, np.nan)
            for r in ledgers:
                if term in r.info["ledger"]:
                    k = pos(r)
                    buf[(k[0], cyc_index[r.cycle], *k[1:])] = float(r.info["ledger"][term])
            if term.endswith("_pct"):  # the wear beside the energy (a vehicle with battery.wear)
                ds[term] = (dims, buf, {"units": "%", "long_name": f"wear ledger: {term}"})
                continue
            unit = "J" if term.endswith("_j") else ""
            ds[term] = (dims, buf, {"units": unit, "long_name": f"energy ledger: {term}"})
        out["ledger"] = ds
    return out


# ---------------------------------------------------------------------------
# Provenance: what a results file says about its inputs (solve and study alike)
# ---------------------------------------------------------------------------

def provenance_attrs(*, title: str, vehicle: Any, strategies: dict[str, dict[str, Any]],
                     scenarios: dict[str, dict[str, Any]], dt_s: float, **extra: Any) -> dict[str, Any]:
    """Root attributes that make a results file explain itself.

    ``strategies`` maps each label to ``{"strategy": name, "options": {...}}``;
    ``scenarios`` maps each name to its SoC values and window (``soc_min``,
    ``soc_max``).  ``extra`` attributes are added as given.
    """
    return {
        "title": title,
        "emsbench_version": __version__,
        "vehicle_name": vehicle.name,
        "vehicle_source": vehicle.source,
        "vehicle_topology": getattr(vehicle, "topology", ""),
        "vehicle_parameters": yaml.safe_dump(vehicle.parameters, sort_keys=False),
        "strategy_options": json.dumps(strategies, default=str),
        "scenarios": json.dumps(scenarios),
        "dt_s": float(dt_s),
        "battery_capacity_ah": vehicle.battery.capacity_ah,
        "coulombic_efficiency": vehicle.battery.coulombic_efficiency,
        **extra,
    }


def vehicle_group(vehicle: Any) -> xr.Dataset | None:
    """The ``/vehicle`` group: the ERAD synchronisation curve (thesis Figure 5.5), None without an ERAD (or with a
    downstream machine that has no clutch, as MG2 of a power-split car: it never synchronises).

    Stored so that the figures need nothing but the file.
    """
    if vehicle.rear is None or not vehicle.rear.decouplable:
        return None
    omega, t_sync = erad_sync_curve(vehicle.rear)
    return xr.Dataset(
        {"erad_sync_time_s": ("erad_speed", np.asarray(t_sync),
                              {"units": "s", "long_name": "ERAD synchronisation time from "
                                                          "standstill (thesis eq. 5.8-5.9)"})},
        coords={"erad_speed_radps": ("erad_speed", np.asarray(omega),
                                     {"units": "rad/s", "long_name": "ERAD speed"})},
        attrs={"note": "of the run's vehicle (a study's without sweep overrides)"})


#: attribute of a run file: SHA-256 of its data as stored (:func:`data_digest`)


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
    lines = [format_table(header, rows, [j > 3 for j in range(len(header))])]
    for r in results:
        if r.message and r.status != "ok":
            lines.append(f"{r.strategy}/{r.cycle}/{r.scenario}: {r.message}")
    return "\n".join(lines)
