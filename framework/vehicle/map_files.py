"""A vehicle's map CSV files: long-format tables read into curves and grids, every problem naming its line.

A map is referenced in the vehicle YAML by a column mapping (``{file: maps/engine.csv, speed_rpm:
speed_rpm, ...}``, see :mod:`emsbench.vehicle.loader`); :class:`MapFile` reads the file, checks every cell
and builds :class:`~emsbench.vehicle.maps.Map1D` and :class:`~emsbench.vehicle.maps.Map2D` from it.
"""

from __future__ import annotations

import csv
import io
import math
import pathlib
import re
from typing import Any

import numpy as np

from emsbench.errors import InputError
from emsbench.vehicle.maps import Map1D, Map2D
from emsbench.vehicle.schema import Context

REL_TOL = 1e-6  # relative tolerance of range and energy checks on map values (CSV rounding)


def _to_float(cell: Any) -> float:
    try:
        return float(cell)
    except (TypeError, ValueError):
        return math.nan


class MapFile:
    """One map CSV referenced at dotted key `key` by the column mapping `ref`."""

    def __init__(self, ctx: Context, key: str, ref: dict[str, str]) -> None:
        self.ctx, self.key, self.ref = ctx, key, ref
        path = pathlib.Path(ref["file"])
        if not path.is_absolute() and ctx.base_dir is not None:
            path = pathlib.Path(ctx.base_dir) / path
        self.path = path
        try:
            found = path.is_file()
        except OSError as exc:
            ctx.error(f"{key}.file", f"cannot access map file {path}: {exc.strerror or exc}")
        if not found:
            ctx.error(f"{key}.file", f"map file not found: {path}")
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            ctx.error(f"{key}.file", f"cannot read map file {path}: {exc}")
        # CSV line of every data row (header = first non-comment, non-blank line)
        content = [i for i, s in enumerate(re.split(r"\r\n|\r|\n", text), 1) if s.split("#", 1)[0].strip()]
        self.header_line, self.row_lines = (content[0] if content else None), content[1:]
        import pandas as pd  # here, not at the top: listing or naming vehicles reads no map

        try:
            df = pd.read_csv(io.StringIO(text), comment="#", dtype=str, skipinitialspace=True)
        except (ValueError, csv.Error, IndexError, TypeError, OverflowError) as exc:
            raise InputError(f"cannot read CSV ({str(exc).strip()}){self._of()}", source=str(path)) from None
        df.columns = [str(c).strip() for c in df.columns]
        if len(set(df.columns)) < len(df.columns):
            raise InputError(f"duplicate column names in the header{self._of()}", source=str(path),
                             line=self.header_line)
        if len(df) < 2:
            raise InputError(f"a map needs at least two data rows, found {len(df)}{self._of()}", source=str(path))
        self.df = df
        self._cache: dict[str, np.ndarray] = {}

    def _of(self) -> str:
        return f" (map '{self.key}' of {self.ctx.source})"

    def line(self, row: int | None) -> int | None:
        return self.row_lines[row] if row is not None and 0 <= row < len(self.row_lines) else None

    def error(self, message: str, row: int | None = None, ckey: str | None = None) -> InputError:
        """An error about the CSV file, at data row `row` and the column mapped to `ckey`."""
        return InputError(message + self._of(), source=str(self.path), line=self.line(row),
                          field=self.ref[ckey] if ckey else None)

    def column(self, ckey: str) -> np.ndarray:
        """Values of the column mapped to `ckey`, as finite floats."""
        if ckey not in self._cache:
            name = self.ref[ckey]
            if name not in self.df.columns:
                self.ctx.error(f"{self.key}.{ckey}", f"column '{name}' not found in {self.path}; "
                                                     f"columns present: {', '.join(self.df.columns)}")
            values = np.array([_to_float(cell) for cell in self.df[name]], dtype=float)
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                cell = self.df[name].iloc[bad[0]]
                raise self.error(f"empty, non-numeric or non-finite cell {cell!r}", bad[0], ckey)
            self._cache[ckey] = values
        return self._cache[ckey]

    def curve(self, xkey: str, ykey: str, name: str, x_scale: float = 1.0) -> Map1D:
        """1-D curve y(x); x must be strictly increasing in file order."""
        x, y = self.column(xkey), self.column(ykey)
        bad = np.flatnonzero(np.diff(x) <= 0)
        if bad.size:
            i = bad[0] + 1
            raise self.error(f"axis must be strictly increasing: {x[i]:g} follows {x[i - 1]:g}", i, xkey)
        try:
            return Map1D(x * x_scale, y, name=name)
        except ValueError as exc:  # e.g. axis values that coincide after unit conversion
            raise self.error(str(exc), None, xkey) from None

    def grid(self, xkey: str, ykey: str, zkey: str, name: str, x_scale: float = 1.0) -> tuple[Map2D, np.ndarray]:
        """2-D table z(x, y) from long format, and the data row of every grid cell."""
        x, y, z = self.column(xkey), self.column(ykey), self.column(zkey)
        xs, xi = np.unique(x, return_inverse=True)
        ys, yi = np.unique(y, return_inverse=True)
        for axis, k in ((xs, xkey), (ys, ykey)):
            if axis.size < 2:
                raise self.error("a 2-D map needs at least two distinct values in its axis columns", None, k)
        rows = np.full((xs.size, ys.size), -1)
        for r, (i, j) in enumerate(zip(xi, yi)):
            if rows[i, j] >= 0:
                raise self.error(f"not a rectangular grid: ({x[r]:g}, {y[r]:g}) appears twice "
                                 f"(also on line {self.line(int(rows[i, j]))})", r, xkey)
            rows[i, j] = r
        if (rows < 0).any():
            i, j = np.argwhere(rows < 0)[0]
            raise self.error(f"not a rectangular grid: {self.ref[xkey]}={xs[i]:g}, {self.ref[ykey]}={ys[j]:g} "
                             f"is missing ({xs.size} x {ys.size} grid needs {rows.size} rows, found {x.size})",
                             None, xkey)
        table = np.empty(rows.shape)
        table[xi, yi] = z
        try:
            return Map2D(xs * x_scale, ys, table, name=name), rows
        except ValueError as exc:
            raise self.error(str(exc), None, xkey) from None

    def check_covers(self, ckey: str, lo: float, hi: float, why: str) -> None:
        """The column mapped to `ckey` must span [lo, hi] (file units) - otherwise the map would be clipped."""
        values = self.column(ckey)
        tol = REL_TOL * max(1.0, abs(lo), abs(hi))
        if values.min() > lo + tol or values.max() < hi - tol:
            raise self.error(f"the axis spans {values.min():g}..{values.max():g} but must cover "
                             f"{lo:g}..{hi:g} ({why}); the map would be clipped", None, ckey)

    def check_sign(self, ckey: str, sign: int, what: str) -> None:
        """Every value of the column mapped to `ckey` must be >= 0 (`sign` 1) or <= 0 (`sign` -1)."""
        bad = np.flatnonzero(sign * self.column(ckey) < 0)
        if bad.size:
            value = self.column(ckey)[bad[0]]
            raise self.error(f"{what} must be {'>=' if sign > 0 else '<='} 0, got {value:g}", bad[0], ckey)
