"""The ECMS at one interval, compiled: the forward ECMS's step (the mode and split that minimise
H = P_f + lambda P_ech, with the transition fuel from the previous mode), the minimum over the admissible
candidates only, and each interval of the extended-Hamiltonian DDP (``ddp_ecms_extended``, thesis 6.1.5).
Same operations as the numpy code they replaced, as :mod:`emsbench.optimal.split_kernels` says.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.compiled import _jit
from emsbench.model.rules import battery_current_dir, effective_current_a


@_jit
def _effective_current(p, u, r_d, r_c, ce):
    """the forward ECMS step's effective current of one power [W]: (effective current [A], +inf beyond the cells;
    whether the current exists)."""
    cur = battery_current_dir(p, u, r_d, r_c)
    if not math.isfinite(cur):
        return np.inf, False
    return effective_current_a(cur, ce), True


@_jit
def ecms_step(cands, modes_try, prev, with_transition_fuel, state, interval, window):
    """One interval of the forward ECMS (``extended.forward_ecms``, compiled loop in ``forward_kernels``): the candidate with the lowest H dt.

    ``cands`` = (p_batt_w, feasible, p_fuel_w), the interval's (M, K) candidates; ``prev`` = (kind_prev,
    fuel_tr_prev_j), the transition kinds (M,) and the transition fuel (M,) [J] from the previous mode;
    ``state`` = (lam, soc, u, r_d, r_c, lo_w, hi_w), the costate, the SoC and the battery there with its power
    limits (the engine start's room taken off ``hi_w``); ``interval`` = (start_w, e_start_j, e_stop_j,
    t_sync_s, dt), the engine start's power, the synchronisation's energies and time and the interval's
    length; ``window`` = (q_as, ce, soc_min, soc_max), the capacity, the coulombic efficiency and the SoC
    window.  Per candidate
    of the modes tried, as the numpy code: admissible inside [lo, hi], base power plus the engine start, the
    effective current (with the synchronisation's sub-interval where any mode tried synchronises: ``i1 (dt -
    ts) + i2 ts``, else ``i1 dt``), ``chem = u charge / dt``, the SoC guard, ``(p_fuel + lam chem) dt``
    (+inf where inadmissible) plus the transition fuel; the first minimum (or first NaN) in the order of
    ``modes_try`` and candidates.  Returns (H dt [J], mode, candidate index, charge [A s]).
    """
    p_batt_w, feasible, p_fuel_w = cands
    kind_prev, fuel_tr_prev_j = prev
    lam, soc, u, r_d, r_c, lo_w, hi_w = state
    start_w, e_start_j, e_stop_j, t_sync_s, dt = interval
    q_as, ce, soc_min, soc_max = window
    n_try = modes_try.size
    k_n = p_batt_w.shape[1]
    any_sync = False
    for a in range(n_try):
        kd = kind_prev[modes_try[a]]
        e = e_start_j if kd & 2 else (e_stop_j if kd & 4 else 0.0)
        any_sync = any_sync or ((kd & 6) > 0 and e != 0.0 and t_sync_s > 0)
    best_h = np.inf
    best_a = 0
    best_k = 0
    best_q = 0.0
    first = True
    for a in range(n_try):
        m = modes_try[a]
        kd = kind_prev[m]
        extra = start_w if kd & 1 else 0.0
        e = e_start_j if kd & 2 else (e_stop_j if kd & 4 else 0.0)
        tsy = t_sync_s if ((kd & 6) > 0 and e != 0.0) else 0.0
        p_sync = e / tsy if tsy > 0 else 0.0
        for k in range(k_n):
            pb = p_batt_w[m, k]
            adm = feasible[m, k] and pb >= lo_w and pb <= hi_w
            base = (pb if adm else 0.0) + extra
            i1, ok = _effective_current(base, u, r_d, r_c, ce)
            if any_sync:
                i2, ok2 = _effective_current(base + p_sync, u, r_d, r_c, ce)
                charge = i1 * (dt - tsy) + (i2 if tsy > 0 else 0.0) * tsy
                ok = ok and (ok2 or tsy <= 0)
            else:
                charge = i1 * dt
            chem = u * charge / dt
            soc_next = soc - charge / q_as
            ok = ok and soc_next >= soc_min and soc_next <= soc_max
            h = ((p_fuel_w[m, k] + lam * chem) if (adm and ok) else np.inf) * dt
            if with_transition_fuel:
                h = h + fuel_tr_prev_j[m]
            if math.isnan(h):
                return h, m, k, charge
            if first or h < best_h:
                best_h, best_a, best_k, best_q = h, a, k, charge
                first = False
    return best_h, modes_try[best_a], best_k, best_q


@_jit
def hamiltonian_admissible(fuel_w, ech_w, k_idx, start, n, m, k_n, lam):
    """:func:`emsbench.optimal.ddp_kernels.hamiltonian_min` of masked (N, M, K) arrays, from their admissible entries only.

    The masked arrays hold ``p_fuel = +inf`` and ``p_ech = 0`` at the
    inadmissible candidates; here only the admissible ones are stored, cell by
    cell (``start`` (N M + 1,) offsets, ``k_idx`` their candidate index), in
    candidate order.  An inadmissible candidate's ``0 lam + inf`` is +inf for
    a finite costate, which never becomes the minimum (where nothing is below
    +inf the first candidate, 0, is kept, as there); for a costate that makes
    it NaN, the first inadmissible candidate not preceded by a NaN is the
    answer, as there.  Returns (h_w (N, M), best (N, M)).
    """
    h_w = np.empty((n, m))
    best = np.empty((n, m), dtype=np.int64)
    v_gap = 0.0 * lam + np.inf
    gap_nan = math.isnan(v_gap)
    for cell in range(n * m):
        i, j = cell // m, cell % m
        b = 0
        bv = np.inf
        expect = 0  # the next candidate index; one skipped is inadmissible
        done = False
        for e in range(start[cell], start[cell + 1]):
            k = k_idx[e]
            if gap_nan and k > expect:
                b, bv, done = expect, v_gap, True
                break
            expect = k + 1
            t = ech_w[e] * lam + fuel_w[e]
            if math.isnan(t):
                b, bv, done = k, t, True
                break
            if t < bv:
                b, bv = k, t
        if not done and gap_nan and expect < k_n:
            b, bv = expect, v_gap
        h_w[i, j] = bv
        best[i, j] = b
    return h_w, best


@_jit
def _extended_current(p, u, r_d, r_c, ce):
    """``extended._interval_chem``'s ``eff_current`` of one power [W]: eq. 4.30 with ``np.nan_to_num(cur,
    nan=inf)`` (NaN beyond the cells -> +inf, +-inf -> +-max float) and the coulombic efficiency on charge;
    and whether the current exists."""
    cur = battery_current_dir(p, u, r_d, r_c)
    ok = math.isfinite(cur)
    if math.isnan(cur):
        cur = np.inf
    elif cur == np.inf:
        cur = np.finfo(np.float64).max
    elif cur == -np.inf:
        cur = -np.finfo(np.float64).max
    return effective_current_a(cur, ce), ok


@_jit
def extended_stage(cands, kinds, at_end, consts, out):
    """One interval of the extended-Hamiltonian DDP (``extended.ExtendedPlanner``, thesis 6.1.5), per transition
    kind and mode: the candidate with the least ``p_fuel + lam chem`` and its charge drawn.

    ``cands`` = (admissible, p_batt_w, p_fuel_w): the interval's (M, K) candidates; ``kinds`` = (extra_w,
    sync_w, t_sync_s, any_sync): (8,) engine-start power, synchronisation power and time per kind, and whether
    any kind synchronises; ``at_end`` = (u, r_d, r_c): (M,) battery values at each mode's interval-end SoC;
    ``consts`` = (ce, dt, lam, q_as); ``out`` = (best_k, h_min, dsoc), (8, M) each.  Per candidate, as the numpy code: ``pb = adm ? p :
    0``, ``base = pb + extra``, the effective current (``i1 (dt - ts) + (ts > 0 ? i2 : 0) ts`` where any kind
    synchronises, else ``i1 dt``), ``chem = u charge / dt``, ``H = adm and ok ? p_fuel + lam chem : inf``; the
    first minimum over the candidates (or the first NaN).  Fills ``best_k``, ``h_min`` and ``dsoc = charge /
    q_as`` (8, M).
    """
    admissible, p_batt_w, p_fuel_w = cands
    extra_w, sync_w, t_sync_s, any_sync = kinds
    u, r_d, r_c = at_end
    ce, dt, lam, q_as = consts
    best_k, h_min, dsoc = out
    m_n, k_n = p_batt_w.shape
    for kd in range(extra_w.size):
        ts = t_sync_s[kd]
        for m in range(m_n):
            best = -1
            best_h = 0.0
            best_q = 0.0
            for k in range(k_n):
                a = admissible[m, k]
                base = (p_batt_w[m, k] if a else 0.0) + extra_w[kd]
                i1, ok = _extended_current(base, u[m], r_d[m], r_c[m], ce)
                if any_sync:
                    i2, ok2 = _extended_current(base + sync_w[kd], u[m], r_d[m], r_c[m], ce)
                    charge = i1 * (dt - ts) + (i2 if ts > 0 else 0.0) * ts
                    ok = ok and (ok2 or ts <= 0)
                else:
                    charge = i1 * dt
                chem = u[m] * charge / dt
                h = (p_fuel_w[m, k] + lam * chem) if (a and ok) else np.inf
                if math.isnan(h):
                    best, best_h, best_q = k, h, charge
                    break
                if best < 0 or h < best_h:
                    best, best_h, best_q = k, h, charge
            best_k[kd, m] = best
            h_min[kd, m] = best_h
            dsoc[kd, m] = best_q / q_as
