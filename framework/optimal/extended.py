"""The extended-Hamiltonian DDP (thesis 6.1.5) and the forward replay of DDP decisions (6.2).

Extended Hamiltonian
    The transition's battery power (engine start, ERAD synchronisation) is
    put inside the battery-loss computation of the power split for every
    pair of consecutive modes, and the battery is evaluated at each node's
    own SoC: the recursion runs backwards from the final SoC, so the optimal
    tail of every node fixes the SoC at its end.  The stage cost then depends
    on the (previous, current) mode pair: O(N_t N_om^2) per costate.  The
    battery model of an interval is exactly the evaluator's (sync power during
    the synchronisation time, engine-start energy over the interval).

Replay
    The discrete decisions (mode per interval) come from a look-up table of
    DDP solutions at costates around the optimum; the continuous split is
    chosen online by ECMS on the actual SoC in a forward simulation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.errors import InfeasibleError
from emsbench.model import rules
from emsbench.model.powertrain import operating_point
from emsbench.optimal import ecms_kernels, forward_kernels
from emsbench.optimal.ddp import transition_costs
from emsbench.optimal.planner import Plan, battery_bounds, planned_fuel_g
from emsbench.optimal.split import SplitTable
from emsbench.problem import Problem
from emsbench.strategy import Decisions

_INF = np.inf


def _transition_kinds(problem: Problem) -> np.ndarray:
    """(M, M) kind of battery transition: engine start (bit 0) and ERAD start (2) / stop (4)."""
    return (problem.ice_start.astype(np.int64) + 2 * problem.erad_start.astype(np.int64)
            + 4 * problem.erad_stop.astype(np.int64))


def transition_battery(problem: Problem, i: int, kinds):
    """Battery side of transitions of ``kinds`` (see :func:`_transition_kinds`) in interval ``i``.

    Returns the engine-start power spread over the interval [W], the ERAD
    synchronisation energy [J] (> 0 start, < 0 shutdown) and its time
    [s], ``min(dt_sync, dt)``, 0 where there is no synchronisation energy;
    arrays of the shape of ``kinds``.
    """
    p = problem
    dt = p.dt_s
    kd = np.asarray(kinds)
    extra_w = np.where(kd & 1, p.vehicle.transitions.ice_start_energy_j / dt, 0.0)
    ts = p.erad_sync_time_s[i]
    t_sync = min(ts, dt) if ts > 0 else 0.0
    e_sync = np.where(kd & 2, p.erad_start_energy_j[i], np.where(kd & 4, p.erad_stop_energy_j[i], 0.0))
    t_sync_s = np.where(((kd & 6) > 0) & (e_sync != 0.0), t_sync, 0.0)
    return extra_w, e_sync, t_sync_s


def _sync_power_w(e_sync_j, t_sync_s):
    """Synchronisation power [W] over its time (0 where there is none)."""
    return np.where(t_sync_s > 0, e_sync_j / np.where(t_sync_s > 0, t_sync_s, 1.0), 0.0)


class ExtendedPlanner:
    """DDP with the extended Hamiltonian (thesis 6.1.5); same interface as :class:`DdpPlanner`."""

    def __init__(self, problem: Problem, table: SplitTable, mode_mask: np.ndarray | None = None) -> None:
        self.problem = problem
        self.table = table
        self.mode_mask = mode_mask
        self.fuel_j, _ = transition_costs(problem)
        self.kind = _transition_kinds(problem)
        est = np.linspace(problem.scenario.soc_initial, problem.scenario.soc_final, problem.n_intervals)
        self.set_battery_bounds(*battery_bounds(problem, est))

    def set_battery_bounds(self, p_lo_w, p_hi_w) -> None:
        adm = self.table.admissible(p_lo_w, p_hi_w)
        if self.mode_mask is not None:
            adm &= self.mode_mask[:, :, None]
        self.admissible = adm

    def __call__(self, lam: float) -> Plan:
        p = self.problem
        veh = p.vehicle
        bat = veh.battery
        n, m, dt = p.n_intervals, p.n_modes, p.dt_s
        t = self.table
        q_as = bat.capacity_as
        kinds = np.arange(8)
        w_value = np.zeros((n + 1, m))  # cost-to-go given the previous mode
        s_value = np.full((n + 1, m), p.scenario.soc_final)  # SoC at the start of interval n given prev mode
        choice = np.empty((n, m), dtype=np.int64)
        best_k = np.empty((n, 8, m), dtype=np.int64)
        rows = np.arange(m)
        kind = self.kind
        ce = float(bat.coulombic_efficiency)
        h_min = np.empty((8, m))  # per transition kind and mode: least H over the candidates ...
        dsoc = np.empty((8, m))  # ... and its SoC drawn
        for i in range(n - 1, -1, -1):
            s_end = s_value[i + 1]  # (m,) SoC at the end of interval i when mode m is used in it
            extra_w, e_sync, tsync = transition_battery(p, i, kinds)  # (8,) per transition kind
            sync_w = _sync_power_w(e_sync, tsync)
            # per kind and mode, the candidate of least p_fuel + lam P_ech (5.16-5.18) with the evaluator's
            # sub-interval battery model (engine-start power over the interval, the ERAD synchronisation's
            # sub-interval, eq. 4.27-4.30) at the mode's interval-end SoC
            ecms_kernels.extended_stage((self.admissible[i], t.p_batt_w[i], t.p_fuel_w[i]),
                                         (extra_w, sync_w, tsync, bool(np.any(tsync > 0))),
                                         (bat.ocv_v(s_end), bat.r_discharge_ohm(s_end), bat.r_charge_ohm(s_end)),
                                         (ce, dt, float(lam), q_as), (best_k[i], h_min, dsoc))
            stage = h_min[kind, rows[None, :]] * dt  # (m_prev, m)
            # transition battery energy is inside the stage cost (chem); the fuel part stays apart
            tot = stage + self.fuel_j[i] + w_value[i + 1][None, :]
            a = np.argmin(tot, axis=1)
            choice[i] = a
            w_value[i] = tot[rows, a]
            s_value[i] = s_end[a] + dsoc[kind[rows, a], a]
        if not np.isfinite(w_value[0, p.initial_mode]):
            raise InfeasibleError(f"no feasible mode sequence at costate {lam:g} (extended Hamiltonian)")
        modes = np.empty(n, dtype=np.int64)
        prev = p.initial_mode
        for i in range(n):
            modes[i] = choice[i, prev]
            prev = modes[i]
        prevs = np.concatenate(([p.initial_mode], modes[:-1]))
        idx = np.arange(n)
        k = best_k[idx, kind[prevs, modes], modes]
        dec = Decisions(modes, t.t_ice_nm[idx, modes, k], t.t_isg_nm[idx, modes, k], t.t_erad_nm[idx, modes, k],
                        costate=float(lam))
        op = operating_point(p, idx, modes, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm)
        planned = np.append(s_value[idx, prevs], p.scenario.soc_final)
        dec.planned_soc = planned
        return Plan(float(lam), dec, op.p_elec_w, planned, planned_fuel_g(p, modes, op.fuel_rate_gps),
                    float(w_value[0, p.initial_mode]), op.fuel_rate_gps)


def replay_forward(problem: Problem, table: SplitTable, modes: np.ndarray, lam) -> Decisions:
    """Forward simulation with given modes and the split chosen online by ECMS on the actual SoC.

    In each interval the candidate of the prescribed mode with the lowest
    P_f + lambda P_ech at the current SoC (inside the battery limits at that
    SoC, and keeping the SoC inside its window) is taken; if the prescribed
    mode has none, the feasible mode with the lowest Hamiltonian is taken
    instead (recorded as an override).
    The SoC advances with the evaluator's battery model.  ``lam`` is a
    costate or one per interval.
    """
    return forward_ecms(problem, table, lam, modes=modes)


@dataclass(frozen=True)
class SocFeedbackCostate:
    """An online costate from the SoC error (``aecms``), for :func:`forward_ecms`.

    In interval i, with the SoC ``soc_i`` reached: ``e_i = soc_ref_i - soc_i``,
    ``lambda_i = lambda_0 + k_p e_i + k_i sum_{j<i} e_j dt``, kept within
    [lambda_min, lambda_max].
    """

    soc_reference: np.ndarray  # (N,) the reference SoC at each interval's start
    costate_initial: float  # lambda_0
    kp: float  # [1 per unit SoC]
    ki: float  # [1 per unit SoC and second]
    costate_min: float
    costate_max: float


def forward_ecms(problem: Problem, table: SplitTable, costate, modes: np.ndarray | None = None) -> Decisions:
    """Forward simulation choosing the split (and, without ``modes``, the mode) online by ECMS.

    ``costate`` is a float, one value per interval, or a
    :class:`SocFeedbackCostate` (set in each interval, in time order, from the
    SoC at the interval's start).  Without prescribed ``modes`` the mode with
    the lowest H dt plus the transition fuel it can see now (from the previous
    interval's mode) is taken; the transitions' battery energy is inside P_ech
    through the interval battery model
    (:func:`~emsbench.optimal.ecms_kernels.ecms_step`, as
    :func:`~emsbench.optimal.ecms_kernels.extended_stage`'s, here with the
    battery's state at the interval's SoC from
    :class:`~emsbench.model.powertrain.ScalarBattery`'s plain-float formulas).
    Candidates that would leave the SoC window are never taken.  The loop is
    compiled (:func:`~emsbench.optimal.forward_kernels.ecms_forward`).
    """
    p = problem
    veh = p.vehicle
    n, dt = p.n_intervals, p.dt_s
    feedback = isinstance(costate, SocFeedbackCostate)
    if feedback:
        lam_given = np.zeros(n)
        soc_ref = np.ascontiguousarray(costate.soc_reference, dtype=float)
        gains = np.array([costate.costate_initial, costate.kp, costate.ki, costate.costate_min,
                          costate.costate_max], dtype=float)
    else:
        lam_given = np.ascontiguousarray(np.broadcast_to(np.asarray(costate, dtype=float), (n,)))
        soc_ref, gains = np.zeros(n), np.zeros(5)
    allowed_idx = np.ascontiguousarray(np.nonzero(p.allowed)[1], dtype=np.int64)
    allowed_start = np.concatenate(([0], np.cumsum(p.allowed.sum(axis=1)))).astype(np.int64)
    prescribed = (np.ascontiguousarray(modes, dtype=np.int64) if modes is not None else np.zeros(0, dtype=np.int64))
    # the interval's synchronisation time min(dt_sync, dt) and energies (transition_battery)
    t_sync = np.array([min(ts, dt) if ts > 0 else 0.0 for ts in p.erad_sync_time_s.tolist()], dtype=float)
    fuel_tr_j = np.ascontiguousarray(p.transition_fuel_g * (veh.engine.fuel_lhv_jpkg / 1000.0))
    bat = rules.battery_model(veh.battery)
    cands = forward_kernels.SplitCandidates(table.p_batt_w, table.feasible, table.p_fuel_w)
    route = forward_kernels.ForwardRoute(allowed_idx, allowed_start, prescribed, float(p.scenario.soc_initial),
                                         int(p.initial_mode), float(dt), float(p.soc_min), float(p.soc_max))
    trans = forward_kernels.ForwardTransitions(
        np.ascontiguousarray(_transition_kinds(p)), fuel_tr_j, veh.transitions.ice_start_energy_j / dt,
        np.ascontiguousarray(p.erad_start_energy_j, dtype=float), np.ascontiguousarray(p.erad_stop_energy_j, dtype=float),
        t_sync)
    out_modes, ks, lam_used, planned, overrides, failed = forward_kernels.ecms_forward(
        cands, route, trans, forward_kernels.Costate(lam_given, feedback, soc_ref, gains), bat)
    if failed >= 0:
        raise InfeasibleError(f"no feasible control at interval {failed} (t = {p.grid.time_s[failed]:g} s, "
                              f"SoC {planned[failed]:.4f})")
    idx = np.arange(n)
    constant = not feedback and np.ndim(costate) == 0
    dec = Decisions(out_modes, table.t_ice_nm[idx, out_modes, ks], table.t_isg_nm[idx, out_modes, ks],
                    table.t_erad_nm[idx, out_modes, ks], costate=float(costate) if constant else lam_used,
                    planned_soc=planned)
    dec.info["mode_overrides"] = int(overrides)
    return dec
