"""Problem = discretised route + vehicle + scenario, with everything per (interval, mode).

A :class:`Problem` precomputes what every strategy and the evaluator need
and must agree on (thesis 4.1-4.2): the wheel demand of each operating mode
(the reflected inertia depends on the engaged paths), the shaft speeds, which
modes are mechanically possible in each interval, and the transition
structure between modes (5.4).  Strategies read it; nothing here decides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench import kernels, rules
from emsbench.cycles import QuasiStaticGrid
from emsbench.errors import InfeasibleError, InputError
from emsbench.vehicle import components as comp
from emsbench.vehicle.modes import Mode, erad_sync_curve, erad_sync_energy_j, erad_sync_time_s, operating_modes
from emsbench.vehicle.params import Vehicle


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


class Problem:
    """The discretised optimal-control problem shared by strategies and evaluator.

    Arrays are indexed ``[interval]`` or ``[interval, mode]``; speeds in
    [rad/s], powers in [W], torques in [Nm].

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
        Shaft speeds at the interval boundaries (see :meth:`_shaft_speeds`).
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

    #: arrays indexed by mode (or mode pair) alone, never cut by :meth:`segment`
    _MODE_ARRAYS = frozenset(("ice_on", "erad_on", "gear", "ice_start", "erad_start", "erad_stop",
                              "downshift_gears", "gear_shift", "fixed_transition_fuel_g", "electric_gear",
                              "isg_on"))

    def __init__(self, grid: QuasiStaticGrid, vehicle: Vehicle, scenario: Scenario) -> None:
        scenario.validate(vehicle)
        self.grid = grid
        self.vehicle = vehicle
        self.scenario = scenario
        self.soc_min, self.soc_max = scenario.window(vehicle)
        self.dt_s = float(grid.dt_s)
        self.modes: tuple[Mode, ...] = operating_modes(vehicle)
        self.ice_on = np.array([md.ice_on for md in self.modes])
        self.erad_on = np.array([md.erad_on for md in self.modes])
        self.gear = np.array([md.gear for md in self.modes], dtype=np.int64)
        #: engine off with a gear engaged: a P2 machine behind K0 drives through the gearbox
        self.electric_gear = ~self.ice_on & (self.gear > 0)
        #: the upstream machine (ISG position) turns and may take torque
        self.isg_on = self.ice_on | self.electric_gear
        self.initial_mode = self.modes[-1].index  # key off

        ch = vehicle.chassis
        v = np.asarray(grid.speed_mps, dtype=float)
        self.speed_mps = v
        self.accel_mps2 = np.asarray(grid.accel_mps2, dtype=float)
        self.grade_rad = np.asarray(grid.grade_rad, dtype=float)
        self.omega_wheel_radps = v / ch.wheel_radius_m
        self.omega_wheel_start_radps = np.asarray(grid.speed_start_mps, dtype=float) / ch.wheel_radius_m
        self._interval_speeds(vehicle)
        self._demand_and_inertia(vehicle)
        self.allowed = self._mechanically_possible(vehicle, grid.gear)
        self._transition_structure(vehicle)

    # ------------------------------------------------------------ construction steps
    def _interval_speeds(self, vehicle: Vehicle) -> None:
        """Shaft speeds during each interval, per mode (N, M) [rad/s], and the launch slip flags."""
        gb, eng = vehicle.gearbox, vehicle.engine
        n, m = self.omega_wheel_radps.size, len(self.modes)
        ratios = np.concatenate(([0.0], np.asarray(gb.ratios, dtype=float)))[self.gear]  # (M,)
        self.omega_gbin_radps = np.outer(self.omega_wheel_radps, ratios * gb.final_drive_ratio)
        self.omega_gbin_radps[:, self.gear == 0] = 0.0
        idle = eng.idle_speed_radps
        in_gear = self.ice_on & (self.gear > 0)
        slip = np.zeros((n, m), dtype=bool)
        if gb.launch_slip:
            slip[:, in_gear & (self.gear == 1)] = True
            slip &= self.omega_gbin_radps < idle
        self.slip = slip
        crank = np.where(in_gear[None, :], self.omega_gbin_radps, 0.0)
        crank = np.where(slip | (self.ice_on & (self.gear == 0))[None, :], idle, crank)
        self.omega_crank_radps = crank
        if vehicle.isg is None:
            self.omega_isg_radps = np.zeros_like(crank)
        elif vehicle.electric_in_gear:  # behind K0: with the engine, or alone on the gearbox input
            self.omega_isg_radps = np.where(self.ice_on[None, :], crank, self.omega_gbin_radps) * vehicle.isg_ratio
        else:
            self.omega_isg_radps = crank * vehicle.isg_ratio
        self.omega_erad_radps = (self.omega_wheel_radps * vehicle.rear.reduction_ratio
                                 if vehicle.rear is not None else np.zeros(n))
        self._shaft_speeds(vehicle, ratios * gb.final_drive_ratio)

    def _demand_and_inertia(self, vehicle: Vehicle) -> None:
        """The wheel demand per mode and the inertia powers of the shafts upstream of it.

        Inertia where it sits (thesis eq. 4.11-4.21 written shaft by shaft): the vehicle, the
        wheels and the rear reduction (while coupled) at the axle, in the wheel demand; the
        crankshaft (engine + ISG) and the gearbox input upstream of the gear mesh, the ERAD rotor
        upstream of its reduction, so their inertia power is not passed through an efficiency.
        """
        ch, gb = vehicle.chassis, vehicle.gearbox
        v = self.speed_mps
        n, m = v.size, len(self.modes)
        j_axle = np.zeros((n, m))
        if vehicle.rear is not None:
            j_axle += np.where(self.erad_on, vehicle.rear.reduction_inertia_kgm2, 0.0)[None, :]
        self.extra_inertia_kgm2 = j_axle
        self.t_req_nm = comp.wheel_torque_demand_nm(ch, v[:, None], self.accel_mps2[:, None],
                                                    self.grade_rad[:, None], j_axle)
        self.p_req_w = self.t_req_nm * self.omega_wheel_radps[:, None]
        self.road_load_w = comp.road_load_force_n(ch, v, self.grade_rad) * v
        dt = self.dt_s
        crank = self.omega_crank_radps
        e_crank = 0.5 * self.j_crank_kgm2 * np.diff(self.omega_crank_boundary_radps ** 2, axis=0)
        self.p_inertia_crank_w = e_crank / dt
        if vehicle.electric_in_gear:
            # the P2 rotor turns with the crankshaft (K0 closed) or alone on the gearbox input (K0 open):
            # its inertia power joins the crank side's, which in the electric modes is the rotor alone
            # (the engine stands still), as a torque at the gearbox input
            p_rotor = (0.5 * vehicle.isg.inertia_kgm2 / dt) * np.diff(self.omega_isg_boundary_radps ** 2, axis=0)
            self.p_inertia_crank_w = self.p_inertia_crank_w + p_rotor
            crank = np.where(self.electric_gear[None, :], self.omega_gbin_radps, crank)
        safe_crank = np.where(crank > 0, crank, 1.0)
        self.tau_inertia_crank_nm = np.where(crank > 0, self.p_inertia_crank_w / safe_crank, 0.0)
        self.p_inertia_gbin_w = (0.5 * gb.inertia_kgm2 / dt) * np.diff(self.omega_gbin_boundary_radps ** 2, axis=0)
        if vehicle.rear is not None:
            self.p_inertia_erad_w = ((0.5 * vehicle.rear.machine.inertia_kgm2 / dt)
                                     * np.diff(self.omega_erad_boundary_radps ** 2))
        else:
            self.p_inertia_erad_w = np.zeros(n)

    def _mechanically_possible(self, vehicle: Vehicle, cycle_gear: np.ndarray | None) -> np.ndarray:
        """(N, M) bool: every shaft within its speed range, and the cycle's prescribed gear if any."""
        gb, eng = vehicle.gearbox, vehicle.engine
        crank, idle = self.omega_crank_radps, eng.idle_speed_radps
        allowed = np.ones(crank.shape, dtype=bool)
        ok_crank = (crank <= eng.max_speed_radps * (1 + 1e-12)) & (crank >= idle * (1 - 1e-12))
        allowed &= np.where(self.ice_on[None, :], ok_crank, True)
        if vehicle.isg is not None:
            allowed &= np.where(self.isg_on[None, :],
                                self.omega_isg_radps <= vehicle.isg.max_speed_radps * (1 + 1e-12), True)
        if vehicle.rear is not None:
            ok_erad = self.omega_erad_radps <= vehicle.rear.machine.max_speed_radps * (1 + 1e-12)
            allowed &= np.where(self.erad_on[None, :], ok_erad[:, None], True)
        if cycle_gear is not None:
            g = np.asarray(cycle_gear, dtype=np.int64)
            if g.max(initial=0) > gb.n_gears:
                raise InputError(f"the cycle prescribes gear {g.max()} but the vehicle "
                                 f"'{vehicle.name}' has {gb.n_gears} gears", field="gear")
            # every mode with a gear (or the engine on) follows the prescription; coasting with the
            # engine off in neutral stays possible
            allowed &= np.where((self.ice_on | (self.gear > 0))[None, :], self.gear[None, :] == g[:, None], True)
        return allowed

    def _transition_structure(self, vehicle: Vehicle) -> None:
        """Which mode pairs start or stop a machine or shift, and what each change costs (5.4)."""
        eng = vehicle.engine
        n, m = self.omega_wheel_radps.size, len(self.modes)
        prev, new = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        self.ice_start = ~self.ice_on[prev] & self.ice_on[new]
        self.erad_start = ~self.erad_on[prev] & self.erad_on[new]
        self.erad_stop = self.erad_on[prev] & ~self.erad_on[new]
        g_prev, g_new = self.gear[prev], self.gear[new]
        engaged = (g_prev > 0) & (g_new > 0)
        self.downshift_gears = np.where(engaged, np.maximum(g_prev - g_new, 0), 0)
        self.gear_shift = engaged & (g_prev != g_new)
        tr = vehicle.transitions
        self.fixed_transition_fuel_g = (self.ice_start * tr.ice_start_fuel_g
                                        + self.downshift_gears * tr.downshift_fuel_g_per_gear)
        self.shaft_fuel_efficiency = comp.engine_peak_efficiency(eng)
        if tr.charges_shaft_energy:
            self.shaft_fuel_g = self.shaft_energy_charged_j(np.arange(n)) / (
                self.shaft_fuel_efficiency * eng.fuel_lhv_jpkg / 1000.0)
        else:
            self.shaft_fuel_g = np.zeros((n, m, m))
        self.transition_fuel_g = self.shaft_fuel_g + self.fixed_transition_fuel_g[None, :, :]
        if vehicle.rear is not None:
            self._sync_curve = erad_sync_curve(vehicle.rear)
            w_sync = self.omega_wheel_start_radps * vehicle.rear.reduction_ratio
            self.erad_sync_time_s = erad_sync_time_s(vehicle.rear, w_sync, self._sync_curve)
            self.erad_start_energy_j = erad_sync_energy_j(vehicle.rear, w_sync, starting=True)
            self.erad_stop_energy_j = erad_sync_energy_j(vehicle.rear, w_sync, starting=False)
        else:
            self._sync_curve = None
            self.erad_sync_time_s = np.zeros(n)
            self.erad_start_energy_j = np.zeros(n)
            self.erad_stop_energy_j = np.zeros(n)

    # ------------------------------------------------------------ shaft kinetic energy
    def _shaft_speeds(self, vehicle: Vehicle, total_ratio: np.ndarray) -> None:
        """Shaft speeds at the interval boundaries, per mode (N+1, M) [rad/s].

        At boundary k the vehicle has the speed v_k (interval k's start, the
        previous interval's end).  In gear the gearbox input turns at
        v_k i_gb i_fd / r; the crankshaft with it, except in 1st gear with a
        launch element, where it never turns slower than idle (the element
        slips); in neutral the crankshaft idles; with the engine off both stand
        still.  A coupled ERAD turns at v_k i_egb / r.  The speed at a boundary
        depends only on v_k and the mode, so within one mode the kinetic energy
        of consecutive intervals telescopes, and a change of mode changes it by
        the difference of the two modes' speeds at the same boundary.
        """
        eng, gb = vehicle.engine, vehicle.gearbox
        in_gear = self.gear > 0  # the gearbox input turns (with the engine, or driven by a P2 machine)
        r = vehicle.chassis.wheel_radius_m
        v_b = np.append(np.asarray(self.grid.speed_start_mps, dtype=float),
                        float(np.asarray(self.grid.speed_end_mps)[-1]) if self.n_intervals else 0.0)
        w_wh = v_b / r
        gbin = np.where(in_gear[None, :], np.outer(w_wh, total_ratio), 0.0)
        crank = np.where(self.ice_on[None, :], gbin, 0.0)
        if gb.launch_slip:
            first = self.ice_on & in_gear & (self.gear == 1)
            crank[:, first] = np.maximum(crank[:, first], eng.idle_speed_radps)
        crank[:, self.ice_on & (self.gear == 0)] = eng.idle_speed_radps
        self.omega_gbin_boundary_radps = gbin
        self.omega_crank_boundary_radps = crank
        self.omega_erad_boundary_radps = (w_wh * vehicle.rear.reduction_ratio if vehicle.rear is not None
                                          else np.zeros_like(w_wh))
        if vehicle.electric_in_gear:
            # a P2 machine behind K0 has a shaft of its own: with the engine, or on the gearbox input
            self.omega_isg_boundary_radps = np.where(self.ice_on[None, :], crank, gbin) * vehicle.isg_ratio
            self.j_crank_kgm2 = eng.inertia_kgm2
        else:
            self.omega_isg_boundary_radps = None  # on the crankshaft: its inertia is in j_crank_kgm2
            self.j_crank_kgm2 = eng.inertia_kgm2 + (vehicle.isg.inertia_kgm2 * vehicle.isg_ratio ** 2
                                                     if vehicle.isg is not None else 0.0)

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
        return kernels.shift_sequence(np.ascontiguousarray(self.gear[modes], dtype=np.int64),
                                      np.ascontiguousarray(standing[:modes.size]), int(self.gear[init]))

    def shaft_energy_change_j(self, boundary, prev, new) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic energy change [J] of the crankshaft and of the gearbox input at a mode change.

        ``boundary`` k is the start of interval k, ``prev`` the mode of
        interval k-1 and ``new`` that of interval k (all broadcast).  Returns
        ``(crank_j, gbin_j)``: 1/2 J (w_new^2 - w_prev^2) of each shaft, the
        whole change (an engine start counts from rest).
        """
        k = np.asarray(boundary)
        wc, wg = self.omega_crank_boundary_radps, self.omega_gbin_boundary_radps
        crank = 0.5 * self.j_crank_kgm2 * (wc[k, new] ** 2 - wc[k, prev] ** 2)
        gbin = 0.5 * self.vehicle.gearbox.inertia_kgm2 * (wg[k, new] ** 2 - wg[k, prev] ** 2)
        if self.omega_isg_boundary_radps is not None:  # a P2 rotor behind K0, counted on the crank side
            wm = self.omega_isg_boundary_radps
            crank = crank + 0.5 * self.vehicle.isg.inertia_kgm2 * (wm[k, new] ** 2 - wm[k, prev] ** 2)
        return crank, gbin

    def shaft_energy_charged_j(self, boundary, prev=None, new=None) -> np.ndarray:
        """Mechanical energy [J] an actuator must add to the front shafts at a mode change.

        Model (``transitions.shaft_kinetic_energy: charged``): an increase of a
        shaft's kinetic energy is supplied by the engine, which runs after
        every change that speeds a front shaft up, and is charged as fuel at
        the engine's peak brake efficiency (:attr:`shaft_fuel_efficiency`); a
        decrease is dissipated (clutch slip, engine friction), never
        recovered.  An engine start counts from idle speed: the start cost
        (``ice_start_energy_j``) brings the crankshaft from rest to idle (where
        it is less than the kinetic energy at idle, the rest is charged here).
        Each shaft is charged on its own (no exchange through a clutch is
        credited).  ``prev``/``new`` default to every pair: shape
        ``(len(boundary), M, M)``.
        """
        k = np.asarray(boundary)
        if prev is None:
            k = k[..., None, None]
            prev = np.arange(self.n_modes)[:, None]
            new = np.arange(self.n_modes)[None, :]
        crank, gbin = self.shaft_energy_change_j(k, prev, new)
        start = ~self.ice_on[prev] & self.ice_on[new]
        e_idle = 0.5 * self.j_crank_kgm2 * self.vehicle.engine.idle_speed_radps ** 2
        crank = np.where(start, crank - min(e_idle, self.vehicle.transitions.ice_start_energy_j), crank)
        return np.maximum(crank, 0.0) + np.maximum(gbin, 0.0)

    # ------------------------------------------------------------ helpers
    def segment(self, start: int, stop: int, soc_initial: float, soc_final: float,
                initial_mode: int | None = None) -> "Problem":
        """The sub-problem of intervals ``start:stop`` with its own SoC boundary values.

        Used by the solution split (thesis 5.7).  ``initial_mode`` is the mode
        the vehicle is in when the segment starts (default: key off).
        """
        import copy
        import dataclasses

        n = self.n_intervals
        if not 0 <= start < stop <= n:
            raise ValueError(f"segment [{start}, {stop}) outside [0, {n})")
        sub = copy.copy(self)
        for key, value in vars(self).items():
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n \
                    and key not in self._MODE_ARRAYS:
                setattr(sub, key, value[start:stop])
            elif key.endswith("_boundary_radps") and value is not None:
                setattr(sub, key, value[start:stop + 1])
        g = self.grid
        fields = {f.name: getattr(g, f.name) for f in dataclasses.fields(g)}
        for name, value in fields.items():
            if isinstance(value, np.ndarray) and value.shape[:1] == (n,):
                fields[name] = value[start:stop]
        sub.grid = dataclasses.replace(g, **{k: v for k, v in fields.items() if k != "dt_s"})
        sub.scenario = dataclasses.replace(self.scenario, soc_initial=float(soc_initial),
                                           soc_final=float(soc_final),
                                           soc_min=self.soc_min, soc_max=self.soc_max)
        if initial_mode is not None:
            sub.initial_mode = int(initial_mode)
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
        :func:`emsbench.rules.transition_energy_j`.
        """
        i = np.asarray(interval)
        flags = (np.ascontiguousarray(x, dtype=float) for x in (self.ice_start, self.erad_start, self.erad_stop))
        flat = rules.transition_energy_table(
            *flags, float(self.vehicle.transitions.ice_start_energy_j),
            *(np.ascontiguousarray(x[i].ravel(), dtype=float) for x in (self.erad_start_energy_j,
                                                                        self.erad_stop_energy_j)))
        return flat.reshape(i.shape + self.ice_start.shape)

    def max_wheel_power_w(self) -> np.ndarray:
        """Largest wheel power [W] each mode can deliver, (N, M), from torque limits alone.

        Battery limits are not applied: this is a screen for routes that no
        mode can drive, not a feasibility proof.
        """
        veh = self.vehicle
        n, m = self.n_intervals, self.n_modes
        front = np.zeros((n, m))
        in_gear = self.ice_on & (self.gear > 0)
        ev = self.electric_gear
        if ev.any() and veh.isg is not None:
            w = self.omega_isg_radps[:, ev]
            t = veh.isg_ratio * comp.machine_torque_limits_nm(veh.isg, w)[1]
            front[:, ev] = comp.front_wheel_power_w(veh.gearbox, t, self.omega_gbin_radps[:, ev],
                                                    self.tau_inertia_crank_nm[:, ev], self.p_inertia_gbin_w[:, ev])
        if in_gear.any():
            w = self.omega_crank_radps[:, in_gear]
            t = comp.engine_torque_limits_nm(veh.engine, w)[1]
            if veh.isg is not None:
                t = t + veh.isg_ratio * comp.machine_torque_limits_nm(veh.isg, w * veh.isg_ratio)[1]
            front[:, in_gear] = comp.front_wheel_power_w(veh.gearbox, t, self.omega_gbin_radps[:, in_gear],
                                                         self.tau_inertia_crank_nm[:, in_gear],
                                                         self.p_inertia_gbin_w[:, in_gear])
        rear = np.zeros(n)
        if veh.rear is not None:
            w = self.omega_erad_radps
            t = comp.machine_torque_limits_nm(veh.rear.machine, w)[1]
            rear = comp.rear_wheel_power_w(veh.rear, t, w, self.p_inertia_erad_w)
        total = front + np.where(self.erad_on[None, :], rear[:, None], 0.0)
        return np.where(self.allowed, total, -np.inf)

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
