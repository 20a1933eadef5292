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
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from emsbench.compiled import _INF, _jit, _jit_inline
from emsbench.model.heat_rules import engine_interval, engine_key_off
from emsbench.model.thermal import key_off_soaks_s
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


def stage_g(parts: tuple[np.ndarray, np.ndarray], factor: float) -> np.ndarray:
    """The candidates' stage cost [g] at a block temperature of fuel factor ``factor``: the warm fuel times the
    factor plus the rest (:meth:`ThermalState.stage_parts_g`)."""
    warm_g, rest_g = parts
    return warm_g * factor + rest_g


def thermal_state(problem: Problem, table: SplitTable, feasible: np.ndarray, temp_points: int) -> ThermalState:
    """The temperature grid and the candidates' warm fuel and brake power of a problem with a soak."""
    veh, scen = problem.vehicle, problem.scenario
    th = veh.engine.thermal
    i, m, k, op = table_operating_point(problem, table, feasible)
    fuel = np.zeros(table.shape)
    brake = np.zeros(table.shape)
    fuel[i, m, k] = op.fuel_rate_gps
    brake[i, m, k] = np.where(op.ice_on, op.p_ice_w, 0.0)  # the judge's brake power (evaluator.evaluate)
    start_c = float(scen.engine_start_c(veh))
    state = ThermalState(np.array([0.0, 1.0]), start_c, fuel, brake, key_off_soaks_s(problem),
                         (float(scen.ambient_c), float(problem.dt_s), float(veh.engine.fuel_lhv_jpkg / 1000.0),
                          float(th.heat_capacity_jpk)), th.rule_parameters())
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


def backward(dp, state: ThermalState, progress: Callable[[int, int], None] | None):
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


def read_out(dp, state: ThermalState, values, bnd, bnd_v):
    """Forward on the actual SoC and temperature: (value at the start [g], decisions, recoveries, fuel [g])."""
    axis, vf = state.axis, dp.vf
    temp = [state.start_c]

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
        t_next, factor = state.next_c(i, mi, ki, temp[-1:])
        stage = stage_g(state.stage_parts_g(dp, i, mi, ki), float(factor[0]))
        if dp.wear.weight_g_per_pct > 0.0:
            stage = stage + kern.wear_fuel_g(dp.wear, charge, dp.dt)
        return stage, value(i + 1, s_next, mi, t_next[0]), lambda c: temp.append(float(t_next[0, c]))

    v0 = float(value(0, np.array([dp.p.scenario.soc_initial]), np.array([dp.p.initial_mode]), state.start_c)[0])
    dec, recoveries, fuel_g = dp.forward((v0, float(bnd[0, 0, dp.p.initial_mode])), step)
    dec.info["planned_engine_temp_c"] = np.array(temp)
    return v0, dec, recoveries, fuel_g
