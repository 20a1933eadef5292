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


@dataclass(frozen=True, eq=False)
class RearDrive:
    """Electric rear axle drive: machine, reduction (EGB) and disconnect clutch (eq. 4.18-4.21, 5.14-5.15)."""

    machine: ElectricMachine
    reduction_ratio: float
    reduction_efficiency: float
    reduction_inertia_kgm2: float  # rotates with the machine only when engaged
    sync_efficiency: float  # eq. 5.6: share of rotor kinetic energy recovered/charged
    sync_step_s: float = 1e-3  # Euler step h of eq. 5.9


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

    @property
    def capacity_as(self) -> float:
        """Capacity [A s]."""
        return self.capacity_ah * 3600.0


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
class Vehicle:
    """A complete parameter set.  ``isg`` sits on the crankshaft at ``isg_ratio``."""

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

    @property
    def has_erad(self) -> bool:
        return self.rear is not None
