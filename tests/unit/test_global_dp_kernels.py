"""The compiled pieces of global_dp's backward pass against the numpy forms they replace: bit for bit.

The whole backward pass is compared with the numpy code's results in
tests/unit/plugins/test_global_dp_reference.py; here each scalar building block and the minimum over the
modes are checked on drawn inputs with NaN, infinities and ties, so a difference names its piece.
"""

from __future__ import annotations

import numpy as np
import oracles as oracle
import pytest

from emsbench.model import lookup, rule_arrays, rules
from emsbench.optimal import global_dp as gdp
from emsbench.optimal import value_kernels
from emsbench.optimal import global_dp_kernels as kern
from emsbench.resolve import resolve_vehicle
from emsbench.vehicle import components as comp

_SPECIAL = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, -1.0, 1e300])


@pytest.fixture(scope="module")
def battery():
    return resolve_vehicle("spa_t8").battery


def _same(a, b):
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)


def test_interp_is_numpys():
    rng = np.random.default_rng(1)
    for n in (2, 3, 7, 40):
        xp = np.cumsum(rng.uniform(0.01, 1.0, n)) - 1.0
        fp = rng.uniform(-5, 5, n)
        fp_inf = fp.copy()
        fp_inf[n // 2] = np.inf  # an infinite slope: numpy's NaN fallbacks
        x = np.concatenate((rng.uniform(xp[0] - 1, xp[-1] + 1, 300), xp, _SPECIAL, np.nextafter(xp, np.inf)))
        for f in (fp, fp_inf):
            slopes = lookup.curve_slopes(xp, f)
            got = np.array([lookup.curve_at(xp, f, slopes, n, v) for v in x])
            assert _same(got, np.interp(x, xp, f)), (n, f)


def test_cost_to_go_is_value_interp():
    rng = np.random.default_rng(3)
    s0, h, n = 0.2, 0.6 / 50, 51
    values = rng.uniform(0, 500, (n, 4))
    values[:12, 1] = np.inf  # a boundary inside the grid
    values[:, 3] = np.inf  # an infeasible column
    values[30, 2] = np.nan
    values[20:23, 0] = values[19, 0]  # ties
    grid = s0 + h * np.arange(n)
    b = np.array([0.2, grid[11] + 0.003, 0.2, np.inf])
    vb = np.array([values[0, 0], 40.0, values[0, 2], np.inf])
    # the DP's queries are finite or NaN (an infinite one has no grid cell in either form)
    x = np.concatenate((rng.uniform(0.19, 0.81, 3000), grid, [np.nan, 0.0, -0.0, -1.0, 5.0, b[1], b[1] - 1e-13,
                                                              b[1] - 1e-11]))
    cols = rng.integers(0, 4, x.size)
    want = value_kernels.value_interp(values, b, vb, x, cols, s0, h, n)
    got = np.empty(x.size)
    for q in range(x.size):
        j, f = kern.grid_cell((x[q] - s0) / h, n)
        c = cols[q]
        got[q] = kern.cell_value(values[j, c], values[j + 1, c], f, j, x[q], (b[c], vb[c]), (s0, h))
    assert _same(got, want)


def test_charge_is_the_numpy_charge(battery):
    rng = np.random.default_rng(11)
    soc = rng.uniform(0.0, 1.0, 500)
    p = np.concatenate((rng.uniform(-1e5, 3e5, 490), [0.0, -0.0, 5e6, -5e6, np.nan, np.inf, -np.inf, 1.0, -1.0, 2e5]))
    u, r_d, r_c = battery.ocv_v(soc), battery.r_discharge_ohm(soc), battery.r_charge_ohm(soc)
    dt = rng.uniform(0.0, 1.0, p.size)
    eta = battery.coulombic_efficiency
    with np.errstate(invalid="ignore"):
        want = oracle.charge_as(p, u, r_d, r_c, dt, eta)
    got = [rules.charge_drawn_as(p[k], u[k], r_d[k], r_c[k], dt[k], eta) for k in range(p.size)]
    assert _same(rule_arrays.charge_drawn_array(p, u, r_d, r_c, dt, eta), want)
    assert _same(got, want)
    assert np.isnan(want).any()  # beyond the cells is covered


def test_interval_charge_is_the_numpy_model(battery):
    """With and without an ERAD synchronisation, stretched where the battery's limit cannot take it."""
    rng = np.random.default_rng(7)
    soc = rng.uniform(0.1, 1.0, 400)
    at = comp.battery_state_at(battery, soc)
    p = rng.uniform(-1.2e5, 2.5e5, soc.size)
    p[:5] = at[4][:5]  # at the limit: no room for a synchronisation
    dt = 1.0
    for extra, e_sync, t_sync in ((0.0, 0.0, 0.0), (3000.0, 0.0, 0.0), (0.0, 4e3, 0.3), (2500.0, 9e4, 0.2),
                                  (0.0, -5e3, 0.4), (0.0, -2e5, 0.1), (0.0, 1e3, 1.0)):
        with np.errstate(invalid="ignore", divide="ignore"):
            want = oracle.interval_charge_as(battery, p + extra, e_sync, t_sync, dt, at)
        ok = np.isfinite(want)
        q, q_ok = gdp.interval_charge_as(battery, p, extra, e_sync, t_sync, dt, soc, at)
        got = np.array([rules.interval_charge_as(p[k] + extra, e_sync, t_sync, dt, tuple(a[k] for a in at),
                                                 battery.coulombic_efficiency) for k in range(soc.size)])
        assert np.array_equal(np.isfinite(got), ok) and np.array_equal(q_ok, ok)
        assert _same(got[ok], want[ok]) and _same(q[ok], want[ok]), (extra, e_sync, t_sync)
        assert np.all(q[~ok] == 0.0)  # NaN beyond the cells is 0 with its flag


def test_battery_at_is_the_numpy_battery(battery):
    x = np.concatenate((np.linspace(0.0, 1.0, 1001), battery.ocv_v.x, [0.0, 1.0, -0.0]))
    want = comp.battery_state_at(battery, x)
    model = rules.battery_model(battery)
    got = np.array([rules.battery_at(model, v) for v in x]).T
    for k in range(5):
        assert _same(got[k], want[k]), k


def _combine_numpy(g_kind, kind_b, kind_vb, kind, fuel_tr, soc_min, eps):
    """The minimum over the modes as _GlobalDP.backward wrote it before the kernel."""
    rows = np.arange(kind.shape[0])
    sel = g_kind[kind, :, rows[None, :]]  # (M_prev, M, S)
    values = np.min(sel + fuel_tr[:, :, None], axis=1).T
    bb = kind_b[kind, rows[None, :]]
    bv = kind_vb[kind, rows[None, :]] + fuel_tr
    bv = np.where(np.isfinite(bb), bv, np.inf)
    order = np.lexsort((bv, bb), axis=1)[:, 0]
    b_i, vb_i = bb[rows, order], bv[rows, order]
    low = b_i < soc_min + eps
    return values, np.where(low, soc_min, b_i), np.where(low, values[0], vb_i)


def test_combine_modes_is_the_numpy_minimum():
    rng = np.random.default_rng(5)
    for trial in range(30):
        m, n_s = int(rng.integers(1, 8)), int(rng.integers(1, 12))
        g_kind = rng.choice([0.5, 1.0, 2.0, np.inf, rng.uniform(0, 3)], size=(8, n_s, m))  # ties and inf
        if trial % 3 == 0:
            g_kind[rng.integers(0, 8), rng.integers(0, n_s), rng.integers(0, m)] = np.nan
        kind_b = rng.choice([0.2, 0.3, 0.3, np.inf, np.nan, 0.1], size=(8, m))
        kind_vb = rng.choice([1.0, 2.0, 2.0, np.inf, np.nan], size=(8, m))
        kind = rng.integers(0, 8, (m, m))
        fuel_tr = rng.choice([0.0, 0.0, 0.25, 1.0], size=(m, m))
        want = _combine_numpy(g_kind, kind_b, kind_vb, kind, fuel_tr, 0.2, 1e-12)
        values, bnd, bnd_v = np.empty((n_s, m)), np.empty(m), np.empty(m)
        kern.combine_modes((g_kind, kind_b, kind_vb), kind, fuel_tr, (0.2, 1e-12), (values, bnd, bnd_v))
        for a, b in zip((values, bnd, bnd_v), want):
            assert _same(a, b), trial
