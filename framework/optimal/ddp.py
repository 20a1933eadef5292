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

from ..problem import Problem


@dataclass
class ModePath:
    """Optimal mode sequence and its cost."""

    modes: np.ndarray  # (N,) mode index per interval
    cost_j: float  # total cost [J of fuel-equivalent energy]
    value_j: np.ndarray  # (N, M) cost-to-go of each node


def transition_costs(problem: Problem, interval_slice: slice | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Fuel energy (M, M) [J] and battery energy (N, M, M) [J] of every mode change (5.4).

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
        Transition costs: (M, M) fuel energy and (N, M, M) battery energy of a
        change (previous mode, new mode) into interval n.
    lam
        Costate pricing the battery energy of transitions.
    initial_mode
        Mode the vehicle is in before the first interval.
    """
    n, m = h_w.shape
    stage = h_w * dt_s
    nxt = np.empty((n, m), dtype=np.int64)
    value = np.empty((n, m))
    v = stage[n - 1].copy()
    value[n - 1] = v
    nxt[n - 1] = -1
    rows = np.arange(m)
    cost = batt_j * lam
    cost += fuel_j
    for i in range(n - 2, -1, -1):
        tot = cost[i + 1] + v
        a = tot.argmin(axis=1)
        v = stage[i] + tot[rows, a]
        nxt[i] = a
        value[i] = v
    first = cost[0][initial_mode] + value[0]
    mode0 = int(np.argmin(first))
    modes = np.empty(n, dtype=np.int64)
    modes[0] = mode0
    for i in range(n - 1):
        modes[i + 1] = nxt[i, modes[i]]
    return ModePath(modes, float(first[mode0]), value)


def path_cost(h_w: np.ndarray, dt_s: float, fuel_j: np.ndarray, batt_j: np.ndarray, lam: float,
              initial_mode: int, modes: np.ndarray) -> float:
    """Cost (eq. 5.2) of a given mode sequence under the same stage and transition costs."""
    modes = np.asarray(modes, dtype=np.int64)
    prev = np.concatenate(([initial_mode], modes[:-1]))
    idx = np.arange(modes.size)
    return float(np.sum(h_w[idx, modes]) * dt_s + np.sum(fuel_j[prev, modes])
                 + lam * np.sum(batt_j[idx, prev, modes]))
