"""The results tree: one xarray DataTree per study (or solve), NetCDF on disk, provenance, metric tables.

Layout (docs/developer/design.md, Results): the root dataset holds one variable per metric
with dims (strategy, cycle, scenario) plus one dim per swept parameter; the
group ``/timeseries/<cycle>`` holds the evaluated time series with dims
(strategy, scenario[, sweeps], time).  Inputs and versions are root
attributes so a result file explains itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import xarray as xr
import yaml

from emsbench import __version__
from emsbench.errors import InputError
from emsbench.results.compare import delta_soc0_pct, gap_to_optimum_pct
from emsbench.results.encoding import (
    INFO_LAYOUT_ATTR,
    TIMESERIES_LAYOUT_ATTR,
    mark_discrete,
    pack_info,
    pack_timeseries,
    read_flat_netcdf,
    read_flat_variables,
    stored_integer_dtype,
    tree_encoding,
    unpack_info,
    unpack_timeseries,
    write_flat_netcdf,
)
from emsbench.results.files import atomic_path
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
}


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


def check_output_dir(path: str | os.PathLike) -> Path:
    """`path` as an output folder that can be created and written, checked before any work.

    Raises
    ------
    InputError
        If it (or the nearest existing folder above it) is a file, or that
        folder refuses a test file (read-only, no space, no permission).
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("the output location exists and is not a folder", source=str(out))
    anchor = out
    while not anchor.exists() and anchor != anchor.parent:
        anchor = anchor.parent
    if not anchor.is_dir():
        raise InputError(f"cannot create the output folder: {anchor} is a file", source=str(out))
    try:
        fd, probe = tempfile.mkstemp(dir=anchor, prefix=".emsbench-write-check-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write in {anchor}: {exc.strerror or exc}", source=str(out)) from None
    return out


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
    dims = ["strategy", "cycle", "scenario", *sweep_names]
    coords = {"strategy": strategies, "cycle": cycles, "scenario": scenarios, **sweep_values}
    shape = tuple(len(coords[d]) for d in dims)
    ref = reference_strategy or strategies[0]

    index = _IndexOf(coords)

    def key(r: RunResult) -> tuple:
        return (index["strategy"][r.strategy], index["cycle"][r.cycle], index["scenario"][r.scenario],
                *(index[k][r.sweep.get(k)] for k in sweep_names))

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
    root.attrs.update({"reference_strategy": ref, **(attrs or {})})
    if "gap_to_optimum_pct" in arrays:
        root.attrs["optimum_strategy"] = optimum

    children: dict[str, xr.Dataset] = {}
    for cyc in cycles if timeseries else ():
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
        children[f"timeseries/{cyc}"] = ds
    for k in ("dt_s", "battery_capacity_ah", "coulombic_efficiency"):
        for ds in children.values():
            if k in ds.attrs and k not in root.attrs:
                root.attrs[k] = ds.attrs[k]
    if internals:
        children.update(internals_datasets(results, strategies, scenarios, sweep_values))
    return xr.DataTree.from_dict({"/": root, **children})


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
    """The ``/vehicle`` group: the ERAD synchronisation curve (thesis Figure 5.5), None without an ERAD.

    Stored so that the figures need nothing but the file.
    """
    if vehicle.rear is None:
        return None
    omega, t_sync = erad_sync_curve(vehicle.rear)
    return xr.Dataset(
        {"erad_sync_time_s": ("erad_speed", np.asarray(t_sync),
                              {"units": "s", "long_name": "ERAD synchronisation time from "
                                                          "standstill (thesis eq. 5.8-5.9)"})},
        coords={"erad_speed_radps": ("erad_speed", np.asarray(omega),
                                     {"units": "rad/s", "long_name": "ERAD speed"})},
        attrs={"note": "of the run's vehicle (a study's without sweep overrides)"})


# ---------------------------------------------------------------------------
# One run on disk (the study runner's per-run files)
# ---------------------------------------------------------------------------

_INFO_PREFIX = "info."


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value  # NaN and inf are written as JSON's NaN / Infinity (read back by json.loads)


def run_to_dataset(result: RunResult, attrs: dict[str, Any] | None = None) -> xr.Dataset:
    """One run as a NetCDF-safe dataset: time series, info arrays, the rest as JSON attributes.

    The time series and the 1-D internals are packed into one variable per
    stored type (:mod:`emsbench.results.encoding`).  The inverse is
    :func:`run_from_dataset`; values round-trip exactly.
    """
    ds = pack_timeseries(result.timeseries) if result.timeseries is not None else xr.Dataset()
    extra: dict[str, Any] = {}
    info_arrays: dict[str, np.ndarray] = {}
    for key, value in result.info.items():
        arr = None if isinstance(value, (str, bytes, dict)) or value is None else np.asarray(value)
        if arr is not None and arr.ndim == 1 and arr.dtype.kind in "biuf":
            info_arrays[key] = arr
        elif arr is not None and arr.ndim == 0 and arr.dtype.kind in "biuf":
            extra[key] = arr.item()
        elif isinstance(value, (str, dict)):
            extra[key] = value
    packed, info_layout = pack_info(info_arrays)
    if packed:
        ds = ds.assign(packed)
    metrics = {k: float(v) for k, v in result.metrics.items()}
    ds.attrs.update({
        "run_strategy": result.strategy, "run_cycle": result.cycle, "run_scenario": result.scenario,
        "run_status": result.status, "run_message": result.message,
        "run_solve_time_s": float(result.solve_time_s),
        "run_metrics": json.dumps(metrics, allow_nan=True),
        "run_sweep": json.dumps(_json_safe(result.sweep)),
        "run_info": json.dumps(_json_safe(extra), allow_nan=True),
        "run_has_timeseries": int(result.timeseries is not None),
        "run_timeseries_attrs": json.dumps(_json_safe(dict(result.timeseries.attrs))
                                           if result.timeseries is not None else {}),
        INFO_LAYOUT_ATTR: info_layout,
        **(attrs or {}),
    })
    return ds


def run_from_dataset(ds: xr.Dataset) -> RunResult:
    """Rebuild the :class:`RunResult` written by :func:`run_to_dataset`."""
    a = ds.attrs
    info: dict[str, Any] = json.loads(a.get("run_info", "{}"))
    if INFO_LAYOUT_ATTR in a:  # packed (results.encoding)
        info.update(unpack_info(ds))
    for name in list(ds.data_vars):  # run files written before the packed layout: one variable each
        if name.startswith(_INFO_PREFIX):
            info[name[len(_INFO_PREFIX):]] = np.asarray(ds[name].values)
    timeseries = None
    if int(a.get("run_has_timeseries", 0)):
        if TIMESERIES_LAYOUT_ATTR in a:
            timeseries = unpack_timeseries(ds)
        else:
            timeseries = ds[[v for v in ds.data_vars if not v.startswith(_INFO_PREFIX)]]
        timeseries.attrs = json.loads(a.get("run_timeseries_attrs", "{}"))
    return RunResult(strategy=str(a["run_strategy"]), cycle=str(a["run_cycle"]),
                     scenario=str(a["run_scenario"]), status=str(a["run_status"]),
                     message=str(a.get("run_message", "")),
                     metrics=json.loads(a.get("run_metrics", "{}")), timeseries=timeseries,
                     solve_time_s=float(a.get("run_solve_time_s", float("nan"))),
                     sweep=json.loads(a.get("run_sweep", "{}")), info=info)


#: attribute of a run file: SHA-256 of its data as stored (:func:`data_digest`)
DIGEST_ATTR = "data_sha256"


def data_digest(ds: xr.Dataset) -> str:
    """SHA-256 of a dataset's variables and attributes as read from its file (the digest itself excluded).

    `ds` is anything with ``variables`` and ``attrs`` (a Dataset, or
    :class:`~emsbench.results.encoding.FlatFile`).
    """
    h = hashlib.sha256()
    for name in sorted(ds.variables):
        var = ds.variables[name]
        values = np.asarray(var.values)
        h.update(f"{name}|{values.dtype.str}|{values.shape}|{list(var.dims)}".encode())
        h.update(values.astype(str).tobytes() if values.dtype.kind in "OUS" else values.tobytes())
    attrs = {k: v for k, v in ds.attrs.items() if k != DIGEST_ATTR}
    h.update(json.dumps(_json_safe(attrs), sort_keys=True, default=str).encode())
    return h.hexdigest()


def write_run(result: RunResult, path: str | os.PathLike, attrs: dict[str, Any] | None = None) -> Path:
    """Write one run to NetCDF atomically (see :func:`run_to_dataset`), with the digest of its data
    as stored (:data:`DIGEST_ATTR`), so a file damaged later is found on resume."""
    return _write_netcdf_atomic(run_to_dataset(result, attrs), path, digest=True)


def _read_run_dataset(path: str | os.PathLike) -> xr.Dataset:
    with netCDF4.Dataset(path, "r") as nc:
        return read_flat_netcdf(nc)


def read_run(path: str | os.PathLike) -> tuple[RunResult, dict[str, Any]]:
    """Read a run written by :func:`write_run`: the result and the file's attributes."""
    ds = _read_run_dataset(path)
    return run_from_dataset(ds), dict(ds.attrs)


def run_file_intact(path: str | os.PathLike) -> bool:
    """True if the run file opens and its data match the digest written with it."""
    try:
        ds = _read_run_dataset(path)
    except Exception:  # noqa: BLE001 - any damage that keeps it from opening
        return False
    return ds.attrs.get(DIGEST_ATTR) == data_digest(ds)


def write_results(tree: xr.DataTree, path: str | os.PathLike) -> Path:
    """Write ``tree`` to NetCDF atomically: a failure leaves no half-written file.

    Discrete signals are stored as small integers and large variables
    compressed, losslessly (:mod:`emsbench.results.encoding`).
    """
    return _write_netcdf_atomic(tree, path, encoding=tree_encoding(tree))


def _write_netcdf_atomic(obj, path: str | os.PathLike, digest: bool = False,
                         encoding: dict | None = None) -> Path:
    """Write a Dataset or DataTree to a temporary file beside ``path``, then rename it into place.

    With `digest` (a run file: a Dataset), it is written with netCDF4 directly
    (:func:`~emsbench.results.encoding.write_flat_netcdf`), the data are read
    back from the temporary file and their :func:`data_digest` stored as an
    attribute before the rename.  A failure to write raises :class:`~emsbench.errors.WriteError`
    (:mod:`emsbench.results.files`).
    """
    with atomic_path(path, "run_file" if digest else "results_nc") as tmp:
        if digest:
            with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
                write_flat_netcdf(obj, nc)
                nc.setncattr(DIGEST_ATTR, data_digest(read_flat_variables(nc)))
        else:
            obj.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return Path(path)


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
    lines = [format_table(header, rows, [j > 3 for j in range(len(header))])]
    for r in results:
        if r.message and r.status != "ok":
            lines.append(f"{r.strategy}/{r.cycle}/{r.scenario}: {r.message}")
    return "\n".join(lines)
