"""The compiled battery trajectory against the numpy fixed point it replaced: bit for bit."""

from __future__ import annotations

import numpy as np
import oracles as oracle
import pytest
from helpers import make_problem
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.model.powertrain import battery_trajectory


def _soc_numpy(bat, p_base, t_sync, e_sync, p_peak, dt, s0, soc_guess):
    """SoC, charge and cap failures as battery_trajectory computed them in numpy (charge_at, sync_at, the sweeps)."""
    n = p_base.size
    has_sync = t_sync > 0
    t_rest = dt - t_sync
    sync_idx = np.flatnonzero(has_sync)
    q_as = bat.capacity_as

    def sync_at(s):
        if not sync_idx.size:
            return t_sync, p_peak, t_rest
        p_lo_s, p_hi_s = oracle.battery_power_limits_w(bat, s[sync_idx])
        ts, pk = t_sync.copy(), p_peak.copy()
        ts[sync_idx], pk[sync_idx] = oracle.sync_stretch(e_sync[sync_idx], t_sync[sync_idx], p_base[sync_idx],
                                                  p_lo_s, p_hi_s, dt)
        return ts, pk, dt - ts

    def charge_at(s):
        ts, pk, tr = sync_at(s)
        u, r = oracle.battery_ocv_r(bat, s, p_base)
        disc = u * u - 4.0 * r * p_base
        fail = disc < 0
        if fail.any():
            _, p_hi = oracle.battery_power_limits_w(bat, s)
            pb = np.where(fail, np.minimum(p_base, p_hi), p_base)
            disc = np.maximum(u * u - 4.0 * r * pb, 0.0)
        else:
            pb = p_base
        i1 = 2.0 * pb / (u + np.sqrt(disc))
        q = np.where(i1 >= 0.0, i1, bat.coulombic_efficiency * i1) * tr
        if sync_idx.size:
            ss, pks = s[sync_idx], pk[sync_idx]
            i2 = oracle.battery_current_a(bat, pks, ss)
            bad = ~np.isfinite(i2)
            if bad.any():
                fail = fail.copy()
                fail[sync_idx[bad]] = True
                _, p_hi2 = oracle.battery_power_limits_w(bat, ss)
                i2 = np.where(bad, oracle.battery_current_a(bat, np.minimum(pks, p_hi2), ss), i2)
            q[sync_idx] += oracle.battery_effective_current_a(bat, i2) * ts[sync_idx]
        return q, fail

    soc = np.full(n + 1, s0) if soc_guess is None else np.asarray(soc_guess, dtype=float).copy()
    soc[0] = s0
    for _ in range(80):
        charge, _fail = charge_at(soc[:-1])
        new = np.empty(n + 1)
        new[0] = s0
        new[1:] = s0 - np.cumsum(charge) / q_as
        delta = np.max(np.abs(new - soc))
        soc = new
        if delta <= 1e-14:
            break
    else:
        for i in range(n):
            c, _fail = charge_at(np.full(n, soc[i]))
            soc[i + 1] = soc[i] - c[i] / q_as
    charge, fail = charge_at(soc[:-1])
    soc[1:] = s0 - np.cumsum(charge) / q_as
    return soc, charge, fail


@pytest.fixture(scope="module")
def problem(spa_t8):
    return make_problem(spa_t8, "nedc")


@given(st.data())
@settings(max_examples=40, deadline=None)
def test_battery_trajectory_is_the_numpy_fixed_point(problem, data):
    p = problem
    n = p.n_intervals
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    # mode changes with ERAD starts and stops, powers from regeneration to beyond what the cells deliver
    mode = rng.integers(0, p.n_modes, n) if data.draw(st.booleans()) else np.repeat(rng.integers(0, p.n_modes, n // 20 + 1),
                                                                                    20)[:n]
    scale = data.draw(st.sampled_from([5e3, 40e3, 400e3]))
    p_elec = rng.normal(0.0, scale, n)
    p_elec[rng.random(n) < 0.02] = data.draw(st.sampled_from([2e6, -2e6, 0.0, -0.0]))
    s0 = data.draw(st.sampled_from([0.5, 0.12, 0.93, 0.0, 1.0]))
    guess = None if data.draw(st.booleans()) else s0 + np.cumsum(rng.normal(0.0, 1e-3, n + 1))
    bt = battery_trajectory(p, mode, p_elec, soc_initial=s0, soc_guess=guess)
    t_sync = np.where(bt.erad_start | bt.erad_stop, np.minimum(p.erad_sync_time_s, p.dt_s), 0.0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        soc, charge, fail = _soc_numpy(p.vehicle.battery, bt.p_base_w, t_sync, bt.e_sync_j, bt.p_base_w, p.dt_s, s0,
                                       guess)
    for got, w in ((bt.soc, soc), (bt.i_eff_mean_a, charge / p.dt_s), (bt.cap_fail, fail)):
        assert np.array_equal(got, w, equal_nan=True) and np.array_equal(np.signbit(got), np.signbit(w))
