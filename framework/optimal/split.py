"""The ECMS power split (thesis 5.5): candidate tables per (interval, mode).

For every interval and operating mode the feasible actuator torques are
enumerated once per problem, and each candidate is reduced to two numbers:
its battery terminal power ``p_batt_w`` (machines plus auxiliaries, eq. 5.19)
and its fuel power ``p_fuel_w`` (eq. 5.17).  With the battery evaluated at a
fixed SoC, the electrochemical power P_ech (eq. 5.18) grows monotonically with
battery power, so the minimum of H = P_f + lambda P_ech (eq. 5.16) over the
candidates is a cheap look-up per costate (docs/developer/design.md, Performance shape).

The six calculation scenarios of 5.5:

1. ICE on, neutral, ERAD off: the ISG charges from the engine at idle
   speed (1-D grid over engine torque, T_ISG = -T_ICE / i_ISG).
2. ICE on in gear, ERAD off: 1-D grid over engine torque; the ISG meets the
   demand exactly (propulsion) or regenerates as far as its limit allows,
   the brakes taking the rest (braking).
3. ICE on, neutral, ERAD on: scenario 1 plus the ERAD meeting the demand
   (propulsion) or regenerating at most its limit (braking).
4. ICE on in gear, ERAD on: a 2-D grid over engine and ISG torque; the ERAD
   closes the demand.  For each engine torque the ISG torque with the least
   battery power is kept (for fixed fuel power and any lambda > 0 the least
   battery power minimises H), so the mode becomes a 1-D search.
5. ERAD only: the ERAD meets the demand (one candidate) or regenerates on a
   grid between the demand and zero (braking; the brakes take the rest).
6. All off: feasible only without positive demand (the brakes hold/slow the car).

Beyond the thesis, a P2 machine behind the clutch K0 drives in gear with the
engine off: scenarios 2 and 4 with the engine's torque fixed at zero (the
machine meets the front demand, or regenerates as far as it can; with the
ERAD on, the least battery power over the machine's torque).

Candidate torque grids include the points where the ISG (or the engine) is
idle exactly, so a pure-engine or pure-electric split is always a candidate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.model import rules
from emsbench.optimal import ddp_kernels, ecms_kernels
from emsbench.optimal.lever_candidates import lever_candidates
from emsbench.optimal.split_candidates import (
    FrontShafts,
    RearAxle,
    electric_candidates,
    engine_in_gear_candidates,
    fuel_power_w,
    idle_charge_candidates,
    three_actuator_envelope,
)
from emsbench.problem import Problem
from emsbench.vehicle import components as comp

_INF = np.inf


@dataclass
class SplitTable:
    """Candidates per (interval, mode): arrays of shape (N, M, K).

    ``feasible`` marks candidates that satisfy every limit except the
    battery's; battery limits (SoC dependent) are applied by
    :meth:`hamiltonian` through per-interval power bounds.
    """

    p_batt_w: np.ndarray
    p_fuel_w: np.ndarray
    t_ice_nm: np.ndarray
    t_isg_nm: np.ndarray
    t_erad_nm: np.ndarray
    feasible: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.p_batt_w.shape

    def segment(self, start: int, stop: int) -> "SplitTable":
        """The candidates of intervals ``start:stop`` (views, no copy)."""
        sl = slice(start, stop)
        return SplitTable(self.p_batt_w[sl], self.p_fuel_w[sl], self.t_ice_nm[sl], self.t_isg_nm[sl],
                          self.t_erad_nm[sl], self.feasible[sl])

    def chemical_power_w(self, problem: Problem, soc) -> np.ndarray:
        """P_ech of every candidate with the battery at ``soc`` (scalar or (N,)), eq. 5.18."""
        bat = problem.vehicle.battery
        n = self.p_batt_w.shape[0]
        s = np.broadcast_to(np.asarray(soc, dtype=float), (n,))
        u, r_d, r_c = (np.asarray(f(s), dtype=float) for f in (bat.ocv_v, bat.r_discharge_ohm, bat.r_charge_ohm))
        return rules.chemical_power(np.ascontiguousarray(self.p_batt_w), np.ascontiguousarray(self.feasible),
                                    u, r_d, r_c, float(bat.coulombic_efficiency))

    def admissible(self, p_lo_w, p_hi_w) -> np.ndarray:
        """Candidates feasible with battery power inside [p_lo, p_hi] (per interval (N,))."""
        lo = np.asarray(p_lo_w, dtype=float).reshape(-1, 1, 1)
        hi = np.asarray(p_hi_w, dtype=float).reshape(-1, 1, 1)
        return self.feasible & (self.p_batt_w >= lo) & (self.p_batt_w <= hi)


@dataclass
class Hamiltonian:
    """Minimised Hamiltonian per (interval, mode) at one costate."""

    h_w: np.ndarray  # (N, M), +inf where the mode is infeasible
    best: np.ndarray  # (N, M) index of the minimising candidate


def minimise(p_fuel_w: np.ndarray, p_ech_w: np.ndarray, admissible: np.ndarray | None, lam: float) -> Hamiltonian:
    """min over candidates of P_f + lambda P_ech; ties go to the lowest candidate index.

    ``admissible`` may be None when ``p_fuel_w`` is already +inf at inadmissible candidates.
    """
    shape = np.broadcast_shapes(np.shape(p_fuel_w), np.shape(p_ech_w))
    fuel = np.ascontiguousarray(np.broadcast_to(p_fuel_w, shape), dtype=float)
    ech = np.ascontiguousarray(np.broadcast_to(p_ech_w, shape), dtype=float)
    adm = (np.ascontiguousarray(np.broadcast_to(admissible, shape), dtype=bool) if admissible is not None
           else np.ones((1, 1, 1), dtype=bool))
    h_w, best = ddp_kernels.hamiltonian_min(fuel, ech, adm, admissible is not None, float(lam))
    return Hamiltonian(h_w, best)


class AdmissibleCandidates:
    """The admissible candidates of a table, cell by cell, for repeated minimisations at many costates.

    :func:`minimise` of ``where(admissible, p_fuel, inf)`` and
    ``where(admissible, p_ech, 0)`` (the bisection calls it at every
    costate) reads every candidate; about half are inadmissible, so they are
    left out once (:func:`~emsbench.optimal.ecms_kernels.hamiltonian_admissible`).
    """

    def __init__(self, p_fuel_w: np.ndarray, p_ech_w: np.ndarray, admissible: np.ndarray) -> None:
        self.shape = admissible.shape
        self.p_fuel_w, self.p_ech_w, self.k_idx, self.start = ddp_kernels.compress_admissible(
            *(np.broadcast_to(np.asarray(a, dtype=float), self.shape) for a in (p_fuel_w, p_ech_w)),
            np.asarray(admissible, dtype=bool))

    def minimise(self, lam: float) -> Hamiltonian:
        """:func:`minimise` of the masked candidates at costate ``lam``, bit for bit."""
        n, m, k = self.shape
        return Hamiltonian(*ecms_kernels.hamiltonian_admissible(self.p_fuel_w, self.p_ech_w, self.k_idx, self.start,
                                                                 n, m, k, float(lam)))


def build_split_table(problem: Problem, n_ice: int = 41, n_isg: int = 41, n_regen: int = 41,
                      exact_machine_losses: bool = False, p_batt_min_w: float | None = None,
                      erad_torque_logic: bool = False) -> SplitTable:
    """Enumerate the power-split candidates of every (interval, mode).

    Parameters
    ----------
    n_ice, n_isg
        Grid sizes over engine and ISG torque (the 2-D grid of scenario 4
        is ``n_ice x n_isg``, plus the idle-ISG column).
    n_regen
        Grid size over ERAD regenerative torque in ERAD-only braking.
    exact_machine_losses
        Evaluate the machine loss maps exactly for every candidate instead of
        the per-interval torque curves (slower; for tests).
    p_batt_min_w
        Lowest battery power [W] the three-actuator envelope may choose (the
        least-battery-power split is taken among splits charging no harder than
        this); default: the charge limit that holds over the whole SoC window.
    erad_torque_logic
        In the modes with engine, gear and ERAD, set the ERAD torque by logic
        instead of optimising it (thesis 6.1.1): engine and ISG give all the
        demand up to the engine's limit, the ERAD the rest; braking, the ERAD
        regenerates first.
    """
    p, veh = problem, problem.vehicle
    k = n_ice + 1
    if p_batt_min_w is None:
        soc_axis = np.linspace(p.soc_min, p.soc_max, 41)
        p_batt_min_w = float(np.max(comp.battery_power_limits_w(veh.battery, soc_axis)[0]))
    shape = (p.n_intervals, p.n_modes, k)
    pb, pf, ti, ts, te = (np.zeros(shape) for _ in range(5))
    ok = np.zeros(shape, dtype=bool)
    lhv_jpg = veh.engine.fuel_lhv_jpkg / 1000.0
    aux = veh.aux_power_w
    if veh.lever is not None:  # a power-split or series car: one torque per mode decides the split
        lever_candidates(p, n_ice, aux, (pb, pf, ti, ts, te, ok))
        return _priced(p, SplitTable(pb, pf, ti, ts, te, ok))
    rear = RearAxle(p, exact_machine_losses) if veh.rear is not None else None

    for md in p.modes:
        m = md.index
        rows = np.flatnonzero(p.allowed[:, m])
        if rows.size == 0:
            continue
        p_req = p.p_req_w[rows, m]
        if not md.ice_on and md.gear == 0:
            t_e, p_elec, good = electric_candidates(p, md, rows, rear, p_req, k)
            if t_e is not None:
                te[rows, m] = t_e
            pb[rows, m] = aux + p_elec
            ok[rows, m] = good
            continue
        front = FrontShafts.of(p, m, rows)
        if md.gear == 0:
            t_ice, t_isg, p_elec, t_e, good = idle_charge_candidates(front, md, rear, p_req, k)
            if t_e is not None:
                te[rows, m] = t_e
            ti[rows, m] = t_ice
            ts[rows, m] = t_isg
            pb[rows, m] = aux + np.where(good, p_elec, 0.0)
            ok[rows, m] = good
        elif not md.erad_on or erad_torque_logic:
            engine_in_gear_candidates(front, md, rear, p_req, n_ice, aux, (pb, ti, ts, te, ok))
        else:  # scenario 4: 2-D grid over (engine, ISG); the ERAD closes the demand
            three_actuator_envelope(p, rows, m, front, rear, p_req, n_ice, n_isg, p_batt_min_w - aux, aux,
                                     (pb, ti, ts, te, ok))
        if md.ice_on:
            fuel_power_w(veh.engine, front.w_c, rows, m, ti, pf, lhv_jpg)

    return _priced(p, SplitTable(pb, pf, ti, ts, te, ok))


def _priced(p: Problem, table: SplitTable) -> SplitTable:
    """The table with each feasible candidate's wear and tailpipe NOx priced into its fuel power (a study's
    objective with a battery price: :meth:`Problem.wear_fuel_w`, at the scenario's mean SoC; with a NOx price:
    :meth:`Problem.nox_fuel_gps`, the warm catalyst's); the table as it is without them."""
    if p.scenario.objective is None:
        return table
    if p.scenario.wear_weight_g_per_pct(p.vehicle) != 0.0:
        wear = p.wear_fuel_w(np.where(table.feasible, table.p_batt_w, 0.0))
        table.p_fuel_w = np.where(table.feasible, table.p_fuel_w + wear, table.p_fuel_w)
    if p.scenario.nox_weight_g_per_g(p.vehicle) != 0.0:
        i, m, _ = np.indices(table.shape)
        lhv_jpg = p.vehicle.engine.fuel_lhv_jpkg / 1000.0
        nox = p.nox_fuel_gps(i, m, np.where(table.feasible, table.t_ice_nm, 0.0),
                             np.where(table.feasible, table.p_fuel_w, 0.0)) * lhv_jpg
        table.p_fuel_w = np.where(table.feasible, table.p_fuel_w + nox, table.p_fuel_w)
    return table


def pareto_mask(p_batt_w: np.ndarray, fuel: np.ndarray, feasible: np.ndarray, p_lo_strict_w: np.ndarray,
                dominators_from_w: float = -np.inf) -> np.ndarray:
    """(N, M, K) candidates not dominated in (battery power, fuel) within their (interval, mode).

    A candidate is dropped when another of the same (interval, mode) has no
    more battery power and strictly less fuel, and that other one is
    admissible wherever the dropped one is: its battery power is at or above
    ``p_lo_strict_w[i]``, the tightest charging limit over the SoC window
    (all candidates are under the same discharge limit), and at or above
    ``dominators_from_w`` (0 where wear is priced: a discharging candidate of
    less power draws less current from every SoC, so it wears the cells
    less, if the wear grows with the current; a charging one may wear them
    more).
    """
    pb = np.where(feasible, p_batt_w, _INF)
    pf = np.where(feasible, fuel, _INF)
    order = np.lexsort((pf, pb), axis=-1)
    pb_s = np.take_along_axis(pb, order, axis=2)
    pf_s = np.take_along_axis(pf, order, axis=2)
    can_dominate = (pb_s >= np.asarray(p_lo_strict_w).reshape(-1, 1, 1)) & (pb_s >= dominators_from_w)
    running = np.minimum.accumulate(np.where(can_dominate, pf_s, _INF), axis=2)
    before = np.concatenate([np.full(running.shape[:2] + (1,), _INF), running[:, :, :-1]], axis=2)
    # equal battery power: the lexsort puts the cheapest first, the rest are dominated
    margin = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(before), before, 0.0)))
    keep_s = np.isfinite(pb_s) & (~np.isfinite(before) | (pf_s < before - margin))
    keep = np.zeros_like(keep_s)
    np.put_along_axis(keep, order, keep_s, axis=2)
    return keep


def table_operating_point(problem: Problem, table: SplitTable, where: np.ndarray):
    """The evaluator's operating point (:func:`~emsbench.model.powertrain.operating_point`) of the table's
    candidates ``where`` (an (N, M, K) mask): their indices (interval, mode, candidate) and the point."""
    from emsbench.model.powertrain import operating_point

    i, m, k = np.nonzero(where)
    return i, m, k, operating_point(problem, i, m, table.t_ice_nm[i, m, k], table.t_isg_nm[i, m, k],
                                    table.t_erad_nm[i, m, k])
