"""``ddp_ecms``'s mode DP with the engine's temperature as a state (a scenario's ``soak``, ``engine.thermal``).

The power split of each (interval, mode) is the warm ECMS split of
:class:`~emsbench.optimal.planner.DdpPlanner` at the costate: the minimising
candidate of ``P_f + lambda P_ech`` with the warm fuel map.  The mode DP's
state is the previous mode and the block's temperature on the grid of
:func:`emsbench.optimal.global_dp_thermal.thermal_state`; the stage cost of a
mode at a grid temperature is its Hamiltonian plus the cold engine's extra fuel
power (the chosen candidate's warm fuel times the cold factor less one), and
the cost-to-go is taken at the temperature the chosen candidate leads to
(:func:`~emsbench.model.heat_rules.engine_interval`, the judge's rule),
interpolated linearly between grid temperatures.  The read-out runs forward on
the actual temperature, so the temperature it plans with is the judge's.

A split that sees the cold factor itself, without the value of the heat the
engine puts into the block, avoids loading the cold engine and warms it later:
measured, it costs 2-3 % more fuel judged cold than planning warm
(docs/validation/cold-start.md), so the split stays warm.
"""

from __future__ import annotations

import numpy as np

from emsbench.compiled import _INF, _jit
from emsbench.errors import InfeasibleError
from emsbench.model.heat_rules import cold_fuel_factor, engine_interval, engine_key_off
from emsbench.optimal.global_dp_thermal import mix, temperature_cell, thermal_state
from emsbench.optimal.planner import DdpPlanner, Plan


@_jit
def chosen_temperatures(grid_c, engine, best, soak_s, warm_up, thermal, out):
    """The block's temperature at the end of each interval from each grid temperature with each mode's chosen
    candidate (``best`` (N, M), -1: none): ``engine`` = (warm fuel [g/s], brake power [W]) (N, M, K) of the
    candidates; ``out`` (T, N, M)."""
    fuel_warm, brake = engine
    n, m = best.shape
    for j in range(grid_c.size):
        for i in range(n):
            for b in range(m):
                k = best[i, b]
                if k < 0:
                    out[j, i, b] = grid_c[j]
                    continue
                t, _, _, lost = engine_interval(grid_c[j], fuel_warm[i, b, k], brake[i, b, k], warm_up, thermal)
                out[j, i, b], _ = engine_key_off(t, soak_s[i], lost, warm_up, thermal)


@_jit
def value_at_temperature(values, temp_c, axis):
    """A cost-to-go ``values`` (T,) over the temperature grid ``axis`` at ``temp_c``: linear between the two grid
    temperatures around it (+inf where either is), the grid's end beyond it."""
    j, f = temperature_cell(temp_c, axis)
    return mix(values[j], values[j + 1], f)


@_jit
def mode_dp(stage_w, t_next, cost_j, dt_s, axis, value):
    """The mode DP's cost-to-go ``value`` (N+1, M, T) [J] from the start of each interval in each previous mode at
    each grid temperature: ``stage_w`` (T, N, M) the stage's power at each grid temperature [W] (+inf: not
    feasible), ``t_next`` (T, N, M) the temperature it leads to, ``cost_j`` (N, M, M) the transition's cost."""
    n_t, n, m = stage_w.shape
    value[n] = 0.0
    for i in range(n - 1, -1, -1):
        for a in range(m):
            for j in range(n_t):
                best = _INF
                for b in range(m):
                    h = stage_w[j, i, b]
                    if h < _INF:
                        v = cost_j[i, a, b] + h * dt_s + value_at_temperature(value[i + 1, b], t_next[j, i, b], axis)
                        best = min(best, v)
                value[i, a, j] = best


class TemperatureDdpPlanner(DdpPlanner):
    """:class:`DdpPlanner` whose mode DP carries the engine block's temperature (module docstring)."""

    def __init__(self, problem, table, soc_ref: float, temp_points: int, **kwargs) -> None:
        super().__init__(problem, table, soc_ref, **kwargs)
        self.state = thermal_state(problem, table, table.feasible, temp_points)
        self.engine = (self.state.fuel_warm_gps, self.state.p_brake_w)  # the candidates' warm fuel, brake power
        self.lhv_jpg = problem.vehicle.engine.fuel_lhv_jpkg / 1000.0
        self.factors = np.array([cold_fuel_factor(float(t), self.state.thermal) for t in self.state.grid_c])

    def __call__(self, lam: float) -> Plan:
        p, st = self.problem, self.state
        n, m, dt = p.n_intervals, p.n_modes, p.dt_s
        ham = self._candidates.minimise(lam)
        best = np.where(np.isfinite(ham.h_w), ham.best, -1).astype(np.int64)
        rows, cols = np.indices(best.shape)
        extra_w = self.engine[0][rows, cols, np.maximum(best, 0)] * self.lhv_jpg  # the warm fuel power chosen
        stage_w = np.stack([ham.h_w + (f - 1.0) * extra_w for f in self.factors])
        t_next = np.empty(stage_w.shape)
        chosen_temperatures(st.grid_c, self.engine, best, st.soak_s, st.warm_up, st.thermal, t_next)
        cost_j = np.ascontiguousarray(self.batt_j * lam + self.fuel_j)
        value = np.empty((n + 1, m, st.grid_c.size))
        mode_dp(stage_w, t_next, cost_j, dt, st.axis, value)
        modes, temp, prev = np.empty(n, dtype=np.int64), st.start_c, p.initial_mode
        first = _INF
        for i in range(n):  # forward on the actual temperature
            f = cold_fuel_factor(temp, st.thermal)
            t_end = np.empty((1, 1, m))
            chosen_temperatures(np.array([temp]), (self.engine[0][i:i + 1], self.engine[1][i:i + 1]), best[i:i + 1],
                                st.soak_s[i:i + 1], st.warm_up, st.thermal, t_end)
            tot = np.array([cost_j[i, prev, b] + (ham.h_w[i, b] + (f - 1.0) * extra_w[i, b]) * dt
                            + value_at_temperature(value[i + 1, b], t_end[0, 0, b], st.axis)
                            if np.isfinite(ham.h_w[i, b]) else _INF for b in range(m)])
            b = int(np.argmin(tot))
            first = float(tot[b]) if i == 0 else first
            modes[i], temp, prev = b, float(t_end[0, 0, b]), b
        if not np.isfinite(first):
            raise InfeasibleError(f"no feasible mode sequence at costate {lam:g} with the engine's temperature")
        return self.plan(lam, modes, best[np.arange(n), modes], first)
