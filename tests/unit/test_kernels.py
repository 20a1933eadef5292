"""The compiled kernels against the numpy expressions they replace: bit for bit, NaN, inf and ties included."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import oracles as oracle
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench import compiled
from emsbench.model import rule_arrays, rules, transitions
from emsbench.optimal import ddp_kernels, split_kernels
from emsbench.optimal.global_dp import ValueFunction
from emsbench.vehicle.maps import Map2D

# values with ties, infinities and NaN, as the cost arrays hold them
_special = st.sampled_from([0.0, 1.0, 1.0, -2.5, np.inf, -np.inf, np.nan, 1e300])
_value = st.one_of(st.floats(-1e6, 1e6, allow_nan=False), _special)


def _array(draw, shape):
    return np.array(draw(st.lists(_value, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))).reshape(shape)


def _ddp_numpy(h_w, dt_s, fuel_j, batt_j, lam, initial_mode):
    """The recursion as ddp.solve_modes wrote it before the kernel."""
    n, m = h_w.shape
    stage = h_w * dt_s
    nxt = np.empty((n, m), dtype=np.int64)
    value = np.empty((n, m))
    v = stage[n - 1].copy()
    value[n - 1] = v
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
    modes = np.empty(n, dtype=np.int64)
    modes[0] = int(np.argmin(first))
    for i in range(n - 1):
        modes[i + 1] = nxt[i, modes[i]]
    return modes, value, first


@given(st.data())
@settings(max_examples=80, deadline=None)
def test_ddp_kernel_is_the_numpy_recursion(data):
    n, m = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 5))
    h = _array(data.draw, (n, m))
    fuel = _array(data.draw, (n, m, m))
    batt = _array(data.draw, (n, m, m))
    lam = data.draw(st.sampled_from([0.0, 0.7, 2.5, -1.0]))
    init = data.draw(st.integers(0, m - 1))
    with np.errstate(invalid="ignore", over="ignore"):
        want = _ddp_numpy(h, 1.0, fuel, batt, lam, init)
    got = ddp_kernels.ddp_solve(h, 1.0, fuel, batt, lam, init)
    for w, g in zip(want, got):
        assert np.array_equal(w, g, equal_nan=True)


@given(st.data())
@settings(max_examples=80, deadline=None)
def test_hamiltonian_kernel_is_the_numpy_minimum(data):
    shape = (data.draw(st.integers(1, 3)), data.draw(st.integers(1, 3)), data.draw(st.integers(1, 6)))
    fuel, ech = _array(data.draw, shape), _array(data.draw, shape)
    adm = np.array(data.draw(st.lists(st.booleans(), min_size=int(np.prod(shape)),
                                      max_size=int(np.prod(shape))))).reshape(shape)
    lam = data.draw(st.sampled_from([0.0, 0.7, 2.5, -1.0]))
    with np.errstate(invalid="ignore", over="ignore"):
        h = ech * lam
        h += fuel
    h[~adm] = np.inf
    best = np.argmin(h, axis=2)
    h_w, got = ddp_kernels.hamiltonian_min(fuel, ech, adm, True, lam)
    assert np.array_equal(got, best)
    assert np.array_equal(h_w, np.take_along_axis(h, best[..., None], axis=2)[..., 0], equal_nan=True)


@given(st.data())
@settings(max_examples=100, deadline=None)
def test_envelope_kernel_is_the_float32_numpy_argmin(data):
    n_rows, n_j, k_w, q = (data.draw(st.integers(1, 3)), data.draw(st.integers(1, 4)), data.draw(st.integers(1, 5)),
                           data.draw(st.integers(0, 2)))
    n_lat = (n_j - 1) * q + k_w
    lat_p = _array(data.draw, (n_rows, n_lat))
    p_isg = _array(data.draw, (n_rows, k_w))
    base = np.broadcast_to(np.arange(n_j, dtype=np.int64)[None, :] * q, (n_rows, n_j)).copy()
    limit = data.draw(st.sampled_from([-5000.0, 0.1, -1e-7, 123456.789]))
    flat = (base + (np.arange(n_rows) * n_lat)[:, None])[:, :, None] + np.arange(k_w)[None, None, :]
    with np.errstate(invalid="ignore", over="ignore"):
        p_el = lat_p.astype(np.float32).ravel().take(flat)
        p_el += p_isg.astype(np.float32)[:, None, :]
    p_el[p_el < limit] = np.inf
    lim = float(np.asarray(limit, dtype=np.result_type(np.zeros(1, np.float32), limit)))
    full = np.full(n_rows, k_w, dtype=np.int64)  # every ISG grid point of every row
    assert np.array_equal(split_kernels.envelope_argmin(lat_p, p_isg, base, full, lim), p_el.argmin(axis=2))


def _bilinear_numpy(m: Map2D, x, y):
    """Map2D.__call__ as numpy wrote it before the kernel."""
    x = np.clip(np.asarray(x, dtype=float), m.x[0], m.x[-1])
    y = np.clip(np.asarray(y, dtype=float), m.y[0], m.y[-1])
    i = np.clip(np.searchsorted(m.x, x, side="right") - 1, 0, m.x.size - 2)
    j = np.clip(np.searchsorted(m.y, y, side="right") - 1, 0, m.y.size - 2)
    u = (x - m.x[i]) / (m.x[i + 1] - m.x[i])
    w = (y - m.y[j]) / (m.y[j + 1] - m.y[j])
    z, ny = m.z.ravel(), m.y.size
    k = i * ny + j
    a = z[k] + u * (z[k + ny] - z[k])
    b = z[k + 1] + u * (z[k + ny + 1] - z[k + 1])
    return a + w * (b - a)


def test_map2d_kernel_is_the_numpy_lookup():
    rng = np.random.default_rng(7)
    m = Map2D(np.cumsum(rng.uniform(0.1, 3.0, 9)), np.cumsum(rng.uniform(0.1, 3.0, 13)) - 10.0,
              rng.normal(0, 100, (9, 13)))
    x = np.concatenate((rng.uniform(-2, 30, 4000), m.x, [m.x[0] - 1, m.x[-1] + 1]))
    y = np.concatenate((rng.uniform(-15, 30, 4000), m.y[: 9].repeat(1), m.y[:2], [np.nan] * 9))
    y = y[: x.size]
    assert np.array_equal(m(x, y), _bilinear_numpy(m, x, y), equal_nan=True)
    xx, yy = x[:60].reshape(6, 10), y[:10]  # broadcasting and a scalar keep numpy's shapes
    assert np.array_equal(m(xx, yy), _bilinear_numpy(m, xx, yy))
    assert np.ndim(m(3.0, 1.0)) == 0 and m(3.0, 1.0) == _bilinear_numpy(m, 3.0, 1.0)


def _value_numpy(vf: ValueFunction, values, b, vb, x, cols):
    """ValueFunction.__call__ as numpy wrote it before the kernel."""
    m = values.shape[1]
    with np.errstate(invalid="ignore"):
        pos = (x - vf.s0) / vf.h
        pos = np.where(pos >= 0.0, pos, 0.0)
        j = np.minimum(pos.astype(np.int64), vf.n - 2)
        f = pos - j
        flat = values.reshape(-1)
        lo, hi = np.take(flat, j * m + cols), np.take(flat, j * m + cols + m)
        out = (hi - lo) * f + lo
    bad = ~(out < np.inf)
    cb, xb = np.broadcast_to(cols, out.shape), np.broadcast_to(x, out.shape)
    s_lo = vf.s0 + j * vf.h
    with np.errstate(invalid="ignore", divide="ignore"):
        g = (xb - b[cb]) / np.maximum(s_lo + vf.h - b[cb], 1e-300)
        from_b = np.where(g > 0.0, vb[cb] + g * (hi - vb[cb]), vb[cb])
    res = np.where(np.isfinite(lo) & (f <= 0.0), lo,
                   np.where(~np.isfinite(lo) & (s_lo < b[cb]) & (xb >= b[cb] - 1e-12), from_b, np.inf))
    return np.where(bad, np.where(res < np.inf, res, np.inf), out)


def test_value_function_kernel_is_the_numpy_interpolation():
    rng = np.random.default_rng(3)
    vf = ValueFunction(0.2, 0.6 / 50, 51)
    values = rng.uniform(0, 500, (51, 4))
    values[:12, 1] = np.inf  # a boundary inside the grid
    values[:, 3] = np.inf  # an infeasible column
    values[30, 2] = np.nan
    b = np.array([0.2, vf.grid[11] + 0.003, 0.2, np.inf])
    vb = np.array([values[0, 0], 40.0, values[0, 2], np.inf])
    x = np.concatenate((rng.uniform(0.19, 0.81, 3000), vf.grid, [np.nan, b[1], b[1] - 1e-13]))
    cols = rng.integers(0, 4, x.size)
    assert np.array_equal(vf(values, b, vb, x, cols), _value_numpy(vf, values, b, vb, x, cols), equal_nan=True)
    xs = x[:40].reshape(10, 4)
    assert np.array_equal(vf(values, b, vb, xs, np.arange(4)[None, :]),
                          _value_numpy(vf, values, b, vb, xs, np.arange(4)[None, :]), equal_nan=True)


def test_nan_to_num_is_numpy_s():
    x = np.array([[np.nan, np.inf, -np.inf], [0.0, -0.0, 1e308]])
    for kw in ({}, {"nan": 1.0, "posinf": 1.0}, {"nan": np.inf}, {"posinf": 1.0}):
        assert np.array_equal(compiled.nan_to_num(x, **kw), np.nan_to_num(x, **kw), equal_nan=True)
        assert np.array_equal(compiled.nan_to_num(x[:, ::2], **kw), np.nan_to_num(x[:, ::2], **kw), equal_nan=True)
    assert np.ndim(compiled.nan_to_num(np.nan)) == 0 and compiled.nan_to_num(np.nan) == 0.0


def test_chemical_power_kernel_is_the_numpy_form():
    from emsbench.resolve import resolve_vehicle
    bat = resolve_vehicle("spa_t8").battery
    rng = np.random.default_rng(5)
    pb = rng.uniform(-2e5, 4e5, (30, 4, 7))  # beyond what the cells can deliver at the top
    pb[0, 0, :3] = [0.0, -0.0, 1e9]
    feasible = rng.random(pb.shape) > 0.2
    for soc in (0.5, np.linspace(0.2, 0.9, 30)):
        s = np.asarray(soc)
        s = s[:, None, None] if s.ndim == 1 else s
        p = np.where(feasible, pb, 0.0)
        with np.errstate(invalid="ignore"):
            cur = oracle.battery_current_a(bat, p, s)
        want = np.where(feasible & np.isfinite(cur), oracle.battery_chemical_power_w(bat, np.nan_to_num(cur), s), np.inf)
        sb = np.broadcast_to(np.asarray(soc, dtype=float), (30,))
        got = rules.chemical_power(pb, feasible, bat.ocv_v(sb), bat.r_discharge_ohm(sb), bat.r_charge_ohm(sb),
                                   bat.coulombic_efficiency)
        assert np.array_equal(got, want)


def test_charge_kernel_is_the_numpy_form():
    from emsbench.resolve import resolve_vehicle
    bat = resolve_vehicle("spa_t8").battery
    rng = np.random.default_rng(11)
    soc = np.linspace(0.15, 0.95, 40)[:, None]
    p = np.concatenate((rng.uniform(-1e5, 3e5, 20), [0.0, -0.0, 5e6]))[None, :]  # 5 MW: beyond the cells
    u, r_d, r_c = bat.ocv_v(soc), bat.r_discharge_ohm(soc), bat.r_charge_ohm(soc)
    dt = rng.uniform(0.0, 1.0, p.shape)
    with np.errstate(invalid="ignore"):
        cur = oracle.battery_current_from_ocv_a(p, u, np.where(p >= 0.0, r_d, r_c))
        want = oracle.battery_effective_current_a(bat, cur) * dt
    got = rule_arrays.charge_drawn_array(p, u, r_d, r_c, dt, bat.coulombic_efficiency)
    assert got.shape == want.shape and np.array_equal(got, want, equal_nan=True)
    assert np.isnan(want).any()  # the case beyond the cells is covered


def test_numba_is_imported_only_when_a_kernel_runs():
    """Loading every built-in strategy and validating a study does not import numba; the first kernel call
    does, and kernels defined in other modules and kernels calling kernels work from then on."""
    import subprocess
    import sys

    code = """
import sys
from emsbench import cli, compiled
from emsbench.registry import registries
names = list(registries().strategies)
assert cli.main(["validate", "studies/quickstart.yaml"]) == 0
print("numba" in sys.modules, len(names) > 5)
from pathlib import Path

import numpy as np
from emsbench.optimal.global_dp import value_interp
print(compiled.argmin_first(np.array([2.0, 1.0, 1.0])), "numba" in sys.modules, type(compiled.argmin_first).__name__)
print(value_interp.dispatcher is not None)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2]).stdout.splitlines()
    assert " ".join(out[-3:]).split() == ["False", "True", "1", "True", "CPUDispatcher", "True"]


def _shift_sequence_python(gears, standing, last):
    """Problem.shift_sequence's loop as Python wrote it before the kernel."""
    prev_gear = last
    down = np.zeros(len(gears), dtype=np.int64)
    shift = np.zeros(len(gears), dtype=bool)
    for k, g in enumerate(gears):
        if prev_gear == 0 and standing[k]:
            last = 0
        if g > 0:
            if last > 0:
                down[k] = max(last - g, 0)
                shift[k] = last != g
            last = g
        prev_gear = g
    return down, shift


@given(st.data())
@settings(max_examples=200, deadline=None)
def test_shift_sequence_is_the_python_walk(data):
    n = data.draw(st.integers(0, 30))
    gears = np.array(data.draw(st.lists(st.integers(0, 8), min_size=n, max_size=n)), dtype=np.int64)
    standing = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool)
    last = data.draw(st.integers(0, 8))
    got = transitions.shift_sequence(gears, standing, last)
    want = _shift_sequence_python(gears.tolist(), standing.tolist(), last)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@given(st.data())
@settings(max_examples=100, deadline=None)
def test_transition_battery_energy_is_the_numpy_sum(data):
    m, k = data.draw(st.integers(1, 4)), data.draw(st.integers(0, 5))
    e_ice = data.draw(st.floats(allow_nan=True, allow_infinity=True))  # the engine start's energy
    ice, start, stop = (np.array(data.draw(st.lists(st.booleans(), min_size=m * m, max_size=m * m))).reshape(m, m)
                        for _ in range(3))
    e_start, e_stop = _array(data.draw, (k,)), _array(data.draw, (k,))
    with np.errstate(invalid="ignore", over="ignore"):
        want = ice * e_ice + start * e_start[:, None, None] + stop * e_stop[:, None, None]
        got = rules.transition_energy_table(ice.astype(float), start.astype(float), stop.astype(float), e_ice,
                                            e_start, e_stop)
    # the same values, NaN where numpy has NaN, and the same sign of every zero (a NaN's sign bit is not a value)
    num = ~np.isnan(want)
    assert np.array_equal(got, want, equal_nan=True) and np.array_equal(np.signbit(got[num]), np.signbit(want[num]))


_check_value = st.one_of(st.floats(-1e4, 1e4), st.sampled_from([0.0, -0.0, 1e-6, -1e-6, 2e-6, 1e-3, np.nan, np.inf,
                                                                  -np.inf]))


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_the_operating_points_checks_are_the_numpy_checks(data):
    """rules' torque, clutch and wheel-demand checks over arrays are operating_point's numpy expressions before
    them, and crank_side_violated on floats is their union for one engine-mode control."""
    n = data.draw(st.integers(1, 12))
    t, lo, hi, t_cl, p_req, p_brk, p_si = (np.array(data.draw(st.lists(_check_value, min_size=n, max_size=n)))
                                           for _ in range(7))
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    neutral, slip = (np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n))) for _ in range(2))
    above, below = rule_arrays.torque_outside_array(t, lo, hi)
    assert np.array_equal(above, t > hi + 1e-6) and np.array_equal(below, t < lo - 1e-6)
    in_neutral, slip_back = rule_arrays.clutch_violations_array(t_cl, neutral, slip)
    assert np.array_equal(in_neutral, neutral & (np.abs(t_cl) > 1e-6))
    assert np.array_equal(slip_back, slip & (t_cl < -1e-6))
    tol = 1e-3 + 1e-7 * np.abs(p_req)
    release = np.maximum(-p_si, 0.0)
    want = ((p_req >= 0) & ((p_brk > tol) | (p_brk < -release - tol)), (p_req < 0) & (p_brk > tol),
            (p_req < 0) & (p_brk < p_req - tol))
    got = rule_arrays.demand_violations_array(p_req, p_brk, p_si)
    assert all(np.array_equal(a, b) for a, b in zip(got, want))
    for k in range(n):
        t_isg, isg_lo, isg_hi = t[(k + 1) % n], lo[(k + 1) % n], hi[(k + 1) % n]
        union = (above[k] or below[k] or t_isg > isg_hi + 1e-6 or t_isg < isg_lo - 1e-6
                 or not (np.isfinite(t[k]) and np.isfinite(t_isg)) or in_neutral[k] or slip_back[k]
                 or any(w[k] for w in want))
        assert rules.crank_side_violated((t[k], lo[k], hi[k]), (t_isg, isg_lo, isg_hi),
                                         (t_cl[k], bool(neutral[k]), bool(slip[k])),
                                         (p_req[k], p_brk[k], p_si[k])) == union
