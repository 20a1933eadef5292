"""Vehicle parameter sets: the typed, validated form of a vehicle YAML file.

A parameter set is data, not code (see ``data/spa_t8.yaml`` and its
``PROVENANCE.md``).  :func:`emsbench.vehicle.load_vehicle` turns a YAML file
plus its map CSVs into a :class:`Vehicle`; the component physics live in
:mod:`emsbench.vehicle.components` and only read these fields.

All fields are SI with the unit in the name; speeds of rotating parts are
[rad/s] here even where the YAML file gives them in rpm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from emsbench.model import rule_arrays, rules
from emsbench.vehicle.maps import Map1D, Map2D


@dataclass(frozen=True, eq=False)
class Chassis:
    """Longitudinal vehicle model parameters (thesis eq. 4.4-4.10)."""

    mass_kg: float
    wheel_radius_m: float
    drag_coefficient: float
    frontal_area_m2: float
    air_density_kgpm3: float
    rolling_resistance_cr0: float
    rolling_resistance_cr1_spm: float
    wheel_inertia_kgm2: float  # all wheels, axles and brake discs together
    gravity_mps2: float = 9.81


@dataclass(frozen=True, eq=False)
class Engine:
    """Internal combustion engine.

    ``fuel_rate_gps(omega, torque)`` covers torques from 0 to the full-load
    curve; below zero torque the fuel follows the Willans line down to zero at
    the drag (closed-throttle, fuel cut-off) torque.
    """

    fuel_rate_gps: Map2D  # axes: speed [rad/s], brake torque [Nm]; value [g/s]
    max_torque_nm: Map1D  # over speed [rad/s]
    drag_torque_nm: Map1D  # over speed [rad/s], <= 0
    idle_speed_radps: float
    max_speed_radps: float
    inertia_kgm2: float
    fuel_lhv_jpkg: float
    fuel_density_kgpl: float
    #: efficiency of the indicated work over speed [rad/s] (``efficiency_over_speed`` in the file):
    #: fuel = (T - T_drag(w)) w / (eta(w) LHV) above the drag torque, none at or below it; None: the map
    indicated_efficiency: Map1D | None = None
    #: the block's warm-up and the fuel of a cold engine (``engine.thermal``); None: always warm
    thermal: EngineThermal | None = None
    #: the engine-out emissions and the catalyst (``engine.emissions``); None: not modelled
    emissions: EngineEmissions | None = None


@dataclass(frozen=True)
class EngineThermal:
    """The engine's block and coolant as one lumped heat capacity, and the fuel of a cold engine (``engine.thermal``;
    FASTSim 3.1's ``FuelConverterThermal``, its stopped-vehicle convection at any speed): see
    :func:`~emsbench.model.heat_rules.lumped_step` and :func:`~emsbench.model.heat_rules.cold_fuel_factor`."""

    heat_capacity_jpk: float
    convection_length_m: float  #: the block's size for its area to ambient, pi L^2 / 4
    htc_wpm2k: float  #: heat transfer coefficient to ambient, the thermostat closed
    radiator_effectiveness: float  #: the conductance's gain with the thermostat fully open
    heat_share_to_block: float  #: of the fuel power that is not brake work
    thermostat_opens_c: float
    thermostat_span_c: float  #: fully open at thermostat_opens_c + this
    efficiency_offset_c: float  #: the efficiency coefficient's exponential (offset, lag, minimum)
    efficiency_lag_c: float
    efficiency_minimum: float
    max_temperature_c: float = 130.0  #: the model's valid range, above it the judge reports a violation

    @property
    def warm_c(self) -> float:
        """The warm engine's temperature [degC], the thermostat fully open (a ``hot`` soak starts there)."""
        return self.thermostat_opens_c + self.thermostat_span_c

    def rule_parameters(self) -> tuple:
        """The parameter tuple of the warm-up rules (:func:`~emsbench.model.heat_rules.cold_fuel_factor`)."""
        return (float(self.heat_capacity_jpk), float(self.convection_length_m), float(self.htc_wpm2k),
                float(self.radiator_effectiveness), float(self.heat_share_to_block), float(self.thermostat_opens_c),
                float(self.thermostat_span_c), float(self.efficiency_offset_c), float(self.efficiency_lag_c),
                float(self.efficiency_minimum))


#: the species of the engine's emission maps and the catalyst's conversion curves
SPECIES = ("hc", "co", "nox")


@dataclass(frozen=True, eq=False)
class EngineEmissions:
    """The engine-out emissions over speed and torque and the catalyst that converts them (``engine.emissions``;
    ADVISOR's engine and exhaust files): used with a scenario's ``soak``."""

    engine_out_gps: dict  #: species -> Map2D over speed [rad/s] and torque [Nm], the warm engine's [g/s]
    conversion: dict  #: species -> Map1D over the catalyst's temperature [degC], 0 to 1
    exhaust_heat_share: tuple[float, float]  #: of the fuel power not turned into work, at idle and at full speed
    air_fuel_ratio: float
    exhaust_cp_jpgk: float
    catalyst_heat_capacity_jpk: float
    catalyst_conductance_wpk: float  #: to ambient
    catalyst_warm_c: float  #: a ``hot`` soak's catalyst temperature

    def engine_out(self, species: str, omega_radps, t_nm, burning) -> np.ndarray:
        """The engine-out flow [g/s] of ``species`` at speed ``omega_radps`` and torque ``t_nm`` where the engine
        burns fuel (``burning``), 0 elsewhere: the warm engine's map, clipped at its edges."""
        burning = np.asarray(burning, dtype=bool)
        return np.where(burning, self.engine_out_gps[species](omega_radps, np.where(burning, t_nm, 0.0)), 0.0)


@dataclass(frozen=True, eq=False)
class ElectricMachine:
    """Electric machine with its inverter.

    ``electrical_power_w(omega, torque)`` is the DC power drawn (positive) or
    delivered (negative); its loss is that minus the mechanical power.
    """

    name: str
    max_torque_nm: Map1D  # motoring limit over speed [rad/s], >= 0
    min_torque_nm: Map1D  # generating limit over speed [rad/s], <= 0
    max_speed_radps: float
    inertia_kgm2: float
    electrical_power_w: Map2D  # axes: speed [rad/s], torque [Nm]


@dataclass(frozen=True, eq=False)
class Gearbox:
    """Stepped gearbox plus final drive on the front axle (thesis eq. 4.15-4.17, 5.12-5.13).

    Loss model, direction-aware: with input power P > 0 the output is
    ``efficiency * P``; with P < 0 (power flowing back from the wheels) the
    input receives ``efficiency * P_wheel``.  ``spin_loss_nm`` is a drag
    torque at the input shaft while a gear is engaged.
    """

    ratios: tuple[float, ...]  # gear 1..n, input speed / output speed
    final_drive_ratio: float
    efficiency: float
    spin_loss_nm: float
    inertia_kgm2: float  # input-shaft side, rotates only with a gear engaged
    launch_slip: bool = True  # 1st gear may slip below engine idle speed

    @property
    def n_gears(self) -> int:
        return len(self.ratios)


class EfficiencyTable:
    """Electrical power of a machine from an efficiency table over speed and |torque|.

    P_el = T w / eta(w, |T|) motoring and T w eta(w, |T|) generating, with eta
    interpolated bilinearly (DPM's machine model); zero at standstill.
    Called like a :class:`Map2D` of electrical power; ``x`` and ``y`` are the
    speed axis and the signed torque axis it covers.
    """

    def __init__(self, speed_radps, torque_nm, efficiency, name: str = "") -> None:
        self.eta = Map2D(speed_radps, torque_nm, efficiency, name=name)
        t = np.asarray(torque_nm, dtype=float)
        self.x = self.eta.x
        self.y = np.concatenate((-t[::-1], t[1:])) if t[0] == 0.0 else np.concatenate((-t[::-1], t))
        self.name = name

    def __call__(self, omega_radps, torque_nm):
        w = np.asarray(omega_radps, dtype=float)
        t = np.asarray(torque_nm, dtype=float)
        return rule_arrays.table_electric_array(t, w, self.eta(w, np.abs(t)))

    def at(self, omega_radps: float, torque_nm: float) -> float:
        """:meth:`__call__` at one point, in plain floats (the same rule)."""
        return rules.table_electric_w(torque_nm, omega_radps, self.eta.at(omega_radps, abs(torque_nm)))


class BeltDriven:
    """Electrical power of a belt-driven (P0) machine against the torque at its pulley on the crank side.

    The belt passes ``efficiency`` of the machine's power to the crankshaft
    when motoring and takes 1/``efficiency`` of it when generating, so the
    pulley torque is T_m eta (T_m > 0) or T_m / eta (T_m < 0); the machine's
    map ``inner`` is evaluated at the machine torque T_m.  The belt's loss is
    thus counted with the machine's.
    """

    def __init__(self, inner, efficiency: float) -> None:
        self.inner = inner
        self.efficiency = float(efficiency)

    def __call__(self, omega_radps, torque_nm):
        return self.inner(omega_radps, rule_arrays.directional_array(self.efficiency, torque_nm, False))

    def at(self, omega_radps: float, torque_nm: float) -> float:
        """:meth:`__call__` at one point, in plain floats (the same rule)."""
        return self.inner.at(omega_radps, rules.directional(self.efficiency, torque_nm, False))


@dataclass(frozen=True, eq=False)
class RearDrive:
    """Electric machine downstream of the gearbox: P4 (the other axle, the thesis's ERAD, eq. 4.18-4.21,
    5.14-5.15) or P3 (the gearbox output), with its reduction and, if decouplable, its clutch.

    ``reduction_ratio`` is machine speed over wheel speed and ``reduction_efficiency``
    the efficiency from the machine shaft to the wheels (for P3 its own stage and the final drive).
    """

    machine: ElectricMachine
    reduction_ratio: float
    reduction_efficiency: float
    reduction_inertia_kgm2: float  # rotates with the machine only when engaged
    sync_efficiency: float  # eq. 5.6: share of rotor kinetic energy recovered/charged
    sync_step_s: float = 1e-3  # Euler step h of eq. 5.9
    position: str = "P4"
    decouplable: bool = True  # a clutch disconnects it (ERAD on/off modes); else always turning


#: Wang et al. (2011)'s pre-exponential factor B over the C-rate (their Table 3)
WANG_C_RATES = (0.5, 2.0, 6.0, 10.0)
WANG_FACTORS = (31630.0, 21681.0, 12934.0, 15512.0)


@dataclass(frozen=True, eq=False)
class BatteryWear:
    """Capacity fade of the cells (``battery.wear`` in the vehicle file).

    ``model``: ``"wang2011"`` (Wang et al., J. Power Sources 196 (2011) 3942: the capacity loss
    ``B(C) exp(-(E_a - alpha C)/(R T)) Ah^z`` of a graphite/LiFePO4 cell, applied interval by interval in the
    severity-factor form, :func:`emsbench.model.rules.interval_wear_pct`) or ``"ah_throughput"`` (a constant
    throughput to end of life, ``life_ah``). The cell's current is the pack's over ``cells_in_parallel``; its
    throughput is scaled to the reference cell's by capacity (Wang et al.'s cells: 2.2 Ah, de-rated to 2 Ah in
    the paper's C-rates and Ah).
    """

    model: str
    cells_in_parallel: float
    temperature_k: float
    end_of_life_loss_pct: float
    activation_energy_jpmol: float = 31700.0
    c_rate_energy_jpmol: float = 370.3
    exponent: float = 0.55
    factor_c_rates: tuple[float, ...] = WANG_C_RATES
    factors: tuple[float, ...] = WANG_FACTORS
    reference_cell_ah: float = 2.0
    life_ah: float = float("nan")

    @staticmethod
    def none_parameters() -> tuple:
        """The parameter tuple of :func:`~emsbench.model.rules.interval_wear_pct` of no wear (model 0), of the
        same types as :meth:`rule_parameters`'s."""
        one = np.ones(1)
        return (0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, one, one, np.zeros(1), 1)

    def rule_parameters(self, pack_capacity_ah: float) -> tuple:
        """The parameter tuple of :func:`~emsbench.model.rules.interval_wear_pct` for a pack of this capacity."""
        from emsbench.model.lookup import curve_slopes

        xs = np.asarray(self.factor_c_rates, dtype=float)
        ys = np.asarray(self.factors, dtype=float)
        model = {"wang2011": 1, "ah_throughput": 2}[self.model]
        return (model, float(pack_capacity_ah / self.cells_in_parallel), float(self.reference_cell_ah),
                float(self.temperature_k), float(self.end_of_life_loss_pct), float(self.activation_energy_jpmol),
                float(self.c_rate_energy_jpmol), float(self.exponent), float(self.life_ah), xs, ys,
                curve_slopes(xs, ys), int(xs.size))


@dataclass(frozen=True, eq=False)
class BatteryThermal:
    """The cells as one lumped heat capacity (``battery.thermal``; ADVISOR 2003's ``ess`` thermal model, used with
    a scenario's ``soak``): the battery's loss heats them, a conductance to ambient cools them (larger with the
    cooling fan on, above ``fan_on_c`` while driving), and their temperature scales both resistances by
    :func:`~emsbench.model.heat_rules.resistance_temperature_factor` (1 at the temperature of the battery's table).
    """

    heat_capacity_jpk: float  #: the pack's
    conductance_wpk: float  #: to ambient, the fan off (and key off)
    fan_conductance_wpk: float  #: to ambient with the fan on
    fan_on_c: float  #: the fan runs above this temperature while driving; a ``hot`` soak starts here
    factor_temperatures_c: tuple[float, ...]  #: increasing
    resistance_factors: tuple[float, ...]  #: R(T) over the table's R, at those temperatures
    min_temperature_c: float  #: the model's valid range: outside it the judge reports a violation
    max_temperature_c: float

    @property
    def warm_c(self) -> float:
        """The cells' temperature after a ``hot`` soak [degC]: where the fan holds them while driving."""
        return self.fan_on_c

    def rule_parameters(self) -> tuple:
        """The parameter tuple of the cell rules (:func:`~emsbench.model.heat_rules.battery_interval`): heat
        capacity, the two conductances, the fan's temperature, 1/T [1/K] of the factor's points (decreasing) and
        the factors' logarithms."""
        inv_t = 1.0 / (np.asarray(self.factor_temperatures_c, dtype=float) + 273.15)
        return (float(self.heat_capacity_jpk), float(self.conductance_wpk), float(self.fan_conductance_wpk),
                float(self.fan_on_c), inv_t, np.log(np.asarray(self.resistance_factors, dtype=float)))


@dataclass(frozen=True, eq=False)
class Battery:
    """Thevenin battery model (thesis eq. 4.24-4.30), SoC-dependent.

    SoC steps by ``-I dt / Q`` when discharging and by
    ``-coulombic_efficiency * I dt / Q`` when charging.
    """

    ocv_v: Map1D  # over SoC
    r_discharge_ohm: Map1D  # over SoC
    r_charge_ohm: Map1D  # over SoC
    capacity_ah: float
    coulombic_efficiency: float
    discharge_power_max_w: float  # terminal power limits
    charge_power_max_w: float
    discharge_current_max_a: float
    charge_current_max_a: float  # positive number
    voltage_min_v: float
    voltage_max_v: float
    soc_min: float
    soc_max: float
    #: the cells' capacity fade (None: not modelled)
    wear: BatteryWear | None = None
    #: the cells' temperature and its resistance (``battery.thermal``, with a scenario's soak); None: not modelled
    thermal: BatteryThermal | None = None

    @property
    def capacity_as(self) -> float:
        """Capacity [A s]."""
        return self.capacity_ah * 3600.0

    def at_temperature(self, temp_c: float) -> Battery:
        """This battery with its cells at ``temp_c`` [degC] (``battery.thermal``): both resistance curves times
        the factor there (:func:`~emsbench.model.heat_rules.resistance_temperature_factor`), and the thermal
        model's factors over it, so that the resistance at any temperature is unchanged.  A problem's battery
        (:class:`~emsbench.problem.Problem`): what the optimisers plan with."""
        from dataclasses import replace

        from emsbench.model.heat_rules import resistance_temperature_factor

        f0 = float(resistance_temperature_factor(float(temp_c), *self.thermal.rule_parameters()[4:]))
        thermal = replace(self.thermal, resistance_factors=tuple(f / f0 for f in self.thermal.resistance_factors))
        return replace(self, r_discharge_ohm=self.r_discharge_ohm.scaled(factor_y=f0),
                       r_charge_ohm=self.r_charge_ohm.scaled(factor_y=f0), thermal=thermal)


@dataclass(frozen=True, eq=False)
class Transitions:
    """Transition costs between operating modes (thesis 5.4).

    ``shaft_kinetic_energy`` is ``"charged"`` (default: a mode change that
    speeds up a front shaft pays for its kinetic energy, see
    :class:`emsbench.problem.Problem`) or ``"ignored"`` (the thesis's and
    DPM's convention: such changes are free, so an optimiser that chooses
    gears can create energy).
    """

    ice_start_fuel_g: float
    ice_start_energy_j: float  # battery terminal energy of one engine start (rest to idle speed)
    downshift_fuel_g_per_gear: float  # fixed fuel per gear stepped down
    shaft_kinetic_energy: str = "charged"

    @property
    def charges_shaft_energy(self) -> bool:
        return self.shaft_kinetic_energy == "charged"


@dataclass(frozen=True, eq=False)
class Lever:
    """The engine's link to the wheels in a power-split or a series hybrid: a lever with three shafts.

    The engine (the planetary's carrier, or the gen-set's crank), the machine MG1 (the sun, or the
    generator) and the ring (the shaft geared to the wheels, which MG2 or the traction machine drives)
    obey one linear speed relation and one torque balance (:mod:`emsbench.model.lever`):

    ``w_mg1 = engine_coefficient w_engine + ring_coefficient w_ring``

    A planetary set with ring-to-sun tooth ratio k (the Willis equation): ``1 + k`` and ``-k``; a series
    gen-set with the generator at ``ratio`` times the engine speed: ``ratio`` and ``0`` (no mechanical
    path to the wheels).  The engine turns at one of ``engine_speeds_radps`` while it runs (the speed is
    a decision: each speed is a mode); ``regen_share`` is the largest share of a braking demand the
    powertrain may take back (the friction brakes take the rest).
    """

    family: str  # "power_split" or "series"
    engine_coefficient: float
    ring_coefficient: float
    engine_speeds_radps: tuple[float, ...]
    regen_share: float = 1.0
    #: MG2's speed over the ring's (power split: 1 with MG2 on the ring)
    mg2_ratio: float = 1.0
    #: the planetary's ring and sun teeth (power split), for the record
    ring_teeth: float | None = None
    sun_teeth: float | None = None

    @property
    def ring_share(self) -> float:
        """Share of the engine torque that reaches the ring, ``-ring_coefficient / engine_coefficient``
        (power split: k / (1 + k); series: 0)."""
        return -self.ring_coefficient / self.engine_coefficient


@dataclass(frozen=True, eq=False)
class Vehicle:
    """A complete parameter set.

    Topology: ``isg`` is the electric machine upstream of the gearbox at
    ``isg_position`` -- P0 (belt on the crankshaft; the belt's efficiency is
    folded into its map at load), P1 (on the crankshaft) or P2 (on the gearbox
    input, behind the clutch K0 when ``k0_clutch``) -- turning at ``isg_ratio``
    times its shaft; ``rear`` the machine downstream of it (P3 or P4).
    """

    name: str
    description: str
    chassis: Chassis
    engine: Engine
    gearbox: Gearbox
    battery: Battery
    aux_power_w: float
    transitions: Transitions
    equivalence_factor: float  # default costate for SoC correction of a single solve
    isg: ElectricMachine | None = None
    isg_ratio: float = 1.0
    rear: RearDrive | None = None
    source: str = ""
    parameters: dict = field(default_factory=dict)  # the flattened parameter tree as loaded
    isg_position: str = "P1"
    k0_clutch: bool = False
    #: a power-split or series hybrid: ``isg`` is then MG1 (the generator), ``rear`` MG2 (the traction
    #: machine) with the ring-to-wheel gear as its reduction, ``gearbox`` that gear alone (no ratios)
    lever: Lever | None = None

    @property
    def family(self) -> str:
        """``"parallel"``, ``"power_split"`` or ``"series"``."""
        return "parallel" if self.lever is None else self.lever.family

    @property
    def has_erad(self) -> bool:
        return self.rear is not None

    @property
    def erad_decouplable(self) -> bool:
        """A downstream machine with a clutch (ERAD on/off modes and synchronisation)."""
        return self.rear is not None and self.rear.decouplable

    @property
    def electric_in_gear(self) -> bool:
        """A P2 machine behind K0: modes with the engine off and a gear engaged (the machine drives)."""
        return self.isg is not None and self.isg_position == "P2" and self.k0_clutch

    @property
    def topology(self) -> str:
        """Machine positions, e.g. ``"P1+P4"`` or ``"P2 (K0)"``; ``"power split"`` or ``"series"``."""
        if self.lever is not None:
            return self.lever.family.replace("_", " ")
        parts = ([self.isg_position] if self.isg is not None else []) + (
            [self.rear.position] if self.rear is not None else [])
        return "+".join(parts) + (" (K0)" if self.k0_clutch else "")
