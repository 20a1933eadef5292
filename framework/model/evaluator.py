"""The shared forward evaluator: the single judge of every strategy.

:func:`evaluate` takes a strategy's :class:`~emsbench.strategy.Decisions`
(mode and actuator torques per interval), simulates forward in time from the
scenario's initial SoC with the SoC-dependent battery, checks every
constraint, charges the transition costs (thesis 5.4) and returns the
time series, the metrics and an energy ledger that closes.

Conventions per interval i (docs/developer/design.md, Results):
``p_req_w = p_wheel_front_w + p_wheel_rear_w + p_brake_w``;
``fuel_g = sum(fuel_rate_gps) * dt`` (transition fuel spread over its
interval); ``soc[i+1] = soc[i] - i_batt_a[i] * dt / capacity`` where
``i_batt_a`` is the interval-mean charge-effective current (coulombic
efficiency applied on charge).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from emsbench import __version__
from emsbench.model import rule_arrays
from emsbench.model.powertrain import (
    BatteryTrajectory,
    OperatingPoint,
    abs_tolerance_w,
    battery_trajectory,
    operating_point,
)
from emsbench.model.thermal import Emissions, WarmUp, bag_metrics, engine_warm_up, tailpipe_emissions
from emsbench.problem import Problem
from emsbench.strategy import USABLE_STATUSES, Decisions, Status
from emsbench.vehicle.modes import erad_kinetic_energy_j

#: Units and long names of the time-series variables (docs/developer/design.md, Results).
TIMESERIES_VARIABLES: dict[str, tuple[str, str]] = {
    "speed_mps": ("m/s", "vehicle speed, interval mean"),
    "p_req_w": ("W", "wheel power demand of the engaged mode"),
    "mode": ("1", "operating mode number (thesis Table 5.1, 1-based)"),
    "gear": ("1", "engaged gear (0 = neutral)"),
    "ice_on": ("1", "engine running (1) or off (0)"),
    "erad_on": ("1", "rear drive engaged (1) or disconnected (0)"),
    "t_ice_nm": ("N m", "engine brake torque"),
    "t_isg_nm": ("N m", "ISG torque at its shaft"),
    "t_erad_nm": ("N m", "ERAD torque at its shaft"),
    "p_ice_w": ("W", "engine mechanical power"),
    "p_isg_w": ("W", "ISG mechanical power"),
    "p_erad_w": ("W", "ERAD mechanical power"),
    "p_wheel_front_w": ("W", "power delivered to the front wheels"),
    "p_wheel_rear_w": ("W", "power delivered to the rear wheels"),
    "p_brake_w": ("W", "friction brake power (<= 0)"),
    "p_shaft_inertia_w": ("W", "power into the kinetic energy of the crankshaft, gearbox input and ERAD rotor"),
    "p_batt_w": ("W", "battery terminal power, interval mean (discharge > 0)"),
    "i_batt_a": ("A", "battery current, interval mean, charge-effective (coulombic efficiency on charge)"),
    "soc": ("1", "state of charge at interval start"),
    "fuel_rate_gps": ("g/s", "fuel mass flow incl. transition fuel spread over its interval"),
}
#: Time series of a run with the engine's warm-up (a scenario's ``soak``, ``engine.thermal``).
WARM_UP_TIMESERIES_VARIABLES = {
    "engine_temp_c": ("degC", "the engine block's temperature at the interval's start (engine.thermal)"),
    "cold_fuel_factor": ("1", "the engine's fuel over its warm fuel map's (engine.thermal)"),
    "catalyst_temp_c": ("degC", "the catalyst's temperature at the interval's start (engine.emissions)"),
    "battery_temp_c": ("degC", "the cells' temperature at the interval's start (battery.thermal)"),
    "resistance_factor": ("1", "the cells' resistance over the table's at their temperature (battery.thermal)"),
}

#: Time series of a vehicle whose battery models its wear (``battery.wear``).
WEAR_TIMESERIES_VARIABLES: dict[str, tuple[str, str]] = {
    "capacity_loss_pct": ("%", "the cells' capacity loss in the interval (battery.wear)"),
}

LEDGER_TERMS = ("fuel_j", "battery_chemical_j", "loss_ice_j", "loss_isg_j", "loss_erad_j",
                "loss_slip_j", "loss_gearbox_j", "loss_egb_j", "loss_battery_j", "aux_j",
                "transition_j", "brake_j", "wheel_j", "road_load_j", "shaft_inertia_j", "inertial_j",
                "kinetic_transition_j", "kinetic_total_j", "loss_transition_j", "shaft_fuel_j")


@dataclass(frozen=True)
class Violation:
    """One broken constraint: where, what, by how much."""

    interval: int
    constraint: str
    value: float
    limit: float

    def __str__(self) -> str:
        return f"interval {self.interval}: {self.constraint} ({self.value:.6g} vs limit {self.limit:.6g})"


@dataclass
class Evaluation:
    """What the evaluator found: status, metrics, time series, ledger, violations."""

    status: str
    message: str
    metrics: dict[str, float]
    timeseries: xr.Dataset
    ledger: dict[str, float]
    violations: list[Violation] = field(default_factory=list)
    decisions: Decisions | None = None

    @property
    def ok(self) -> bool:
        return self.status in USABLE_STATUSES


def equivalent_fuel_g(fuel_g: float, soc_final: float, soc_target: float, vehicle, lam: float) -> float:
    """Fuel corrected for the final-SoC deviation from the target [g] (docs/developer/design.md, Results).

    ``fuel_g + lam (soc_target - soc_final) Q U_oc(mean SoC) / LHV``: the
    battery energy by which the run ends off its target, priced with the
    equivalence factor ``lam`` (dimensionless, H = P_f + lam P_ech) and the
    fuel's lower heating value.  ``U_oc`` is taken at the mean of the final
    SoC and the target.  The one definition: the judge's metric and the
    study's re-pricing (:mod:`emsbench.results.compare`) both call it.

    Parameters
    ----------
    fuel_g
        Fuel burnt [g].
    soc_final, soc_target
        Final SoC of the run and the scenario's target [-].
    vehicle
        The :class:`~emsbench.vehicle.Vehicle` of the run (battery capacity
        and OCV, fuel LHV).
    lam
        Equivalence factor [-].
    """
    bat = vehicle.battery
    u_mean = float(bat.ocv_v(0.5 * (soc_final + soc_target)))
    deficit_j = (soc_target - soc_final) * bat.capacity_as * u_mean
    return float(fuel_g + float(lam) * deficit_j / (vehicle.engine.fuel_lhv_jpkg / 1000.0))


def evaluate(problem: Problem, decisions: Decisions, *, equivalence_factor: float | None = None,
             soc_tolerance: float = 1e-9) -> Evaluation:
    """Simulate ``decisions`` forward on ``problem`` and judge them.

    Parameters
    ----------
    problem
        The discretised problem.
    decisions
        Mode index and actuator torques per interval.
    equivalence_factor
        Costate that prices the SoC deviation from the scenario target in
        ``equivalent_fuel_g``; defaults to the vehicle's documented value.
    soc_tolerance
        Allowed excursion beyond the SoC window before it counts as a violation.
    """
    p = problem
    n = p.n_intervals
    mode = np.asarray(decisions.mode, dtype=np.int64)
    if mode.shape != (n,):
        raise ValueError(f"decisions cover {mode.shape[0]} intervals, the problem has {n}")
    op = operating_point(p, np.arange(n), mode, decisions.t_ice_nm, decisions.t_isg_nm, decisions.t_erad_nm)
    # the engine's warm-up (a scenario's soak): the cold engine's fuel over the warm map's
    warm = engine_warm_up(p, op.fuel_rate_gps, np.where(op.ice_on, op.p_ice_w, 0.0))
    fuel_warm_gps = op.fuel_rate_gps
    if warm is not None:
        op.fuel_rate_gps = op.fuel_rate_gps * warm.factor
    # transitions (5.4) and the battery, forward in time on the actual SoC
    bt = battery_trajectory(p, op.mode, op.p_isg_el_w + op.p_erad_el_w)
    violations = check_limits(p, op, bt, soc_tolerance)
    if warm is not None:
        violations += warm_up_violations(p, warm)
    if bt.cells is not None:
        violations += cell_temperature_violations(p, bt)
        violations.sort(key=lambda v: v.interval)
    fuel_g = float(np.sum(op.fuel_rate_gps + bt.transition_fuel_g / p.dt_s) * p.dt_s)
    ledger = energy_ledger(p, op, bt, fuel_g)
    metrics = run_metrics(p, bt, ledger, fuel_g, decisions.costate, equivalence_factor)
    if violations:
        status = Status.INFEASIBLE
        message = f"{len(violations)} constraint violation(s); first: {violations[0]}"
    elif decisions.status == Status.TARGET_MISSED:
        status, message = Status.TARGET_MISSED, decisions.message
    else:
        status, message = Status.OK, decisions.message
    ds = timeseries_dataset(p, op, bt)
    wear = battery_wear(p, bt)
    if wear is not None:
        loss, metrics_wear = wear
        metrics.update(metrics_wear)
        # the wear beside the energy: the run's capacity loss [%], the sum of the intervals' (the time series)
        ledger["wear_capacity_loss_pct"] = metrics_wear["capacity_loss_pct"]
        units, long_name = WEAR_TIMESERIES_VARIABLES["capacity_loss_pct"]
        ds["capacity_loss_pct"] = ("time", loss, {"units": units, "long_name": long_name})
    if bt.cells is not None:
        _book_cells(p, bt, (metrics, ledger, ds))
    if warm is not None:
        emissions = tailpipe_emissions(p, op, op.fuel_rate_gps)
        _book_warm_up(p, (warm, emissions), fuel_warm_gps, op.fuel_rate_gps + bt.transition_fuel_g / p.dt_s,
                      (metrics, ledger, ds))
    if p.scenario.objective is not None:
        metrics.update(run_cost(p, metrics))
    if decisions.planned_soc is not None and decisions.planned_soc.shape == (n + 1,):
        ds["planned_soc"] = ("time", decisions.planned_soc[:-1],
                             {"units": "1", "long_name": "SoC the strategy planned with, at interval start"})
    return Evaluation(status=status, message=message, metrics=metrics, timeseries=ds,
                      ledger=ledger, violations=violations, decisions=decisions)


def warm_up_violations(problem: Problem, warm: WarmUp) -> list[Violation]:
    """The intervals whose block temperature ends above the engine model's range (``max_temperature_c``)."""
    t_max = problem.vehicle.engine.thermal.max_temperature_c
    return [Violation(int(i), "engine temperature above the model's range", float(warm.temp_c[i + 1]), t_max)
            for i in np.flatnonzero(warm.temp_c[1:] > t_max)]


def cell_temperature_violations(problem: Problem, bt: BatteryTrajectory) -> list[Violation]:
    """The intervals whose cells end outside their model's range (``battery.thermal``'s min and max)."""
    cells = problem.vehicle.battery.thermal
    t_end = bt.cells.temp_c[1:]
    out = [Violation(int(i), "battery temperature above its model's range", float(t_end[i]), cells.max_temperature_c)
           for i in np.flatnonzero(t_end > cells.max_temperature_c)]
    return out + [Violation(int(i), "battery temperature below its model's range", float(t_end[i]),
                            cells.min_temperature_c) for i in np.flatnonzero(t_end < cells.min_temperature_c)]


def _book_cells(problem: Problem, bt: BatteryTrajectory, books) -> None:
    """The cells' temperature in the run's metrics (start, end, range), its heat ledger (the battery's loss in,
    stored, to ambient and the residual) and its time series (the temperature and the resistance factor)."""
    metrics, ledger, ds = books
    cells, capacity = bt.cells, problem.vehicle.battery.thermal.heat_capacity_jpk
    metrics.update({"battery_temp_initial_c": float(cells.temp_c[0]), "battery_temp_final_c": float(cells.temp_c[-1]),
                    "battery_temp_min_c": float(np.min(cells.temp_c)),
                    "battery_temp_max_c": float(np.max(cells.temp_c))})
    heat_in, lost = float(np.sum(cells.heat_j)), float(np.sum(cells.lost_j))
    stored = float(capacity * (cells.temp_c[-1] - cells.temp_c[0]))
    ledger.update({"heat_battery_j": heat_in, "heat_battery_stored_j": stored, "heat_battery_to_ambient_j": lost,
                   "heat_battery_residual_j": heat_in - stored - lost})
    for name, values in (("battery_temp_c", cells.temp_c[:-1]), ("resistance_factor", cells.factor)):
        units, long_name = WARM_UP_TIMESERIES_VARIABLES[name]
        ds[name] = ("time", np.asarray(values, dtype=float), {"units": units, "long_name": long_name})


def _book_warm_up(problem: Problem, states: tuple[WarmUp, Emissions | None], fuel_warm_gps, fuel_total_gps,
                  books) -> None:
    """The warm-up in the run's metrics (the cold engine's extra fuel, the block's temperatures, a test
    procedure's bags), its ledger (the block's heat: in, stored, to ambient and the residual) and its time
    series (the block's temperature, the fuel factor); the emissions (engine-out and tailpipe per species, in the
    bags too, the catalyst's temperature) where the engine has them."""
    metrics, ledger, ds = books
    warm, emissions = states
    dt = problem.dt_s
    metrics["cold_fuel_g"] = float(np.sum(np.asarray(fuel_warm_gps) * (warm.factor - 1.0)) * dt)
    metrics["engine_temp_final_c"] = float(warm.temp_c[-1])
    metrics["engine_temp_max_c"] = float(np.max(warm.temp_c))
    metrics.update(bag_metrics(problem, fuel_total_gps, None if emissions is None else emissions.tailpipe_gps))
    if emissions is not None:
        km = float(np.sum(problem.speed_mps) * dt / 1000.0)
        for sp, rate in emissions.tailpipe_gps.items():
            metrics[f"{sp}_engine_out_g"] = float(np.sum(emissions.engine_out_gps[sp]) * dt)
            metrics[f"{sp}_tailpipe_g"] = float(np.sum(rate) * dt)
            metrics[f"{sp}_tailpipe_gpkm"] = metrics[f"{sp}_tailpipe_g"] / km if km > 0 else float("nan")
            ds[f"{sp}_tailpipe_gps"] = ("time", np.asarray(rate, dtype=float),
                                        {"units": "g/s", "long_name": f"tailpipe {sp} (engine.emissions)"})
        metrics["catalyst_temp_max_c"] = float(np.max(emissions.catalyst_c))
        units, long_name = WARM_UP_TIMESERIES_VARIABLES["catalyst_temp_c"]
        ds["catalyst_temp_c"] = ("time", emissions.catalyst_c[:-1], {"units": units, "long_name": long_name})
    heat_in = float(np.sum(warm.heat_j))
    lost = float(np.sum(warm.lost_j))
    ledger.update({"heat_block_j": heat_in, "heat_stored_j": warm.stored_j, "heat_to_ambient_j": lost,
                   "heat_residual_j": heat_in - warm.stored_j - lost})
    for name, values in (("engine_temp_c", warm.temp_c[:-1]), ("cold_fuel_factor", warm.factor)):
        units, long_name = WARM_UP_TIMESERIES_VARIABLES[name]
        ds[name] = ("time", np.asarray(values, dtype=float), {"units": units, "long_name": long_name})


def battery_wear(problem: Problem, bt: BatteryTrajectory) -> tuple[np.ndarray, dict[str, float]] | None:
    """The cells' wear of a run (None without ``battery.wear``): the capacity loss [%] per interval
    (:func:`emsbench.model.rules.interval_wear_of_charge_pct` at the interval's mean current, with
    ``battery.thermal`` at the cells' temperature) and the metrics: its
    sum ``capacity_loss_pct``, the pack's Ah throughput and its equivalent full cycles (throughput over twice
    the capacity: a charge and a discharge)."""
    bat = problem.vehicle.battery
    if bat.wear is None:
        return None
    i_eff = np.asarray(bt.i_eff_mean_a, dtype=float)
    wear = bat.wear.rule_parameters(bat.capacity_ah)
    if bt.cells is None:
        loss = rule_arrays.interval_wear_of_charge_array(i_eff, problem.dt_s, bat.coulombic_efficiency,
                                                         bat.wear.cells_in_parallel, wear)
    else:  # at the cells' temperature of each interval's start (battery.thermal)
        loss = rule_arrays.interval_wear_at_array(i_eff, bt.cells.temp_c[:-1] + 273.15, problem.dt_s,
                                                  bat.coulombic_efficiency, bat.wear.cells_in_parallel, wear)
    i_pack = np.asarray(rule_arrays.terminal_current_array(i_eff, bat.coulombic_efficiency), dtype=float)
    ah = float(np.sum(np.abs(i_pack)) * problem.dt_s / 3600.0)
    return np.asarray(loss, dtype=float), {"capacity_loss_pct": float(np.sum(loss)), "ah_throughput_ah": ah,
                                           "equivalent_full_cycles": ah / (2.0 * bat.capacity_ah)}


def run_cost(problem: Problem, metrics: dict[str, float]) -> dict[str, float]:
    """The run's cost under the scenario's objective: the fuel burnt times its price, the electrochemical energy
    taken from the battery times the electricity price (the grid energy that puts it back; negative where the run
    ends fuller), the capacity loss over the end-of-life loss times the pack's price, and with a NOx price the
    tailpipe NOx times it."""
    obj, veh = problem.scenario.objective, problem.vehicle
    fuel = metrics["fuel_g"] / 1000.0 / veh.engine.fuel_density_kgpl * obj.fuel_price_per_l
    electricity = metrics["electric_energy_kwh"] * obj.electricity_price_per_kwh
    wear = metrics["capacity_loss_pct"] * problem.scenario.wear_price_per_pct(veh) if veh.battery.wear else 0.0
    out = {"fuel_cost": fuel, "electricity_cost": electricity, "wear_cost": wear}
    if obj.nox_price_per_g > 0:  # the tailpipe NOx (engine.emissions with a soak: the scenario is checked for it)
        out["nox_cost"] = metrics["nox_tailpipe_g"] * obj.nox_price_per_g
    out["total_cost"] = sum(out.values())
    return out


def check_limits(problem: Problem, op: OperatingPoint, bt: BatteryTrajectory,
                 soc_tolerance: float = 1e-9) -> list[Violation]:
    """Every broken constraint, in interval order: the operating point's checks, the battery's
    power limits at the SoC reached and the SoC window."""
    violations: list[Violation] = []

    def flag(mask, name, value, limit):
        for i in np.flatnonzero(mask):
            violations.append(Violation(int(i), name, float(np.broadcast_to(value, mask.shape)[i]),
                                        float(np.broadcast_to(limit, mask.shape)[i])))

    for mask, name, value, limit in op.checks:
        flag(mask, name, value, limit)
    p_base, p_lo, p_hi = bt.p_base_w, bt.p_lo_w, bt.p_hi_w
    flag(bt.cap_fail, "battery power beyond what the cells can deliver", p_base, p_hi)
    flag(p_base > p_hi + abs_tolerance_w(p_hi), "battery discharge power above its limit", p_base, p_hi)
    flag(p_base < p_lo - abs_tolerance_w(p_lo), "battery charge power above its limit", p_base, p_lo)
    soc_pts = bt.soc[1:]
    flag(soc_pts < problem.soc_min - soc_tolerance, "SoC below its window", soc_pts, problem.soc_min)
    flag(soc_pts > problem.soc_max + soc_tolerance, "SoC above its window", soc_pts, problem.soc_max)
    violations.sort(key=lambda v: v.interval)
    return violations


def energy_ledger(problem: Problem, op: OperatingPoint, bt: BatteryTrajectory, fuel_g: float) -> dict[str, float]:
    """Where the energy went [J]: supply (``fuel_g`` [g] burnt, transitions included, and the
    battery), every component's loss, transitions, brakes, the road load and the kinetic terms;
    ``residual_j`` is supply minus use (0 up to round-off)."""
    p, veh = problem, problem.vehicle
    n, dt = p.n_intervals, p.dt_s
    lhv_jpg = veh.engine.fuel_lhv_jpkg / 1000.0
    ice_on, erad_on = op.ice_on, op.erad_on
    # kinetic energy stored in the shafts at the mode changes (the engine start's rise to idle, the
    # ERAD synchronisation and every gear change included), from the boundary speeds
    e_crank_jump, e_gbin_jump = p.shaft_energy_change_j(np.arange(n), bt.prev_mode, op.mode)
    e_erad_jump = np.zeros(n)
    if veh.rear is not None:
        e_erad_jump = (erad_kinetic_energy_j(veh.rear, p.omega_erad_boundary_radps[:-1])
                       * (bt.erad_start.astype(float) - bt.erad_stop))
    ledger = {
        "fuel_j": fuel_g * lhv_jpg,
        "battery_chemical_j": float(np.sum(bt.chem_j)),
        "loss_ice_j": float(np.sum(op.fuel_rate_gps * lhv_jpg - np.where(ice_on, op.p_ice_w, 0.0)) * dt),
        "loss_isg_j": float(np.sum(op.p_isg_el_w - np.where(p.isg_on[op.mode], op.p_isg_w, 0.0)) * dt),
        "loss_erad_j": float(np.sum(op.p_erad_el_w - np.where(erad_on, op.p_erad_w, 0.0)) * dt),
        "loss_slip_j": float(np.sum(op.p_slip_w) * dt),
        "loss_gearbox_j": float(np.sum(op.p_gbin_w - op.p_front_w) * dt),
        "loss_egb_j": float(np.sum(op.p_egb_in_w - op.p_rear_w) * dt),
        "loss_battery_j": float(np.sum(rule_arrays.battery_loss_array(bt.chem_j, bt.p_batt_mean_w * dt))),
        "aux_j": float(veh.aux_power_w * n * dt),
        "transition_j": float(np.sum(bt.transition_fuel_g) * lhv_jpg + np.sum(bt.e_ice_start_j) + np.sum(bt.e_sync_j)),
        "brake_j": float(-np.sum(np.minimum(op.p_brake_raw_w, 0.0)) * dt),
        "wheel_j": float(np.sum(op.p_req_w) * dt),
        "road_load_j": float(np.sum(p.road_load_w) * dt),
        "shaft_inertia_j": float(np.sum(op.p_shaft_inertia_w) * dt),
        "kinetic_transition_j": float(np.sum(e_crank_jump) + np.sum(e_gbin_jump) + np.sum(e_erad_jump)),
        "shaft_fuel_j": float(np.sum(bt.shaft_fuel_g) * lhv_jpg),
    }
    # kinetic energy of everything that turns: in the intervals (vehicle and wheels in the wheel
    # demand, the shafts on their own) and at the mode changes; from rest to rest it sums to zero
    ledger["inertial_j"] = ledger["wheel_j"] - ledger["road_load_j"] + ledger["shaft_inertia_j"]
    ledger["kinetic_total_j"] = ledger["inertial_j"] + ledger["kinetic_transition_j"]
    # what the transitions cost beyond the kinetic energy they store: >= 0 unless a change
    # creates energy (as it may with shaft_kinetic_energy: ignored)
    ledger["loss_transition_j"] = ledger["transition_j"] - ledger["kinetic_transition_j"]
    # crank power in neutral has nowhere to go; it is ~0 when feasible, keep it visible
    ledger["neutral_crank_j"] = float(np.sum(op.p_neutral_w) * dt)
    supplied = ledger["fuel_j"] + ledger["battery_chemical_j"]
    used = (sum(ledger[k] for k in ("loss_ice_j", "loss_isg_j", "loss_erad_j", "loss_slip_j",
                                    "loss_gearbox_j", "loss_egb_j", "loss_battery_j", "aux_j",
                                    "transition_j", "brake_j", "wheel_j", "shaft_inertia_j"))
            + ledger["neutral_crank_j"])
    ledger["residual_j"] = supplied - used
    return ledger


def run_metrics(problem: Problem, bt: BatteryTrajectory, ledger: dict[str, float], fuel_g: float, costate,
                equivalence_factor: float | None = None) -> dict[str, float]:
    """The run's metrics (docs/developer/design.md, Results): fuel, equivalent fuel, SoC, counts, distance."""
    p, veh = problem, problem.vehicle
    dt, soc = p.dt_s, bt.soc
    distance_km = float(np.sum(p.speed_mps) * dt / 1000.0)
    lam_eq = veh.equivalence_factor if equivalence_factor is None else float(equivalence_factor)
    target = p.scenario.soc_final
    fuel_l = fuel_g / 1000.0 / veh.engine.fuel_density_kgpl
    return {
        "fuel_g": fuel_g,
        "fuel_l_per_100km": fuel_l / distance_km * 100.0 if distance_km > 0 else float("nan"),
        "equivalent_fuel_g": equivalent_fuel_g(fuel_g, float(soc[-1]), target, veh, lam_eq),
        "soc_initial": float(soc[0]),
        "soc_final": float(soc[-1]),
        "soc_target": float(target),
        "electric_energy_kwh": ledger["battery_chemical_j"] / 3.6e6,
        "ice_starts": int(np.sum(bt.ice_start)),
        "gear_shifts": int(np.sum(bt.gear_shift)),
        "erad_starts": int(np.sum(bt.erad_start)),
        "distance_km": distance_km,
        "costate": float(np.mean(costate)) if costate is not None and np.size(costate) else float("nan"),
        "equivalence_factor": lam_eq,
    }


def timeseries_dataset(problem: Problem, op: OperatingPoint, bt: BatteryTrajectory) -> xr.Dataset:
    """The evaluated time series (:data:`TIMESERIES_VARIABLES`) with units and long names."""
    p, bat = problem, problem.vehicle.battery
    data = {
        "speed_mps": p.speed_mps, "p_req_w": op.p_req_w, "mode": op.mode + 1, "gear": op.gear,
        "ice_on": op.ice_on.astype(np.int8), "erad_on": op.erad_on.astype(np.int8),
        "t_ice_nm": op.t_ice_nm, "t_isg_nm": op.t_isg_nm, "t_erad_nm": op.t_erad_nm,
        "p_ice_w": op.p_ice_w, "p_isg_w": op.p_isg_w, "p_erad_w": op.p_erad_w,
        "p_wheel_front_w": op.p_front_w, "p_wheel_rear_w": op.p_rear_w,
        "p_brake_w": np.minimum(op.p_brake_raw_w, 0.0),
        "p_shaft_inertia_w": op.p_shaft_inertia_w,
        "p_batt_w": bt.p_batt_mean_w, "i_batt_a": bt.i_eff_mean_a * 1.0, "soc": bt.soc[:-1],
        "fuel_rate_gps": op.fuel_rate_gps + bt.transition_fuel_g / p.dt_s,
    }
    return xr.Dataset(
        {k: ("time", np.asarray(v), {"units": TIMESERIES_VARIABLES[k][0],
                                     "long_name": TIMESERIES_VARIABLES[k][1]})
         for k, v in data.items()},
        coords={"time_s": ("time", np.asarray(p.grid.time_s, dtype=float),
                           {"units": "s", "long_name": "interval start time"})},
        attrs={"dt_s": p.dt_s, "battery_capacity_ah": bat.capacity_ah,
               "coulombic_efficiency": bat.coulombic_efficiency,
               "soc_final": float(bt.soc[-1]), "emsbench_version": __version__},
    )
