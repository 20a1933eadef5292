"""Compiled kernel of the learning environment: every control of one interval as the judge would charge it.

:func:`interval_choices` takes the judge's operating points of the split table's candidates
(:class:`emsbench.gym.episode.JudgedCandidates`) and, at the SoC reached, gives each candidate of each mode
what :func:`emsbench.model.evaluator.evaluate` would make of it in this interval: whether it passes every check
(the operating point's, the battery's power limits and the cells' limit, the SoC window), its fuel (the
transition fuel of the change from the previous mode included) and the charge it draws.  The rules are the
judge's own compiled functions: the gear walk (:func:`emsbench.model.transitions.gear_walk`), the transition
fuel (:func:`emsbench.model.rules.transition_fuel_g`), the battery's state at the SoC reached
(:func:`emsbench.model.rules.battery_at`, taken by the caller) and the interval's charge with its ERAD synchronisation
(:func:`emsbench.model.powertrain_kernels.interval_charge`).
"""

from __future__ import annotations

from emsbench.compiled import _jit
from emsbench.model.powertrain_kernels import interval_charge
from emsbench.model.rules import power_tolerance_w, transition_fuel_g
from emsbench.model.transitions import gear_walk


@_jit
def interval_choices(i, walk, battery, route, cands, bat, out):
    """Every candidate (M, K) of interval ``i`` into ``out`` = (accepted, fuel [g], charge [A s]).

    ``walk`` = (the previous interval's mode, the last engaged gear, the previous interval's gear);
    ``battery`` = (the SoC reached, and the battery there: U_oc [V], R_dis, R_chg [Ohm], the minimum and
    maximum terminal power [W] of :func:`~emsbench.model.rules.battery_at`);
    ``route`` = (allowed (N, M), the modes' gears (M,), standing (N,), engine start (M, M), the engine start's
    battery energy (M, M) [J], the ERAD synchronisation's energy and time (N, M, M) [J, s] of
    :func:`emsbench.model.powertrain.transition_battery`, the shaft fuel (N, M, M) [g], (the start's fuel, the
    downshift fuel per gear) [g], the auxiliary power [W], dt [s], (SoC min, SoC max, the judge's SoC
    tolerance)); ``cands`` = the judged candidates (ok, electrical power of the machines [W], fuel rate
    [g/s]), (N, M, K) each; ``bat``: the :class:`~emsbench.model.rules.BatteryModel`.

    A candidate is accepted where the judge flags nothing in this interval: its operating point passes,
    the cells deliver its power (no cap failure), the base power ``aux + p_elec + E_start / dt`` lies
    within the limits at ``soc`` (each within :func:`~emsbench.model.rules.power_tolerance_w`) and the SoC
    after it stays inside the window (within the tolerance).  The fuel is ``(fuel rate + transition fuel /
    dt) dt``, the judge's per interval.
    """
    prev, last_gear, prev_gear = walk
    allowed, gear, standing, ice_start, e_ice_j, e_sync_j, t_sync_s, shaft_fuel_g, fuel_fixed, aux_w, dt, window = route
    ok, p_elec_w, fuel_rate_gps = cands
    accepted, fuel_g, charge_as = out
    soc_min, soc_max, tol = window
    soc, (u, r_d, r_c, p_lo, p_hi) = battery
    lo, hi = p_lo - power_tolerance_w(p_lo), p_hi + power_tolerance_w(p_hi)
    cells = (bat.coulombic_efficiency, bat.limits)
    n_m, n_k = accepted.shape
    for m in range(n_m):
        if not allowed[i, m]:
            for k in range(n_k):
                accepted[m, k] = False
            continue
        down, _, _ = gear_walk(gear[m], standing[i], last_gear, prev_gear)
        fuel_tr_g = transition_fuel_g(1.0 if ice_start[prev, m] else 0.0, float(down), shaft_fuel_g[i, prev, m],
                                      fuel_fixed[0], fuel_fixed[1])
        ts = t_sync_s[i, prev, m]
        sync = (ts > 0, ts, e_sync_j[i, prev, m])
        for k in range(n_k):
            if not ok[i, m, k]:
                accepted[m, k] = False
                continue
            pb = aux_w + p_elec_w[i, m, k] + e_ice_j[prev, m] / dt
            q, fail = interval_charge((u, r_d, r_c), pb, sync, dt, cells)
            s = soc - q / bat.capacity_as
            accepted[m, k] = (not fail) and lo <= pb <= hi and soc_min - tol <= s <= soc_max + tol
            fuel_g[m, k] = (fuel_rate_gps[i, m, k] + fuel_tr_g / dt) * dt
            charge_as[m, k] = q
