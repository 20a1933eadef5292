"""The ECMS power split (thesis 5.5) against the evaluator's physics and a brute-force search."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_problem
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.model.powertrain import operating_point
from emsbench.optimal.split import build_split_table, minimise
from emsbench.optimal.split_candidates import isg_lattice
from emsbench.vehicle import components as comp

SOC_REF = 0.5


@pytest.fixture(scope="module")
def problem(spa_t8):
    return make_problem(spa_t8, "wltc_class3b", 0.5)


@pytest.fixture(scope="module")
def table(problem):
    return build_split_table(problem, exact_machine_losses=True)


def test_every_candidate_is_what_it_claims(problem, table):
    """Each feasible candidate, replayed through the evaluator's physics, meets the demand and
    reproduces the table's battery and fuel power."""
    veh = problem.vehicle
    ok = np.argwhere(table.feasible)
    rng = np.random.default_rng(7)
    pick = ok[rng.choice(len(ok), size=min(len(ok), 20000), replace=False)]
    i, m, k = pick.T
    op = operating_point(problem, i, m, table.t_ice_nm[i, m, k], table.t_isg_nm[i, m, k], table.t_erad_nm[i, m, k])
    bad = ~op.feasible()
    assert not bad.any(), [c[1] for c in op.checks if c[0].any()]
    np.testing.assert_allclose(veh.aux_power_w + op.p_elec_w, table.p_batt_w[i, m, k], rtol=1e-9, atol=1e-6)
    lhv = veh.engine.fuel_lhv_jpkg / 1000
    np.testing.assert_allclose(op.fuel_rate_gps * lhv, table.p_fuel_w[i, m, k], rtol=1e-12, atol=1e-9)


def test_pure_modes_are_always_candidates(problem, table):
    """Where the engine alone (ISG idle) or the ERAD alone can drive, the table has that split."""
    idx = np.arange(problem.n_intervals)
    ev = problem.mode_index(False, True, 0)
    assert table.feasible[:, ev].any(axis=1)[problem.p_req_w[:, ev] < 30e3].all()
    g = problem.mode_index(True, False, 4)
    has_alone = (np.abs(table.t_isg_nm[:, g]) < 1e-12) & table.feasible[:, g]
    veh = problem.vehicle
    w_gb = problem.omega_gbin_radps[:, g]
    t_need = comp.crank_torque_for_front_power_nm(veh.gearbox, problem.p_req_w[:, g], w_gb,
                                                  problem.tau_inertia_crank_nm[:, g], problem.p_inertia_gbin_w[:, g])
    t_max = veh.engine.max_torque_nm(problem.omega_crank_radps[:, g])
    want = problem.allowed[:, g] & (problem.p_req_w[:, g] > 0) & (t_need <= t_max) & ~problem.slip[:, g]
    assert want.sum() > 100
    assert has_alone.any(axis=1)[want].all()
    del idx


def _brute_force_three_actuator(problem, i, m, lam, p_lo, p_hi):
    """min H over the full (engine x ISG) grid, the ERAD closing the demand, via the evaluator's physics."""
    veh = problem.vehicle
    rear = veh.rear
    w_c = problem.omega_crank_radps[i, m]
    t_drag, t_max = (float(x) for x in comp.engine_torque_limits_nm(veh.engine, w_c))
    w_isg = problem.omega_isg_radps[i, m]
    i_lo, i_hi = (float(x) for x in comp.machine_torque_limits_nm(veh.isg, w_isg))
    q, d_isg, k_min, k_cnt = (np.asarray(a).item() for a in isg_lattice(
        np.array([t_drag]), np.array([t_max]), np.array([i_lo]), np.array([i_hi]), veh.isg_ratio, 41, 41))
    t_isg = np.concatenate(((k_min + np.arange(k_cnt)) * d_isg, [i_lo, i_hi]))
    t_isg = np.clip(t_isg, i_lo, i_hi)
    t_ice = np.linspace(t_drag, t_max, 41)
    ti, ts = (a.ravel() for a in np.meshgrid(t_ice, t_isg, indexing="ij"))
    ii = np.full(ti.size, i)
    mm = np.full(ti.size, m)
    front = operating_point(problem, ii, mm, ti, ts, np.zeros_like(ti)).p_front_w
    p_req = problem.p_req_w[i, m]
    w_e = problem.omega_erad_radps[i]
    e_lo, _ = comp.machine_torque_limits_nm(rear.machine, w_e)
    te = comp.erad_torque_for_rear_power_nm(rear, p_req - front, w_e, problem.p_inertia_erad_w[i])
    if p_req < 0:
        te = np.maximum(te, float(e_lo))
    op = operating_point(problem, ii, mm, ti, ts, te)
    p_batt = veh.aux_power_w + op.p_elec_w
    ok = op.feasible() & (p_batt >= p_lo) & (p_batt <= p_hi)
    cur = comp.battery_current_a(veh.battery, p_batt, SOC_REF)
    h = op.fuel_rate_gps * veh.engine.fuel_lhv_jpkg / 1000 + lam * comp.battery_chemical_power_w(
        veh.battery, np.nan_to_num(cur), SOC_REF)
    h = np.where(ok & np.isfinite(cur), h, np.inf)
    return float(h.min())


@given(data=st.data())
@settings(max_examples=60)
def test_three_actuator_split_equals_brute_force(problem, table, data):
    modes = [md.index for md in problem.modes if md.ice_on and md.erad_on and md.gear > 0]
    candidates = np.argwhere(problem.allowed[:, modes] & (problem.speed_mps[:, None] > 0))
    row = candidates[data.draw(st.integers(0, len(candidates) - 1))]
    i, m = int(row[0]), modes[int(row[1])]
    lam = data.draw(st.floats(1.5, 5.0))
    lo, hi = comp.battery_power_limits_w(problem.vehicle.battery, SOC_REF)
    adm = table.admissible(np.full(problem.n_intervals, lo), np.full(problem.n_intervals, hi))
    p_ech = table.chemical_power_w(problem, SOC_REF)
    h_table = minimise(table.p_fuel_w[i:i + 1, m:m + 1], p_ech[i:i + 1, m:m + 1], adm[i:i + 1, m:m + 1], lam)
    h_brute = _brute_force_three_actuator(problem, i, m, lam, float(lo), float(hi))
    if np.isinf(h_brute):
        assert np.isinf(h_table.h_w[0, 0])
    else:
        assert h_table.h_w[0, 0] == pytest.approx(h_brute, rel=1e-9, abs=1e-6)
