"""Compiled forward loop of the online ECMS (``aecms``, ``ddp_ecms_replay``, ``ddp_ecms_mpc``).

:func:`emsbench.optimal.extended.forward_ecms` steps the SoC interval by
interval: set the costate (given, or from the SoC error), evaluate the
battery at the SoC reached, take the best candidate of the interval
(:func:`~emsbench.optimal.ecms_kernels.ecms_step`), advance the SoC.  In
Python that cost some 20 us per interval around a 5 us kernel; here the
whole route is one loop.  The battery is
:class:`emsbench.model.powertrain.ScalarBattery`'s: the compiled rules of
:mod:`emsbench.model.rules` (``np.interp`` of its curves with numpy's special cases,
the power limits), so every number equals the Python loop's bit for bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from emsbench.compiled import _jit
from emsbench.model.rules import battery_at
from emsbench.optimal.ecms_kernels import ecms_step


@_jit
def _py_min(a, b):
    """Python's ``min(a, b)`` of two floats: ``a`` unless ``b < a`` (a NaN ``b`` never wins)."""
    return b if b < a else a  # noqa: FURB136 (the rule spelled out: numba does not promise it)


@_jit
def _py_max(a, b):
    """Python's ``max(a, b)`` of two floats: ``a`` unless ``b > a``."""
    return b if b > a else a  # noqa: FURB136


class SplitCandidates(NamedTuple):
    """The split table's candidates as the forward loop reads them, (N, M, K) each."""

    p_batt_w: np.ndarray  #: battery terminal power
    feasible: np.ndarray  #: feasibility without the battery's limits
    p_fuel_w: np.ndarray  #: fuel power


class ForwardRoute(NamedTuple):
    """The route of the forward ECMS: each interval's allowed modes, a prescribed mode per interval (or none),
    the start and the SoC window."""

    allowed_idx: np.ndarray  #: the allowed modes of interval i: allowed_idx[allowed_start[i]:allowed_start[i + 1]]
    allowed_start: np.ndarray  #: (N + 1,)
    modes: np.ndarray  #: (N,) the prescribed mode per interval; empty: chosen with the transition fuel
    soc0: float  #: the initial SoC
    prev0: int  #: the mode before the first interval
    dt_s: float  #: the interval's length
    soc_min: float  #: the SoC window
    soc_max: float


class ForwardTransitions(NamedTuple):
    """The mode changes as the forward ECMS charges them (``extended._transition_kinds``, eq. 5.6-5.9)."""

    kind: np.ndarray  #: (M, M) the transition kind of each mode change (bit 1: engine start, 2: ERAD start, 4: stop)
    fuel_j: np.ndarray  #: (N, M, M) the transition fuel [J]
    start_w: float  #: the engine start's energy spread over the interval [W]
    e_start_j: np.ndarray  #: (N,) the ERAD synchronisation's energy on a start [J] ...
    e_stop_j: np.ndarray  #: (N,) ... and on a shutdown
    t_sync_s: np.ndarray  #: (N,) its time, min(dt_sync, dt) (0: none)


class Costate(NamedTuple):
    """The costate per interval: given, or (``feedback``) the SoC-feedback rule of ``aecms``."""

    lam_given: np.ndarray  #: (N,) the costate where it is given
    feedback: bool
    soc_ref: np.ndarray  #: (N,) the reference SoC of the feedback rule
    gains: np.ndarray  #: (5,) lambda_0, k_p, k_i, lambda_min, lambda_max


@_jit
def ecms_forward(cands, route, trans, costate, bat):
    """The forward ECMS over the whole route: ``extended.forward_ecms``'s loop.

    ``cands``: the :class:`SplitCandidates`; ``route``: the :class:`ForwardRoute` (each interval's allowed
    modes, the prescribed mode per interval, if any, else the mode is chosen with the transition fuel from
    the previous mode); ``trans``: the :class:`ForwardTransitions`; ``bat``: the
    :class:`~emsbench.model.rules.BatteryModel`, at the SoC reached (:func:`emsbench.model.rules.battery_at`).  The
    costate (:class:`Costate`) is ``lam_given[i]``, or with ``feedback`` the SoC-feedback rule of ``aecms``:
    ``e = soc_ref[i] - soc``, ``lambda = lambda_0 + k_p e + k_i I``, ``I += e dt``, then
    ``min(max(lambda, lambda_min), lambda_max)`` (``gains`` = lambda_0, k_p,
    k_i, lambda_min, lambda_max).

    Returns (modes, candidate indices, costates, SoC (N+1,), overrides, the
    first interval without a feasible control or -1).
    """
    p_batt_w, feasible, p_fuel_w = cands
    allowed_idx, allowed_start, modes, soc0, prev0, dt, soc_min, soc_max = route
    kind, fuel_tr_j, start_w, e_start_j, e_stop_j, t_sync_s = trans
    lam_given, feedback, soc_ref, gains = costate
    q_as, ce = bat.capacity_as, bat.coulombic_efficiency
    window = (q_as, ce, soc_min, soc_max)
    n = p_batt_w.shape[0]
    out_modes = np.empty(n, dtype=np.int64)
    ks = np.empty(n, dtype=np.int64)
    lam_used = np.empty(n)
    planned = np.empty(n + 1)
    prescribed = modes.size > 0
    soc = soc0
    prev = prev0
    planned[0] = soc
    overrides = 0
    integral = 0.0
    lam0, kp, ki, lam_lo, lam_hi = gains[0], gains[1], gains[2], gains[3], gains[4]
    for i in range(n):
        if feedback:
            err = soc_ref[i] - soc
            lam = lam0 + kp * err + ki * integral
            integral += err * dt
            lam = _py_min(_py_max(lam, lam_lo), lam_hi)
        else:
            lam = lam_given[i]
        lam_used[i] = lam
        u, r_d, r_c, lo, hi = battery_at(bat, soc)
        hi = hi - start_w
        allowed = allowed_idx[allowed_start[i]:allowed_start[i + 1]]
        here = (p_batt_w[i], feasible[i], p_fuel_w[i])
        from_prev = (kind[prev], fuel_tr_j[i, prev])
        state = (lam, soc, u, r_d, r_c, lo, hi)
        interval = (start_w, e_start_j[i], e_stop_j[i], t_sync_s[i], dt)
        if prescribed:
            h, m, k, charge = ecms_step(here, modes[i:i + 1], from_prev, False, state, interval, window)
            if not math.isfinite(h):
                h, m, k, charge = ecms_step(here, allowed, from_prev, False, state, interval, window)
                overrides += 1
        else:
            h, m, k, charge = ecms_step(here, allowed, from_prev, True, state, interval, window)
        if not math.isfinite(h):
            return out_modes, ks, lam_used, planned, overrides, i
        out_modes[i] = m
        ks[i] = k
        soc = soc - charge / q_as
        planned[i + 1] = soc
        prev = m
    return out_modes, ks, lam_used, planned, overrides, -1
