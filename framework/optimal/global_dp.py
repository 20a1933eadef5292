"""Full dynamic programming over SoC and operating mode: the global optimum (beyond the thesis, 9.2).

State
    The SoC at the start of an interval, on a uniform grid over the
    scenario's SoC window, and the operating mode of the previous interval
    (it decides the transition costs).  The vehicle starts key-off.
Control
    The operating mode of the interval and its power-split candidate: the
    same candidates as ``ddp_ecms`` (:func:`~emsbench.optimal.split.build_split_table`),
    with those that another candidate of the same (interval, mode) beats in
    both fuel and battery power removed (they can never be optimal: the
    charge drawn grows monotonically with battery power at every SoC; the
    one exception, a winner that would push the SoC over the window's top
    where the loser would not, can occur only within one interval's charge
    of the upper limit, and the read-out considers every candidate).
Dynamics
    The evaluator's battery: explicit Euler from the interval-start SoC with
    the SoC-dependent open-circuit voltage, the resistance of the power's
    direction and the coulombic efficiency (thesis eq. 4.27-4.30); the
    battery power limits at that SoC; the SoC window.  A transition's
    battery power (engine-start energy over the interval, ERAD
    synchronisation power during its synchronisation time) is inside the
    interval's battery current, exactly as the evaluator charges it.  With a
    transition the DP evaluates two candidates of the mode at every grid
    SoC: the optimum without the transition and the most-charging one
    (boundary); the read-out evaluates all.
Cost
    Fuel [g]: the candidates' fuel plus the transition fuel of engine
    starts and downshifts and of the front shafts' kinetic energy at mode
    changes (:attr:`Problem.transition_fuel_g`).  No costate, no equivalence
    factor.  With a study's battery price (``objective``), plus the cells'
    wear in fuel (:meth:`Scenario.wear_weight_g_per_pct`), an exact stage
    cost: the judge's rule (:func:`emsbench.model.rules.interval_wear_of_charge_pct`)
    at the charge each candidate draws from each grid SoC (and in the
    read-out from the actual SoC).  Charging candidates are then all kept
    (more charge is more wear, so a lower battery power no longer dominates).
Final SoC
    At or above the target.  The set of states from which the target can be
    reached is bounded below by a boundary line (Sundstrom, Ambuhl and
    Guzzella, "On implementation of dynamic programming for optimal control
    problems with final state constraints", Oil Gas Sci. Technol. 65, 2010):
    the lowest SoC per (time, previous mode) from which the target is still
    reachable, computed exactly backwards by inverting the battery step of
    the most-charging candidate, together with its cost.  Values between the
    boundary and the first grid point above it are interpolated from the
    boundary point, so the grid neither leaks infeasible states nor erodes
    the feasible set by a cell per interval (what +inf terminal costs with
    plain interpolation do).
Read-out
    Forward from the initial SoC on the actual SoC: in every interval the
    mode and candidate with the least stage cost plus interpolated
    cost-to-go, the stage computed with the evaluator's interval model
    (transition power inside the battery current), over all candidates of
    the table.
Computation
    Each backward stage (the value without a transition over every kept
    candidate and grid SoC, the transition options, the boundary inversions
    and the minimum over the mode per previous mode) is a compiled loop of
    :mod:`emsbench.optimal.global_dp_kernels` (with a mode change
    :mod:`emsbench.optimal.global_dp_transitions`) that keeps only running minima;
    its floating-point operations are those of the numpy form it replaced,
    in the same order, so the results are bit-identical.
The engine's temperature
    With a scenario's soak, optionally a second state:
    :mod:`emsbench.optimal.global_dp_thermal` (``solve_global(..., temp_points=)``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emsbench.compiled import nan_to_num
from emsbench.errors import InfeasibleError, InputError
from emsbench.limits import memory_limit_bytes
from emsbench.model import rule_arrays, rules
from emsbench.model.rule_arrays import interval_charge_array
from emsbench.model.thermal import CellsAlong
from emsbench.optimal import global_dp_kernels as kern
from emsbench.optimal import global_dp_transitions as trk
from emsbench.optimal.extended import _transition_kinds, transition_battery
from emsbench.optimal.global_dp_kernels import wear_fuel_g
from emsbench.optimal.split import SplitTable, pareto_mask, table_operating_point
from emsbench.optimal.value_kernels import value_interp
from emsbench.problem import Problem
from emsbench.strategy import Decisions
from emsbench.vehicle import components as comp
from emsbench.vehicle.params import BatteryWear

_INF = np.inf


def exact_candidates(problem: Problem, table: SplitTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Battery power [W], fuel [g/s] and feasibility of every table candidate with the evaluator's physics.

    The split tables interpolate the machines' loss maps along torque (a few
    W off in the three-actuator modes); the DP and its read-out use the
    evaluator's :func:`~emsbench.model.powertrain.operating_point` instead, so its
    SoC trajectory is the evaluator's.
    """
    i, m, k, op = table_operating_point(problem, table, table.feasible)
    p_batt = np.full(table.shape, np.nan)
    fuel = np.full(table.shape, np.nan)
    feasible = np.zeros(table.shape, dtype=bool)
    p_batt[i, m, k] = op.p_elec_w + problem.vehicle.aux_power_w
    # the wear, where priced, is the DP's stage cost at each SoC; the tailpipe NOx, where priced, the warm catalyst's
    fuel[i, m, k] = op.fuel_rate_gps + problem.nox_fuel_gps(i, m, table.t_ice_nm[i, m, k], op.fuel_rate_gps)
    feasible[i, m, k] = op.feasible()
    return p_batt, fuel, feasible


def wear_cost(problem: Problem) -> kern.WearCost:
    """The wear's stage cost of a problem: the scenario's fuel per percent of capacity loss and the battery's wear
    rule (a zero weight, and no wear evaluated, without a battery price)."""
    bat = problem.vehicle.battery
    weight = problem.scenario.wear_weight_g_per_pct(problem.vehicle)
    wear = bat.wear
    if wear is None or weight == 0.0:
        return kern.WearCost(0.0, float(bat.coulombic_efficiency), 1.0, BatteryWear.none_parameters(), False)
    params = wear.rule_parameters(bat.capacity_ah)
    return kern.WearCost(float(weight), float(bat.coulombic_efficiency), float(wear.cells_in_parallel), params,
                         _wear_grows_with_current(problem, params, float(wear.cells_in_parallel)))


def _wear_grows_with_current(problem: Problem, params: tuple, n_parallel: float) -> bool:
    """Whether an interval's wear never falls as its cell current grows, up to the pack's greatest current
    (eq. 4.30 at its most), on 4001 currents: where it does, a candidate's lower battery power or current bounds
    nothing."""
    bat = problem.vehicle.battery
    soc = np.linspace(0.0, 1.0, 101)
    i_max_a = float(np.max(bat.ocv_v(soc)) / (2.0 * np.min(bat.r_discharge_ohm(soc))))
    cell_a = np.linspace(0.0, i_max_a / n_parallel, 4001)
    loss = np.asarray(rule_arrays.interval_wear_array(cell_a, problem.dt_s, params), dtype=float)
    return bool(np.all(np.diff(loss) >= 0.0))


def _dominators_from_w(wear: kern.WearCost) -> float:
    """The least battery power [W] of a candidate that may dominate another (:func:`pareto_mask`): any without a
    wear price; with one, 0 where the wear grows with the current, else none (+inf: every candidate kept)."""
    if not wear.weight_g_per_pct > 0.0:
        return -np.inf
    return 0.0 if wear.monotone else np.inf


def interval_charge_as(bat, p_w, extra_w, e_sync_j, t_sync_s, dt, soc, at=None):
    """Charge drawn [A s] over an interval and whether the cells can deliver it: the evaluator's model.

    ``p_w`` is the candidate's terminal power (machines and auxiliaries),
    ``extra_w`` the engine-start power spread over the interval, ``e_sync_j``
    the ERAD synchronisation energy delivered in the first ``t_sync_s``
    (0: none).  Where the battery's power limit cannot take base plus
    synchronisation power, the synchronisation is stretched to the limit, at
    most the interval (:func:`emsbench.model.rules.interval_charge_as`).
    Battery quantities at ``soc``, the interval-start SoC (or ``at``: their
    values there from :func:`~emsbench.vehicle.components.battery_state_at`); all arguments broadcast.
    """
    s = np.asarray(soc, dtype=float)
    base = np.asarray(p_w, dtype=float) + extra_w
    q = interval_charge_array(base, e_sync_j, t_sync_s, dt, comp.battery_state_at(bat, s) if at is None else at,
                              bat.coulombic_efficiency)
    return nan_to_num(q, nan=0.0), np.isfinite(q)


class ValueFunction:
    """Cost-to-go on the SoC grid with a boundary point per column (mode)."""

    def __init__(self, soc_min: float, step: float, n_points: int) -> None:
        self.s0 = soc_min
        self.h = step
        self.n = n_points
        self.grid = soc_min + step * np.arange(n_points)

    def __call__(self, values: np.ndarray, b: np.ndarray, vb: np.ndarray, x: np.ndarray, cols) -> np.ndarray:
        """Interpolate ``values`` (S, M) with boundary (``b``, ``vb``) (M,) at ``x`` in columns ``cols``.

        Below a column's boundary the value is +inf.  In the grid cell whose
        lower point is infeasible the value is interpolated between the
        boundary point and the upper grid point.  ``x`` must lie in the
        window (callers mask the rest).
        """
        xb, cb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(cols, dtype=np.int64))
        with np.errstate(invalid="ignore", divide="ignore"):
            out = value_interp(np.ascontiguousarray(values), np.ascontiguousarray(b, dtype=float),
                               np.ascontiguousarray(vb, dtype=float), xb.ravel(), cb.ravel(), float(self.s0),
                               float(self.h), int(self.n))
        return out.reshape(xb.shape)


@dataclass
class GlobalSolution:
    """Result of :func:`solve_global`."""

    decisions: Decisions
    value_g: float  # DP cost-to-go at the initial state [g]
    grid: np.ndarray  # the SoC grid
    values_g: np.ndarray  # (N+1, [T,] S, M) cost-to-go [g] on the grid per [grid temperature and] previous mode
    boundary_soc: np.ndarray  # (N+1, [T,] M) lowest SoC from which the target is reachable, per previous mode
    boundary_value_g: np.ndarray  # (N+1, [T,] M) cost-to-go at the boundary [g]
    backward_time_s: float
    forward_time_s: float
    recoveries: int  # read-out steps where no option had a finite cost-to-go (max charge taken)
    fuel_g: float  # fuel of the read-out [g] (candidates and transitions, the evaluator's figures)
    grid_c: np.ndarray | None = None  # the engine's temperature grid [degC] (with the temperature as a state)


def solve_global(problem: Problem, table: SplitTable, soc_points: int,
                 progress: Callable[[int, int], None] | None = None,
                 transition_neighbours: int | None = 2, temp_points: int = 0,
                 temp_state: str = "engine") -> GlobalSolution:
    """Global optimum of fuel with the final SoC at or above the target (module docstring).

    ``transition_neighbours``: with a mode change, the backward pass evaluates
    the no-transition optimum and this many candidates either side of it (and
    every candidate where none of those is feasible); ``None``: every
    candidate everywhere (exact, slower).  ``temp_points`` > 1 with a
    scenario's soak: the engine's temperature as a second state on that many
    grid points (:mod:`emsbench.optimal.global_dp_thermal`); 0: the warm engine.  ``temp_state``:
    ``"engine"`` (the block's temperature) or ``"catalyst"`` (the catalyst's, with a NOx price).
    """
    thermal = temp_points > 1 and problem.scenario.engine_start_c(problem.vehicle) is not None
    if thermal:
        check_memory(problem, soc_points, temp_points, int(table.feasible.sum(axis=(1, 2)).max()))
    else:
        check_memory(problem, soc_points)
    dp = _GlobalDP(problem, table, soc_points, transition_neighbours, prune=not thermal)
    t0 = time.perf_counter()
    if thermal:
        from emsbench.optimal import global_dp_thermal as th

        build = th.catalyst_state if temp_state == "catalyst" else th.thermal_state
        state = build(problem, table, dp.feasible, temp_points)
        values, bnd, bnd_v = th.backward(dp, state, progress)
    else:
        values, bnd, bnd_v = dp.backward(progress)
    t_back = time.perf_counter() - t0
    t1 = time.perf_counter()
    v0, dec, recoveries, fuel_total_g = th.read_out(dp, state, values, bnd, bnd_v) if thermal else \
        dp.read_out(values, bnd, bnd_v)
    t_fwd = time.perf_counter() - t1
    return GlobalSolution(dec, v0, dp.grid, values, bnd, bnd_v, t_back, t_fwd, recoveries, fuel_total_g,
                          state.grid_c if thermal else None)


def memory_estimate_bytes(n_intervals: int, n_modes: int, soc_points: int, temp_points: int = 1,
                          n_candidates: int = 0) -> int:
    """Memory [B] of the backward pass: the cost-to-go (N+1, [T,] S, M) and one stage's working arrays.

    Per stage: the value per transition kind (8, S, M), G0 and its arg-min (S, M) each, one kind's values
    (S, at most M), and the kernels' buffers along the grid (under 16 S); 8 bytes each (the arrays per
    candidate, a few kB, aside).  With the engine's temperature (``temp_points`` T > 1) a stage per core at
    once, each with its candidates' columns of cost-to-go (S, ``n_candidates``).
    """
    stages = 1 if temp_points <= 1 else len(os.sched_getaffinity(0))
    per_stage = 11 * soc_points * n_modes + 16 * soc_points + (soc_points * n_candidates if temp_points > 1 else 0)
    return 8 * ((n_intervals + 1) * temp_points * soc_points * n_modes + stages * per_stage)


def check_memory(problem: Problem, soc_points: int, temp_points: int = 1, n_candidates: int = 0) -> None:
    """Refuse a grid whose backward pass would not fit: more than ``EMSBENCH_MAX_MEMORY_GIB`` (default:
    three quarters of the machine's memory), before any of it is allocated."""
    need = memory_estimate_bytes(problem.n_intervals, problem.n_modes, soc_points, temp_points, n_candidates)
    limit = memory_limit_bytes()
    if limit is not None and need > limit:
        temps = f"{temp_points} temperature points x " if temp_points > 1 else ""
        raise InputError(f"global_dp needs about {need / 2 ** 30:.1f} GiB for {problem.n_intervals} intervals x "
                         f"{soc_points} SoC points x {temps}{problem.n_modes} modes, above the limit of "
                         f"{limit / 2 ** 30:.1f} GiB; fewer soc_points{' or temperature_points' if temps else ''} "
                         "or a larger dt_s fit, EMSBENCH_MAX_MEMORY_GIB raises the limit on purpose",
                         field="temperature_points" if temps else "soc_points")


@dataclass
class _Stage:
    """One interval's backward step: the value without a transition, per kind with one, and boundaries."""

    g_kind: np.ndarray  # (8, S, M) value per transition kind, grid SoC and mode
    kind_b: np.ndarray  # (8, M) boundary SoC per kind and mode
    kind_vb: np.ndarray  # (8, M) value at that boundary


class _GlobalDP:
    """The backward pass and the read-out of :func:`solve_global` over one problem."""

    EPS = 1e-12

    def __init__(self, problem: Problem, table: SplitTable, soc_points: int, transition_neighbours: int | None,
                 prune: bool = True):
        self.offsets = np.array([] if transition_neighbours is None else [
            d for k in range(1, transition_neighbours + 1) for d in (-k, k)], dtype=np.int64)
        self.exhaustive = transition_neighbours is None
        p = self.p = problem
        self.table = table
        bat = self.bat = p.vehicle.battery
        self.n, self.m, self.dt = p.n_intervals, p.n_modes, p.dt_s
        self.q_as = bat.capacity_as
        self.e_ice_j = p.vehicle.transitions.ice_start_energy_j
        self.target = p.scenario.soc_final
        self.soc_min, self.soc_max = p.soc_min, p.soc_max
        self.soc_points = soc_points
        self.step = (self.soc_max - self.soc_min) / (soc_points - 1)
        self.vf = ValueFunction(self.soc_min, self.step, soc_points)
        self.grid = self.vf.grid
        self.grid_at_flat = comp.battery_state_at(bat, self.grid)
        lo_w, hi_w = self.grid_at_flat[3], self.grid_at_flat[4]
        self.lo_max, self.hi_start_min = float(np.max(lo_w)), float(np.min(hi_w - self.e_ice_j / self.dt))
        self.hi_start_w = hi_w - self.e_ice_j / self.dt  # the forward_ecms rule: room for an engine start
        self.kind = _transition_kinds(p)
        self.fuel_tr_g = p.transition_fuel_g
        self.p_batt_all, fuel_gps, self.feasible = exact_candidates(p, table)
        self.wear = wear_cost(p)
        self.keep = pareto_mask(self.p_batt_all, fuel_gps, self.feasible, np.full(self.n, float(np.max(lo_w))),
                                _dominators_from_w(self.wear)) if prune else self.feasible
        self.fuel_g_all = fuel_gps * self.dt
        self.rows = np.arange(self.m)
        self.e_ice_dt = float(self.e_ice_j / self.dt)
        # the compiled stage's battery (its model for the inversions at any SoC, its state on the grid) and grid
        u, r_d, r_c = self.grid_at_flat[:3]
        self.batt = kern.GridBattery(rules.battery_model(bat), u, r_d, r_c, lo_w, hi_w, self.hi_start_w, self.lo_max,
                                     self.hi_start_min, self.e_ice_dt, self.wear)
        self.dp_grid = kern.DpGrid(self.grid, float(self.soc_min), float(self.step), soc_points, float(self.soc_min),
                                   float(self.soc_max), self.EPS, float(self.dt))

    # ------------------------------------------------------------ backward pass
    def backward(self, progress):
        """Cost-to-go (N+1, S, M), boundary SoC (N+1, M) and boundary value (N+1, M)."""
        n, m = self.n, self.m
        values = np.empty((n + 1, self.soc_points, m))
        bnd = np.empty((n + 1, m))
        bnd_v = np.empty((n + 1, m))
        values[n] = np.where(self.grid >= self.target - 1e-12, 0.0, _INF)[:, None]
        bnd[n], bnd_v[n] = self.target, 0.0
        for i in range(n - 1, -1, -1):
            mi, ki = self.candidate_index(i)
            st = self.stage(i, kern.Candidates(mi, self.p_batt_all[i, mi, ki], self.fuel_g_all[i, mi, ki], mi),
                             kern.NextValue(values[i + 1], bnd[i + 1], bnd_v[i + 1]))
            # V[s, prev] = min over mode of transition fuel + G_kind(prev, mode)[s, mode], and the boundary
            kern.combine_modes((st.g_kind, st.kind_b, st.kind_vb), self.kind, self.fuel_tr_g[i],
                               (float(self.soc_min), self.EPS), (values[i], bnd[i], bnd_v[i]))
            if progress is not None:
                progress(n - i, n)
        return values, bnd, bnd_v

    def candidate_index(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Interval `i`'s kept candidates sorted by mode: their mode and index in the table."""
        return np.nonzero(self.keep[i])

    def stage(self, i: int, cands: kern.Candidates, nxt: kern.NextValue) -> _Stage:
        """Interval `i`'s value per (transition kind, grid SoC, mode) from the next cost-to-go (``nxt``, its
        column of each candidate ``cands.vcol``)."""
        soc_points, m, mi = self.soc_points, self.m, cands.mi
        g0, b0, vb0, kstar, cb, seg_start, seg_end = self._without_transition(cands, nxt)
        low = b0 < self.soc_min + self.EPS  # not binding: the grid's lowest point is feasible
        b0 = np.where(low, self.soc_min, b0)
        vb0 = np.where(low, g0[0], vb0)
        # --- with a transition from the previous mode: its battery power inside the interval's current.
        st = _Stage(np.full((8, soc_points, m), _INF), np.full((8, m), _INF), np.full((8, m), _INF))
        st.g_kind[0] = g0
        st.kind_b[0], st.kind_vb[0] = b0, vb0
        feasible_modes = np.zeros(m, dtype=bool)
        feasible_modes[mi] = True
        for kd in np.unique(self.kind):
            if kd == 0 or not mi.size:
                continue
            cols = self.rows[(self.kind == kd).any(axis=0) & feasible_modes]
            if not cols.size:
                continue
            self._with_transition(st, i, int(kd), cols, cands, nxt, kstar, cb, seg_start, seg_end)
        return st

    def _without_transition(self, cands, nxt):
        """G0[s, mode] over all kept candidates, its arg-min, each mode's most-charging candidate at the
        boundary, and the candidate segment of each mode."""
        soc_points, m, mi = self.soc_points, self.m, cands.mi
        g0 = np.full((soc_points, m), _INF)
        b0 = np.full(m, _INF)
        vb0 = np.full(m, _INF)
        kstar = np.full((soc_points, m), -1)  # G0's optimal candidate (index into mi/ki)
        cb = np.full(m, -1)  # the most-charging candidate at the boundary
        seg_start = np.zeros(m, dtype=np.int64)  # each mode's candidates: mi[seg_start:seg_end]
        seg_end = np.zeros(m, dtype=np.int64)
        if not mi.size:
            return g0, b0, vb0, kstar, cb, seg_start, seg_end
        # eq. 4.30 at every grid SoC and candidate, the window and the battery limits: one compiled loop
        # that keeps the minimum per mode and its first candidate
        kern.no_transition_values(cands, nxt, self.batt, self.dp_grid, (g0, kstar))
        starts = np.flatnonzero(np.r_[True, mi[1:] != mi[:-1]])
        seg_start[mi[starts]] = starts
        seg_end[mi[starts]] = np.r_[starts[1:], mi.size]
        # boundary: the start SoC from which each candidate lands on the next boundary, by mode the lowest
        kern.no_transition_boundary(cands, nxt, self.batt, self.dp_grid, (b0, vb0, cb))
        return g0, b0, vb0, kstar, cb, seg_start, seg_end

    def _with_transition(self, st: _Stage, i, kd, cols, cands, nxt, kstar, cb, seg_start, seg_end) -> None:
        """Fill `st` for transition kind `kd` in modes `cols`.

        G0's optimum and its neighbours along the mode's candidates are evaluated exactly at every
        grid SoC (over a long horizon the transition's battery power moves the optimum by a candidate
        or two), with the most-charging candidate at the boundary, so every state above the
        transition's boundary keeps a feasible option.
        """
        soc_min, eps = self.soc_min, self.EPS
        trans = trk.TransitionBattery(*(float(q) for q in transition_battery(self.p, i, np.array(kd))))
        # boundary: the most-charging candidate of the next boundary, inverted with the transition
        kb, kvb = np.empty(cols.size), np.empty(cols.size)
        trk.transition_boundary(cols, cb, cands, nxt, trans, self.batt, self.dp_grid, (kb, kvb))
        st.kind_b[kd, cols], st.kind_vb[kd, cols] = kb, kvb
        # G0's optimum and its neighbours at every grid SoC; where none of those reaches a feasible state
        # (next to the boundary, or where only the transition's own energy makes the mode feasible), every
        # candidate of the mode
        search = trk.TransitionSearch(cols, kstar, seg_start, seg_end, kb, self.offsets, self.exhaustive)
        gk = trk.transition_values(search, cands, nxt, trans, self.batt, self.dp_grid)
        st.g_kind[kd][:, cols] = gk
        lowk = st.kind_b[kd, cols] < soc_min + eps
        st.kind_b[kd, cols] = np.where(lowk, soc_min, st.kind_b[kd, cols])
        st.kind_vb[kd, cols] = np.where(lowk, st.g_kind[kd][0, cols], st.kind_vb[kd, cols])

    # ------------------------------------------------------------ forward read-out
    def read_out(self, values, bnd, bnd_v):
        """Forward on the actual SoC: (value at the start [g], decisions, recoveries, fuel [g])."""
        vf = self.vf
        v0 = float(vf(values[0], bnd[0], bnd_v[0], np.array([self.p.scenario.soc_initial]),
                      np.array([self.p.initial_mode]))[0])

        def step(i, opt):
            mi, ki, s_next, charge = opt
            stage = self.fuel_g_all[i, mi, ki]
            if self.wear.weight_g_per_pct > 0.0:  # the wear's exact stage cost at the actual SoC
                stage = stage + wear_fuel_g(self.wear, charge, self.dt)
            return stage, vf(values[i + 1], bnd[i + 1], bnd_v[i + 1], s_next, mi), None

        return (v0, *self.forward((v0, float(bnd[0][self.p.initial_mode])), step))

    def forward(self, start: tuple[float, float], step) -> tuple[Decisions, int, float]:
        """The read-out's loop (:meth:`read_out`): in every interval the option of least stage cost plus cost-to-go
        from ``step(i, (mi, ki, next SoC clipped to the window, charge [A s]))`` = (stage [g], cost-to-go [g],
        ``on_choice``: None or a callable of the chosen option's index); (decisions, recoveries, fuel [g]).
        ``start`` = (the cost-to-go at the initial state, the boundary SoC there).  Where the cells have a
        temperature (:class:`~emsbench.model.thermal.CellsAlong`) each interval's charge and limits are those of
        its temperature."""
        p, bat, dt, q_as = self.p, self.bat, self.dt, self.q_as
        n, e_ice_j, soc_min, soc_max = self.n, self.e_ice_j, self.soc_min, self.soc_max
        soc, prev = p.scenario.soc_initial, p.initial_mode
        v0, boundary = start
        if not np.isfinite(v0) and soc >= boundary:  # the target is reachable: the grid's top has eroded
            raise InfeasibleError(
                f"global_dp: no state of the {self.soc_points}-point SoC grid at the initial SoC {soc:g} keeps a "
                f"finite cost, though the final SoC {self.target:g} can be reached from it (from {boundary:.4g} up): "
                "on a coarse grid the window's top, where every option charges, erodes by a grid cell per charging "
                "interval; more soc_points fit")
        if not np.isfinite(v0):
            raise InfeasibleError(f"global_dp: the final SoC {self.target:g} cannot be reached from the initial "
                                  f"SoC {soc:g} within the window [{soc_min:g}, {soc_max:g}]")
        modes, ks = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        planned = np.empty(n + 1)
        planned[0] = soc
        recoveries = 0
        fuel_total_g = 0.0
        cells = CellsAlong.of(p)
        for i in range(n):
            mi, ki = np.nonzero(self.feasible[i])
            pb = self.p_batt_all[i, mi, ki]
            extra, sync, tsy = transition_battery(p, i, self.kind[prev, mi])
            at = comp.battery_state_at(bat, soc, None if cells is None else cells.factor())
            adm = (pb >= at[3]) & (pb <= at[4] - e_ice_j / dt)
            charge, okc = interval_charge_as(bat, np.where(adm, pb, 0.0), extra, sync, tsy, dt, soc, at)
            s_next = soc - charge / q_as
            ok = adm & okc & (s_next >= soc_min) & (s_next <= soc_max)
            stage, cost, on_choice = step(i, (mi, ki, np.clip(s_next, soc_min, soc_max), charge))
            cost = np.where(ok, cost + stage + self.fuel_tr_g[i, prev, mi], _INF)
            c = int(np.argmin(cost))
            if not np.isfinite(cost[c]):
                if not ok.any():
                    raise InfeasibleError(f"global_dp: no feasible control at interval {i} "
                                          f"(t = {p.grid.time_s[i]:g} s, SoC {soc:.5f})")
                recoveries += 1  # off the grid's reach by round-off: charge as hard as possible
                c = int(np.argmax(np.where(ok, s_next, -_INF)))
            if on_choice is not None:
                on_choice(c)
            modes[i], ks[i] = mi[c], ki[c]
            if cells is not None:
                terminal_j = (pb[c] + np.broadcast_to(extra, pb.shape)[c]) * dt + np.broadcast_to(sync, pb.shape)[c]
                cells.advance(i, float(np.broadcast_to(at[0], pb.shape)[c]), float(charge[c]), float(terminal_j))
            fuel_total_g += float(stage[c] + self.fuel_tr_g[i, prev, mi[c]])
            soc = float(s_next[c])
            planned[i + 1] = soc
            prev = int(mi[c])
        idx = np.arange(n)
        t = self.table
        dec = Decisions(modes, t.t_ice_nm[idx, modes, ks], t.t_isg_nm[idx, modes, ks],
                        t.t_erad_nm[idx, modes, ks], planned_soc=planned)
        return dec, recoveries, fuel_total_g
