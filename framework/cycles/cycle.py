"""Drive cycles: the :class:`Cycle` container, the CSV reader and the built-in cycles.

A cycle is a speed trace v(t) sampled at strictly increasing times, with an
optional road grade and an optional prescribed gear per sample.  The CSV
format is described in :func:`load_cycle_csv`; the shipped cycles and their
provenance are listed in ``data/PROVENANCE.md``.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass
from importlib import resources
from os import PathLike

import numpy as np

from emsbench.errors import InputError

KMH_PER_MPS = 3.6
MAX_GEAR = 99  # sanity bound for a gear number read from a file

TIME_COLUMN = "time_s"
SPEED_COLUMNS = {"speed_kmh": KMH_PER_MPS, "speed_kph": KMH_PER_MPS, "speed_mps": 1.0}  # divisor to m/s
OPTIONAL_COLUMNS = ("grade_pct", "altitude_m", "gear")
ALLOWED_COLUMNS = (TIME_COLUMN, *SPEED_COLUMNS, *OPTIONAL_COLUMNS)

_DATA_PACKAGE = "emsbench.cycles"
_DATA_DIR = "data"


def _frozen_array(values, dtype, what: str, source: str) -> np.ndarray:
    try:
        arr = np.array(values, dtype=dtype)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{what} cannot be read as {np.dtype(dtype).name}: {exc}",
                         source=source) from None
    if arr.ndim != 1:
        raise InputError(f"{what} must be one-dimensional, got shape {arr.shape}", source=source)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Cycle:
    """A drive cycle: speed over time, optionally with grade and prescribed gears.

    Parameters
    ----------
    name
        Short name of the cycle.
    time_s
        Sample times [s], strictly increasing (the first need not be 0).
    speed_mps
        Vehicle speed at the sample times [m/s], finite and non-negative.
    grade_rad
        Road inclination angle at each sample [rad]; ``None`` means flat.
    gear
        Gear engaged during the interval starting at each sample (0 = neutral);
        ``None`` leaves the gear free.
    source
        Where the cycle came from: a file path, ``"builtin:<name>"`` or a route spec.

    Raises
    ------
    InputError
        If the arrays are inconsistent or violate the conditions above.
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    grade_rad: np.ndarray | None = None
    gear: np.ndarray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or self.name
        t = _frozen_array(self.time_s, np.float64, "time_s", src)
        v = _frozen_array(self.speed_mps, np.float64, "speed_mps", src)
        if t.size < 2:
            raise InputError(f"a cycle needs at least two samples, got {t.size}", source=src)
        if v.shape != t.shape:
            raise InputError(f"speed_mps has {v.size} samples but time_s has {t.size}", source=src)
        if not np.all(np.isfinite(t)):
            raise InputError("time_s contains non-finite values", source=src)
        with np.errstate(over="ignore"):
            increasing = np.diff(t) > 0
        if not np.all(increasing):
            k = int(np.argmax(~increasing)) + 1
            raise InputError(f"time_s must be strictly increasing (sample {k})", source=src)
        if not (np.all(np.isfinite(v)) and np.all(v >= 0)):
            raise InputError("speed_mps must be finite and non-negative", source=src)
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "speed_mps", v)
        if self.grade_rad is not None:
            g = _frozen_array(self.grade_rad, np.float64, "grade_rad", src)
            if g.shape != t.shape or not np.all(np.isfinite(g)) or np.any(np.abs(g) >= np.pi / 2):
                raise InputError("grade_rad must be finite angles in (-pi/2, pi/2), one per sample",
                                 source=src)
            object.__setattr__(self, "grade_rad", g)
        if self.gear is not None:
            raw = np.asarray(self.gear)
            if raw.dtype.kind not in "iub" and not (
                    raw.dtype.kind == "f" and np.all(np.isfinite(raw)) and np.all(raw == np.round(raw))):
                raise InputError("gear must be integers", source=src)
            gr = _frozen_array(raw, np.int64, "gear", src)
            if gr.shape != t.shape or np.any(gr < 0):
                raise InputError("gear must be non-negative integers, one per sample", source=src)
            object.__setattr__(self, "gear", gr)

    @property
    def duration_s(self) -> float:
        """Last sample time minus first sample time [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def distance_m(self) -> float:
        """Distance [m], trapezoidal integral of v(t)."""
        return float(np.trapezoid(self.speed_mps, self.time_s))

    @property
    def max_speed_mps(self) -> float:
        """Highest sample speed [m/s]."""
        return float(np.max(self.speed_mps))

    @property
    def mean_speed_mps(self) -> float:
        """Distance divided by duration [m/s]."""
        return self.distance_m / self.duration_s

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.size)


# ---------------------------------------------------------------------------
# CSV reader
# ---------------------------------------------------------------------------

def _parse_float(cell: str, src: str, line: int, col: str) -> float:
    if cell == "":
        raise InputError("empty cell, expected a number", source=src, line=line, field=col)
    try:
        x = float(cell)
    except ValueError:
        raise InputError(f"not a number: {cell[:40]!r}", source=src, line=line, field=col) from None
    if not math.isfinite(x):
        raise InputError(f"value must be finite, got {cell[:40]!r}", source=src, line=line, field=col)
    return x


def _grade_from_altitude(time_s: np.ndarray, speed_mps: np.ndarray, altitude_m: np.ndarray,
                         lines: list[int], src: str) -> np.ndarray:
    """Road angle per sample from the altitude profile.

    The slope dh/ds is a central difference over the travelled distance s
    (one-sided at the ends); s is measured along the road, so the angle is
    ``arcsin(dh/ds)``.  Samples where the car does not move over the
    difference stencil take the grade of the nearest moving sample (all zero
    if the car never moves).
    """
    with np.errstate(all="ignore"):
        s = np.concatenate(([0.0], np.cumsum(np.diff(time_s) * (speed_mps[1:] + speed_mps[:-1]) / 2)))
        hi = np.minimum(np.arange(s.size) + 1, s.size - 1)
        lo = np.maximum(np.arange(s.size) - 1, 0)
        ds = s[hi] - s[lo]
        dh = altitude_m[hi] - altitude_m[lo]
        moving = ds > 1e-9
        slope = np.where(moving, dh / np.where(moving, ds, 1.0), 0.0)
    bad = moving & ~(np.abs(slope) < 1.0)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InputError("altitude changes by more than the distance travelled",
                         source=src, line=lines[k], field="altitude_m")
    grade = np.arcsin(slope)
    idx = np.flatnonzero(moving)
    if idx.size == 0:
        return np.zeros_like(time_s)
    pos = np.searchsorted(idx, np.arange(s.size))
    left = idx[np.clip(pos - 1, 0, idx.size - 1)]
    right = idx[np.clip(pos, 0, idx.size - 1)]
    with np.errstate(all="ignore"):
        use_right = np.abs(time_s[right] - time_s) < np.abs(time_s - time_s[left])
    nearest = np.where(use_right, right, left)
    return np.where(moving, grade, grade[nearest])


def load_cycle_csv(path: str | PathLike, name: str | None = None) -> Cycle:
    """Read a drive cycle from a CSV file.

    Format: the first non-comment line is the header; lines starting with
    ``#`` and blank lines are ignored.  Columns:

    - ``time_s`` (required), strictly increasing;
    - exactly one of ``speed_kmh`` / ``speed_kph`` [km/h] or ``speed_mps`` [m/s],
      finite and non-negative;
    - optional ``grade_pct`` [%] (angle = atan(pct/100)) *or* ``altitude_m`` [m]
      (angle from the central difference of altitude over distance), not both;
    - optional ``gear``, non-negative integers, the gear engaged during the
      interval starting at that row (0 = neutral).

    Parameters
    ----------
    path
        CSV file.
    name
        Cycle name; defaults to the file stem.

    Returns
    -------
    Cycle
        With ``source`` set to ``str(path)``.

    Raises
    ------
    InputError
        For a missing or unreadable file and any format violation; the
        message names the file, the 1-based line and the column.
    """
    p = pathlib.Path(path)
    src = str(path)
    header, header_line, rows = _csv_rows(read_text(p, src), src)
    cols = _checked_header(header, header_line, src)
    if len(rows) < 2:
        raise InputError(f"a cycle needs at least two samples, got {len(rows)}", source=src)
    data = _parse_table(header, cols, rows, src)
    lines = [ln for ln, _ in rows]
    name_of = dict(zip(cols, header))
    t = data[TIME_COLUMN]
    _check_increasing(t, lines, src, name_of[TIME_COLUMN])
    sc = next(c for c in cols if c in SPEED_COLUMNS)
    neg = data[sc] < 0
    if np.any(neg):
        k = int(np.argmax(neg))
        raise InputError(f"speed must be non-negative, got {data[sc][k]:g}",
                         source=src, line=lines[k], field=name_of[sc])
    v = data[sc] / SPEED_COLUMNS[sc]

    grade = None
    if "grade_pct" in data:
        grade = np.arctan(data["grade_pct"] / 100.0)
        steep = ~(np.abs(grade) < np.pi / 2)
        if np.any(steep):
            k = int(np.argmax(steep))
            raise InputError("grade too steep", source=src, line=lines[k], field=name_of["grade_pct"])
    elif "altitude_m" in data:
        grade = _grade_from_altitude(t, v, data["altitude_m"], lines, src)
    gear = _gear_column(data["gear"], lines, src, name_of["gear"]) if "gear" in data else None
    return Cycle(name=p.stem if name is None else name, time_s=t, speed_mps=v,
                 grade_rad=grade, gear=gear, source=src)


def read_text(p: pathlib.Path, src: str, what: str = "cycle file") -> str:
    """The text of a cycle or track file (UTF-8, an optional byte-order mark dropped); errors name `what`."""
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} not found", source=src) from None
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", source=src) from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=src) from None


def _csv_rows(text: str, src: str) -> tuple[list[str], int, list[tuple[int, list[str]]]]:
    """(header cells, header line, [(line, cells)] of the data rows); comments and blank lines skipped."""
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(text.split("\n"), start=1):
        line = line.rstrip("\r").strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header, header_line = cells, lineno
        else:
            rows.append((lineno, cells))
    if header is None:
        raise InputError("empty cycle file (no header line)", source=src)
    return header, header_line, rows


def _checked_header(header: list[str], header_line: int, src: str) -> list[str]:
    """The lower-cased column names, checked: known, unique, time and exactly one speed, one grade source."""
    cols = [c.lower() for c in header]
    allowed = ", ".join(ALLOWED_COLUMNS)
    seen: set[str] = set()
    for orig, c in zip(header, cols):
        if c in seen:
            raise InputError("duplicate column name", source=src, line=header_line, field=orig)
        seen.add(c)
        if c not in ALLOWED_COLUMNS:
            raise InputError(f"unknown column; allowed columns are: {allowed}",
                             source=src, line=header_line, field=orig)
    if TIME_COLUMN not in seen:
        raise InputError(f"missing required column '{TIME_COLUMN}'", source=src, line=header_line)
    speed_cols = [c for c in cols if c in SPEED_COLUMNS]
    if len(speed_cols) != 1:
        raise InputError(f"need exactly one speed column ({', '.join(SPEED_COLUMNS)}), "
                         f"got {len(speed_cols)}", source=src, line=header_line)
    if "grade_pct" in seen and "altitude_m" in seen:
        raise InputError("give either 'grade_pct' or 'altitude_m', not both",
                         source=src, line=header_line)
    return cols


def _parse_table(header: list[str], cols: list[str], rows: list[tuple[int, list[str]]],
                 src: str) -> dict[str, np.ndarray]:
    """Column name -> float values; every row must have one finite number per column."""
    data = {c: np.empty(len(rows)) for c in cols}
    for i, (lineno, cells) in enumerate(rows):
        if len(cells) != len(cols):
            raise InputError(f"expected {len(cols)} cells, got {len(cells)}", source=src, line=lineno)
        for orig, c, cell in zip(header, cols, cells):
            data[c][i] = _parse_float(cell, src, lineno, orig)
    return data


def _check_increasing(t: np.ndarray, lines: list[int], src: str, field: str) -> None:
    with np.errstate(over="ignore"):
        bad = ~(np.diff(t) > 0)
    if np.any(bad):
        k = int(np.argmax(bad)) + 1
        raise InputError(f"time must be strictly increasing ({t[k]:g} after {t[k - 1]:g})",
                         source=src, line=lines[k], field=field)


def _gear_column(g: np.ndarray, lines: list[int], src: str, field: str) -> np.ndarray:
    """The prescribed gears as integers 0..MAX_GEAR (0 = neutral)."""
    bad = ~((g >= 0) & (g <= MAX_GEAR) & (g == np.round(g)))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InputError(f"gear must be an integer 0..{MAX_GEAR}, got {g[k]:g}",
                         source=src, line=lines[k], field=field)
    return g.astype(np.int64)


def write_cycle_csv(cycle: Cycle, path: str | PathLike, comments: list[str] | tuple[str, ...] = ()) -> pathlib.Path:
    """Write `cycle` as a CSV that :func:`load_cycle_csv` reads back.

    Columns ``time_s``, ``speed_kmh`` (3 decimals, 1 mm/s) and ``grade_pct`` (100 tan(angle),
    3 decimals; 0 for a flat cycle), and ``gear`` when the cycle prescribes one; `comments` go
    first, each as a ``#`` line.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    p = pathlib.Path(path)
    grade = np.zeros(cycle.n_samples) if cycle.grade_rad is None else np.tan(cycle.grade_rad) * 100.0
    head = [f"# {c}".rstrip() for text in comments for c in str(text).splitlines()]
    cols = ["time_s", "speed_kmh", "grade_pct"] + (["gear"] if cycle.gear is not None else [])
    rows = []
    for k in range(cycle.n_samples):
        row = f"{cycle.time_s[k]:.6g},{cycle.speed_mps[k] * KMH_PER_MPS:.3f},{grade[k]:.3f}"
        rows.append(row + (f",{cycle.gear[k]}" if cycle.gear is not None else ""))
    try:
        p.write_text("\n".join(head + [",".join(cols)] + rows) + "\n", encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write cycle file: {exc.strerror or exc}", source=str(p)) from None
    return p


# ---------------------------------------------------------------------------
# Built-in cycles
# ---------------------------------------------------------------------------

def _data_dir():
    return resources.files(_DATA_PACKAGE).joinpath(_DATA_DIR)


def builtin_cycle_names() -> list[str]:
    """Names (file stems) of the shipped cycles, sorted."""
    return sorted(f.name[:-4] for f in _data_dir().iterdir() if f.name.endswith(".csv"))


def builtin_cycle_path(name: str) -> pathlib.Path:
    """Path of the shipped CSV file of cycle `name`.

    Raises
    ------
    InputError
        If `name` is not a built-in cycle; the message lists the known names.
    """
    names = builtin_cycle_names()
    if name not in names:
        raise InputError(f"unknown built-in cycle; known cycles: {', '.join(names)}", field=str(name))
    return pathlib.Path(str(_data_dir().joinpath(f"{name}.csv")))


def load_builtin_cycle(name: str) -> Cycle:
    """Load a shipped cycle; its ``source`` is ``"builtin:<name>"``."""
    c = load_cycle_csv(builtin_cycle_path(name), name=name)
    return Cycle(name=c.name, time_s=c.time_s, speed_mps=c.speed_mps, grade_rad=c.grade_rad,
                 gear=c.gear, source=f"builtin:{name}")


def cycle_stats(cycle: Cycle) -> dict:
    """Summary figures of a cycle (distance in km, speeds in km/h)."""
    return {
        "name": cycle.name,
        "duration_s": cycle.duration_s,
        "distance_km": cycle.distance_m / 1000.0,
        "max_speed_kmh": cycle.max_speed_mps * KMH_PER_MPS,
        "mean_speed_kmh": cycle.mean_speed_mps * KMH_PER_MPS,
        "samples": cycle.n_samples,
        "has_grade": cycle.grade_rad is not None,
        "has_gear": cycle.gear is not None,
        "source": cycle.source,
    }
