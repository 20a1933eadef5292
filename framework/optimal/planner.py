"""Costate -> plan: the DDP/ECMS solve at one costate (thesis 5.3-5.5), for a whole route or a segment.

A :class:`DdpPlanner` holds the power-split candidates of its intervals, the
battery evaluated at a fixed SoC (by default the mean of the segment's
initial and final SoC, as the thesis does), per-interval battery power
bounds, and optional restrictions of the modes (for logic-controlled
variants).  Calling it with a costate returns a :class:`Plan`: the optimal
mode sequence, the torques of the minimising split in each interval, and the
SoC integrated back from the final SoC target (thesis 5.3) to give xi_0.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from emsbench.errors import InfeasibleError
from emsbench.model.powertrain import operating_point
from emsbench.optimal.ddp import dwell_ok, solve_modes, solve_modes_dwell, transition_costs
from emsbench.optimal.split import AdmissibleCandidates, SplitTable
from emsbench.problem import Problem
from emsbench.strategy import Decisions
from emsbench.vehicle import components as comp


@dataclass
class Plan:
    """The solution at one costate."""

    lam: float
    decisions: Decisions
    p_elec_w: np.ndarray  # (N,) machines' electrical power of the chosen split
    planned_soc: np.ndarray  # (N+1,) integrated back from the final SoC target
    planned_fuel_g: float
    cost_j: float
    fuel_map_gps: np.ndarray | None = None  # (N,) engine fuel of the chosen split, transitions excluded

    @property
    def planned_soc0(self) -> float:
        return float(self.planned_soc[0])


def battery_bounds(problem: Problem, soc_estimate, margin: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Per-interval battery power bounds [W] safe for SoC within ``margin`` of the estimate.

    The upper bound also leaves room for an engine start's battery energy,
    which the evaluator adds to the interval's power.
    """
    bat = problem.vehicle.battery
    s = np.asarray(soc_estimate, dtype=float)
    lows, highs = [], []
    for d in (-margin, 0.0, margin):
        lo, hi = comp.battery_power_limits_w(bat, np.clip(s + d, 0.0, 1.0))
        lows.append(lo)
        highs.append(hi)
    start_w = problem.vehicle.transitions.ice_start_energy_j / problem.dt_s
    return np.max(lows, axis=0), np.min(highs, axis=0) - start_w


class DdpPlanner:
    """DDP over operating modes with the ECMS split as stage cost, at any costate.

    Parameters
    ----------
    problem
        The (segment) problem.
    table
        Split candidates of exactly these intervals.
    soc_ref
        SoC at which the battery (U_oc, R_i) is evaluated for P_ech.
    mode_mask
        Optional (N, M) boolean restriction of the modes per interval.
    with_transitions
        Include transition costs in the DP decision (False: pure ECMS,
        which picks the lowest Hamiltonian per interval).
    min_ice_on_s, min_gear_dwell_s
        Driveability: shortest engine run and gear hold [s], enforced exactly
        by dwell counters in the DP state (0: off, as in the thesis).
    """

    def __init__(self, problem: Problem, table: SplitTable, soc_ref: float,
                 mode_mask: np.ndarray | None = None, with_transitions: bool = True,
                 min_ice_on_s: float = 0.0, min_gear_dwell_s: float = 0.0) -> None:
        self.problem = problem
        self.table = table
        self.soc_ref = float(soc_ref)
        self.p_ech = table.chemical_power_w(problem, self.soc_ref)
        self.mode_mask = mode_mask
        self.with_transitions = with_transitions
        self.min_ice_on = int(np.ceil(min_ice_on_s / problem.dt_s - 1e-9)) if min_ice_on_s > 0 else 0
        self.min_gear = int(np.ceil(min_gear_dwell_s / problem.dt_s - 1e-9)) if min_gear_dwell_s > 0 else 0
        fuel_j, batt_j = transition_costs(problem)
        self.transition_battery_j = batt_j
        if not with_transitions:
            fuel_j = np.zeros_like(fuel_j)
            batt_j = np.zeros_like(batt_j)
        self.fuel_j, self.batt_j = fuel_j, batt_j
        n = problem.n_intervals
        est = np.linspace(problem.scenario.soc_initial, problem.scenario.soc_final, n)
        self.set_battery_bounds(*battery_bounds(problem, est))

    def accepts(self, modes: np.ndarray) -> bool:
        """Whether a mode sequence meets this planner's own constraints (the dwell times)."""
        if not (self.min_ice_on or self.min_gear):
            return True
        p = self.problem
        return dwell_ok(p.ice_on, p.gear, modes, self.min_ice_on, self.min_gear, p.initial_mode)

    def fixed_modes(self, modes: np.ndarray) -> DdpPlanner:
        """This planner with the mode of every interval fixed: the costate then sets the power split alone."""
        n, m = self.problem.n_intervals, self.problem.n_modes
        mask = np.zeros((n, m), dtype=bool)
        mask[np.arange(n), np.asarray(modes, dtype=np.int64)] = True
        if self.mode_mask is not None:
            mask &= self.mode_mask
        out = copy.copy(self)
        out.mode_mask = mask
        out.min_ice_on = out.min_gear = 0  # the sequence is given (and met them)
        out.set_battery_bounds(*self._bounds)
        return out

    def set_battery_bounds(self, p_lo_w, p_hi_w) -> None:
        """Restrict candidates to battery power in [p_lo, p_hi] per interval."""
        self._bounds = (p_lo_w, p_hi_w)
        adm = self.table.admissible(p_lo_w, p_hi_w)
        if self.mode_mask is not None:
            adm &= self.mode_mask[:, :, None]
        self.admissible = adm
        self._candidates = AdmissibleCandidates(self.table.p_fuel_w, self.p_ech, adm)

    def __call__(self, lam: float) -> Plan:
        p = self.problem
        n, dt = p.n_intervals, p.dt_s
        ham = self._candidates.minimise(lam)
        if self.min_ice_on or self.min_gear:
            path = solve_modes_dwell(ham.h_w, dt, self.fuel_j, self.batt_j, lam, p.initial_mode, p.ice_on, p.gear,
                                     self.min_ice_on, self.min_gear)
        else:
            path = solve_modes(ham.h_w, dt, self.fuel_j, self.batt_j, lam, p.initial_mode)
        if not np.isfinite(path.cost_j):
            bad = np.flatnonzero(~np.isfinite(ham.h_w).any(axis=1))
            where = (f"; first interval without a feasible mode: {int(bad[0])} "
                     f"(t = {p.grid.time_s[int(bad[0])]:g} s)") if bad.size else ""
            raise InfeasibleError(f"no feasible mode sequence at costate {lam:g}{where}")
        idx = np.arange(n)
        return self.plan(lam, path.modes, ham.best[idx, path.modes], path.cost_j)

    def plan(self, lam: float, modes: np.ndarray, k: np.ndarray, cost_j: float) -> Plan:
        """The :class:`Plan` of a mode sequence and its candidates ``k`` at costate ``lam`` (DP cost ``cost_j``)."""
        p = self.problem
        veh = p.vehicle
        n, dt = p.n_intervals, p.dt_s
        idx = np.arange(n)
        t = self.table
        dec = Decisions(modes, t.t_ice_nm[idx, modes, k], t.t_isg_nm[idx, modes, k],
                        t.t_erad_nm[idx, modes, k], costate=float(lam))
        # the chosen split's powers, recomputed with the evaluator's exact physics (the candidate
        # tables may interpolate machine losses on per-interval torque curves)
        op = operating_point(p, idx, modes, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm)
        p_elec = op.p_elec_w
        p_batt = p_elec + veh.aux_power_w
        # SoC integrated back from the final target with the planning battery (thesis 5.3)
        prev = np.concatenate(([p.initial_mode], modes[:-1]))
        e_tr = self.transition_battery_j[idx, prev, modes]
        cur = comp.battery_current_a(veh.battery, p_batt + e_tr / dt, self.soc_ref)
        dsoc = comp.soc_step(veh.battery, np.nan_to_num(cur), dt)
        planned = np.empty(n + 1)
        planned[-1] = p.scenario.soc_final
        planned[:-1] = p.scenario.soc_final - np.cumsum(dsoc[::-1])[::-1]
        dec.planned_soc = planned
        fuel_map = op.fuel_rate_gps
        return Plan(float(lam), dec, p_elec, planned, planned_fuel_g(p, modes, fuel_map), cost_j, fuel_map)


def planned_fuel_g(problem: Problem, modes: np.ndarray, fuel_map_gps: np.ndarray) -> float:
    """Fuel [g] of a mode sequence as planned: engine fuel plus transition fuel (5.4)."""
    prev = np.concatenate(([problem.initial_mode], modes[:-1]))
    idx = np.arange(modes.size)
    return float(np.sum(fuel_map_gps) * problem.dt_s + np.sum(problem.transition_fuel_g[idx, prev, modes]))
