"""Random topologies (spa_t8's components at every machine position): physics and optimality invariants.

For every combination of an upstream machine (none, P0, P1, P2, P2 behind K0)
and a downstream one (none, P3 with or without a clutch, P4 with or without):
the split candidates chosen at a random costate pass the judge (limits, demand
met), the energy ledger closes, a K0-open interval burns no fuel and carries
neither engine drag nor engine inertia, and ``global_dp`` never beats an
exhaustive search over the same candidates.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers import DOWNSTREAM_CHOICES, UPSTREAM_CHOICES, exhaustive, make_problem, topology_vehicle
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from emsbench.errors import InfeasibleError
from emsbench.model.evaluator import evaluate
from emsbench.model.powertrain import operating_point
from emsbench.optimal.global_dp import solve_global
from emsbench.optimal.planner import DdpPlanner
from emsbench.optimal.split import build_split_table
from emsbench.strategy import Decisions

TOPOLOGIES = [(u, d) for u in UPSTREAM_CHOICES for d in DOWNSTREAM_CHOICES if (u, d) != (None, None)]


@functools.lru_cache(maxsize=None)
def _problem(upstream, downstream):
    return make_problem(topology_vehicle(upstream, downstream), "wltc_class3b", 0.5)


@pytest.mark.parametrize("topology", TOPOLOGIES, ids=lambda t: f"{t[0]}-{t[1]}")
@settings(max_examples=4)
@given(start=st.integers(0, 1700), lam=st.floats(1.5, 4.5))
def test_split_decisions_meet_demand_and_close_the_ledger(topology, start, lam):
    full = _problem(*topology)
    p = full.segment(start, start + 60, 0.5, 0.5)
    plan = DdpPlanner(p, build_split_table(p, n_ice=9, n_isg=5, n_regen=5), 0.5)(lam)
    ev = evaluate(p, plan.decisions)
    # the battery's SoC-dependent limits are the strategies' job (their search re-plans); the rest is physics
    physics = [v for v in ev.violations if "SoC" not in v.constraint and "battery" not in v.constraint]
    assert not physics, physics[:3]
    supplied = ev.ledger["fuel_j"] + abs(ev.ledger["battery_chemical_j"])
    assert abs(ev.ledger["residual_j"]) <= 1e-6 * supplied + 1e-3
    # K0 open: the engine stands still (its fuel, torque and speed are zero; a transition's fuel for the
    # shafts' kinetic energy belongs to the mode change, docs/theory/model.md)
    d = plan.decisions
    op = operating_point(p, np.arange(p.n_intervals), d.mode, d.t_ice_nm, d.t_isg_nm, d.t_erad_nm)
    ts = ev.timeseries
    k0_open = p.electric_gear[d.mode]
    if k0_open.any():
        assert np.all(op.fuel_rate_gps[k0_open] == 0.0)
        assert np.all(op.t_ice_nm[k0_open] == 0.0) and np.all(op.p_ice_w[k0_open] == 0.0)
        assert np.all(op.omega_crank_radps[k0_open] == 0.0)
        # the shafts' inertia power is the machine rotor's and the gearbox input's: no engine inertia
        idx = np.flatnonzero(k0_open)
        m = plan.decisions.mode[idx]
        veh = p.vehicle
        wm = p.omega_isg_boundary_radps
        wg = p.omega_gbin_boundary_radps
        rotor = 0.5 * veh.isg.inertia_kgm2 * (wm[idx + 1, m] ** 2 - wm[idx, m] ** 2) / p.dt_s
        gbin = 0.5 * veh.gearbox.inertia_kgm2 * (wg[idx + 1, m] ** 2 - wg[idx, m] ** 2) / p.dt_s
        erad = np.where(p.erad_on[m], p.p_inertia_erad_w[idx], 0.0)
        np.testing.assert_allclose(np.asarray(ts["p_shaft_inertia_w"])[idx], rotor + gbin + erad,
                                   rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("topology", TOPOLOGIES, ids=lambda t: f"{t[0]}-{t[1]}")
@settings(max_examples=2)
@given(start=st.integers(0, 1790), soc0=st.floats(0.3, 0.7), u=st.floats(0.0, 1.0))
def test_global_dp_never_beats_exhaustive_search(topology, start, soc0, u):
    window = {"soc_min": soc0 - 0.004, "soc_max": soc0 + 0.008}
    base = make_problem(topology_vehicle(*topology), "wltc_class3b", soc0, soc0, **window)
    base = base.segment(start, start + 3, soc0, soc0)
    table = build_split_table(base, n_ice=5, n_isg=3, n_regen=3)
    s_end, fuel, hist_m, hist_k = exhaustive(base, table)
    assume(s_end.size > 0)
    target = float(s_end.min() + u * (s_end.max() - s_end.min()))
    prob = base.segment(0, base.n_intervals, soc0, target, initial_mode=base.initial_mode)
    ok = s_end >= target
    best = float(fuel[ok].min())
    try:
        sol = solve_global(prob, table, soc_points=4001, transition_neighbours=None)
    except InfeasibleError:
        pytest.fail("global_dp found no solution where the exhaustive search has one")
    ev = evaluate(prob, sol.decisions)
    assert ev.ok, ev.message
    assert ev.metrics["soc_final"] >= target - 1e-12
    assert ev.metrics["fuel_g"] >= best - 1e-9  # same candidates, same model: never better
    # and a feasible sequence of the exhaustive search passes the judge with the fuel it was found with
    j = np.flatnonzero(ok)[np.argmin(fuel[ok])]
    idx = np.arange(base.n_intervals)
    ev_best = evaluate(base, Decisions(hist_m[j], table.t_ice_nm[idx, hist_m[j], hist_k[j]],
                                       table.t_isg_nm[idx, hist_m[j], hist_k[j]],
                                       table.t_erad_nm[idx, hist_m[j], hist_k[j]]))
    assert ev_best.ok and ev_best.metrics["fuel_g"] == pytest.approx(best, rel=1e-12)


@pytest.mark.parametrize("topology", TOPOLOGIES, ids=lambda t: f"{t[0]}-{t[1]}")
@settings(max_examples=2)
@given(start=st.integers(0, 1600))
def test_every_split_candidate_is_what_it_claims(topology, start):
    """Each candidate the table marks feasible meets the demand and every limit under the shared physics,
    with the battery and fuel power the table records (exact machine maps)."""
    p = _problem(*topology).segment(start, start + 200, 0.5, 0.5)
    veh = p.vehicle
    table = build_split_table(p, n_ice=9, n_isg=5, n_regen=5, exact_machine_losses=True)
    i, m, k = np.nonzero(table.feasible)
    assert i.size
    op = operating_point(p, i, m, table.t_ice_nm[i, m, k], table.t_isg_nm[i, m, k], table.t_erad_nm[i, m, k])
    bad = ~op.feasible()
    assert not bad.any(), sorted({c[1] for c in op.checks if (c[0] & bad).any()})
    np.testing.assert_allclose(veh.aux_power_w + op.p_elec_w, table.p_batt_w[i, m, k], rtol=1e-9, atol=1e-6)
    lhv = veh.engine.fuel_lhv_jpkg / 1000
    np.testing.assert_allclose(op.fuel_rate_gps * lhv, table.p_fuel_w[i, m, k], rtol=1e-12, atol=1e-9)
