"""The DDP's compiled loops: the recursion over intervals (thesis eq. 5.5), the minimum of the Hamiltonian
H = P_f + lambda P_ech over the split candidates (5.16), and the gathering of the admissible candidates
for the planner.  Compiled as :mod:`emsbench.compiled` says.
"""

from __future__ import annotations

import math

import numpy as np

from emsbench.compiled import _jit, argmin_first


@_jit
def ddp_solve(h_w, dt_s, fuel_j, batt_j, lam, initial_mode):
    """Backward recursion of the mode DDP (eq. 5.5) and its read-out; ``fuel_j``, ``batt_j`` (N, M, M).

    Same as, with ``stage = h_w * dt_s`` and ``cost = batt_j * lam + fuel_j``::

        v = stage[n - 1]
        for i in range(n - 2, -1, -1):
            tot = cost[i + 1] + v
            a = tot.argmin(axis=1)
            v = stage[i] + tot[rows, a]

    then ``first = cost[0][initial_mode] + value[0]``, ``modes[0] = first.argmin()`` and
    ``modes[i + 1] = nxt[i, modes[i]]``.  Returns (modes (N,), cost-to-go (N, M), first (M,)).
    """
    n, m = h_w.shape
    nxt = np.empty((n, m), dtype=np.int64)
    value = np.empty((n, m))
    v = np.empty(m)
    for b in range(m):
        v[b] = h_w[n - 1, b] * dt_s
        value[n - 1, b] = v[b]
        nxt[n - 1, b] = -1
    v_new = np.empty(m)
    for i in range(n - 2, -1, -1):
        for a in range(m):
            best = 0
            best_v = batt_j[i + 1, a, 0] * lam + fuel_j[i + 1, a, 0] + v[0]
            if not math.isnan(best_v):
                for b in range(1, m):
                    t = batt_j[i + 1, a, b] * lam + fuel_j[i + 1, a, b] + v[b]
                    if math.isnan(t):  # NaN: numpy's arg-min stops at the first one
                        best = b
                        best_v = t
                        break
                    if t < best_v:
                        best = b
                        best_v = t
            nxt[i, a] = best
            v_new[a] = h_w[i, a] * dt_s + best_v
        for a in range(m):
            v[a] = v_new[a]
            value[i, a] = v[a]
    first = np.empty(m)
    for b in range(m):
        first[b] = batt_j[0, initial_mode, b] * lam + fuel_j[0, initial_mode, b] + value[0, b]
    modes = np.empty(n, dtype=np.int64)
    modes[0] = argmin_first(first)
    for i in range(n - 1):
        modes[i + 1] = nxt[i, modes[i]]
    return modes, value, first


@_jit
def hamiltonian_min(p_fuel_w, p_ech_w, admissible, use_admissible, lam):
    """Minimised Hamiltonian over the candidates (eq. 5.16), ties to the lowest index.

    Same as ``h = p_ech_w * lam; h += p_fuel_w; h[~admissible] = inf`` (the
    last only with ``use_admissible``), then ``best = h.argmin(axis=2)`` and
    ``h_w = h[best]``; arrays (N, M, K).  Returns (h_w (N, M), best (N, M)).
    """
    n, m, k = p_fuel_w.shape
    h_w = np.empty((n, m))
    best = np.empty((n, m), dtype=np.int64)
    for i in range(n):
        for j in range(m):
            b = 0
            bv = np.inf
            for c in range(k):
                t = p_ech_w[i, j, c] * lam + p_fuel_w[i, j, c]
                if use_admissible and not admissible[i, j, c]:
                    t = np.inf
                if math.isnan(t):
                    b = c
                    bv = t
                    break
                if c == 0 or t < bv:
                    b = c
                    bv = t
            h_w[i, j] = bv
            best[i, j] = b
    return h_w, best


@_jit
def compress_admissible(p_fuel_w, p_ech_w, admissible):
    """The admissible candidates of (N, M, K) arrays, cell by cell in C order (``split.AdmissibleCandidates``).

    Same as ``p_fuel_w[admissible]``, ``p_ech_w[admissible]``,
    ``np.nonzero(admissible)[2]`` and the cells' offsets ``concatenate(([0],
    cumsum(admissible.reshape(-1, K).sum(axis=1))))``, in two passes (count,
    then copy) instead of four full-array operations.  Returns (fuel, ech,
    candidate index, offsets (N M + 1,)).
    """
    n, m, k = admissible.shape
    start = np.empty(n * m + 1, dtype=np.int64)
    start[0] = 0
    total = 0
    for i in range(n):
        for j in range(m):
            for c in range(k):
                if admissible[i, j, c]:
                    total += 1
            start[i * m + j + 1] = total
    fuel = np.empty(total)
    ech = np.empty(total)
    k_idx = np.empty(total, dtype=np.int64)
    at = 0
    for i in range(n):
        for j in range(m):
            for c in range(k):
                if admissible[i, j, c]:
                    fuel[at] = p_fuel_w[i, j, c]
                    ech[at] = p_ech_w[i, j, c]
                    k_idx[at] = c
                    at += 1
    return fuel, ech, k_idx, start
