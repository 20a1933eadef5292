"""``global_dp`` with the engine's temperature as a second state (a scenario's ``soak``, ``engine.thermal``).

State
    The SoC grid of :mod:`emsbench.optimal.global_dp`, the previous mode, and
    the engine block's temperature on a uniform grid from the lowest
    temperature the engine can have (the colder of its start and ambient) to
    the highest it can reach (the run that puts the most heat into the block
    in every interval: the interval's end temperature grows with its start
    temperature and its heat).
Dynamics
    The judge's warm-up exactly (:func:`emsbench.model.heat_rules.engine_interval`
    and :func:`~emsbench.model.heat_rules.engine_key_off`): each candidate's fuel
    is its warm fuel times the cold engine's factor at the interval's start
    temperature, its heat into the block follows from that fuel and its
    brake power, a test procedure's key-off soak cools the block after its
    interval.  The SoC's dynamics do not depend on the temperature.
Cost
    That fuel (with a NOx price, plus the warm catalyst's NOx as fuel, as
    without the state; with a battery price, plus the wear), the transition
    fuel (an engine start's is the warm engine's, as in the judge).
Computation
    Per interval and grid temperature, the SoC stage of
    :mod:`~emsbench.optimal.global_dp` with each candidate's fuel at that
    temperature and its cost-to-go at the temperature it leads to: the next
    interval's values interpolated linearly between the two grid
    temperatures around it, one column per candidate
    (:attr:`~emsbench.optimal.global_dp_kernels.Candidates.vcol`).  The
    lowest SoC from which the target can be reached does not depend on the
    temperature, so each column's boundary is that of its mode.  No
    candidate is pruned: one with more fuel heats the engine more.  The grid
    temperatures of an interval are solved on all cores (threads: the
    compiled stages release the GIL).
Read-out
    Forward on the actual SoC and the actual temperature (the judge's), the
    cost-to-go interpolated in both.

The catalyst's temperature instead (``temperature_state: catalyst``, with a
NOx price): the same machinery with the catalyst's rule
(:func:`emsbench.model.heat_rules.catalyst_interval`) as the dynamics, heated
by each candidate's exhaust on the warm engine's fuel, and each candidate's
priced NOx through the conversion at the interval's start temperature
(:class:`CatalystState`): when to run the engine to light the catalyst.  The
fuel is the warm engine's in the backward pass; the read-out follows the
judge, the block's temperature too (the cold engine's exhaust heats the
catalyst more).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from emsbench.compiled import _INF, _jit, _jit_inline
from emsbench.model.heat_rules import catalyst_interval, cold_fuel_factor, engine_interval, engine_key_off
from emsbench.model.lookup import curve_at, curve_slopes
from emsbench.model.thermal import exhaust_of, key_off_soaks_s
from emsbench.optimal import global_dp_kernels as kern
from emsbench.optimal.split import SplitTable, table_operating_point
from emsbench.problem import Problem


@_jit
def next_temperatures(temps_c, fuel_warm_gps, p_brake_w, soak_s, warm_up, thermal, out):
    """Each candidate's block temperature at the interval's end (a key-off soak of ``soak_s`` [s] after it
    included) from each start temperature ``temps_c`` (T,), and the fuel factor there: ``out`` = ((T, K)
    temperatures [degC], (T,) factors); ``warm_up`` and ``thermal`` as :func:`~emsbench.model.heat_rules.engine_interval`'s.
    """
    t_end, factor = out
    for j in range(temps_c.size):
        for c in range(fuel_warm_gps.size):
            t, f, _, lost = engine_interval(temps_c[j], fuel_warm_gps[c], p_brake_w[c], warm_up, thermal)
            t_end[j, c], _ = engine_key_off(t, soak_s, lost, warm_up, thermal)
            factor[j] = f


@_jit_inline
def temperature_cell(temp_c, axis):
    """The grid cell ``j`` and the fraction ``f`` of a temperature on the grid ``axis`` = (first point, step,
    points), clamped to the grid."""
    t0, h, n = axis
    pos = (temp_c - t0) / h
    if not pos > 0.0:
        pos = 0.0
    if pos > n - 1.0:  # noqa: PLR1730
        pos = n - 1.0
    j = int(pos)
    if j > n - 2:  # noqa: PLR1730
        j = n - 2
    return j, pos - j


@_jit
def temperature_cells(temps_c, axis, out):
    """:func:`temperature_cell` of each of ``temps_c`` into ``out`` = (cells, fractions)."""
    cells, fractions = out
    for q in range(temps_c.size):
        cells[q], fractions[q] = temperature_cell(temps_c[q], axis)


@_jit_inline
def mix(lo, hi, f):
    """Linear interpolation of two values, +inf where either is (exactly ``lo`` at ``f = 0``)."""
    if not f > 0.0:
        return lo
    if not (lo < _INF and hi < _INF):
        return _INF
    return lo + f * (hi - lo)


@_jit
def candidate_columns(nxt, mi, t_next, axis, out):
    """The next cost-to-go of each candidate at the temperature it leads to: ``nxt`` = (values (T, S, M), boundary
    SoC (T, M), its value (T, M)) of the next interval, ``mi`` the candidates' modes, ``t_next`` their end
    temperatures; ``out`` = (values (S, K), boundary SoC (K,), its value (K,)) interpolated in the temperature."""
    values, bnd, bnd_v = nxt
    v_out, b_out, vb_out = out
    for c in range(mi.size):
        j, f = temperature_cell(t_next[c], axis)
        m = mi[c]
        b_out[c] = bnd[j, m]  # the same at every temperature
        vb_out[c] = mix(bnd_v[j, m], bnd_v[j + 1, m], f)
        for s in range(values.shape[1]):
            v_out[s, c] = mix(values[j, s, m], values[j + 1, s, m], f)


@_jit
def mix_values(lo, hi, f, out):
    """:func:`mix` element by element into ``out``: the cost-to-go between two grid temperatures."""
    for q in range(lo.size):
        out[q] = mix(lo[q], hi[q], f[q])


@dataclass
class ThermalState:
    """The engine's temperature of :func:`solve_thermal`: its grid and the candidates' engine figures."""

    grid_c: np.ndarray  #: (T,) the temperature grid [degC]
    start_c: float  #: the block's temperature at the start
    fuel_warm_gps: np.ndarray  #: (N, M, K) each candidate's fuel on the warm map [g/s]
    p_brake_w: np.ndarray  #: (N, M, K) its brake power [W] (0 with the engine off)
    soak_s: np.ndarray  #: (N,) the key-off seconds after each interval
    warm_up: tuple  #: (ambient [degC], dt [s], LHV [J/g], heat capacity [J/K])
    thermal: tuple  #: :meth:`EngineThermal.rule_parameters`

    @property
    def axis(self) -> tuple[float, float, int]:
        return float(self.grid_c[0]), float(self.grid_c[1] - self.grid_c[0]), int(self.grid_c.size)

    def stage_parts_g(self, dp, i: int, mi, ki) -> tuple[np.ndarray, np.ndarray]:
        """Interval ``i``'s candidates' warm fuel [g] and the rest of their stage cost [g] (a priced NOx's fuel):
        :func:`stage_g`'s parts."""
        warm_g = self.fuel_warm_gps[i, mi, ki] * dp.dt
        return warm_g, dp.fuel_g_all[i, mi, ki] - warm_g

    def next_c(self, i: int, mi, ki, temps_c) -> tuple[np.ndarray, np.ndarray]:
        """The candidates' end temperatures (T, K) and the fuel factors (T,) of interval ``i`` from ``temps_c``."""
        temps = np.ascontiguousarray(temps_c, dtype=float)
        out = (np.empty((temps.size, mi.size)), np.ones(temps.size))
        next_temperatures(temps, np.ascontiguousarray(self.fuel_warm_gps[i, mi, ki]),
                          np.ascontiguousarray(self.p_brake_w[i, mi, ki]), float(self.soak_s[i]), self.warm_up,
                          self.thermal, out)
        return out


    #: what :func:`read_out` reports of the state: the planned temperature's name
    planned_key = "planned_engine_temp_c"

    def begin_read_out(self) -> None:
        self.planned = [self.start_c]

    def read_step(self, i: int, mi, ki):
        """The read-out's interval ``i``: each candidate's end temperature (K,), the stage's factor, and the
        callable that takes the chosen candidate's."""
        t_next, factor = self.next_c(i, mi, ki, self.planned[-1:])
        return t_next[0], float(factor[0]), lambda c: self.planned.append(float(t_next[0, c]))


@_jit
def next_catalyst_temperatures(temps_c, exhaust, fuel_factor, soak_s, cat, conversion, out):
    """Each candidate's catalyst temperature at the interval's end
    (:func:`~emsbench.model.heat_rules.catalyst_interval`) from each start temperature ``temps_c`` (T,), its fuel
    power and exhaust flow times ``fuel_factor``, and the share of the NOx that passes there, 1 - conversion:
    ``out`` = ((T, K) temperatures, (T,) shares)."""
    t_end, passing = out
    p_fuel_w, p_brake_w, share, exhaust_wpk = exhaust
    xs, ys, slopes, n = conversion
    for j in range(temps_c.size):
        passing[j] = 1.0 - curve_at(xs, ys, slopes, n, temps_c[j])
        for c in range(p_fuel_w.size):
            t_end[j, c] = catalyst_interval(temps_c[j], (p_fuel_w[c] * fuel_factor, p_brake_w[c], share[c],
                                                         exhaust_wpk[c] * fuel_factor), soak_s, cat)


@dataclass
class CatalystState:
    """The catalyst's temperature as :func:`backward`'s state (``temperature_state: catalyst``): its grid, the
    candidates' exhaust and priced NOx, and the engine's :class:`ThermalState` for the read-out."""

    grid_c: np.ndarray  #: (T,) the temperature grid [degC]
    start_c: float  #: the catalyst's temperature at the start
    exhaust: tuple  #: (N, M, K) each: :func:`~emsbench.model.thermal.exhaust_of` of the warm engine's fuel
    nox_g: np.ndarray  #: (N, M, K) each candidate's engine-out NOx, priced in fuel [g]
    soak_s: np.ndarray  #: (N,) the key-off seconds after each interval
    cat: tuple  #: (ambient [degC], dt [s], conductance [W/K], heat capacity [J/K])
    conversion: tuple  #: the NOx conversion curve over temperature: (xs, ys, slopes, n)
    warm_passing: float  #: 1 - the conversion at ``warm_c``: the NOx term of the warm problem's stage cost
    engine: ThermalState  #: the block, for the read-out's exhaust (its grid unused)
    planned_key = "planned_catalyst_temp_c"

    @property
    def axis(self) -> tuple[float, float, int]:
        return float(self.grid_c[0]), float(self.grid_c[1] - self.grid_c[0]), int(self.grid_c.size)

    def stage_parts_g(self, dp, i: int, mi, ki) -> tuple[np.ndarray, np.ndarray]:
        """Interval ``i``'s candidates' priced engine-out NOx [g] and the rest of their stage cost [g]: the stage
        at a catalyst temperature is ``NOx x (1 - conversion) + rest`` (:func:`stage_g`)."""
        nox = self.nox_g[i, mi, ki]
        return nox, dp.fuel_g_all[i, mi, ki] - nox * self.warm_passing

    def next_c(self, i: int, mi, ki, temps_c, fuel_factor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """The candidates' end temperatures (T, K) and the NOx's passing shares (T,) of interval ``i`` from
        ``temps_c``, the engine's fuel times ``fuel_factor``."""
        temps = np.ascontiguousarray(temps_c, dtype=float)
        out = (np.empty((temps.size, mi.size)), np.ones(temps.size))
        exhaust = tuple(np.ascontiguousarray(x[i, mi, ki]) for x in self.exhaust)
        next_catalyst_temperatures(temps, exhaust, float(fuel_factor), float(self.soak_s[i]), self.cat,
                                   self.conversion, out)
        return out

    def begin_read_out(self) -> None:
        self.planned = [self.start_c]
        self.block_c = self.engine.start_c

    def read_step(self, i: int, mi, ki):
        """As :meth:`ThermalState.read_step`, the exhaust of the cold engine (the judge's): the block's temperature
        followed too."""
        factor = float(cold_fuel_factor(self.block_c, self.engine.thermal))
        t_next, passing = self.next_c(i, mi, ki, [self.planned[-1]], factor)

        def choose(c):
            self.planned.append(float(t_next[0, c]))
            self.block_c = float(self.engine.next_c(i, mi[c:c + 1], ki[c:c + 1], [self.block_c])[0][0, 0])

        return t_next[0], float(passing[0]), choose


def catalyst_state(problem: Problem, table: SplitTable, feasible: np.ndarray, temp_points: int) -> CatalystState:
    """The catalyst's temperature grid, from the colder of its start and ambient to the hottest it can reach (the
    most exhaust heat in every interval, the engine's fuel at its coldest factor), and the candidates' exhaust
    and priced NOx of a problem with a soak and a NOx price."""
    veh, scen = problem.vehicle, problem.scenario
    eng, em = veh.engine, veh.engine.emissions
    i, m, k, op = at = table_operating_point(problem, table, feasible)
    engine = thermal_state(problem, table, feasible, 0, at)
    burning = np.asarray(op.ice_on, dtype=bool) & (np.asarray(op.fuel_rate_gps) > 0)
    parts = exhaust_of(eng, burning, op.fuel_rate_gps, op.p_ice_w, op.omega_crank_radps)
    exhaust = tuple(np.zeros(table.shape) for _ in parts)
    for full, part in zip(exhaust, parts, strict=True):
        full[i, m, k] = part
    nox = np.zeros(table.shape)
    nox[i, m, k] = (scen.nox_weight_g_per_g(veh) * em.engine_out("nox", op.omega_crank_radps, op.t_ice_nm, burning)
                    * problem.dt_s)
    curve = em.conversion["nox"]
    xs, ys = np.asarray(curve.x, dtype=float), np.asarray(curve.y, dtype=float)
    start_c = float(scen.catalyst_start_c(veh))
    state = CatalystState(np.array([0.0, 1.0]), start_c, exhaust, nox, key_off_soaks_s(problem),
                          (float(scen.ambient_c), float(problem.dt_s), float(em.catalyst_conductance_wpk),
                           float(em.catalyst_heat_capacity_jpk)), (xs, ys, curve_slopes(xs, ys), int(xs.size)),
                          float(1.0 - curve(em.catalyst_warm_c)), engine)
    lo = min(start_c, float(scen.ambient_c))
    coldest = float(cold_fuel_factor(min(engine.start_c, float(scen.ambient_c)), engine.thermal))
    hi = t = start_c
    for n in range(problem.n_intervals):
        mi, ki = np.nonzero(feasible[n])
        if mi.size:
            t = float(np.max(state.next_c(n, mi, ki, [t], coldest)[0]))
        hi = max(hi, t)
    state.grid_c = np.linspace(lo, max(hi, lo + 1.0), temp_points)
    return state


def stage_g(parts: tuple[np.ndarray, np.ndarray], factor: float) -> np.ndarray:
    """The candidates' stage cost [g] at a block temperature of fuel factor ``factor``: the warm fuel times the
    factor plus the rest (:meth:`ThermalState.stage_parts_g`)."""
    warm_g, rest_g = parts
    return warm_g * factor + rest_g


def thermal_state(problem: Problem, table: SplitTable, feasible: np.ndarray, temp_points: int,
                  at: tuple | None = None) -> ThermalState:
    """The temperature grid and the candidates' warm fuel and brake power of a problem with a soak (no grid with
    ``temp_points`` 0); ``at``: the candidates' :func:`~emsbench.optimal.split.table_operating_point` where the
    caller has it."""
    veh, scen = problem.vehicle, problem.scenario
    th = veh.engine.thermal
    i, m, k, op = table_operating_point(problem, table, feasible) if at is None else at
    fuel = np.zeros(table.shape)
    brake = np.zeros(table.shape)
    fuel[i, m, k] = op.fuel_rate_gps
    brake[i, m, k] = np.where(op.ice_on, op.p_ice_w, 0.0)  # the judge's brake power (evaluator.evaluate)
    start_c = float(scen.engine_start_c(veh))
    state = ThermalState(np.array([0.0, 1.0]), start_c, fuel, brake, key_off_soaks_s(problem),
                         (float(scen.ambient_c), float(problem.dt_s), float(veh.engine.fuel_lhv_jpkg / 1000.0),
                          float(th.heat_capacity_jpk)), th.rule_parameters())
    if temp_points == 0:  # the block's figures only (the catalyst's read-out)
        return state
    lo = min(start_c, float(scen.ambient_c))
    hi = t = start_c
    for n in range(problem.n_intervals):  # the most heat in every interval: the highest reachable temperature
        mi, ki = np.nonzero(feasible[n])
        if mi.size:
            t = float(np.max(state.next_c(n, mi, ki, [t])[0]))
        hi = max(hi, t)
    hi = max(hi, lo + 1.0)
    state.grid_c = np.linspace(lo, hi, temp_points)
    return state


def backward(dp, state: ThermalState | CatalystState, progress: Callable[[int, int], None] | None):
    """Cost-to-go (N+1, T, S, M), boundary SoC (N+1, T, M) and its value (N+1, T, M) of ``dp`` (a
    :class:`~emsbench.optimal.global_dp._GlobalDP` with every feasible candidate kept) with the temperature."""
    n, m, n_s, n_t = dp.n, dp.m, dp.soc_points, state.grid_c.size
    values = np.empty((n + 1, n_t, n_s, m))
    bnd, bnd_v = np.empty((n + 1, n_t, m)), np.empty((n + 1, n_t, m))
    values[n] = np.where(dp.grid >= dp.target - 1e-12, 0.0, _INF)[None, :, None]
    bnd[n], bnd_v[n] = dp.target, 0.0
    axis = state.axis
    with ThreadPoolExecutor(max_workers=len(os.sched_getaffinity(0))) as pool:
        for i in range(n - 1, -1, -1):
            mi, ki = dp.candidate_index(i)
            pb, parts = dp.p_batt_all[i, mi, ki], state.stage_parts_g(dp, i, mi, ki)
            t_next, factor = state.next_c(i, mi, ki, state.grid_c)
            nxt = (values[i + 1], bnd[i + 1], bnd_v[i + 1])
            cols = np.arange(mi.size)

            def one(j, i=i, mi=mi, pb=pb, parts=parts, t_next=t_next, factor=factor, nxt=nxt, cols=cols):
                out = (np.empty((n_s, mi.size)), np.empty(mi.size), np.empty(mi.size))
                candidate_columns(nxt, mi, t_next[j], axis, out)
                st = dp.stage(i, kern.Candidates(mi, pb, stage_g(parts, factor[j]), cols), kern.NextValue(*out))
                kern.combine_modes((st.g_kind, st.kind_b, st.kind_vb), dp.kind, dp.fuel_tr_g[i],
                                   (float(dp.soc_min), dp.EPS), (values[i, j], bnd[i, j], bnd_v[i, j]))

            list(pool.map(one, range(n_t)))
            if progress is not None:
                progress(n - i, n)
    return values, bnd, bnd_v


def read_out(dp, state: ThermalState | CatalystState, values, bnd, bnd_v):
    """Forward on the actual SoC and temperature: (value at the start [g], decisions, recoveries, fuel [g])."""
    axis, vf = state.axis, dp.vf
    state.begin_read_out()

    def value(i, soc, mi, temps_c):
        """The cost-to-go of interval ``i`` at SoC ``soc`` and temperatures ``temps_c`` in modes ``mi``."""
        temps = np.atleast_1d(np.asarray(temps_c, dtype=float))
        j, f = np.empty(temps.size, dtype=np.int64), np.empty(temps.size)
        temperature_cells(temps, axis, (j, f))
        lo = np.empty(j.size)
        hi = np.empty(j.size)
        for jj in np.unique(j):
            at = j == jj
            lo[at] = vf(values[i, jj], bnd[i, jj], bnd_v[i, jj], np.broadcast_to(soc, j.shape)[at], mi[at])
            hi[at] = vf(values[i, jj + 1], bnd[i, jj + 1], bnd_v[i, jj + 1], np.broadcast_to(soc, j.shape)[at],
                        mi[at])
        out = np.empty(j.size)
        mix_values(lo, hi, f, out)
        return out

    def step(i, opt):
        mi, ki, s_next, charge = opt
        t_next, factor, choose = state.read_step(i, mi, ki)
        stage = stage_g(state.stage_parts_g(dp, i, mi, ki), factor)
        if dp.wear.weight_g_per_pct > 0.0:
            stage = stage + kern.wear_fuel_g(dp.wear, charge, dp.dt)
        return stage, value(i + 1, s_next, mi, t_next), choose

    v0 = float(value(0, np.array([dp.p.scenario.soc_initial]), np.array([dp.p.initial_mode]), state.start_c)[0])
    dec, recoveries, fuel_g = dp.forward((v0, float(bnd[0, 0, dp.p.initial_mode])), step)
    dec.info[state.planned_key] = np.array(state.planned)
    return v0, dec, recoveries, fuel_g
