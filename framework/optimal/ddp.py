"""Deterministic dynamic programming over operating modes (thesis 5.3-5.4).

Nodes are (interval, mode), N_t x N_om of them.  The stage cost of mode m
in interval n is its minimised Hamiltonian times the interval length plus the
transition cost from the previous interval's mode (eq. 5.2-5.5).  The
recursion runs backwards from the last interval with no terminal cost; the
vehicle starts in the key-off mode, so the first interval's transition is
charged too.  Ties go to the lowest mode index (deterministic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.optimal import ddp_kernels
from emsbench.problem import Problem


@dataclass
class ModePath:
    """Optimal mode sequence and its cost."""

    modes: np.ndarray  # (N,) mode index per interval
    cost_j: float  # total cost [J of fuel-equivalent energy]
    value_j: np.ndarray  # (N, M) cost-to-go of each node


def transition_costs(problem: Problem, interval_slice: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Fuel energy (N, M, M) [J] and battery energy (N, M, M) [J] of every mode change (5.4) into interval n.

    The battery energy of a change into interval n is priced by the costate
    (``fuel + lambda * battery``), the fuel part at the fuel's heating value.
    """
    veh = problem.vehicle
    fuel_j = problem.transition_fuel_g * (veh.engine.fuel_lhv_jpkg / 1000.0)
    batt_j = problem.transition_battery_energy_j(np.arange(problem.n_intervals))
    return fuel_j, batt_j


def solve_modes(h_w: np.ndarray, dt_s: float, fuel_j: np.ndarray, batt_j: np.ndarray, lam: float,
                initial_mode: int) -> ModePath:
    """Backward recursion (eq. 5.5) and forward read-out of the optimal mode sequence.

    Parameters
    ----------
    h_w
        (N, M) minimised Hamiltonian [W]; +inf marks infeasible nodes.
    fuel_j, batt_j
        Transition costs: (N, M, M) fuel energy (or (M, M), the same in every
        interval) and (N, M, M) battery energy of a change (previous mode, new
        mode) into interval n.
    lam
        Costate pricing the battery energy of transitions.
    initial_mode
        Mode the vehicle is in before the first interval.
    """
    n, m = h_w.shape
    fuel3 = fuel_j if fuel_j.ndim == 3 else np.broadcast_to(fuel_j, (n, m, m))
    modes, value, first = ddp_kernels.ddp_solve(np.ascontiguousarray(h_w, dtype=float), float(dt_s),
                                            np.ascontiguousarray(fuel3, dtype=float),
                                            np.ascontiguousarray(batt_j, dtype=float), float(lam), int(initial_mode))
    mode0 = int(modes[0])
    return ModePath(modes, float(first[mode0]), value)


def path_cost(h_w: np.ndarray, dt_s: float, fuel_j: np.ndarray, batt_j: np.ndarray, lam: float,
              initial_mode: int, modes: np.ndarray) -> float:
    """Cost (eq. 5.2) of a given mode sequence under the same stage and transition costs."""
    modes = np.asarray(modes, dtype=np.int64)
    prev = np.concatenate(([initial_mode], modes[:-1]))
    idx = np.arange(modes.size)
    fuel = fuel_j[idx, prev, modes] if fuel_j.ndim == 3 else fuel_j[prev, modes]
    return float(np.sum(h_w[idx, modes]) * dt_s + np.sum(fuel)
                 + lam * np.sum(batt_j[idx, prev, modes]))


def dwell_ok(ice_on: np.ndarray, gear: np.ndarray, modes: np.ndarray, min_ice_on: int, min_gear: int,
             initial_mode: int) -> bool:
    """True if no engine run and no engaged gear ends before it has lasted the minimum (intervals).

    A run still going at the end of the route is not cut short by anyone and is allowed.
    """
    seq = np.concatenate(([initial_mode], np.asarray(modes, dtype=np.int64)))
    run_ice = run_gear = 0
    for a, b in zip(seq[:-1], seq[1:]):
        if ice_on[a] and not ice_on[b] and run_ice < min_ice_on:
            return False
        if gear[a] > 0 and gear[b] != gear[a] and run_gear < min_gear:
            return False
        run_ice = run_ice + 1 if ice_on[b] and ice_on[a] else (1 if ice_on[b] else 0)
        run_gear = run_gear + 1 if gear[b] > 0 and gear[b] == gear[a] else (1 if gear[b] > 0 else 0)
    return True


def solve_modes_dwell(h_w: np.ndarray, dt_s: float, fuel_j: np.ndarray, batt_j: np.ndarray, lam: float,
                      initial_mode: int, ice_on: np.ndarray, gear: np.ndarray, min_ice_on: int,
                      min_gear: int) -> ModePath:
    """:func:`solve_modes` with minimum engine-run and gear-hold times, enforced exactly.

    The DP state is (mode, engine-run counter, gear-hold counter), each
    counter saturating at its minimum (in intervals): the engine may stop
    only once it has run ``min_ice_on`` intervals, an engaged gear may change
    (to another gear, neutral or engine off) only after ``min_gear``.  Every
    (state, next mode) pair leads to exactly one next state, so a stage costs
    O(S x M) for S = M (A+1) (B+1) states.
    """
    n, m = h_w.shape
    a_max, b_max = max(int(min_ice_on), 0), max(int(min_gear), 0)
    na, nb = a_max + 1, b_max + 1
    n_states = m * na * nb
    st_mode = np.repeat(np.arange(m), na * nb)
    st_a = np.tile(np.repeat(np.arange(na), nb), m)
    st_b = np.tile(np.arange(nb), m * na)
    nxt_mode = np.broadcast_to(np.arange(m)[None, :], (n_states, m))
    prev_m = st_mode[:, None]
    same_ice = ice_on[prev_m] & ice_on[nxt_mode]
    new_a = np.where(ice_on[nxt_mode], np.where(same_ice, np.minimum(st_a[:, None] + 1, a_max), min(1, a_max)), 0)
    same_gear = (gear[prev_m] > 0) & (gear[nxt_mode] == gear[prev_m])
    new_b = np.where(gear[nxt_mode] > 0, np.where(same_gear, np.minimum(st_b[:, None] + 1, b_max), min(1, b_max)), 0)
    nxt_state = (nxt_mode * na + new_a) * nb + new_b
    allowed = ~(ice_on[prev_m] & ~ice_on[nxt_mode] & (st_a[:, None] < a_max))
    allowed &= ~((gear[prev_m] > 0) & (gear[nxt_mode] != gear[prev_m]) & (st_b[:, None] < b_max))
    stage = h_w * dt_s
    cost = batt_j * lam
    cost += fuel_j
    value = np.zeros((n, n_states))
    choice = np.zeros((n, n_states), dtype=np.int64)
    v = np.zeros(n_states)  # after the last interval: no terminal cost
    rows = np.arange(n_states)
    for i in range(n - 1, -1, -1):
        tot = cost[i][st_mode] + stage[i][None, :] + v[nxt_state]
        tot = np.where(allowed, tot, np.inf)
        a = tot.argmin(axis=1)
        choice[i] = a
        v = tot[rows, a]
        value[i] = v
    state = (initial_mode * na + 0) * nb + 0
    modes = np.empty(n, dtype=np.int64)
    for i in range(n):
        mm = int(choice[i, state])
        modes[i] = mm
        state = int(nxt_state[state, mm])
    start = (initial_mode * na) * nb
    mode_value = value.reshape(n, m, na, nb)[:, :, 0, 0]
    return ModePath(modes, float(value[0, start]), mode_value)
