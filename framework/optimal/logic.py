"""Logic that replaces part of the optimisation (thesis 6.1.1-6.1.3): mode masks per interval.

Each rule turns into a boolean (N, M) mask of the operating modes the DDP
may still choose; the rest of the strategy (power split, DDP over the
remaining modes, bisection, split) is the shared machinery.  Rules that read
the SoC use an SoC trajectory estimate and are re-applied with the SoC the
evaluator computes until the mask no longer changes (see
:func:`solve_with_soc_rules`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from emsbench.model.powertrain import battery_trajectory, operating_point
from emsbench.optimal.search import SearchOutcome, SearchSettings, solve_with_costate
from emsbench.problem import Problem
from emsbench.vehicle import components as comp

RPM = np.pi / 30.0


def front_power_max_w(problem: Problem) -> np.ndarray:
    """(N, M) largest front-wheel power of the engine alone (its full-load torque through the gearbox)."""
    veh = problem.vehicle
    t_max = veh.engine.max_torque_nm(problem.omega_crank_radps)
    out = comp.front_wheel_power_w(veh.gearbox, t_max, problem.omega_gbin_radps, problem.tau_inertia_crank_nm,
                                   problem.p_inertia_gbin_w)
    return np.where(problem.ice_on[None, :] & (problem.gear[None, :] > 0), out, 0.0)


def erad_engagement(problem: Problem, power_threshold_w: float, speed_threshold_mps: float) -> np.ndarray:
    """(N, M) ERAD state required by the engagement logic of thesis 6.1.1.

    Engaged when the wheel power is below ``power_threshold_w`` or the speed
    below ``speed_threshold_mps``; always when the engine is off or the
    demand exceeds what the engine can deliver in that gear.
    """
    # one decision per (engine state, gear): judged on the demand with the ERAD disconnected
    twin = np.array([problem.mode_index(md.ice_on, False, md.gear) if md.ice_on else md.index
                     for md in problem.modes])
    p_req = problem.p_req_w[:, twin]
    v = problem.speed_mps[:, None]
    want = (p_req < power_threshold_w) | (v < speed_threshold_mps)
    want |= p_req > front_power_max_w(problem)[:, twin]
    want |= ~problem.ice_on[None, :]
    return want


def erad_logic_mask(problem: Problem, power_threshold_w: float, speed_threshold_mps: float) -> np.ndarray:
    """Modes left by the ERAD logic: each (engine state, gear) with the ERAD state the logic sets (Table 6.1)."""
    want = erad_engagement(problem, power_threshold_w, speed_threshold_mps)
    return want == problem.erad_on[None, :]


def ice_logic_states(problem: Problem, soc: np.ndarray, speed_axis_kmh, soc_axis, power_on_kw,
                     min_on_s: float = 0.0) -> np.ndarray:
    """(N,) engine on/off from a look-up table over speed and SoC of the wheel power (thesis 6.1.2).

    The engine runs where the wheel power exceeds the table's threshold at
    the interval's speed and SoC (bilinear interpolation); with ``min_on_s``
    it then stays on at least that long (hysteresis, off by default).
    """
    from emsbench.vehicle.maps import Map2D

    table = Map2D(np.asarray(speed_axis_kmh, float), np.asarray(soc_axis, float), np.asarray(power_on_kw, float),
                  "ice logic table")
    m_ev = int(np.argmax(~problem.ice_on & problem.erad_on)) if (~problem.ice_on & problem.erad_on).any() \
        else problem.initial_mode
    p_wheel_kw = problem.p_req_w[:, m_ev] / 1e3
    thresh = table(problem.speed_mps * 3.6, np.asarray(soc, float)[: problem.n_intervals])
    on = (p_wheel_kw > thresh) & (problem.speed_mps > 0)
    if not problem.has_electric_drive:
        on |= problem.speed_mps > 0
    if min_on_s > 0:
        hold = int(np.ceil(min_on_s / problem.dt_s))
        out = on.copy()
        left = 0
        for i in range(on.size):
            if on[i]:
                left = hold if (i == 0 or not out[i - 1]) else max(left, 0)
            if left > 0 and problem.speed_mps[i] >= 0:
                out[i] = True
                left -= 1
        on = out
    return on


def ice_logic_mask(problem: Problem, ice_on: np.ndarray) -> np.ndarray:
    """Modes left when the engine state is set per interval (Table 6.2)."""
    return problem.ice_on[None, :] == ice_on[:, None]


def gear_logic_gears(problem: Problem, soc: np.ndarray, soc_axis, min_rpm, max_load: float) -> np.ndarray:
    """(N,) gear from a shift map over speed, wheel torque and SoC (thesis 6.1.3).

    The highest gear whose engine speed is at least the shift map's minimum
    (interpolated over SoC: a lower SoC asks for a higher engine speed, where
    the ISG can charge harder) and whose required engine torque is at most
    ``max_load`` of full load; where none is, the gear with the most power.
    Neutral at standstill.
    """
    veh = problem.vehicle
    n = problem.n_intervals
    rpm_min = np.interp(np.asarray(soc, float)[:n], soc_axis, min_rpm) * RPM
    gears = np.zeros(n, dtype=np.int64)
    best_power = np.full(n, -np.inf)
    fallback = np.ones(n, dtype=np.int64)
    chosen = np.zeros(n, dtype=bool)
    for g in range(veh.gearbox.n_gears, 0, -1):
        m = problem.mode_index(True, veh.rear is not None and not veh.rear.decouplable, g)
        ok = problem.allowed[:, m]
        w_gb = problem.omega_gbin_radps[:, m]
        t_need = comp.crank_torque_for_front_power_nm(veh.gearbox, np.maximum(problem.p_req_w[:, m], 0), w_gb,
                                                      problem.tau_inertia_crank_nm[:, m],
                                                      problem.p_inertia_gbin_w[:, m])
        t_max = veh.engine.max_torque_nm(problem.omega_crank_radps[:, m])
        good = ok & ~chosen & (problem.omega_crank_radps[:, m] >= rpm_min) & (t_need <= max_load * t_max)
        gears[good] = g
        chosen |= good
        power = np.where(ok, t_max * problem.omega_crank_radps[:, m], -np.inf)
        better = power > best_power
        fallback[better] = g
        best_power = np.maximum(best_power, power)
    gears = np.where(chosen, gears, fallback)
    return np.where(problem.speed_mps > 0, gears, 0)


def gear_logic_mask(problem: Problem, gears: np.ndarray) -> np.ndarray:
    """Modes left when the gear is set per interval (Table 6.3): engine-off modes stay free."""
    return ~problem.ice_on[None, :] | (problem.gear[None, :] == gears[:, None])


def solve_with_soc_rules(problem: Problem, mask_for: Callable[[np.ndarray], np.ndarray],
                         make_planner: Callable[[Problem, int, int, np.ndarray], object],
                         settings: SearchSettings, iterations: int = 3) -> tuple[SearchOutcome, np.ndarray]:
    """Costate search with a mode mask that depends on the SoC.

    The first mask uses the straight line from the initial to the final SoC;
    each further pass re-applies the rules on the SoC the evaluator computes
    for the previous solution, until the mask stops changing.
    """
    n = problem.n_intervals
    soc = np.linspace(problem.scenario.soc_initial, problem.scenario.soc_final, n + 1)
    mask = mask_for(soc)
    outcome = None
    for _ in range(max(1, iterations)):
        outcome = solve_with_costate(problem, lambda sub, a, b: make_planner(sub, a, b, mask[a:b]), settings)
        dec = outcome.decisions

        op = operating_point(problem, np.arange(n), dec.mode, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm)
        soc = battery_trajectory(problem, dec.mode, op.p_elec_w).soc
        new = mask_for(soc)
        if np.array_equal(new, mask):
            break
        mask = new
    return outcome, mask
