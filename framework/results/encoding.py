"""How results are stored in NetCDF: discrete signals as small integers, time series compressed, losslessly.

- **Discrete signals** (mode, gear, engine and ERAD on/off: the integer and
  boolean time series of the evaluator) are stored as the smallest signed
  integer type that holds their values (int8 for every shipped vehicle).
  In ``results.nc`` a cell that no run filled (a failed run) holds the
  type's minimum, -128 for int8 or -32768 for int16, declared as
  ``_FillValue``: ``xarray.open_datatree`` decodes it back to NaN, so the
  signal reads as float (float32 for int8/int16) with NaN where it did
  before.  ``open_datatree(..., mask_and_scale=False)`` gives the integers.
- **Compression.** Every numeric variable of at least
  :data:`COMPRESS_MIN_BYTES` is written with NetCDF-4's zlib filter after
  HDF5's byte shuffle (:data:`COMPRESSION`), the filter every NetCDF-4
  reader has.  It is lossless: the floats read back are bit for bit the
  ones written.  Smaller variables stay uncompressed, since a compressed
  (chunked) variable costs about 2-4 kB of chunk index in the file.
- **Run files** (``runs/<run-id>.nc``) pack their time series into one 2-D
  variable per stored type, ``timeseries_<dtype>(timeseries_<dtype>_name,
  time)``, and the strategy's 1-D internals into one 1-D variable per type,
  ``info_<dtype>(info_<dtype>_index)``: each NetCDF variable costs about
  3 kB of headers and chunk index, several times what a compressed signal
  of a short cycle takes.  The attributes ``run_timeseries_layout`` and
  ``run_info_layout`` (JSON) say where each signal and internal array sits,
  with its type and attributes; :func:`unpack_timeseries` and
  :func:`unpack_info` rebuild them exactly.  Run files written before this
  layout (one variable per signal) are read as they are.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import netCDF4
import numpy as np
import xarray as xr

#: NetCDF-4 filter settings of every compressed variable (lossless).
COMPRESSION: dict[str, Any] = {"zlib": True, "complevel": 4, "shuffle": True}
#: Variables smaller than this [bytes] as stored are not compressed.
COMPRESS_MIN_BYTES = 4096
#: Upper bound of one compressed chunk [bytes]: a reader decompresses whole chunks.
CHUNK_MAX_BYTES = 4 * 2**20

#: Run-file attribute: the packed time series' layout (JSON).
TIMESERIES_LAYOUT_ATTR = "run_timeseries_layout"
#: Run-file attribute: the packed internals' layout (JSON).
INFO_LAYOUT_ATTR = "run_info_layout"

_INTEGER_TYPES = (np.int8, np.int16, np.int32, np.int64)


def integer_dtype(low: int, high: int) -> np.dtype:
    """The smallest signed integer type holding [`low`, `high`] with its minimum left free as fill value."""
    for dt in _INTEGER_TYPES:
        info = np.iinfo(dt)
        if info.min < low and high <= info.max:
            return np.dtype(dt)
    raise ValueError(f"integer range [{low}, {high}] does not fit int64 with a fill value")


def fill_value(dtype: np.dtype) -> int:
    """Fill value of a discrete signal stored as the integer `dtype`: the type's minimum."""
    return int(np.iinfo(dtype).min)


def stored_integer_dtype(values: np.ndarray) -> np.dtype:
    """Stored type of an integer or boolean signal: the smallest that holds its values."""
    values = np.asarray(values)
    if values.size == 0:
        return np.dtype(np.int8)
    return integer_dtype(int(values.min()), int(values.max()))


def mark_discrete(var: xr.Variable | xr.DataArray, dtype: np.dtype) -> None:
    """Declare a float variable that holds a discrete signal (NaN where missing) as stored in `dtype`."""
    var.encoding["dtype"] = np.dtype(dtype)
    var.encoding["_FillValue"] = fill_value(np.dtype(dtype))


def chunk_shape(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Chunks of a compressed variable: whole, or with leading dims cut to 1 until a chunk fits
    :data:`CHUNK_MAX_BYTES` (the last dim, time in a time series, is never cut)."""
    chunks = [max(1, n) for n in shape]
    for i in range(len(chunks) - 1):
        if int(np.prod(chunks)) * itemsize <= CHUNK_MAX_BYTES:
            break
        rest = int(np.prod(chunks[i + 1:])) * itemsize
        chunks[i] = max(1, min(chunks[i], CHUNK_MAX_BYTES // max(rest, 1)))
    return tuple(chunks)


def variable_encoding(var: xr.Variable) -> dict[str, Any]:
    """The NetCDF encoding of one variable (see the module docstring)."""
    enc: dict[str, Any] = {}
    stored = np.dtype(var.encoding.get("dtype", var.dtype))
    if var.dtype.kind == "f" and stored.kind in "iu":  # a discrete signal held as float, NaN where missing
        enc = {"dtype": stored, "_FillValue": var.encoding.get("_FillValue", fill_value(stored))}
    elif stored.kind not in "fiub":
        return enc
    if var.ndim and 0 not in var.shape and var.size * stored.itemsize >= COMPRESS_MIN_BYTES:
        enc.update(COMPRESSION, chunksizes=chunk_shape(var.shape, stored.itemsize))
    return enc


def dataset_encoding(ds: xr.Dataset) -> dict[str, dict[str, Any]]:
    """`encoding` argument of ``Dataset.to_netcdf`` for `ds`: one entry per variable."""
    return {name: variable_encoding(var) for name, var in ds.variables.items()}


def tree_encoding(tree: xr.DataTree) -> dict[str, dict[str, dict[str, Any]]]:
    """`encoding` argument of ``DataTree.to_netcdf``: :func:`dataset_encoding` of every group."""
    return {node.path: dataset_encoding(node.to_dataset(inherit=False)) for node in tree.subtree}


# ---------------------------------------------------------------------------
# Run files: packed time series and internals
# ---------------------------------------------------------------------------

def _json_attrs(attrs: Mapping[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in attrs.items():
        out[str(k)] = v.item() if isinstance(v, np.generic) else v
    return out


def pack_timeseries(ts: xr.Dataset) -> xr.Dataset:
    """A run's time series as one 2-D variable per stored type (see the module docstring).

    Integer and boolean signals are stored as the smallest integer type that
    holds them; floats as they are.  Only 1-D variables along ``time`` are
    packed; any other variable is kept as it is.
    """
    groups: dict[str, list[tuple[str, np.ndarray]]] = {}
    layout = []
    kept = {}
    for name in ts.data_vars:
        da = ts.variables[name]
        values = np.asarray(da.values)
        if da.dims != ("time",) or values.dtype.kind not in "biuf":
            kept[name] = da
            layout.append({"name": str(name), "variable": str(name), "row": None})
            continue
        stored = values.dtype if values.dtype.kind == "f" else stored_integer_dtype(values)
        key = f"timeseries_{stored.name}"
        rows = groups.setdefault(key, [])
        layout.append({"name": str(name), "dtype": values.dtype.str, "variable": key, "row": len(rows),
                       "attrs": _json_attrs(da.attrs)})
        rows.append((str(name), values.astype(stored)))
    data = {key: ((f"{key}_name", "time"), np.stack([v for _, v in rows])) for key, rows in groups.items()}
    coords = {**{k: v.variable for k, v in ts.coords.items()},
              **{f"{key}_name": (f"{key}_name", np.array([n for n, _ in rows], dtype=object))
                 for key, rows in groups.items()}}
    attrs = {**ts.attrs, TIMESERIES_LAYOUT_ATTR: json.dumps(layout, allow_nan=True)}
    return xr.Dataset({**data, **kept}, coords=coords, attrs=attrs)


def unpack_timeseries(ds: xr.Dataset) -> xr.Dataset:
    """The time series packed by :func:`pack_timeseries`: same variables, order, types and attributes."""
    layout = json.loads(ds.attrs[TIMESERIES_LAYOUT_ATTR])
    names = {e["variable"] + "_name" for e in layout}
    coords = {k: v.variable for k, v in ds.coords.items() if k not in names}
    packed = {e["variable"]: np.asarray(ds.variables[e["variable"]].values) for e in layout if e["row"] is not None}
    data = {}
    for e in layout:
        if e["row"] is None:  # stored as it is
            data[e["name"]] = ds.variables[e["variable"]]
        else:
            data[e["name"]] = xr.Variable("time", packed[e["variable"]][e["row"]].astype(np.dtype(e["dtype"])),
                                          dict(e["attrs"]))
    return xr.Dataset(data, coords=coords)


def pack_info(arrays: Mapping[str, np.ndarray]) -> tuple[dict[str, tuple[str, np.ndarray]], str]:
    """1-D internal arrays concatenated into one 1-D variable per type.

    Returns
    -------
    variables, layout
        ``{"info_<dtype>": (dim, values)}`` and the JSON layout (name, type,
        variable, start, length).
    """
    chunks: dict[str, list[np.ndarray]] = {}
    layout = []
    for name, arr in arrays.items():
        arr = np.asarray(arr)
        stored = np.dtype(np.int8) if arr.dtype.kind == "b" else arr.dtype
        key = f"info_{stored.name}"
        parts = chunks.setdefault(key, [])
        start = sum(p.size for p in parts)
        layout.append({"name": str(name), "dtype": arr.dtype.str, "variable": key, "start": start,
                       "length": int(arr.size)})
        parts.append(arr.astype(stored))
    variables = {key: (f"{key}_index", np.concatenate(parts)) for key, parts in chunks.items()}
    return variables, json.dumps(layout)


def unpack_info(ds: xr.Dataset) -> dict[str, np.ndarray]:
    """The internal arrays packed by :func:`pack_info`, with their types."""
    layout = json.loads(ds.attrs.get(INFO_LAYOUT_ATTR, "[]"))
    values = {key: np.asarray(ds[key].values) for key in {e["variable"] for e in layout}}
    return {e["name"]: values[e["variable"]][e["start"]:e["start"] + e["length"]].astype(np.dtype(e["dtype"]))
            for e in layout}


# ---------------------------------------------------------------------------
# Run files: a flat dataset written and read with netCDF4 directly
# ---------------------------------------------------------------------------

def write_flat_netcdf(ds: xr.Dataset, nc: netCDF4.Dataset) -> None:
    """Write a dataset without groups into the open file `nc`, with :func:`dataset_encoding`.

    What xarray's writer does for such a dataset, without its per-variable
    machinery (a study writes one run file per run): dimensions, variables
    with their attributes, the non-index coordinates in the global attribute
    ``coordinates`` (which ``xarray.open_dataset`` reads), the attributes.
    """
    encoding = dataset_encoding(ds)
    for dim, size in ds.sizes.items():
        nc.createDimension(str(dim), size)
    for name, var in ds.variables.items():
        values = np.asarray(var.values)
        kind = str if values.dtype.kind in "OUS" else values.dtype
        enc = encoding.get(name, {})
        out = nc.createVariable(str(name), kind, tuple(str(d) for d in var.dims), fill_value=False,
                                **{k: v for k, v in enc.items() if k in ("zlib", "complevel", "shuffle", "chunksizes")})
        if var.attrs:
            out.setncatts({str(k): v for k, v in var.attrs.items()})
        if values.size:
            out[...] = values.astype(object) if kind is str else values
    extra = [str(k) for k in ds.coords if k not in ds.dims]
    attrs = {str(k): v for k, v in ds.attrs.items()}
    if extra:
        attrs["coordinates"] = " ".join(extra)
    nc.setncatts(attrs)


def read_flat_netcdf(nc: netCDF4.Dataset) -> xr.Dataset:
    """The dataset in the open file `nc`, values as stored (no masking or scaling), as
    :func:`write_flat_netcdf` wrote it; also reads run files written by xarray."""
    flat = read_flat_variables(nc)
    variables, coord_names = dict(flat.variables), flat.coord_names
    coords = {k: variables.pop(k) for k in list(variables) if k in coord_names or variables[k].dims == (k,)}
    return xr.Dataset(variables, coords=coords, attrs=flat.attrs)


@dataclass
class FlatFile:
    """The variables and attributes of a flat NetCDF file, without building a Dataset."""

    variables: dict[str, xr.Variable]
    attrs: dict[str, Any]
    coord_names: set[str]


def read_flat_variables(nc: netCDF4.Dataset) -> FlatFile:
    """What :func:`read_flat_netcdf` reads, before the Dataset is built (enough for a digest)."""
    nc.set_auto_maskandscale(False)
    attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    coord_names = set(str(attrs.pop("coordinates", "")).split())
    variables: dict[str, xr.Variable] = {}
    for name, var in nc.variables.items():
        values = np.asarray(var[...])
        var_attrs = {k: var.getncattr(k) for k in var.ncattrs()}
        coord_names.update(str(var_attrs.pop("coordinates", "")).split())
        variables[name] = xr.Variable(var.dimensions, values, var_attrs)
    return FlatFile(variables, attrs, coord_names)
