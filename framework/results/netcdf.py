"""Results on disk: results.nc and the study runner's per-run files (NetCDF), written whole or not at all.

The tree's layout is :mod:`emsbench.results.tree`; this module turns a tree or one run into files and back
(as xarray keeps its ``backends`` apart from its data model).  A run file carries a digest of its data
(``data_sha256``), so a resume trusts only a file written completely.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
import xarray as xr

from emsbench.errors import InputError
from emsbench.results.encoding import (
    INFO_LAYOUT_ATTR,
    TIMESERIES_LAYOUT_ATTR,
    pack_info,
    pack_timeseries,
    read_flat_netcdf,
    read_flat_variables,
    tree_encoding,
    unpack_info,
    unpack_timeseries,
    write_flat_netcdf,
)
from emsbench.results.files import atomic_path
from emsbench.results.tree import RunResult

_INFO_PREFIX = "info."
DIGEST_ATTR = "data_sha256"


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
