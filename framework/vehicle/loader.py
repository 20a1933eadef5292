"""Read a vehicle parameter set: a YAML file plus map CSVs -> :class:`~emsbench.vehicle.params.Vehicle`.

File format
-----------
A vehicle YAML file has the top-level keys ``name, description, chassis,
engine, gearbox, battery, auxiliary, transitions, strategy_defaults``, one
section per electric machine named by its position -- ``p0`` (belt on the
crankshaft), ``p1`` (on the crankshaft; ``isg`` is the thesis's name),
``p2`` (on the gearbox input), ``p3`` (on the gearbox output), ``p4`` (the
other axle; ``rear``) -- at most one upstream (P0-P2) and one downstream
(P3/P4) of the gearbox, and optionally ``k0_clutch: true`` between the
engine and a P2 machine.  The allowed keys of every section are listed in
:mod:`emsbench.vehicle.schema` (shipped examples: ``data/spa_t8.yaml``,
``data/parallel_p1.yaml``, ``data/p2_phev.yaml``, ``data/dpm_hev.yaml``).  Every scalar key carries
its unit in the name; rotational speeds are given in rpm (``*_rpm``) and
converted to rad/s, the fuel heating value in MJ/kg (to J/kg).  An optional
section given as ``null`` counts as absent.

Maps are CSV files in long format (one row per point, ``#`` lines are
comments) referenced relative to the YAML file's folder with a column
mapping, so that source files can be used unchanged::

    fuel_map: {file: maps/engine.csv, speed_rpm: speed_rpm, torque_nm: torque_Nm, fuel_rate_gps: fuel_rate_g_s}

1-D curves need strictly increasing axis values; 2-D maps must hold every
(speed, torque) pair of a rectangular grid exactly once.  Instead of
``fuel_map`` an engine may give ``efficiency_curve: {file, torque_nm,
efficiency}`` and ``idle_fuel_rate_gps``; the fuel map is then
``idle_fuel_rate_gps + T omega / (eta(T) LHV)`` on a 41 x 41 grid (speed from
idle to maximum, torque from 0 to the full-load maximum); or
``efficiency_over_speed: {file, speed_rpm, efficiency}``, the efficiency of
the indicated work (brake torque plus drag), evaluated exactly.  A machine
gives ``efficiency_map`` (electrical power over speed and torque) or
``efficiency_table`` (efficiency over speed and |torque|).

Every problem is an :class:`~emsbench.errors.InputError` naming the file,
the line and the dotted key (or, for map contents, the CSV file, its line
and column).
"""

from __future__ import annotations

import copy
import math
import pathlib
from collections.abc import Mapping
from importlib import resources
from os import PathLike
from typing import Any

import numpy as np

from emsbench.errors import InputError
from emsbench.vehicle import lever_loader, schema
from emsbench.vehicle.map_files import REL_TOL, MapFile
from emsbench.vehicle.maps import Map1D, Map2D
from emsbench.vehicle.params import (
    Battery,
    BeltDriven,
    Chassis,
    EfficiencyTable,
    ElectricMachine,
    Engine,
    Gearbox,
    RearDrive,
    Transitions,
    Vehicle,
)
from emsbench.vehicle.schema import Context
from emsbench.vehicle.state_loader import battery_thermal, battery_wear, engine_emissions, engine_thermal
from emsbench.yamltree import read_yaml_tree

RADPS_PER_RPM = math.pi / 30.0
JPKG_PER_MJPKG = 1.0e6
G_PER_KG = 1.0e3
FUEL_GRID_POINTS = 41  # per axis of a fuel map built from an efficiency curve

_DATA_PACKAGE = "emsbench.vehicle"
_DATA_DIR = "data"


def read_vehicle_tree(path: str | PathLike) -> tuple[dict, dict[str, int]]:
    """Parse a vehicle YAML file into a plain tree and the line of every dotted key (see :func:`read_yaml_tree`)."""
    tree, lines, _ = read_yaml_tree(path, "vehicle")
    return tree, lines


# ---------------------------------------------------------------------------
# Overrides
# ---------------------------------------------------------------------------

def apply_overrides(tree: dict, overrides: Mapping[str, Any], source: str) -> dict:
    """Return a copy of `tree` with dotted-key `overrides` applied (`tree` is not changed).

    Parameters
    ----------
    tree
        A vehicle parameter tree as read from YAML.
    overrides
        ``{"battery.capacity_ah": 40, "gearbox.ratios": [...], "rear": None, ...}``.
        A key must name an entry that is in `tree` or allowed by the schema at
        that place; whole sections and lists are replaced, ``None`` removes an
        optional section.
    source
        Shown in error messages (usually the YAML file).

    Raises
    ------
    InputError
        If a key path is unknown.
    """
    new = copy.deepcopy(tree)
    if not isinstance(new, dict):
        raise InputError("cannot apply overrides: the parameter tree is not a mapping", source=source)
    for key, value in overrides.items():
        if not isinstance(key, str) or not all(key.split(".")):
            raise InputError("override keys must be dotted key names such as 'battery.capacity_ah'",
                             source=source, field=str(key))
        parts = key.split(".")
        node = new
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if not isinstance(child, dict):
                section = ".".join(parts[:i + 1])
                state = "not a section" if part in node else "not present in this vehicle"
                raise InputError(f"unknown override key: '{section}' is {state}", source=source, field=key)
            node = child
        leaf = parts[-1]
        allowed = schema.allowed_keys(parts[:-1]) or ()
        if leaf not in node and leaf not in allowed:
            known = sorted(set(node) | set(allowed))
            raise InputError(f"unknown override key; allowed keys here: {', '.join(known)}",
                             source=source, field=key)
        node[leaf] = copy.deepcopy(value)
    return new


# ---------------------------------------------------------------------------
# Components
# ---------------------------------------------------------------------------

def _engine(ctx: Context, e: dict) -> Engine:
    idle_rpm, max_rpm = e["idle_speed_rpm"], e["max_speed_rpm"]
    if max_rpm <= idle_rpm:
        ctx.error("engine.max_speed_rpm", f"must be above idle_speed_rpm ({idle_rpm:g}); got {max_rpm:g}")
    lhv_jpkg = e["fuel_lhv_mjpkg"] * JPKG_PER_MJPKG
    fl = MapFile(ctx, "engine.full_load", e["full_load"])
    max_torque = fl.curve("speed_rpm", "max_torque_nm", "engine max torque", RADPS_PER_RPM)
    drag_torque = fl.curve("speed_rpm", "drag_torque_nm", "engine drag torque", RADPS_PER_RPM)
    fl.check_sign("max_torque_nm", 1, "the maximum torque curve")
    fl.check_sign("drag_torque_nm", -1, "the drag (closed-throttle) torque")
    fl.check_covers("speed_rpm", idle_rpm, max_rpm, "engine idle to maximum speed")
    if float(max_torque.y.max()) <= 0:
        raise fl.error("the maximum torque curve is zero everywhere", None, "max_torque_nm")
    if e["full_load_torque"] == "indicated":
        # the file's full-load torque is indicated (brake torque + drag): the brake limit is the sum
        max_torque = Map1D(max_torque.x, max_torque.y + drag_torque.y, name="engine max brake torque")
        if np.any(max_torque.y <= drag_torque.y):
            raise fl.error("the indicated full-load torque must exceed the drag torque's magnitude", None,
                           "max_torque_nm")
    t_full_nm = float(max_torque.y.max())
    given = [k for k in ("fuel_map", "efficiency_curve", "efficiency_over_speed") if e[k] is not None]
    if len(given) != 1:
        ctx.error("engine", "give exactly one of 'fuel_map', 'efficiency_curve' or 'efficiency_over_speed'"
                  + (f"; got {', '.join(given)}" if given else ""))
    indicated = None
    if e["idle_fuel_rate_gps"] is not None and e["efficiency_curve"] is None:
        ctx.error("engine.idle_fuel_rate_gps", f"is only used together with 'efficiency_curve', not '{given[0]}'")
    if e["fuel_map"] is not None:
        fm = MapFile(ctx, "engine.fuel_map", e["fuel_map"])
        fuel, _ = fm.grid("speed_rpm", "torque_nm", "fuel_rate_gps", "engine fuel rate", RADPS_PER_RPM)
        fm.check_sign("fuel_rate_gps", 1, "the fuel rate")
        fm.check_covers("speed_rpm", idle_rpm, max_rpm, "engine idle to maximum speed")
        fm.check_covers("torque_nm", 0.0, t_full_nm, "torque 0 to the full-load maximum")
    elif e["efficiency_curve"] is not None:
        if e["idle_fuel_rate_gps"] is None:
            ctx.error("engine.idle_fuel_rate_gps", "missing required key 'idle_fuel_rate_gps' "
                                                   "(needed with 'efficiency_curve')")
        ec = MapFile(ctx, "engine.efficiency_curve", e["efficiency_curve"])
        eta = ec.curve("torque_nm", "efficiency", "engine brake efficiency")
        bad = np.flatnonzero((eta.y <= 0) | (eta.y > 1))
        if bad.size:
            raise ec.error(f"efficiency must be in (0, 1], got {eta.y[bad[0]]:g}", bad[0], "efficiency")
        omega = np.linspace(idle_rpm, max_rpm, FUEL_GRID_POINTS) * RADPS_PER_RPM
        torque = np.linspace(0.0, t_full_nm, FUEL_GRID_POINTS)
        fuel_gps = e["idle_fuel_rate_gps"] + G_PER_KG * np.outer(omega, torque / (eta(torque) * lhv_jpkg))
        fuel = Map2D(omega, torque, fuel_gps, name="engine fuel rate (from efficiency curve)")
    else:
        es = MapFile(ctx, "engine.efficiency_over_speed", e["efficiency_over_speed"])
        indicated = es.curve("speed_rpm", "efficiency", "engine indicated efficiency", RADPS_PER_RPM)
        bad = np.flatnonzero((indicated.y <= 0) | (indicated.y > 1))
        if bad.size:
            raise es.error(f"efficiency must be in (0, 1], got {indicated.y[bad[0]]:g}", bad[0], "efficiency")
        es.check_covers("speed_rpm", idle_rpm, max_rpm, "engine idle to maximum speed")
        # the fuel follows from the efficiency exactly (components.engine_fuel_rate_gps); this table
        # only serves what reads a map (plots), on the speed knots and two torques (linear in torque)
        w = indicated.x
        t_ends = np.array([0.0, t_full_nm])
        fuel = Map2D(w, t_ends, G_PER_KG * (t_ends[None, :] - drag_torque(w)[:, None]) * w[:, None]
                     / (indicated(w)[:, None] * lhv_jpkg), name="engine fuel rate (from efficiency over speed)")
    return Engine(fuel_rate_gps=fuel, max_torque_nm=max_torque, drag_torque_nm=drag_torque,
                  idle_speed_radps=idle_rpm * RADPS_PER_RPM, max_speed_radps=max_rpm * RADPS_PER_RPM,
                  inertia_kgm2=e["inertia_kgm2"], fuel_lhv_jpkg=lhv_jpkg, fuel_density_kgpl=e["fuel_density_kgpl"],
                  indicated_efficiency=indicated, thermal=engine_thermal(ctx, e["thermal"]),
                  emissions=engine_emissions(ctx, e["emissions"], RADPS_PER_RPM))


def _machine(ctx: Context, key: str, m: dict, name: str) -> ElectricMachine:
    max_rpm = m["max_speed_rpm"]
    lim = MapFile(ctx, f"{key}.torque_limits", m["torque_limits"])
    t_max = lim.curve("speed_rpm", "max_torque_nm", f"{name} max torque", RADPS_PER_RPM)
    t_min = lim.curve("speed_rpm", "min_torque_nm", f"{name} min torque", RADPS_PER_RPM)
    lim.check_sign("max_torque_nm", 1, "the maximum (motoring) torque curve")
    lim.check_sign("min_torque_nm", -1, "the minimum (generating) torque curve")
    lim.check_covers("speed_rpm", 0.0, max_rpm, "standstill to max_speed_rpm")
    if (m["efficiency_map"] is None) == (m["efficiency_table"] is None):
        ctx.error(key, "give exactly one of 'efficiency_map' (electrical power) or 'efficiency_table'")
    if m["efficiency_map"] is not None:
        em = MapFile(ctx, f"{key}.efficiency_map", m["efficiency_map"])
        power, rows = em.grid("speed_rpm", "torque_nm", "electrical_power_w", f"{name} electrical power",
                              RADPS_PER_RPM)
    else:
        em = MapFile(ctx, f"{key}.efficiency_table", m["efficiency_table"])
        eta, rows = em.grid("speed_rpm", "torque_nm", "efficiency", f"{name} efficiency", RADPS_PER_RPM)
        bad = np.argwhere((eta.z <= 0) | (eta.z > 1))
        if bad.size:
            i, j = bad[0]
            raise em.error(f"efficiency must be in (0, 1], got {eta.z[i, j]:g}", int(rows[i, j]), "efficiency")
        if eta.y[0] != 0.0:
            raise em.error("the torque axis of an efficiency table is |torque| and must start at 0", None,
                           "torque_nm")
        power = EfficiencyTable(eta.x, eta.y, eta.z, name=f"{name} electrical power (from efficiency)")
    em.check_covers("speed_rpm", 0.0, max_rpm, "standstill to max_speed_rpm")
    lo, hi = float(power.y[0]), float(power.y[-1])
    tol = REL_TOL * max(1.0, abs(lo), abs(hi))
    if t_max.y.max() > hi + tol or t_min.y.min() < lo - tol:
        ctx.error(f"{key}.torque_limits", f"torque limits {t_min.y.min():g}..{t_max.y.max():g} Nm exceed the torque "
                                          f"axis {lo:g}..{hi:g} Nm of the loss map {em.path} (losses would be clipped)")
    if isinstance(power, Map2D):
        mech_w = np.outer(power.x, power.y)
        loss_w = power.z - mech_w
        bad = np.argwhere(loss_w < -REL_TOL * np.abs(mech_w))
        if bad.size:
            i, j = bad[0]
            raise em.error(f"the map creates energy: electrical power {power.z[i, j]:g} W is below the mechanical "
                           f"power {mech_w[i, j]:g} W (loss {loss_w[i, j]:g} W < 0)", int(rows[i, j]),
                           "electrical_power_w")
    return ElectricMachine(name=name, max_torque_nm=t_max, min_torque_nm=t_min,
                           max_speed_radps=max_rpm * RADPS_PER_RPM, inertia_kgm2=m["inertia_kgm2"],
                           electrical_power_w=power)


def _belt_driven(machine: ElectricMachine, efficiency: float) -> ElectricMachine:
    """A P0 machine seen from its pulley: torques through the belt (motoring x eta, generating / eta)."""
    return ElectricMachine(name=machine.name, max_torque_nm=machine.max_torque_nm.scaled(factor_y=efficiency),
                           min_torque_nm=machine.min_torque_nm.scaled(factor_y=1.0 / efficiency),
                           max_speed_radps=machine.max_speed_radps, inertia_kgm2=machine.inertia_kgm2,
                           electrical_power_w=BeltDriven(machine.electrical_power_w, efficiency))


#: positions upstream and downstream of the gearbox
UPSTREAM = ("p0", "p1", "p2")
DOWNSTREAM = ("p3", "p4")


def _sections(p: dict, ctx: Context) -> dict[str, tuple[str, dict]]:
    """Position -> (the file's section key, its values); the thesis's names ``isg``/``rear`` are P1/P4."""
    found: dict[str, tuple[str, dict]] = {}
    for key in ("isg", "p0", "p1", "p2", "p3", "p4", "rear"):
        if p.get(key) is None:
            continue
        pos = schema.SECTION_ALIASES.get(key, key)
        if pos in found:
            ctx.error(key, f"'{key}' and '{found[pos][0]}' both describe the {pos.upper()} machine; give one")
        found[pos] = (key, p[key])
    for group, what in ((UPSTREAM, "upstream of the gearbox (P0, P1 or P2)"),
                        (DOWNSTREAM, "downstream of the gearbox (P3 or P4)")):
        here = [found[g][0] for g in group if g in found]
        if len(here) > 1:
            ctx.error(here[1], f"at most one electric machine {what}; this file gives {' and '.join(here)} "
                               "(the power split has one actuator in each place)")
    if not found:
        ctx.error("", "a hybrid needs at least one electric machine: give one of the sections "
                      "p0, p1 (isg), p2, p3 or p4 (rear)")
    if p["k0_clutch"] and "p2" not in found:
        ctx.error("k0_clutch", "the clutch K0 separates the engine from a P2 machine; this vehicle has no "
                               "P2 machine (a P0 or P1 machine turns with the engine)")
    return found


def _downstream(ctx: Context, key: str, pos: str, d: dict, gearbox: dict) -> RearDrive:
    machine = _machine(ctx, key, d, "erad" if pos == "p4" else "p3")
    if d["decouplable"] and d["sync_efficiency"] is None:
        ctx.error(f"{key}.sync_efficiency", "missing required key 'sync_efficiency' (needed for a decouplable "
                                            "machine: the share of the rotor's kinetic energy recovered or "
                                            "charged when its clutch synchronises)")
    sync = d["sync_efficiency"] if d["sync_efficiency"] is not None else 1.0
    if pos == "p4":
        return RearDrive(machine=machine, reduction_ratio=d["reduction_ratio"],
                         reduction_efficiency=d["reduction_efficiency"],
                         reduction_inertia_kgm2=d["reduction_inertia_kgm2"], sync_efficiency=sync,
                         sync_step_s=d["sync_step_s"], position="P4", decouplable=d["decouplable"])
    # P3: on the gearbox output, which turns at the wheel speed times the final drive
    return RearDrive(machine=machine, reduction_ratio=d["ratio"] * gearbox["final_drive_ratio"],
                     reduction_efficiency=d["efficiency"], reduction_inertia_kgm2=0.0, sync_efficiency=sync,
                     sync_step_s=d["sync_step_s"], position="P3", decouplable=d["decouplable"])


def _battery(ctx: Context, b: dict) -> Battery:
    if b["soc_min"] >= b["soc_max"]:
        ctx.error("battery.soc_min", f"must be below soc_max ({b['soc_max']:g}); got {b['soc_min']:g}")
    if b["voltage_min_v"] >= b["voltage_max_v"]:
        ctx.error("battery.voltage_min_v", f"must be below voltage_max_v ({b['voltage_max_v']:g}); "
                                           f"got {b['voltage_min_v']:g}")
    t = MapFile(ctx, "battery.table", b["table"])
    ocv = t.curve("soc", "ocv_v", "battery open-circuit voltage")
    r_dis = t.curve("soc", "r_discharge_ohm", "battery discharge resistance")
    r_chg = t.curve("soc", "r_charge_ohm", "battery charge resistance")
    soc = t.column("soc")
    if soc.min() < 0 or soc.max() > 1:
        raise t.error("SoC values must lie in [0, 1]", int(np.argmax((soc < 0) | (soc > 1))), "soc")
    t.check_covers("soc", b["soc_min"], b["soc_max"], "the SoC window soc_min..soc_max")
    for ckey, curve in (("ocv_v", ocv), ("r_discharge_ohm", r_dis), ("r_charge_ohm", r_chg)):
        bad = np.flatnonzero(curve.y <= 0)
        if bad.size:
            raise t.error(f"values must be > 0, got {curve.y[bad[0]]:g}", bad[0], ckey)
    return Battery(ocv_v=ocv, r_discharge_ohm=r_dis, r_charge_ohm=r_chg, wear=battery_wear(ctx, b["wear"]),
                   thermal=battery_thermal(ctx, b["thermal"]),
                   **{k: v for k, v in b.items() if k not in ("table", "wear", "thermal")})


def _vehicle(tree: Any, ctx: Context, source: str) -> Vehicle:
    p = schema.validate(tree, schema.VEHICLE, "", ctx)
    if p["topology"] != "parallel":
        return lever_loader.lever_vehicle(p, tree, ctx, source, _machine, _engine, _battery)
    lever_loader.check_sections(p, tree, ctx)
    for key in ("engine", "gearbox"):
        if p[key] is None:
            ctx.error(key, f"missing required key '{key}'")
    problems, built, step = lever_loader.collector(ctx)  # every component's problem is reported, not only the first
    built.update({"isg": None, "rear": None, "engine": None, "battery": None})

    g = p["gearbox"]

    def ratios() -> None:
        steps = np.flatnonzero(np.diff(g["ratios"]) >= 0)
        if steps.size:
            i = int(steps[0]) + 1
            ctx.error(f"gearbox.ratios[{i}]", f"gear ratios must decrease strictly from 1st gear up; "
                                              f"{g['ratios'][i]:g} follows {g['ratios'][i - 1]:g}")

    step("ratios", ratios)
    found: dict[str, tuple[str, dict]] = {}

    def topology() -> None:
        found.update(_sections(p, ctx))

    step("topology", topology)
    up = next((pos for pos in UPSTREAM if pos in found), None)
    down = next((pos for pos in DOWNSTREAM if pos in found), None)
    ratio = 1.0
    if up is not None:
        key, m = found[up]
        ratio = m["pulley_ratio"] if up == "p0" else m["ratio"]
        if up == "p0":
            step("isg", lambda: _belt_driven(_machine(ctx, key, m, "isg"), m["belt_efficiency"]))
        else:
            step("isg", lambda: _machine(ctx, key, m, "isg"))
    if down is not None:
        key, d = found[down]
        step("rear", lambda: _downstream(ctx, key, down, d, g))
    step("engine", lambda: _engine(ctx, p["engine"]))
    step("battery", lambda: _battery(ctx, p["battery"]))
    problems.raise_if_any()
    isg, rear, engine = built["isg"], built["rear"], built["engine"]
    tr = p["transitions"]
    return Vehicle(
        name=p["name"], description=p["description"], chassis=Chassis(**p["chassis"]),
        engine=engine, gearbox=Gearbox(**g), battery=built["battery"],
        aux_power_w=p["auxiliary"]["power_w"], transitions=Transitions(**tr),
        equivalence_factor=p["strategy_defaults"]["equivalence_factor"],
        isg=isg, isg_ratio=ratio, rear=rear, source=source, parameters=copy.deepcopy(tree),
        isg_position=up.upper() if up is not None else "P1", k0_clutch=bool(p["k0_clutch"]))


# ---------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------

def _load(path: pathlib.Path, overrides: Mapping[str, Any] | None, label: str) -> Vehicle:
    tree, lines = read_vehicle_tree(path)
    overridden: set[str] = set()
    if overrides:
        tree = apply_overrides(tree, overrides, str(path))
        overridden = set(overrides)
    ctx = Context(str(path), lines, overridden, base_dir=path.parent)
    return _vehicle(tree, ctx, label)


def vehicle_from_tree(tree: dict, base_dir: str | PathLike, source: str = "<tree>") -> Vehicle:
    """Validate a parameter tree given in memory (the parsed form of a vehicle file).

    Map files are resolved relative to `base_dir`; errors name `source` and
    the dotted key (no line numbers).  For programmatic variants of a
    vehicle, e.g. other topologies of the same components in tests.
    """
    return _vehicle(copy.deepcopy(tree), Context(source, {}, set(), base_dir=pathlib.Path(base_dir)), source)


def load_vehicle(path: str | PathLike, overrides: Mapping[str, Any] | None = None) -> Vehicle:
    """Read and validate a vehicle YAML file and its map CSVs.

    Parameters
    ----------
    path
        The YAML file; map files are resolved relative to its folder.
    overrides
        Dotted-key replacements applied before validation, see :func:`apply_overrides`.

    Returns
    -------
    Vehicle
        SI units throughout; ``parameters`` holds the parameter tree after
        overrides, ``source`` the file path.

    Raises
    ------
    InputError
        For any problem with the files or values (file, line and key in the message).
    """
    path = pathlib.Path(path)
    return _load(path, overrides, str(path))


def _data_dir():
    return resources.files(_DATA_PACKAGE).joinpath(_DATA_DIR)


def builtin_vehicle_names() -> list[str]:
    """Names of the shipped vehicle parameter sets, sorted."""
    return sorted(f.name[:-5] for f in _data_dir().iterdir() if f.name.endswith(".yaml"))


def builtin_vehicle_path(name: str) -> pathlib.Path:
    """Path of the shipped YAML file of vehicle `name`.

    Raises
    ------
    InputError
        If `name` is not a built-in vehicle; the message lists the known names.
    """
    names = builtin_vehicle_names()
    if name not in names:
        raise InputError(f"unknown built-in vehicle; known vehicles: {', '.join(names)}", field=str(name))
    return pathlib.Path(str(_data_dir().joinpath(f"{name}.yaml")))


def load_builtin_vehicle(name: str, overrides: Mapping[str, Any] | None = None) -> Vehicle:
    """Load a shipped vehicle (see :func:`builtin_vehicle_names`); ``source`` is ``"builtin:<name>"``."""
    return _load(builtin_vehicle_path(name), overrides, f"builtin:{name}")
