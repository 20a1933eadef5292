"""The candidates of the power split, mode by mode: the machines' powers and the engine's fuel per torque.

:func:`emsbench.optimal.split.build_split_table` calls one builder per kind of mode: electric only,
the engine idling (charging through the ISG), the engine in gear (with the ERAD by logic), and the
three-actuator envelope of scenario 4 (thesis 5.5); the front shafts and the rear axle are the pieces
they share.  The compiled rows are :mod:`emsbench.optimal.split_kernels` and
:mod:`emsbench.optimal.table_kernels`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.model import lookup, rules
from emsbench.optimal import split_kernels, table_kernels
from emsbench.problem import Problem
from emsbench.vehicle import components as comp
from emsbench.vehicle.maps import Map2D

_INF = np.inf

#: power tolerance of the demand balance [W]
_TOL_W = rules.POWER_TOL_ABS_W


def _machine_power_rows(machine, omega_rows, torque):
    """Electrical power [W] of a machine at one speed per row (R,) and torques (R, C): its map, row by row.

    A machine given by a power map (:class:`~emsbench.vehicle.maps.Map2D`)
    is looked up with the speed's grid cell found once per row
    (:func:`~emsbench.model.lookup.map_rows`, the map's own
    operations); other machine models (an efficiency table, a belt) are
    called as they are.
    """
    table = machine.electrical_power_w
    w = np.asarray(omega_rows, dtype=float)
    if isinstance(table, Map2D):
        t = np.ascontiguousarray(np.broadcast_to(np.asarray(torque, dtype=float), (w.size,) + np.shape(torque)[1:]))
        return lookup.map_rows(table.x, table.y, table.z, w, t.reshape(w.size, -1)).reshape(t.shape)
    return comp.machine_electrical_power_w(machine, w.reshape((-1,) + (1,) * (np.ndim(torque) - 1)), torque)


def fuel_power_w(engine, omega_rows, rows, m, t_ice, out, lhv_jpg):
    """Fuel power [W] (eq. 5.17) of the engine torques ``t_ice[rows, m]`` at one crank speed per row (R,),
    written into ``out[rows, m]`` (the table's (N, M, K) arrays).

    ``components.engine_fuel_rate_gps`` times the heating value; a fuel map
    is looked up row by row (:func:`~emsbench.optimal.split_kernels.engine_fuel_power`),
    an engine given by its indicated efficiency through the components' formula.
    """
    if engine.indicated_efficiency is None and isinstance(engine.fuel_rate_gps, Map2D):
        mp = engine.fuel_rate_gps
        w = np.asarray(omega_rows, dtype=float)
        drag = np.asarray(engine.drag_torque_nm(w), dtype=float)
        split_kernels.engine_fuel_power((mp.x, mp.y, mp.z), w, drag, float(lhv_jpg), (rows, m), t_ice, out)
    else:
        out[rows, m] = comp.engine_fuel_rate_gps(engine, omega_rows[:, None], t_ice[rows, m]) * lhv_jpg


def _linspace_rows(lo, hi, k):
    """(R, k) grid from per-row bounds lo..hi."""
    f = np.linspace(0.0, 1.0, k)
    return lo[:, None] + (hi - lo)[:, None] * f[None, :]


class _MachineCurves:
    """Fast electrical power of a machine at fixed speed per row, any torque.

    The 2-D loss map is sampled once per row on a uniform torque grid between
    the row's torque limits; torques in between are interpolated linearly.
    """

    def __init__(self, machine, omega_rows, n_grid: int = 241):
        self.lo, self.hi = (np.asarray(x, dtype=float) for x in comp.machine_torque_limits_nm(machine, omega_rows))
        self.n = n_grid
        grid = _linspace_rows(self.lo, self.hi, n_grid)
        self.values = _machine_power_rows(machine, omega_rows, grid)
        self.step = np.where(self.hi > self.lo, (self.hi - self.lo) / (n_grid - 1), 1.0)

    def __call__(self, rows, torque, good=None):
        """Electrical power at ``torque`` for the given row indices (broadcast); +inf where not ``good``.

        Linear between the grid points: ``x = (t - lo) / step``, the grid cell
        ``floor(x)`` clipped to the grid, the fraction ``x - j`` clipped to
        [0, 1] (:func:`~emsbench.optimal.split_kernels.curve_power`).
        """
        rows, torque = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(torque, dtype=float))
        shape = torque.shape
        ok = np.ones(shape, dtype=bool) if good is None else np.broadcast_to(good, shape)
        out = split_kernels.curve_power(self.lo, self.step, self.values, np.ascontiguousarray(rows).ravel(),
                                        *(np.ascontiguousarray(a).reshape(a.size, 1) for a in (torque, ok)))
        return out.reshape(shape)


def isg_lattice(t_drag, t_max, i_lo, i_hi, ratio, n_ice, n_isg):
    """Engine and ISG torque grids of the three-actuator modes, on a common crank-torque lattice.

    The engine grid has ``n_ice`` points from drag to full-load torque (step
    d_ice); the ISG grid has step d_ice / (ratio q) with the smallest integer
    q that makes it at least as fine as ``n_isg`` points over the ISG range,
    and contains zero; the ISG limits are added as extra points.  Every
    engine/ISG pair on the grids then lands on the crank-torque lattice
    ``base + l * ratio * d_isg``, so everything that depends only on the crank
    torque (front power, the ERAD torque closing the demand, its losses) is
    computed once per lattice point instead of once per pair.

    Returns per row: q, d_isg, k_min (first ISG grid index, ISG torque
    k * d_isg) and the number of ISG grid points.
    """
    d_ice = (t_max - t_drag) / (n_ice - 1)
    span = np.maximum(i_hi - i_lo, 1e-12)
    d_target = span / (n_isg - 1)
    q = np.maximum(1, np.ceil(d_ice / (ratio * d_target) - 1e-9)).astype(np.int64)
    q = np.where(d_ice > 0, q, 0)  # the engine's torque fixed (a P2 machine alone): one lattice for all
    d_isg = np.where(d_ice > 0, d_ice / (ratio * np.maximum(q, 1)), d_target)
    k_min = np.ceil(i_lo / d_isg - 1e-9).astype(np.int64)
    k_max = np.floor(i_hi / d_isg + 1e-9).astype(np.int64)
    return q, d_isg, k_min, k_max - k_min + 1


def three_actuator_envelope(p, rows, m, front: FrontShafts, rear: RearAxle, p_req, n_ice, n_isg, p_elec_min_w,
                             aux_w, out):
    """Least battery power over the ISG torque for every engine torque (scenario 4), written into ``out``.

    The lattice's set-up per row is made here; the rest, row by row, by
    :func:`~emsbench.optimal.table_kernels.envelope`, which writes
    (p_batt, t_ice, t_isg, t_erad, feasible) of mode ``m`` into the table's
    arrays ``out``, (n_ice + 1) candidates per interval, the last a copy of
    the last engine torque marked infeasible (padding to the table's width).
    With the exact machine losses the ERAD's power on the lattice and at the
    ISG's limits is computed here (the machine's own model, in numpy) and
    handed to the kernel.
    """
    veh = p.vehicle
    r = veh.isg_ratio
    gb, red = veh.gearbox, veh.rear
    n_rows = rows.size
    t_drag, t_max, i_lo, i_hi = front.t_drag, front.t_max, front.i_lo, front.i_hi
    if veh.isg is not None:
        q, d_isg, k_min, k_cnt = isg_lattice(t_drag, t_max, i_lo, i_hi, r, n_ice, n_isg)
    else:  # the engine alone on the crank side: the lattice is the engine's grid (step r d_isg = d_ice)
        d_ice = (t_max - t_drag) / (n_ice - 1)
        q = np.where(d_ice > 0, 1, 0).astype(np.int64)
        d_isg = np.where(d_ice > 0, d_ice / r, 1.0)
        k_min = np.zeros(n_rows, dtype=np.int64)
        k_cnt = np.ones(n_rows, dtype=np.int64)
    k_w = int(k_cnt.max())
    n_lat = int((n_ice - 1) * q.max() + k_w)  # every j*q + kk fits
    # crank-torque lattice: base + l * r * d_isg
    base = t_drag + r * k_min * d_isg
    step = r * d_isg
    shafts = split_kernels.Shafts(rear.w[rows], rear.lo[rows], rear.hi[rows], rear.p_inertia_w[rows], front.tau_c,
                                  p_req, p_req < 0, front.slip, front.w_gb, front.pj_gb)
    # the arg-min over the ISG grid runs in single precision (it only selects); the limit is compared in
    # numpy's promotion of float32 with the limit's type
    lim_w = float(np.asarray(p_elec_min_w, dtype=np.result_type(np.zeros(1, np.float32), p_elec_min_w)))
    consts = (float(r), float(gb.efficiency), float(gb.spin_loss_nm), float(red.reduction_efficiency), _TOL_W, lim_w,
              float(p_elec_min_w), n_lat, k_w)
    f_ice = np.linspace(0.0, 1.0, n_ice)
    none1, none2, none3 = np.empty(0), np.empty((0, 0)), np.empty((0, 0, 0))
    isg = _isg_source(veh.isg, front, k_min, d_isg, k_cnt, k_w, none1, none2)
    if rear.exact:
        erad = (none1, none1, none2)
        given = (True, *_exact_erad(rows, rear, shafts, consts, base, step, n_lat, t_drag, t_max, f_ice, i_lo, i_hi,
                                    veh.isg is not None))
    else:
        erad = (rear.curve.lo, rear.curve.step, rear.curve.values)
        given = (False, none2, none2, none3, none3)
    lattice = (t_drag, t_max, i_lo, i_hi, q, d_isg, k_min, k_cnt, base, step)
    table_kernels.envelope(out, (rows, m, float(aux_w), f_ice), lattice, shafts, consts, erad, isg, given)


def _isg_source(isg, front: FrontShafts, k_min, d_isg, k_cnt, k_w, none1, none2):
    """The ISG's part of :func:`~emsbench.optimal.table_kernels.envelope`: its power map, looked up there,
    or (another machine model) its power on the ISG grid and at its two limits, computed here."""
    if isg is None:
        return (False, False, none1, none1, none2, front.w_isg, none2, none2)
    table = isg.electrical_power_w
    if isinstance(table, Map2D):
        return (True, True, table.x, table.y, np.ascontiguousarray(table.z), front.w_isg, none2, none2)
    grid = table_kernels.isg_grid(k_min, d_isg, k_cnt, front.i_lo, front.i_hi, k_w)
    valid = np.arange(k_w)[None, :] < k_cnt[:, None]
    p_grid = np.where(valid, _machine_power_rows(isg, front.w_isg, grid), _INF)
    p_limits = np.concatenate([_machine_power_rows(isg, front.w_isg, t[:, None]) for t in (front.i_lo, front.i_hi)],
                              axis=1)
    return (True, False, none1, none1, none2, front.w_isg, p_grid, np.ascontiguousarray(p_limits))


def _exact_erad(rows, rear: RearAxle, shafts, consts, base, step, n_lat, t_drag, t_max, f_ice, i_lo, i_hi, has_isg):
    """The ERAD's torque closing the demand and its exact electrical power (+inf where it cannot close it), on
    the crank-torque lattice (R, n_lat) and at the ISG's two limits (R, 2, n_ice)."""
    ratio, gb_eff, spin, red_eff, tol_w = consts[:5]

    def close(t_crank):
        t_e, good = split_kernels.close_demand(np.ascontiguousarray(t_crank), shafts,
                                               split_kernels.Losses(gb_eff, spin, red_eff, tol_w))
        return rear.power_where(rows, t_e, good), t_e

    lat_p, lat_t = close(base[:, None] + np.arange(n_lat)[None, :] * step[:, None])
    n_rows, n_ice = rows.size, f_ice.size
    lim_p, lim_t = np.zeros((n_rows, 2, n_ice)), np.zeros((n_rows, 2, n_ice))
    if has_isg:
        t_ice = t_drag[:, None] + (t_max - t_drag)[:, None] * f_ice[None, :]
        for s, t_lim in enumerate((i_lo, i_hi)):
            lim_p[:, s], lim_t[:, s] = close(t_ice + ratio * t_lim[:, None])
    return lat_p, lat_t, lim_p, lim_t


class RearAxle:
    """The ERAD's torque limits and electrical power per interval, shared by every ERAD-on mode."""

    def __init__(self, p: Problem, exact_machine_losses: bool):
        self.rear = p.vehicle.rear
        self.w = p.omega_erad_radps
        self.p_inertia_w = p.p_inertia_erad_w
        self.lo, self.hi = (np.asarray(x, dtype=float) for x in comp.machine_torque_limits_nm(self.rear.machine,
                                                                                              self.w))
        self.exact = exact_machine_losses
        self.curve = None if exact_machine_losses else _MachineCurves(self.rear.machine, self.w)

    def power(self, rows, torque):
        """Electrical power [W] at `torque` [Nm] in the given intervals (broadcast)."""
        if self.exact:
            return comp.machine_electrical_power_w(self.rear.machine, np.broadcast_to(self.w[rows], np.shape(torque)),
                                                   torque)
        return self.curve(rows, torque)

    def power_where(self, rows, torque, good):
        """:meth:`power` of torques (R, C) in intervals ``rows`` (R,), +inf where not ``good``."""
        if self.exact:
            return np.where(good, self.power(rows[:, None], torque), _INF)
        return self.curve(rows[:, None], torque, good)

    def torque_for(self, rows, p_rear_w, braking):
        """ERAD torque delivering ``p_rear_w`` at the rear wheels; while braking, at most its regen limit.

        Returns (torque clipped to the limits, feasible).
        """
        w = self.w[rows]
        t = comp.erad_torque_for_rear_power_nm(self.rear, p_rear_w, w, self.p_inertia_w[rows])
        t = np.where(braking, np.maximum(t, self.lo[rows]), t)
        good = ((t <= self.hi[rows] + 1e-9) & (t >= self.lo[rows] - 1e-9)
                & ((w > 0) | (np.abs(p_rear_w) <= _TOL_W)))
        return np.clip(t, self.lo[rows], self.hi[rows]), good


@dataclass
class FrontShafts:
    """Speeds, inertia and torque limits of a mode that drives the gearbox input from the crank side
    (the engine on, or a P2 machine alone with K0 open) in its feasible intervals (R,)."""

    vehicle: object
    rows: np.ndarray
    w_c: np.ndarray
    w_gb: np.ndarray
    w_isg: np.ndarray
    slip: np.ndarray
    tau_c: np.ndarray
    pj_gb: np.ndarray
    pj_crank: np.ndarray
    t_drag: np.ndarray
    t_max: np.ndarray
    i_lo: np.ndarray
    i_hi: np.ndarray

    @classmethod
    def of(cls, p: Problem, m: int, rows: np.ndarray) -> FrontShafts:
        veh = p.vehicle
        w_c = p.omega_crank_radps[rows, m]
        w_isg = p.omega_isg_radps[rows, m]
        if p.ice_on[m]:
            t_drag, t_max = (np.asarray(x, dtype=float) for x in comp.engine_torque_limits_nm(veh.engine, w_c))
        else:  # a P2 machine alone in gear (K0 open): the engine stands still and gives no torque
            t_drag = t_max = np.zeros(rows.size)
        if veh.isg is not None:
            i_lo, i_hi = (np.asarray(x, dtype=float) for x in comp.machine_torque_limits_nm(veh.isg, w_isg))
        else:
            i_lo = i_hi = np.zeros(rows.size)
        return cls(veh, rows, w_c, p.omega_gbin_radps[rows, m], w_isg, p.slip[rows, m],
                   p.tau_inertia_crank_nm[rows, m], p.p_inertia_gbin_w[rows, m], p.p_inertia_crank_w[rows, m],
                   t_drag, t_max, i_lo, i_hi)

    def power(self, shape, t_crank):
        """Front-wheel power [W] of crank torques (R, ...) [Nm], the shafts' inertia on their shafts."""
        return comp.front_wheel_power_w(self.vehicle.gearbox, t_crank, self.w_gb.reshape(shape),
                                        self.tau_c.reshape(shape), self.pj_gb.reshape(shape))

    def isg_power(self, torque):
        """ISG electrical power [W] of torques (R, ...) [Nm]; zero without an ISG."""
        if self.vehicle.isg is None:
            return np.zeros(np.shape(torque))
        return _machine_power_rows(self.vehicle.isg, self.w_isg, torque)


def electric_candidates(p: Problem, md, rows, rear: RearAxle | None, p_req, k: int):
    """Scenarios 5 (ERAD only) and 6 (all off): (ERAD torque or None, machine power, feasible), (R, k)."""
    if not md.erad_on:  # scenario 6
        return None, 0.0, (p_req <= _TOL_W)[:, None]
    braking = p_req < 0
    w = rear.w[rows]
    pje = rear.p_inertia_w[rows]
    t_req = comp.erad_torque_for_rear_power_nm(rear.rear, p_req, w, pje)
    t_min = np.maximum(t_req, rear.lo[rows])
    # braking: from the demand (or the regeneration limit) to no rear power at all, at most
    # zero torque (the rotor's own inertia torque, where it decelerates)
    t_zero = comp.erad_torque_for_rear_power_nm(rear.rear, np.zeros_like(p_req), w, pje)
    t_top = np.maximum(t_min, np.minimum(t_zero, 0.0))
    grid = np.where(braking[:, None], _linspace_rows(t_min, t_top, k), t_req[:, None])
    good = np.where(braking[:, None], True, (t_req <= rear.hi[rows] + 1e-9)[:, None])
    good &= ((w > 0) | (np.abs(p_req) <= _TOL_W))[:, None]
    grid = np.clip(grid, rear.lo[rows][:, None], rear.hi[rows][:, None])
    return grid, rear.power(rows[:, None], grid), good


def idle_charge_candidates(front: FrontShafts, md, rear: RearAxle | None, p_req, k: int):
    """Scenarios 1 and 3: the ISG charges from the idling engine in neutral (the ERAD, if on, meets
    the demand).  Returns (t_ice, t_isg, machine power, ERAD torque or None, feasible), (R, k)."""
    r = front.vehicle.isg_ratio
    has_isg = front.vehicle.isg is not None
    n_rows = front.rows.size
    t_top = np.minimum(front.t_max, -r * front.i_lo) if has_isg else np.zeros(n_rows)
    t_ice = _linspace_rows(np.zeros(n_rows), np.maximum(t_top, 0.0), k)
    t_isg = -t_ice / r if has_isg else np.zeros_like(t_ice)
    good = np.ones_like(t_ice, dtype=bool)
    p_elec = front.isg_power(t_isg)
    t_e_out = None
    if md.erad_on:
        t_e, g_e = rear.torque_for(front.rows, p_req, p_req < 0)
        good &= g_e[:, None]
        p_elec = p_elec + rear.power(front.rows, t_e)[:, None]
        t_e_out = t_e[:, None]
    else:
        good &= (p_req <= _TOL_W)[:, None]
    return t_ice, t_isg, p_elec, t_e_out, good


def engine_in_gear_candidates(front: FrontShafts, md, rear: RearAxle | None, p_req, n_ice: int, aux_w, out):
    """Scenario 2 (ERAD off), or scenario 4 with the ERAD torque set by logic (thesis 6.1.1), written into ``out``.

    A 1-D grid over engine torque plus the ISG-idle candidate; the ISG meets
    the front demand exactly, or regenerates as far as it can while braking.
    The per-interval quantities are found here, the (R, n_ice + 1)
    candidates by :func:`~emsbench.optimal.table_kernels.in_gear`, which
    writes (p_batt, t_ice, t_isg, t_erad, feasible) of the mode into the
    table's arrays ``out``; an ISG that is not a power map is looked up here
    at the ISG torques written.
    """
    veh, rows = front.vehicle, front.rows
    r = veh.isg_ratio
    braking = p_req < 0
    slip, tau_c, w_gb, pj_gb = front.slip, front.tau_c, front.w_gb, front.pj_gb
    t_drag, t_max, i_lo, i_hi = front.t_drag, front.t_max, front.i_lo, front.i_hi
    logic_rear = md.erad_on
    p_front_req = p_req
    none1 = np.empty(0)
    rear_e = (False, np.empty(0, dtype=bool), none1, none1)
    if logic_rear:
        # ERAD torque by logic: the front axle gives all it can up to the engine's limit,
        # the ERAD the rest; while braking the ERAD regenerates first
        p_front_cap = np.where(w_gb > 0, front.power((-1,), t_max), 0.0)
        w = rear.w[rows]
        pje = rear.p_inertia_w[rows]
        t_brk = np.where(w > 0, np.maximum(comp.erad_torque_for_rear_power_nm(veh.rear, p_req, w, pje),
                                           rear.lo[rows]), 0.0)
        p_rear_brk = np.where(w > 0, comp.rear_wheel_power_w(veh.rear, t_brk, w, pje), 0.0)
        p_rear = np.where(braking, p_rear_brk, p_req - np.minimum(p_req, p_front_cap))
        t_e_fixed, ok_e = rear.torque_for(rows, p_rear, np.zeros_like(braking))
        p_front_req = p_req - np.where(braking, p_rear_brk, p_rear)
        rear_e = (True, ok_e, np.asarray(rear.power(rows, t_e_fixed), dtype=float), t_e_fixed)
    # gearbox input torque that meets the front demand
    t_crank_req = comp.crank_torque_for_front_power_nm(veh.gearbox, p_front_req, w_gb, tau_c, pj_gb)
    # crank torque that passes no power to the front wheels (its inertia alone)
    t_crank_zero = comp.crank_torque_for_front_power_nm(veh.gearbox, np.zeros_like(p_front_req), w_gb,
                                                        tau_c, pj_gb)
    # a slipping launch element passes no negative torque: where the decelerating gearbox
    # input alone pushes more than the (small, positive) demand to the wheels, the element
    # passes nothing and the brakes take the surplus, as while braking
    surplus = slip & ~braking & (t_crank_req < tau_c - 1e-9)
    p_release = np.maximum(-(front.pj_crank + pj_gb), 0.0)
    # extra candidate: ISG idle (engine alone), where the engine can do it
    t_alone = np.clip(np.where(braking, np.maximum(t_crank_req, t_drag), t_crank_req), t_drag, t_max)
    t_alone = np.where(surplus, np.clip(tau_c, t_drag, t_max), t_alone)
    table = veh.isg.electrical_power_w if veh.isg is not None else None
    is_map = isinstance(table, Map2D)
    isg = ((True, True, table.x, table.y, np.ascontiguousarray(table.z), front.w_isg) if is_map
           else (veh.isg is not None, False, none1, none1, np.empty((0, 0)), front.w_isg))
    shafts = (t_drag, t_max, i_lo, i_hi, t_crank_req, t_crank_zero, t_alone, np.asarray(p_front_req, dtype=float),
              p_release, tau_c, w_gb, pj_gb, braking, slip, surplus)
    consts = (float(r), float(veh.gearbox.efficiency), float(veh.gearbox.spin_loss_nm), _TOL_W)
    m = md.index
    table_kernels.in_gear(out, (rows, m, float(aux_w), np.linspace(0.0, 1.0, n_ice)), shafts, consts, isg, rear_e)
    if veh.isg is not None and not is_map:  # another ISG model: its power at the torques written
        pb, ts, ok = out[0], out[2], out[4]
        p_elec = front.isg_power(np.clip(ts[rows, m], i_lo[:, None], i_hi[:, None]))
        if logic_rear:
            p_elec = p_elec + rear_e[2][:, None]
        pb[rows, m] = aux_w + np.where(ok[rows, m], p_elec, 0.0)
