"""Problem = discretised route + vehicle + scenario, with everything per (interval, mode).

A :class:`Problem` precomputes what every strategy and the evaluator need
and must agree on (thesis 4.1-4.2): the wheel demand of each operating mode
(the reflected inertia depends on the engaged paths), the shaft speeds, which
modes are mechanically possible in each interval, and the transition
structure between modes (5.4).  Strategies read it; nothing here decides.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np

from emsbench.cycles import QuasiStaticGrid
from emsbench.errors import InfeasibleError, InputError
from emsbench.model import demand, rules, transitions
from emsbench.model.demand import wheel_demand
from emsbench.model.kinematics import ModeSet, route_kinematics
from emsbench.model.parts import Part
from emsbench.model.transitions import mode_transitions
from emsbench.vehicle.modes import Mode
from emsbench.vehicle.params import Vehicle


@dataclass(frozen=True)
class Objective:
    """The prices of a run's cost (a study's ``objective``): fuel [currency/L], grid electricity
    [currency/kWh], the battery pack [currency/kWh of its energy]."""

    fuel_price_per_l: float = 0.0
    electricity_price_per_kwh: float = 0.0
    battery_price_per_kwh: float = 0.0
    currency: str = "EUR"
    #: the price of a gram of tailpipe NOx [currency/g] (engine.emissions, a scenario's soak)
    nox_price_per_g: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """Initial SoC, final-SoC target and the SoC window of one run.

    ``soc_min``/``soc_max`` default to the battery's window.
    """

    soc_initial: float
    soc_final: float
    soc_min: float | None = None
    soc_max: float | None = None
    name: str = "default"
    #: the prices of the run's cost (None: fuel alone, no cost reported)
    objective: Objective | None = None
    #: the engine's temperature at the start: ``cold`` (at ambient after a long soak), ``hot`` (warm, the
    #: thermostat open) or a temperature [degC]; None: no warm-up modelled (the engine always warm)
    soak: str | float | None = None
    #: the ambient temperature [degC] of the engine's warm-up (with ``soak``)
    ambient_c: float = 22.0

    def engine_start_c(self, vehicle: Vehicle) -> float | None:
        """The engine's block temperature at the start [degC] (None without a soak or without ``engine.thermal``)."""
        if vehicle.engine is None or vehicle.engine.thermal is None:
            return None
        return self._start_c(lambda: vehicle.engine.thermal.warm_c)

    def catalyst_start_c(self, vehicle: Vehicle) -> float | None:
        """The catalyst's temperature at the start [degC]: as the block's, warm at ``catalyst.warm_c``."""
        return self._start_c(lambda: vehicle.engine.emissions.catalyst_warm_c)

    def battery_start_c(self, vehicle: Vehicle) -> float | None:
        """The cells' temperature at the start [degC] (None without ``battery.thermal`` or a soak): as the
        block's, at the fan's temperature ``fan_on_c`` when ``hot``."""
        if vehicle.battery.thermal is None:
            return None
        return self._start_c(lambda: vehicle.battery.thermal.warm_c)

    def _start_c(self, warm_c) -> float | None:
        """A soaked part's start temperature: ambient when ``cold``, ``warm_c()`` when ``hot``, else the soak's."""
        if self.soak is None:
            return None
        if self.soak == "cold":
            return float(self.ambient_c)
        if self.soak == "hot":
            return float(warm_c())
        return float(self.soak)

    def window(self, vehicle: Vehicle) -> tuple[float, float]:
        lo = vehicle.battery.soc_min if self.soc_min is None else self.soc_min
        hi = vehicle.battery.soc_max if self.soc_max is None else self.soc_max
        return float(lo), float(hi)

    def validate(self, vehicle: Vehicle) -> None:
        lo, hi = self.window(vehicle)
        if not (0.0 <= lo < hi <= 1.0):
            raise InputError(f"SoC window [{lo}, {hi}] must satisfy 0 <= min < max <= 1",
                             field=f"scenario {self.name}")
        for key in ("soc_initial", "soc_final"):
            value = getattr(self, key)
            if not (np.isfinite(value) and lo <= value <= hi):
                raise InputError(f"{key} = {value} is outside the SoC window [{lo}, {hi}]",
                                 field=key)
        self._validate_soak(vehicle)
        self._validate_nox_price(vehicle)
        if self.objective is not None and self.objective.battery_price_per_kwh > 0:
            if vehicle.battery.wear is None:
                raise InputError(f"battery_price_per_kwh prices the battery's wear, but vehicle '{vehicle.name}' has "
                                 "no wear model (battery.wear in its file)", field="objective.battery_price_per_kwh")
            if self.objective.fuel_price_per_l <= 0:
                raise InputError("with a battery price the optimisers trade the battery's wear against fuel: "
                                 "fuel_price_per_l must be above 0", field="objective.fuel_price_per_l")

    def _validate_nox_price(self, vehicle: Vehicle) -> None:
        if self.objective is None or not self.objective.nox_price_per_g > 0:
            return
        if vehicle.engine is None or vehicle.engine.emissions is None:
            raise InputError(f"nox_price_per_g prices the tailpipe NOx, but vehicle '{vehicle.name}' has no "
                             "engine.emissions section in its file", field="objective.nox_price_per_g")
        if self.soak is None or vehicle.engine.thermal is None:
            raise InputError("nox_price_per_g prices the tailpipe NOx, which the judge reports with the engine's "
                             "warm-up: the scenario needs a soak and the vehicle engine.thermal", field="soak")
        if self.objective.fuel_price_per_l <= 0:
            raise InputError("with a NOx price the optimisers trade NOx against fuel: fuel_price_per_l must be above 0",
                             field="objective.fuel_price_per_l")

    def nox_weight_g_per_g(self, vehicle: Vehicle) -> float:
        """The fuel [g] that a gram of tailpipe NOx costs under the objective (0 without a NOx price)."""
        obj = self.objective
        if obj is None or not obj.nox_price_per_g > 0:
            return 0.0
        return float(obj.nox_price_per_g / (obj.fuel_price_per_l / (1000.0 * vehicle.engine.fuel_density_kgpl)))

    def _validate_soak(self, vehicle: Vehicle) -> None:
        if self.soak is None:
            return
        thermal = vehicle.engine.thermal if vehicle.engine is not None else None
        if thermal is None and vehicle.battery.thermal is None:
            raise InputError(f"soak models the engine's warm-up and the battery's temperature, but vehicle "
                             f"'{vehicle.name}' has no engine.thermal and no battery.thermal section in its file",
                             field="soak")
        if isinstance(self.soak, str) and self.soak not in ("cold", "hot"):
            raise InputError(f"soak must be 'cold', 'hot' or a temperature in degC; got {self.soak!r}", field="soak")
        if not (np.isfinite(self.ambient_c) and self.ambient_c > -273.15):
            raise InputError(f"ambient_c = {self.ambient_c} must be a temperature above absolute zero (-273.15 degC)",
                             field="ambient_c")
        start_c = self.engine_start_c(vehicle)
        if thermal is not None and not (np.isfinite(start_c) and -273.15 < start_c <= thermal.max_temperature_c):
            raise InputError(f"the engine's start temperature {start_c:g} degC is outside the model's range "
                             f"(-273.15, {thermal.max_temperature_c:g}] degC", field="soak")
        cells = vehicle.battery.thermal
        start_c = self.battery_start_c(vehicle)
        if cells is not None and not (np.isfinite(start_c)
                                      and cells.min_temperature_c <= start_c <= cells.max_temperature_c):
            raise InputError(f"the battery's start temperature {start_c:g} degC is outside its model's range "
                             f"[{cells.min_temperature_c:g}, {cells.max_temperature_c:g}] degC (battery.thermal in "
                             f"vehicle '{vehicle.name}')", field="soak")
        if thermal is not None and self.ambient_c > thermal.max_temperature_c:
            raise InputError(f"ambient_c = {self.ambient_c:g} degC is above the engine model's range "
                             f"({thermal.max_temperature_c:g} degC)", field="ambient_c")

    def wear_price_per_pct(self, vehicle: Vehicle) -> float:
        """What one percent of capacity loss costs under the objective [currency]: the pack's price (per kWh times
        its energy, :func:`emsbench.vehicle.components.battery_pack_energy_kwh`) over its end-of-life loss; 0
        without an objective, a battery price or a wear model."""
        obj, bat = self.objective, vehicle.battery
        if obj is None or obj.battery_price_per_kwh <= 0 or bat.wear is None:
            return 0.0
        from emsbench.vehicle.components import battery_pack_energy_kwh

        return float(obj.battery_price_per_kwh * battery_pack_energy_kwh(bat) / bat.wear.end_of_life_loss_pct)

    def wear_weight_g_per_pct(self, vehicle: Vehicle) -> float:
        """The fuel [g] that one percent of capacity loss costs under the objective (0 without a battery price):
        :meth:`wear_price_per_pct` in fuel at the objective's fuel price."""
        price_per_pct = self.wear_price_per_pct(vehicle)
        if price_per_pct == 0.0:
            return 0.0
        price_per_g = self.objective.fuel_price_per_l / (1000.0 * vehicle.engine.fuel_density_kgpl)
        return float(price_per_pct / price_per_g)


class Problem:
    """The discretised optimal-control problem shared by strategies and evaluator.

    Arrays are indexed ``[interval]`` or ``[interval, mode]``; speeds in
    [rad/s], powers in [W], torques in [Nm].

    The problem is made of :attr:`parts`, each a frozen dataclass of
    :mod:`emsbench.model` whose fields declare their axis (per interval, per
    boundary or fixed): :class:`~emsbench.model.kinematics.ModeSet`,
    :class:`~emsbench.model.kinematics.Kinematics` (the route and the shaft
    speeds), :class:`~emsbench.model.demand.WheelDemand` and
    :class:`~emsbench.model.transitions.Transitions`.  Their fields are the
    problem's attributes (the same arrays); :meth:`segment` cuts the declared
    per-interval and per-boundary fields and nothing else.

    Attributes
    ----------
    modes : tuple of Mode
        The vehicle's operating modes (for the thesis's car, those of its Table 5.1).
    ice_on, erad_on, gear : (M,) arrays
        Engine on, ERAD engaged and gear of each mode.
    omega_wheel_radps : (N,) array
        Wheel speed at the interval mean speed (eq. 4.10).
    omega_wheel_start_radps : (N,) array
        Wheel speed at the interval start (for ERAD synchronisation).
    omega_gbin_radps : (N, M) array
        Gearbox input speed (0 in neutral / ICE off).
    omega_crank_radps : (N, M) array
        Crankshaft speed (idle in neutral and while the launch element slips).
    slip : (N, M) array
        Launch element slipping (1st gear below idle).
    omega_isg_radps : (N, M) array
        ISG speed.
    omega_erad_radps : (N,) array
        ERAD speed when engaged.
    extra_inertia_kgm2 : (N, M) array
        Powertrain inertia at the axle beside the wheels' (the rear reduction while coupled).
    t_req_nm, p_req_w : (N, M) array
        Torque and power demand at the wheels (eq. 4.4, 4.9): vehicle, wheels and axle-side inertia,
        and the road load.
    road_load_w : (N,) array
        Power of the road load alone (air, rolling, grade).
    omega_crank_boundary_radps, omega_gbin_boundary_radps : (N+1, M) array
        Shaft speeds at the interval boundaries (:func:`emsbench.model.kinematics.route_kinematics`).
    omega_erad_boundary_radps : (N+1,) array
        ERAD speed at the boundaries while coupled.
    p_inertia_crank_w, p_inertia_gbin_w : (N, M) array
        Power into the kinetic energy of the crankshaft (engine + ISG) and of the gearbox input within
        an interval, 1/2 J (w_end^2 - w_start^2) / dt; it acts on its own shaft, upstream of the gear
        mesh (eq. 4.11-4.15).
    tau_inertia_crank_nm : (N, M) array
        The crankshaft's inertia torque at its operating speed.
    p_inertia_erad_w : (N,) array
        The same for the ERAD rotor while coupled, upstream of the reduction (eq. 4.18).
    allowed : (N, M) array
        Mode mechanically possible (speeds in range, prescribed gear).
    initial_mode : int
        Index of the all-off mode the vehicle starts in (key off).
    transition_fuel_g : (N, M, M) array
        Fuel of a change (previous mode, new mode) into interval n: the fixed engine-start and
        downshift fuel (5.4) plus, with ``shaft_kinetic_energy: charged``, the shafts' kinetic energy
        (:meth:`shaft_energy_charged_j`).
    """

    def __init__(self, grid: QuasiStaticGrid, vehicle: Vehicle, scenario: Scenario) -> None:
        scenario.validate(vehicle)
        self.grid = grid
        start_c = scenario.battery_start_c(vehicle)
        if start_c is not None:  # the cells' resistance at their start temperature (battery.thermal, a soak)
            vehicle = dataclasses.replace(vehicle, battery=vehicle.battery.at_temperature(start_c))
        self.vehicle = vehicle
        self.scenario = scenario
        self.soc_min, self.soc_max = scenario.window(vehicle)
        self.dt_s = float(grid.dt_s)
        ms = ModeSet.of(vehicle)
        kin = route_kinematics(grid, vehicle, ms)
        self._set_parts((ms, kin, wheel_demand(vehicle, ms, kin, self.dt_s), mode_transitions(vehicle, ms, kin)))

    #: the modes, their attributes and the all-off mode (set from :attr:`parts`)
    modes: tuple[Mode, ...]
    initial_mode: int

    def _set_parts(self, parts: tuple[Part, ...]) -> None:
        """Make `parts` the problem's: their fields become its attributes (each checked against N)."""
        n = parts[1].speed_mps.size
        for part in parts:
            part.check(n)
            vars(self).update(part.fields())
        #: (ModeSet, Kinematics, WheelDemand, Transitions)
        self.parts = parts

    # ------------------------------------------------------------ shaft kinetic energy
    def shift_sequence(self, modes, initial_mode: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Gears stepped down and gear changes per interval, following the last engaged gear.

        A shift is a change between the last engaged gear and the gear of an
        interval: neutral or engine-off intervals in between do not reset it
        while the vehicle moves (6th, neutral, 3rd is a downshift by three
        gears), a stop outside a gear does.  Returns ``(downshift_gears,
        gear_shift)``, (N,) each; with no neutral in between these are the
        mode pairs' :attr:`downshift_gears` and :attr:`gear_shift`.
        """
        modes = np.asarray(modes, dtype=np.int64)
        init = self.initial_mode if initial_mode is None else int(initial_mode)
        standing = np.asarray(self.grid.speed_start_mps, dtype=float) <= 0.0
        if modes.size > standing.size:
            raise IndexError(f"{modes.size} modes for a route of {standing.size} intervals")
        return transitions.shift_sequence(np.ascontiguousarray(self.gear[modes], dtype=np.int64),
                                      np.ascontiguousarray(standing[:modes.size]), int(self.gear[init]))

    def shaft_energy_change_j(self, boundary, prev, new) -> tuple[np.ndarray, np.ndarray]:
        """:func:`emsbench.model.transitions.shaft_energy_change_j` of this problem: ``(crank_j, gbin_j)``."""
        return transitions.shaft_energy_change_j(self.vehicle, self.parts[1], boundary, prev, new)

    def shaft_energy_charged_j(self, boundary, prev=None, new=None) -> np.ndarray:
        """:func:`emsbench.model.transitions.shaft_energy_charged_j` of this problem [J]: the mechanical
        energy an actuator must add to the front shafts at a mode change (``shaft_kinetic_energy: charged``)."""
        return transitions.shaft_energy_charged_j(self.vehicle, self.parts[0], self.parts[1], boundary, prev, new)

    # ------------------------------------------------------------ helpers
    def segment(self, start: int, stop: int, soc_initial: float, soc_final: float,
                initial_mode: int | None = None) -> Problem:
        """The sub-problem of intervals ``start:stop`` with its own SoC boundary values.

        Used by the solution split (thesis 5.7).  ``initial_mode`` is the mode
        the vehicle is in when the segment starts (default: key off).
        """
        n = self.n_intervals
        if not 0 <= start < stop <= n:
            raise ValueError(f"segment [{start}, {stop}) outside [0, {n})")
        sub = copy.copy(self)
        parts = tuple(part.segment(start, stop) for part in self.parts)
        if initial_mode is not None:
            parts = (dataclasses.replace(parts[0], initial_mode=int(initial_mode)), *parts[1:])
        sub._set_parts(parts)
        sub.grid = self.grid.segment(start, stop)
        sub.scenario = dataclasses.replace(self.scenario, soc_initial=float(soc_initial),
                                           soc_final=float(soc_final),
                                           soc_min=self.soc_min, soc_max=self.soc_max)
        return sub

    @property
    def n_intervals(self) -> int:
        return self.speed_mps.size

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def has_electric_drive(self) -> bool:
        """Some engine-off mode can propel the car (an ERAD, a P3 machine, or a P2 machine in gear)."""
        return bool(np.any(~self.ice_on & (self.erad_on | (self.gear > 0))))

    def mode_index(self, ice_on: bool, erad_on: bool, gear: int) -> int:
        """Index of the mode with these discrete controls (InputError if there is none)."""
        for md in self.modes:
            if md.ice_on == ice_on and md.erad_on == erad_on and md.gear == gear:
                return md.index
        raise InputError(f"vehicle '{self.vehicle.name}' has no mode ice_on={ice_on}, "
                         f"erad_on={erad_on}, gear={gear}")

    def transition_battery_energy_j(self, interval) -> np.ndarray:
        """Battery terminal energy [J] of each mode change (prev, new) at ``interval``.

        Shape (M, M) for a scalar interval, (K, M, M) for an array of K.
        ICE start energy plus ERAD synchronisation (eq. 5.6):
        :func:`emsbench.model.rules.transition_energy_j`.
        """
        i = np.asarray(interval)
        flags = (np.ascontiguousarray(x, dtype=float) for x in (self.ice_start, self.erad_start, self.erad_stop))
        flat = rules.transition_energy_table(
            *flags, float(self.vehicle.transitions.ice_start_energy_j),
            *(np.ascontiguousarray(x[i].ravel(), dtype=float) for x in (self.erad_start_energy_j,
                                                                        self.erad_stop_energy_j)))
        return flat.reshape(i.shape + self.ice_start.shape)

    def nox_fuel_gps(self, interval, mode, t_ice_nm, fuel_gps) -> np.ndarray:
        """The tailpipe NOx of candidates as fuel [g/s] (a study's NOx price; zeros without one): the engine-out
        map (``engine.emissions``) at each candidate's engine speed and torque where it burns fuel, through the
        warm catalyst (its conversion at ``warm_c``: the optimisers plan warm), times the objective's fuel per
        gram of NOx."""
        weight = self.scenario.nox_weight_g_per_g(self.vehicle)
        t = np.asarray(t_ice_nm, dtype=float)
        if weight == 0.0:
            return np.zeros(t.shape)
        em = self.vehicle.engine.emissions
        w = self.omega_crank_radps[np.asarray(interval), np.asarray(mode)]
        out_gps = em.engine_out("nox", w, t, np.asarray(fuel_gps) > 0)
        return weight * out_gps * (1.0 - float(em.conversion["nox"](em.catalyst_warm_c)))

    def wear_fuel_w(self, p_batt_w, soc: float | None = None) -> np.ndarray:
        """The wear of candidates at battery power ``p_batt_w`` (N, ...) as fuel power [W]: their capacity loss
        (:func:`emsbench.model.rule_arrays.wear_of_power_array`) at the SoC ``soc`` (default: the mean of the
        scenario's initial SoC and target) times the objective's fuel per percent, per second. Zeros without a
        battery price."""
        weight = self.scenario.wear_weight_g_per_pct(self.vehicle)
        p = np.asarray(p_batt_w, dtype=float)
        if weight == 0.0:
            return np.zeros(p.shape)
        from emsbench.model import rule_arrays

        bat = self.vehicle.battery
        s = 0.5 * (self.scenario.soc_initial + self.scenario.soc_final) if soc is None else float(soc)
        u, r_d, r_c = (float(f(s)) for f in (bat.ocv_v, bat.r_discharge_ohm, bat.r_charge_ohm))
        loss = rule_arrays.wear_of_power_array(p, u, r_d, r_c, self.dt_s, bat.wear.cells_in_parallel,
                                               bat.wear.rule_parameters(bat.capacity_ah))
        return np.asarray(loss) * weight * (self.vehicle.engine.fuel_lhv_jpkg / 1000.0) / self.dt_s

    def max_wheel_power_w(self) -> np.ndarray:
        """Largest wheel power [W] each mode can deliver, (N, M), from torque limits alone
        (:func:`emsbench.model.demand.max_wheel_power_w`: a screen, not a feasibility proof)."""
        return demand.max_wheel_power_w(self.vehicle, *self.parts[:3])

    def check_drivable(self) -> None:
        """Raise InfeasibleError naming the first interval no mode can drive."""
        p_max = self.max_wheel_power_w()
        short = self.p_req_w > p_max + 1e-6
        bad = np.all(short | ~self.allowed, axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            # the mode that comes closest: its own demand (the coupled inertia differs by mode) and limit
            margin = np.where(self.allowed[i], p_max[i] - self.p_req_w[i], -np.inf)
            best = int(np.argmax(margin))
            need, have = float(self.p_req_w[i, best]), float(p_max[i, best])
            raise InfeasibleError(
                f"route '{self.grid.name}' is not drivable by vehicle '{self.vehicle.name}': "
                f"interval {i} (t = {self.grid.time_s[i]:g} s, v = {self.speed_mps[i] * 3.6:.1f} km/h, "
                f"a = {self.accel_mps2[i]:.2f} m/s^2) needs {need / 1e3:.1f} kW at the wheels in its best mode "
                f"({self.modes[best].label}), which delivers at most {have / 1e3:.1f} kW")
