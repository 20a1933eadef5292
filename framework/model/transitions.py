"""The transition structure between modes: which changes start or stop a machine or shift, and their cost (5.4).

Also the front shafts' kinetic energy at a mode change (``transitions.shaft_kinetic_energy: charged``) and
the ERAD synchronisation per interval (5.6, 5.9).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from emsbench.compiled import _jit, _jit_inline
from emsbench.model.kinematics import Kinematics, ModeSet
from emsbench.model.parts import Part, fixed, per_interval
from emsbench.vehicle import components as comp
from emsbench.vehicle.modes import erad_sync_curve, erad_sync_energy_j, erad_sync_time_s
from emsbench.vehicle.params import Vehicle


@dataclasses.dataclass(frozen=True, eq=False)
class Transitions(Part):
    """Mode pairs (previous, new) as (M, M) arrays; their costs per interval as (N, M, M) or (N,)."""

    ice_start: np.ndarray = fixed()
    erad_start: np.ndarray = fixed()
    erad_stop: np.ndarray = fixed()
    #: gears stepped down by the change (0 unless both modes are in gear)
    downshift_gears: np.ndarray = fixed()
    gear_shift: np.ndarray = fixed()
    #: the fixed engine-start and downshift fuel of each change (5.4) [g]
    fixed_transition_fuel_g: np.ndarray = fixed()
    #: the engine's peak brake efficiency, at which shaft kinetic energy is charged as fuel
    shaft_fuel_efficiency: float = fixed()
    #: (N, M, M) the shafts' kinetic energy as fuel (zeros unless ``charged``) [g]
    shaft_fuel_g: np.ndarray = per_interval()
    #: (N, M, M) fuel of a change into interval n: the fixed fuel plus the shafts' [g]
    transition_fuel_g: np.ndarray = per_interval()
    #: (N,) ERAD synchronisation time and battery energy of engaging and disengaging at each interval's start
    erad_sync_time_s: np.ndarray = per_interval()
    erad_start_energy_j: np.ndarray = per_interval()
    erad_stop_energy_j: np.ndarray = per_interval()


def mode_transitions(vehicle: Vehicle, ms: ModeSet, kin: Kinematics) -> Transitions:
    """Which mode pairs start or stop a machine or shift, and what each change costs (5.4)."""
    eng = vehicle.engine
    n, m = kin.omega_wheel_radps.size, len(ms.modes)
    prev, new = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    ice_start = ~ms.ice_on[prev] & ms.ice_on[new]
    g_prev, g_new = ms.gear[prev], ms.gear[new]
    engaged = (g_prev > 0) & (g_new > 0)
    downshift = np.where(engaged, np.maximum(g_prev - g_new, 0), 0)
    tr = vehicle.transitions
    fixed_fuel = ice_start * tr.ice_start_fuel_g + downshift * tr.downshift_fuel_g_per_gear
    efficiency = comp.engine_peak_efficiency(eng)
    if tr.charges_shaft_energy:
        shaft_fuel = shaft_energy_charged_j(vehicle, ms, kin, np.arange(n)) / (efficiency * eng.fuel_lhv_jpkg / 1000.0)
    else:
        shaft_fuel = np.zeros((n, m, m))
    if vehicle.rear is not None:
        w_sync = kin.omega_wheel_start_radps * vehicle.rear.reduction_ratio
        sync_time = erad_sync_time_s(vehicle.rear, w_sync, erad_sync_curve(vehicle.rear))
        e_start = erad_sync_energy_j(vehicle.rear, w_sync, starting=True)
        e_stop = erad_sync_energy_j(vehicle.rear, w_sync, starting=False)
    else:
        sync_time, e_start, e_stop = np.zeros(n), np.zeros(n), np.zeros(n)
    return Transitions(ice_start=ice_start, erad_start=~ms.erad_on[prev] & ms.erad_on[new],
                       erad_stop=ms.erad_on[prev] & ~ms.erad_on[new], downshift_gears=downshift,
                       gear_shift=engaged & (g_prev != g_new), fixed_transition_fuel_g=fixed_fuel,
                       shaft_fuel_efficiency=efficiency, shaft_fuel_g=shaft_fuel,
                       transition_fuel_g=shaft_fuel + fixed_fuel[None, :, :], erad_sync_time_s=sync_time,
                       erad_start_energy_j=e_start, erad_stop_energy_j=e_stop)


def shaft_energy_change_j(vehicle: Vehicle, kin: Kinematics, boundary, prev, new) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic energy change [J] of the crankshaft and of the gearbox input at a mode change.

    ``boundary`` k is the start of interval k, ``prev`` the mode of
    interval k-1 and ``new`` that of interval k (all broadcast).  Returns
    ``(crank_j, gbin_j)``: 1/2 J (w_new^2 - w_prev^2) of each shaft, the
    whole change (an engine start counts from rest).
    """
    k = np.asarray(boundary)
    wc, wg = kin.omega_crank_boundary_radps, kin.omega_gbin_boundary_radps
    crank = 0.5 * kin.j_crank_kgm2 * (wc[k, new] ** 2 - wc[k, prev] ** 2)
    gbin = 0.5 * vehicle.gearbox.inertia_kgm2 * (wg[k, new] ** 2 - wg[k, prev] ** 2)
    if kin.omega_isg_boundary_radps is not None:  # a P2 rotor behind K0, counted on the crank side
        wm = kin.omega_isg_boundary_radps
        crank = crank + 0.5 * vehicle.isg.inertia_kgm2 * (wm[k, new] ** 2 - wm[k, prev] ** 2)
    return crank, gbin


def shaft_energy_charged_j(vehicle: Vehicle, ms: ModeSet, kin: Kinematics, boundary, prev=None,
                           new=None) -> np.ndarray:
    """Mechanical energy [J] an actuator must add to the front shafts at a mode change.

    Model (``transitions.shaft_kinetic_energy: charged``): an increase of a
    shaft's kinetic energy is supplied by the engine, which runs after
    every change that speeds a front shaft up, and is charged as fuel at
    the engine's peak brake efficiency (``shaft_fuel_efficiency``); a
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
        prev = np.arange(len(ms.modes))[:, None]
        new = np.arange(len(ms.modes))[None, :]
    crank, gbin = shaft_energy_change_j(vehicle, kin, k, prev, new)
    start = ~ms.ice_on[prev] & ms.ice_on[new]
    e_idle = 0.5 * kin.j_crank_kgm2 * vehicle.engine.idle_speed_radps ** 2
    crank = np.where(start, crank - min(e_idle, vehicle.transitions.ice_start_energy_j), crank)
    return np.maximum(crank, 0.0) + np.maximum(gbin, 0.0)


@_jit_inline
def gear_walk(gear, standing, last, prev_gear):
    """One interval of the walk over the gears (:func:`shift_sequence`): ``(downshift gears, gear shift, the last
    engaged gear after it)`` of an interval in ``gear`` (0: none) after the last engaged gear ``last`` and the
    previous interval's gear ``prev_gear``.  A stop (``standing``) right after an interval outside a gear resets
    the last engaged gear; an interval in gear counts a shift from it and the gears stepped down."""
    if prev_gear == 0 and standing:
        last = 0
    down = 0
    shift = False
    if gear > 0:
        if last > 0:
            down = max(last - gear, 0)
            shift = last != gear
        last = gear
    return down, shift, last


@_jit
def shift_sequence(gears, standing, last):
    """``Problem.shift_sequence``'s walk over the intervals' gears (N,) from the last engaged gear ``last``
    (:func:`gear_walk` interval by interval).  Returns (downshift gears, gear shift), (N,) each.
    """
    n = gears.size
    down = np.zeros(n, dtype=np.int64)
    shift = np.zeros(n, dtype=np.bool_)
    prev_gear = last
    for k in range(n):
        g = gears[k]
        down[k], shift[k], last = gear_walk(g, standing[k], last, prev_gear)
        prev_gear = g
    return down, shift
