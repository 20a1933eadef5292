"""Schema of the vehicle YAML format: allowed keys, value types and physical ranges.

The schema is a tree of :class:`Section` objects whose leaves are
:class:`Number`, :class:`NumberList`, :class:`Flag`, :class:`Choice`,
:class:`Text` and :class:`MapRef` specs.  :func:`validate` checks a parsed YAML tree against it
and reports every problem (one per key) together as
:class:`~emsbench.errors.InputErrors`, each naming the file, the line and the
dotted key.  Cross-field rules (idle below
maximum speed, SoC window, map contents) are checked by the loader.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, NoReturn

from emsbench.errors import InputError
from emsbench.yamltree import ErrorCollector, line_of


class Context:
    """Where a parameter tree came from, for error messages.

    Parameters
    ----------
    source
        The YAML file (shown first in every message).
    lines
        1-based line of every dotted key (and ``key[i]`` list item) in the file.
    overridden
        Dotted keys whose values were replaced by overrides (no file line).
    base_dir
        Folder that relative map file names are resolved against.
    """

    def __init__(self, source: str, lines: dict[str, int] | None = None,
                 overridden: set[str] | frozenset[str] = frozenset(), base_dir=None) -> None:
        self.source = source
        self.lines = lines or {}
        self.overridden = set(overridden)
        self.base_dir = base_dir

    @staticmethod
    def _prefixes(key: str) -> list[str]:
        cuts = [i for i, c in enumerate(key) if c in ".["] + [len(key)]
        return [key[:i] for i in cuts if i > 0]

    def is_overridden(self, key: str) -> bool:
        return any(p in self.overridden for p in self._prefixes(key))

    def line(self, key: str) -> int | None:
        """Line of `key`, else of its closest parent present in the file."""
        if self.is_overridden(key):
            return None
        return line_of(self.lines, key)

    def error(self, key: str, message: str) -> NoReturn:
        """Raise an :class:`InputError` about `key` (a dotted key, "" for the whole file)."""
        if key and self.is_overridden(key):
            message += " (value set by override)"
        raise InputError(message, source=self.source, line=self.line(key), field=key or None)


@dataclass(frozen=True)
class Number:
    """A finite real number in a range; ``lo_open``/``hi_open`` exclude the bound."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    optional: bool = False
    default: float | None = None

    def describe(self) -> str:
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        return "a number" + (" " + " and ".join(parts) if parts else "")


@dataclass(frozen=True)
class NumberList:
    """A non-empty list of numbers, each satisfying ``item``."""

    item: Number
    optional: bool = False
    default: Any = None


@dataclass(frozen=True)
class Flag:
    """``true`` or ``false``."""

    optional: bool = False
    default: bool | None = None


@dataclass(frozen=True)
class Text:
    """A string (``nonempty``: at least one non-blank character)."""

    nonempty: bool = False
    optional: bool = False
    default: str | None = None


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of words (``options``)."""

    options: tuple[str, ...]
    optional: bool = False
    default: str | None = None


@dataclass(frozen=True)
class MapRef:
    """Reference to a map CSV: ``{file: <path>, <column key>: <CSV column name>, ...}``."""

    columns: tuple[str, ...]
    optional: bool = False
    default: Any = None

    @property
    def keys(self) -> tuple[str, ...]:
        return ("file", *self.columns)


@dataclass(frozen=True)
class Section:
    """A mapping with a fixed set of keys; optional sections may be absent or ``null``."""

    fields: dict[str, Any] = field(default_factory=dict)
    optional: bool = False
    default: Any = None


POSITIVE = Number(lo=0.0, lo_open=True)
NON_NEGATIVE = Number(lo=0.0)
EFFICIENCY = Number(lo=0.0, hi=1.0, lo_open=True)
FRACTION = Number(lo=0.0, hi=1.0)
#: a temperature [degC], above absolute zero
CELSIUS = Number(lo=-273.15, lo_open=True)

_MACHINE_MAPS = {
    "efficiency_map": MapRef(("speed_rpm", "torque_nm", "electrical_power_w"), optional=True),
    "efficiency_table": MapRef(("speed_rpm", "torque_nm", "efficiency"), optional=True),
    "torque_limits": MapRef(("speed_rpm", "max_torque_nm", "min_torque_nm")),
    "max_speed_rpm": POSITIVE,
    "inertia_kgm2": NON_NEGATIVE,
}
_RATIO = Number(lo=0.0, lo_open=True, optional=True, default=1.0)
_SYNC = {
    "sync_efficiency": Number(lo=0.0, hi=1.0, optional=True),
    "sync_step_s": Number(lo=0.0, lo_open=True, optional=True, default=1e-3),
}

#: the machine sections by position (``isg`` and ``rear`` are the thesis's names for ``p1`` and ``p4``)
MACHINE_SECTIONS = {
    "p0": Section({**_MACHINE_MAPS, "pulley_ratio": POSITIVE, "belt_efficiency": EFFICIENCY}, optional=True),
    "p1": Section({**_MACHINE_MAPS, "ratio": _RATIO}, optional=True),
    "p2": Section({**_MACHINE_MAPS, "ratio": _RATIO}, optional=True),
    "p3": Section({**_MACHINE_MAPS, "ratio": POSITIVE, "efficiency": EFFICIENCY,
                   "decouplable": Flag(optional=True, default=False), **_SYNC}, optional=True),
    "p4": Section({**_MACHINE_MAPS, "reduction_ratio": POSITIVE, "reduction_efficiency": EFFICIENCY,
                   "reduction_inertia_kgm2": Number(lo=0.0, optional=True, default=0.0),
                   "decouplable": Flag(optional=True, default=True), **_SYNC}, optional=True),
}
#: the thesis's names of the P1 and P4 sections
SECTION_ALIASES = {"isg": "p1", "rear": "p4"}

#: the machines of a power-split and of a series hybrid
LEVER_MACHINES = {
    "mg1": Section(dict(_MACHINE_MAPS), optional=True),
    "mg2": Section(dict(_MACHINE_MAPS), optional=True),
    "generator": Section(dict(_MACHINE_MAPS), optional=True),
    "traction": Section(dict(_MACHINE_MAPS), optional=True),
}
_SPEEDS = NumberList(POSITIVE, optional=True)
_REGEN = Number(lo=0.0, hi=1.0, optional=True, default=1.0)
#: the families' own sections
LEVER_SECTIONS = {
    "power_split": Section({
        "ring_teeth": POSITIVE,
        "sun_teeth": POSITIVE,
        "final_drive_ratio": POSITIVE,
        "final_drive_efficiency": EFFICIENCY,
        "mg2_ratio": _RATIO,
        "engine_speeds_rpm": NumberList(POSITIVE),
        "regen_share": _REGEN,
    }, optional=True),
    "series": Section({
        "reduction_ratio": POSITIVE,
        "reduction_efficiency": EFFICIENCY,
        "generator_ratio": _RATIO,
        "engine_speeds_rpm": _SPEEDS,
        "regen_share": _REGEN,
    }, optional=True),
    "genset": Section({
        "fuel_curve": MapRef(("power_w", "fuel_rate_gps")),
        "speed_rpm": POSITIVE,
        "max_power_w": POSITIVE,
        "inertia_kgm2": NON_NEGATIVE,
        "fuel_lhv_mjpkg": POSITIVE,
        "fuel_density_kgpl": POSITIVE,
    }, optional=True),
}

VEHICLE = Section({
    "name": Text(nonempty=True),
    "description": Text(),
    "topology": Choice(("parallel", "power_split", "series"), optional=True, default="parallel"),
    "chassis": Section({
        "mass_kg": POSITIVE,
        "wheel_radius_m": POSITIVE,
        "drag_coefficient": NON_NEGATIVE,
        "frontal_area_m2": POSITIVE,
        "air_density_kgpm3": POSITIVE,
        "rolling_resistance_cr0": NON_NEGATIVE,
        "rolling_resistance_cr1_spm": NON_NEGATIVE,
        "wheel_inertia_kgm2": NON_NEGATIVE,
        "gravity_mps2": Number(lo=0.0, lo_open=True, optional=True, default=9.81),
    }),
    "engine": Section({
        "fuel_map": MapRef(("speed_rpm", "torque_nm", "fuel_rate_gps"), optional=True),
        "efficiency_curve": MapRef(("torque_nm", "efficiency"), optional=True),
        "efficiency_over_speed": MapRef(("speed_rpm", "efficiency"), optional=True),
        "idle_fuel_rate_gps": Number(lo=0.0, optional=True),
        "full_load": MapRef(("speed_rpm", "max_torque_nm", "drag_torque_nm")),
        "full_load_torque": Choice(("brake", "indicated"), optional=True, default="brake"),
        "idle_speed_rpm": POSITIVE,
        "max_speed_rpm": POSITIVE,
        "inertia_kgm2": NON_NEGATIVE,
        "fuel_lhv_mjpkg": POSITIVE,
        "fuel_density_kgpl": POSITIVE,
        "thermal": Section({
            "heat_capacity_jpk": POSITIVE,
            "convection_length_m": POSITIVE,
            "htc_wpm2k": NON_NEGATIVE,
            "radiator_effectiveness": NON_NEGATIVE,
            "heat_share_to_block": FRACTION,
            "thermostat_opens_c": CELSIUS,
            "thermostat_span_c": POSITIVE,
            "efficiency_offset_c": CELSIUS,
            "efficiency_lag_c": POSITIVE,
            "efficiency_minimum": EFFICIENCY,
            "max_temperature_c": Number(lo=-273.15, lo_open=True, optional=True, default=130.0),
        }, optional=True),
        "emissions": Section({
            "engine_out": MapRef(("speed_rpm", "torque_nm", "hc_gps", "co_gps", "nox_gps")),
            "exhaust_heat_share": NumberList(FRACTION),
            "air_fuel_ratio": POSITIVE,
            "exhaust_cp_jpgk": POSITIVE,
            "catalyst": Section({
                "conversion": MapRef(("temperature_c", "hc", "co", "nox")),
                "heat_capacity_jpk": POSITIVE,
                "conductance_wpk": NON_NEGATIVE,
                "warm_c": Number(lo=-273.15, lo_open=True, optional=True, default=550.0),
            }),
        }, optional=True),
    }, optional=True),
    "isg": MACHINE_SECTIONS["p1"],
    **MACHINE_SECTIONS,
    "rear": MACHINE_SECTIONS["p4"],
    "k0_clutch": Flag(optional=True, default=False),
    "gearbox": Section({
        "ratios": NumberList(POSITIVE),
        "final_drive_ratio": POSITIVE,
        "efficiency": EFFICIENCY,
        "spin_loss_nm": NON_NEGATIVE,
        "inertia_kgm2": NON_NEGATIVE,
        "launch_slip": Flag(optional=True, default=True),
    }, optional=True),
    **LEVER_MACHINES,
    **LEVER_SECTIONS,
    "battery": Section({
        "table": MapRef(("soc", "ocv_v", "r_discharge_ohm", "r_charge_ohm")),
        "capacity_ah": POSITIVE,
        "coulombic_efficiency": EFFICIENCY,
        "discharge_power_max_w": POSITIVE,
        "charge_power_max_w": POSITIVE,
        "discharge_current_max_a": POSITIVE,
        "charge_current_max_a": POSITIVE,
        "voltage_min_v": NON_NEGATIVE,
        "voltage_max_v": POSITIVE,
        "soc_min": FRACTION,
        "soc_max": FRACTION,
        "wear": Section({
            "model": Choice(("none", "wang2011", "ah_throughput")),
            "cells_in_parallel": Number(lo=1.0, optional=True, default=1.0),
            "temperature_c": Number(lo=-273.15, lo_open=True, optional=True, default=25.0),
            "end_of_life_loss_pct": Number(lo=0.0, hi=100.0, lo_open=True, hi_open=True, optional=True,
                                           default=20.0),
            "activation_energy_jpmol": Number(lo=0.0, lo_open=True, optional=True, default=31700.0),
            "c_rate_energy_jpmol": Number(lo=0.0, optional=True, default=370.3),
            "exponent": Number(lo=0.0, hi=1.0, lo_open=True, optional=True, default=0.55),
            "factor_c_rates": NumberList(NON_NEGATIVE, optional=True),
            "factors": NumberList(POSITIVE, optional=True),
            "reference_cell_ah": Number(lo=0.0, lo_open=True, optional=True, default=2.0),
            "life_ah": Number(lo=0.0, lo_open=True, optional=True),
        }, optional=True),
        "thermal": Section({
            "heat_capacity_jpk": POSITIVE,
            "conductance_wpk": NON_NEGATIVE,
            "fan_conductance_wpk": NON_NEGATIVE,
            "fan_on_c": CELSIUS,
            "resistance_factor": Section({
                "temperature_c": NumberList(CELSIUS),
                "factor": NumberList(POSITIVE),
            }),
            "min_temperature_c": CELSIUS,
            "max_temperature_c": CELSIUS,
        }, optional=True),
    }),
    "auxiliary": Section({"power_w": NON_NEGATIVE}),
    "transitions": Section({
        "ice_start_fuel_g": NON_NEGATIVE,
        "ice_start_energy_j": NON_NEGATIVE,
        "downshift_fuel_g_per_gear": NON_NEGATIVE,
        "shaft_kinetic_energy": Choice(("charged", "ignored"), optional=True, default="charged"),
    }),
    "strategy_defaults": Section({"equivalence_factor": POSITIVE}),
})


def allowed_keys(parts: list[str] | tuple[str, ...], spec: Section = VEHICLE) -> tuple[str, ...] | None:
    """Keys allowed inside the section (or map reference) at path `parts`; ``None`` if it is no section."""
    for part in parts:
        if not isinstance(spec, Section) or part not in spec.fields:
            return None
        spec = spec.fields[part]
    if isinstance(spec, Section):
        return tuple(spec.fields)
    if isinstance(spec, MapRef):
        return spec.keys
    return None


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def _shown(value: Any) -> str:
    kind = {str: "text", list: "a list", tuple: "a list", dict: "a mapping", bool: "a boolean"}
    if value is None:
        return "an empty value"
    text = repr(value)
    text = text if len(text) <= 40 else text[:37] + "..."
    return f"{kind.get(type(value), type(value).__name__)} {text}"


def validate(value: Any, spec: Any, key: str, ctx: Context) -> Any:
    """Check `value` against `spec`; return it with numbers as floats and defaults filled in.

    Raises
    ------
    InputError
        On unknown or missing keys, wrong types, non-finite numbers and values out of range.
    """
    if isinstance(spec, Section):
        if not isinstance(value, dict):
            what = "the file" if not key else "this section"
            ctx.error(key, f"{what} must be a mapping with the keys {', '.join(spec.fields)}; "
                           f"got {_shown(value)}")
        # every problem of the section is reported, one per key (a key's own sub-tree stops at its first)
        problems = ErrorCollector(ctx.source)
        for name in value:
            if name not in spec.fields:
                where = f" in '{key}'" if key else ""
                try:
                    ctx.error(_join(key, str(name)), f"unknown key '{name}'; allowed keys{where}: "
                                                     f"{', '.join(spec.fields)}")
                except InputError as exc:
                    problems.add_error(exc)
        out = {}
        for name, sub in spec.fields.items():
            sub_key = _join(key, name)
            absent = name not in value or (value[name] is None and isinstance(sub, (Section, MapRef)))
            try:
                if absent:
                    if not sub.optional:
                        ctx.error(sub_key, f"missing required key '{name}'")
                    out[name] = sub.default
                else:
                    out[name] = validate(value[name], sub, sub_key, ctx)
            except InputError as exc:
                problems.add_error(exc)
        problems.raise_if_any()
        return out
    if isinstance(spec, MapRef):
        if not isinstance(value, dict):
            ctx.error(key, f"must be a map reference {{{', '.join(k + ': ...' for k in spec.keys)}}}; "
                           f"got {_shown(value)}")
        for name in value:
            if name not in spec.keys:
                ctx.error(_join(key, str(name)), f"unknown key '{name}'; allowed keys: {', '.join(spec.keys)}")
        for name in spec.keys:
            if name not in value:
                ctx.error(_join(key, name), f"missing required key '{name}'")
            if not isinstance(value[name], str) or not value[name].strip():
                what = "file name" if name == "file" else "CSV column name"
                ctx.error(_join(key, name), f"must be a {what} (text); got {_shown(value[name])}")
        return {name: value[name] for name in spec.keys}
    if isinstance(spec, Number):
        return _number(value, spec, key, ctx)
    if isinstance(spec, NumberList):
        if not isinstance(value, (list, tuple)) or not value:
            ctx.error(key, f"must be a non-empty list of numbers; got {_shown(value)}")
        return tuple(_number(v, spec.item, f"{key}[{i}]", ctx) for i, v in enumerate(value))
    if isinstance(spec, Flag):
        if not isinstance(value, bool):
            ctx.error(key, f"must be true or false; got {_shown(value)}")
        return value
    if isinstance(spec, Choice):
        if not isinstance(value, str) or value not in spec.options:
            ctx.error(key, f"must be one of {', '.join(spec.options)}; got {_shown(value)}")
        return value
    if isinstance(spec, Text):
        if not isinstance(value, str) or (spec.nonempty and not value.strip()):
            ctx.error(key, f"must be {'non-empty ' if spec.nonempty else ''}text; got {_shown(value)}")
        return value
    raise TypeError(f"unknown schema spec {spec!r}")  # pragma: no cover - programming error


def _number(value: Any, spec: Number, key: str, ctx: Context) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        ctx.error(key, f"must be {spec.describe()}; got {_shown(value)}")
    try:
        x = float(value)
    except (OverflowError, ValueError):
        ctx.error(key, f"must be {spec.describe()}; {value!r} is out of the floating-point range")
    if not math.isfinite(x):
        ctx.error(key, f"must be a finite number; got {x!r}")
    too_low = spec.lo is not None and (x <= spec.lo if spec.lo_open else x < spec.lo)
    too_high = spec.hi is not None and (x >= spec.hi if spec.hi_open else x > spec.hi)
    if too_low or too_high:
        ctx.error(key, f"must be {spec.describe()}; got {x:g}")
    return x
