"""The split table's compiled kernels against the numpy code they replaced: bit for bit, NaN, inf, -0.0 and ties."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import oracles as oracle
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.optimal import ddp_kernels, ecms_kernels, split_kernels
from emsbench.vehicle import components as comp
from emsbench.vehicle.params import Gearbox

_special = st.sampled_from([0.0, -0.0, 1.0, 1.0, -2.5, np.inf, -np.inf, np.nan, 1e300])
_value = st.one_of(st.floats(-1e5, 1e5, allow_nan=False), _special)
_torque = st.one_of(st.floats(-400.0, 400.0), st.sampled_from([0.0, -0.0, 100.0, -100.0]))


def _array(draw, shape, elements=_value):
    return np.array(draw(st.lists(elements, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))).reshape(shape)


def _same(a, b):
    """Equal bit for bit (the sign of a zero included; any NaN equals any NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


def _close_numpy(gearbox, rear, t_crank, w, lo, hi, pje, tc, pr, brk, sl, w_gb, pj_gb, tol):
    """split_candidates.three_actuator_envelope's close() as numpy wrote it, before its power look-up."""
    col = lambda a: a[:, None]  # noqa: E731
    w, lo, hi, pje, tc, pr, brk, sl = (col(a) for a in (w, lo, hi, pje, tc, pr, brk, sl))
    pfw = comp.front_wheel_power_w(gearbox, t_crank, col(w_gb), tc, col(pj_gb))
    p_rear = pr - pfw
    t_e = comp.erad_torque_for_rear_power_nm(rear, p_rear, w, pje)
    t_e = np.where(brk, np.maximum(t_e, lo), t_e)
    good = (t_e <= hi + 1e-9) & (t_e >= lo - 1e-9) & ((w > 0) | (np.abs(p_rear) <= tol))
    good &= ~sl | (t_crank - tc >= -1e-9)
    t_e = np.clip(t_e, lo, hi)
    if brk.any():
        p_tot = pfw + comp.rear_wheel_power_w(rear, t_e, w, pje)
        good &= ~brk | ((p_tot >= pr - tol) & (p_tot <= tol))
    return t_e, good


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_close_demand_is_the_numpy_closing(data):
    n_rows, n_c = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 5))
    gearbox = Gearbox((3.0,), 3.5, data.draw(st.sampled_from([0.95, 1.0])), data.draw(st.sampled_from([0.0, 1.5])),
                      0.1)
    rear = SimpleNamespace(reduction_efficiency=data.draw(st.sampled_from([0.97, 1.0])))  # all the EGB's physics reads
    t_crank = _array(data.draw, (n_rows, n_c), _torque)
    speed = st.sampled_from([0.0, 0.0, 50.0, 300.0, -1.0])
    w, w_gb = (_array(data.draw, (n_rows,), speed) for _ in range(2))
    lo = _array(data.draw, (n_rows,), st.sampled_from([-300.0, -0.0, 0.0, -50.0, np.nan]))
    hi = _array(data.draw, (n_rows,), st.sampled_from([300.0, 0.0, 50.0, -0.0]))
    pje, tc, pj_gb = (_array(data.draw, (n_rows,), st.sampled_from([0.0, -0.0, 120.0, -80.0, 3.5])) for _ in range(3))
    pr = _array(data.draw, (n_rows,), st.one_of(st.floats(-60e3, 60e3), st.sampled_from([0.0, -0.0, -1e-4])))
    brk = pr < 0
    sl = np.array(data.draw(st.lists(st.booleans(), min_size=n_rows, max_size=n_rows)))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        want = _close_numpy(gearbox, rear, t_crank, w, lo, hi, pje, tc, pr, brk, sl, w_gb, pj_gb, 1e-3)
    got = split_kernels.close_demand(t_crank, split_kernels.Shafts(w, lo, hi, pje, tc, pr, brk, sl, w_gb, pj_gb),
                                     split_kernels.Losses(gearbox.efficiency, gearbox.spin_loss_nm,
                                                          rear.reduction_efficiency, 1e-3))
    assert _same(got[0], want[0])
    assert np.array_equal(got[1], want[1])


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_curve_power_is_the_numpy_interpolation(data):
    n_int, n_grid = data.draw(st.integers(1, 3)), data.draw(st.integers(2, 6))
    lo = _array(data.draw, (n_int,), st.sampled_from([-300.0, -0.0, 0.0, 10.0]))
    step = _array(data.draw, (n_int,), st.sampled_from([1.0, 2.5, 0.3, 1e-300]))
    values = _array(data.draw, (n_int, n_grid), st.one_of(st.floats(-1e5, 1e5), st.sampled_from([0.0, -0.0])))
    n_rows, n_c = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 4))
    rows = np.array(data.draw(st.lists(st.integers(0, n_int - 1), min_size=n_rows, max_size=n_rows)), dtype=np.int64)
    torque = _array(data.draw, (n_rows, n_c), st.one_of(_torque, st.sampled_from([np.nan, np.inf, -np.inf, 1e300])))
    good = np.array(data.draw(st.lists(st.booleans(), min_size=n_rows * n_c, max_size=n_rows * n_c))).reshape(
        n_rows, n_c)
    r = rows[:, None]
    with np.errstate(invalid="ignore", over="ignore"):  # _MachineCurves.__call__ as numpy wrote it
        x = (torque - lo[r]) / step[r]
        j = np.clip(np.floor(x).astype(np.int64), 0, n_grid - 2)
        f = np.clip(x - j, 0.0, 1.0)
        v0 = values[r, j]
        want = np.where(good, v0 + f * (values[r, j + 1] - v0), np.inf)
    assert _same(split_kernels.curve_power(lo, step, values, rows, torque, good), want)


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_envelope_argmin_is_the_full_argmin(data):
    """Stopping at each row's ISG grid size selects what the search over the padded grid selected."""
    n_rows, n_j, k_w, q = (data.draw(st.integers(1, 3)), data.draw(st.integers(1, 4)), data.draw(st.integers(1, 5)),
                           data.draw(st.integers(0, 2)))
    n_lat = (n_j - 1) * q + k_w
    lat_p = _array(data.draw, (n_rows, n_lat))
    k_cnt = np.array(data.draw(st.lists(st.integers(-1, k_w), min_size=n_rows, max_size=n_rows)), dtype=np.int64)
    p_isg = np.where(np.arange(k_w)[None, :] < k_cnt[:, None], _array(data.draw, (n_rows, k_w)), np.inf)
    base = np.broadcast_to(np.arange(n_j, dtype=np.int64)[None, :] * q, (n_rows, n_j)).copy()
    lim = data.draw(st.sampled_from([-5000.0, 0.1, -1e-7, 123456.789]))
    # the search over the padded grid, as numpy wrote it (the limit compared in float32, as numpy compares it)
    flat = (base + (np.arange(n_rows) * n_lat)[:, None])[:, :, None] + np.arange(k_w)[None, None, :]
    with np.errstate(invalid="ignore", over="ignore"):
        p_el = lat_p.astype(np.float32).ravel().take(flat)
        p_el += p_isg.astype(np.float32)[:, None, :]
    p_el[p_el < lim] = np.inf
    want = p_el.argmin(axis=2)
    lim = float(np.asarray(lim, dtype=np.result_type(np.zeros(1, np.float32), lim)))
    assert np.array_equal(split_kernels.envelope_argmin(lat_p, p_isg, base, k_cnt, lim), want)


def _ecms_step_numpy(step, i, prev, modes_try, with_transition_fuel, lam, soc, u, r_d, r_c, lo, hi):
    """The forward ECMS's interval step as numpy wrote it before the kernel."""
    table, dt, ce = step.table, step.dt, step.ce

    def effective_current(p_w):
        cur = oracle.battery_current_from_ocv_a(p_w, u, np.where(p_w >= 0.0, r_d, r_c))
        ok = np.isfinite(cur)
        return np.where(ok, np.where(cur >= 0.0, cur, ce * cur), np.inf), ok

    kd = step.kind[prev, modes_try]
    extra = np.where(kd & 1, step.start_w, 0.0)[:, None]
    pb = table.p_batt_w[i, modes_try]
    adm = table.feasible[i, modes_try] & (pb >= lo) & (pb <= hi)
    base = np.where(adm, pb, 0.0) + extra
    i1, ok = effective_current(base)
    e_sync = np.where(kd & 2, step.e_start_i[i], np.where(kd & 4, step.e_stop_i[i], 0.0))
    tsy = np.where(((kd & 6) > 0) & (e_sync != 0.0), step.t_sync_i[i], 0.0)[:, None]
    if np.any(tsy > 0):
        sync_w = np.where(tsy > 0, e_sync[:, None] / np.where(tsy > 0, tsy, 1.0), 0.0)
        i2, ok2 = effective_current(base + sync_w)
        charge = i1 * (dt - tsy) + np.where(tsy > 0, i2, 0.0) * tsy
        ok = ok & (ok2 | (tsy <= 0))
    else:
        charge = i1 * dt
    chem = u * charge / dt
    soc_next = soc - charge / step.q_as
    ok = ok & (soc_next >= step.soc_min) & (soc_next <= step.soc_max)
    h = np.where(adm & ok, table.p_fuel_w[i, modes_try] + lam * chem, np.inf) * dt
    if with_transition_fuel:
        h = h + step.fuel_tr_j[i, prev, modes_try][:, None]
    r, k = divmod(int(np.argmin(h)), h.shape[1])
    return h[r, k], modes_try[r], k, charge[r, k]


@given(st.data())
@settings(max_examples=120, deadline=None)
def test_ecms_step_is_the_numpy_step(ecms_case, data):
    from emsbench.model.powertrain import ScalarBattery
    p, step = ecms_case
    i = data.draw(st.integers(0, p.n_intervals - 1))
    prev = data.draw(st.integers(0, p.n_modes - 1))
    allowed = np.flatnonzero(p.allowed[i])
    modes_try = allowed if data.draw(st.booleans()) else np.array([data.draw(st.sampled_from(list(allowed)))])
    soc = data.draw(st.sampled_from([0.5, 0.2, 0.9, 0.1501, 0.9499]))
    u, r_d, r_c = ScalarBattery(p.vehicle.battery).state(soc)
    lo, hi = data.draw(st.sampled_from([(-60e3, 60e3), (-5e3, 8e3), (0.0, 0.0), (-np.inf, np.inf)]))
    lam = data.draw(st.sampled_from([2.5, 0.0, -1.0, 7.3]))
    with_fuel = data.draw(st.booleans())
    with np.errstate(invalid="ignore", over="ignore"):
        want = _ecms_step_numpy(step, i, prev, modes_try, with_fuel, lam, soc, u, r_d, r_c, lo, hi)
    got = step(i, prev, modes_try, with_fuel, lam, soc, u, r_d, r_c, lo, hi)
    assert _same(got[0], want[0]) and got[1] == want[1] and got[2] == want[2] and _same(got[3], want[3])


class _Step:
    """One interval of the forward ECMS with the kernel's arguments at hand (forward_ecms's set-up)."""

    def __init__(self, p, table) -> None:
        from emsbench.optimal.extended import _transition_kinds
        bat = p.vehicle.battery
        dt = p.dt_s
        self.table, self.kind, self.dt = table, _transition_kinds(p), dt
        self.fuel_tr_j = p.transition_fuel_g * (p.vehicle.engine.fuel_lhv_jpkg / 1000.0)
        self.t_sync_i = [min(ts, dt) if ts > 0 else 0.0 for ts in p.erad_sync_time_s.tolist()]
        self.e_start_i, self.e_stop_i = p.erad_start_energy_j.tolist(), p.erad_stop_energy_j.tolist()
        self.q_as, self.ce = bat.capacity_as, bat.coulombic_efficiency
        self.start_w = p.vehicle.transitions.ice_start_energy_j / dt
        self.soc_min, self.soc_max = p.soc_min, p.soc_max

    def __call__(self, i, prev, modes_try, with_transition_fuel, lam, soc, u, r_d, r_c, lo, hi):
        t = self.table
        return ecms_kernels.ecms_step(
            (t.p_batt_w[i], t.feasible[i], t.p_fuel_w[i]), modes_try, (self.kind[prev], self.fuel_tr_j[i, prev]),
            with_transition_fuel, (lam, soc, u, r_d, r_c, lo, hi),
            (self.start_w, self.e_start_i[i], self.e_stop_i[i], self.t_sync_i[i], self.dt),
            (self.q_as, self.ce, self.soc_min, self.soc_max))


@pytest.fixture(scope="module")
def ecms_case(spa_t8):
    """An interval step of the forward ECMS on NEDC (ERAD starts and stops among its transitions)."""
    from helpers import make_problem

    from emsbench.optimal.split import build_split_table
    p = make_problem(spa_t8, "nedc", soc_min=0.15, soc_max=0.95)
    return p, _Step(p, build_split_table(p))


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_admissible_minimisation_is_the_masked_minimisation(data):
    from emsbench.optimal.split import AdmissibleCandidates
    n, m, k = data.draw(st.integers(1, 3)), data.draw(st.integers(1, 3)), data.draw(st.integers(1, 5))
    fuel, ech = _array(data.draw, (n, m, k)), _array(data.draw, (n, m, k))
    adm = np.array(data.draw(st.lists(st.booleans(), min_size=n * m * k, max_size=n * m * k))).reshape(n, m, k)
    lam = data.draw(st.sampled_from([2.5, 0.0, -1.0, 1e300, np.inf, -np.inf, np.nan]))
    with np.errstate(invalid="ignore", over="ignore"):
        want = ddp_kernels.hamiltonian_min(np.where(adm, fuel, np.inf), np.where(adm, ech, 0.0), np.ones((1, 1, 1), bool),
                                       False, lam)
        got = AdmissibleCandidates(fuel, ech, adm).minimise(lam)
    assert _same(got.h_w, want[0]) and np.array_equal(got.best, want[1])


def _extended_stage_numpy(bat, adm, p_batt, p_fuel, extra_w, sync_w, tsync, s_end, dt, lam, q_as):
    """One interval of extended.ExtendedPlanner as numpy wrote it (with its ``_interval_chem``), before the kernel."""
    extra_w, sync_w, tsync = (x[:, None, None] for x in (extra_w, sync_w, tsync))
    soc = s_end[None, :, None]

    def eff_current(pw):
        cur = oracle.battery_current_a(bat, pw, soc)
        return oracle.battery_effective_current_a(bat, np.nan_to_num(cur, nan=np.inf)), np.isfinite(cur)

    pb = np.where(adm, p_batt, 0.0)[None]
    base = pb + extra_w
    i1, ok1 = eff_current(base)
    if np.any(tsync > 0):
        i2, ok2 = eff_current(base + sync_w)
        charge = i1 * (dt - tsync) + np.where(tsync > 0, i2, 0.0) * tsync
        ok = ok1 & (ok2 | (tsync <= 0))
    else:
        charge, ok = i1 * dt, ok1
    chem = bat.ocv_v(soc) * charge / dt
    h = np.where(adm[None] & ok, p_fuel[None] + lam * chem, np.inf)
    k = np.argmin(h, axis=2)
    h_min = np.take_along_axis(h, k[..., None], axis=2)[..., 0]
    dsoc = np.take_along_axis(charge, k[..., None], axis=2)[..., 0] / q_as
    return k, h_min, dsoc


_power = st.one_of(st.floats(-1.5e5, 1.5e5), st.sampled_from([0.0, -0.0, 5e5, -5e5, 2e6]))  # 2e6 W: beyond the cells


@given(st.data())
@settings(max_examples=120, deadline=None)
def test_extended_stage_is_the_numpy_stage(spa_t8, data):
    bat = spa_t8.battery
    m, k = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 6))
    adm = _array(data.draw, (m, k), st.booleans())
    p_batt = _array(data.draw, (m, k), _power)
    p_fuel = _array(data.draw, (m, k), st.one_of(st.floats(0.0, 2e5), st.sampled_from([0.0, 1e4, 1e4])))
    extra_w = _array(data.draw, (8,), st.sampled_from([0.0, 0.0, 3000.0]))
    tsync = _array(data.draw, (8,), st.sampled_from([0.0, 0.0, 0.3, 1.0]))
    sync_w = np.where(tsync > 0, _array(data.draw, (8,), st.floats(-2e4, 2e4)), 0.0)
    s_end = _array(data.draw, (m,), st.floats(0.1, 0.95))
    lam = data.draw(st.sampled_from([0.0, 1.0, 2.5, 3.7]))
    dt, q_as = 1.0, bat.capacity_as
    with np.errstate(invalid="ignore"):  # inf * 0 where a synchronisation time is 0, as in the numpy code
        want = _extended_stage_numpy(bat, adm, p_batt, p_fuel, extra_w, sync_w, tsync, s_end, dt, lam, q_as)
    got = (np.empty((8, m), dtype=np.int64), np.empty((8, m)), np.empty((8, m)))
    ecms_kernels.extended_stage((adm, p_batt, p_fuel), (extra_w, sync_w, tsync, bool(np.any(tsync > 0))),
                                 (bat.ocv_v(s_end), bat.r_discharge_ohm(s_end), bat.r_charge_ohm(s_end)),
                                 (float(bat.coulombic_efficiency), dt, lam, q_as), got)
    assert np.array_equal(got[0], want[0])
    assert _same(got[1], want[1]) and _same(got[2], want[2])


def _full_argmin_numpy(lat_p, p_isg, base, lim):
    """The envelope's arg-min over the padded ISG grid as numpy wrote it (the limit compared in float32)."""
    n_rows, n_lat = lat_p.shape
    flat = (base + (np.arange(n_rows) * n_lat)[:, None])[:, :, None] + np.arange(p_isg.shape[1])[None, None, :]
    with np.errstate(invalid="ignore", over="ignore"):
        p_el = lat_p.astype(np.float32).ravel().take(flat)
        p_el += p_isg.astype(np.float32)[:, None, :]
    p_el[p_el < lim] = np.inf
    return p_el.argmin(axis=2)


# no NaN and no -inf: the rows the arg-min searches by its integer-key passes; each example draws from one
# palette: zeros of both signs and +inf alone (ties of 0.0 with -0.0 as the least sum), or with values whose
# float32 sum overflows to +-inf, denormals and small integers (many ties)
_palettes = st.sampled_from([[0.0, -0.0, np.inf], [0.0, -0.0, 1.0, np.inf, 3e38, -3e38, 1e300],
                             [0.0, -0.0, 1.0, -1.0, 2.5, np.inf, 3e38, -3e38, 1e-45, -1e-45, 7.0, -3.0, 2.0, 3.0]])


@given(st.data())
@settings(max_examples=300, deadline=None)
def test_envelope_argmin_keeps_the_first_minimum_in_rows_without_nan(data):
    """Where no sum can be NaN the search compares integer keys; it keeps numpy's first minimum (ties, -0.0 against
    0.0, all +inf, sums at the charge limit)."""
    n_rows, n_j, k_w, q = (data.draw(st.integers(1, 3)), data.draw(st.integers(1, 4)), data.draw(st.integers(1, 9)),
                           data.draw(st.integers(0, 3)))
    n_lat = (n_j - 1) * q + k_w + data.draw(st.integers(0, 2))
    clean = st.sampled_from(data.draw(_palettes))
    lat_p = _array(data.draw, (n_rows, n_lat), clean)
    k_cnt = np.array(data.draw(st.lists(st.integers(0, k_w), min_size=n_rows, max_size=n_rows)), dtype=np.int64)
    p_isg = np.where(np.arange(k_w)[None, :] < k_cnt[:, None], _array(data.draw, (n_rows, k_w), clean), np.inf)
    base = np.broadcast_to(np.arange(n_j, dtype=np.int64)[None, :] * q, (n_rows, n_j)).copy()
    lim = data.draw(st.sampled_from([-np.inf, -5000.0, -1.0, 0.0, -0.0, 1.0, 2.0, 3.5, 1e-45]))
    want = _full_argmin_numpy(lat_p, p_isg, base, lim)
    lim = float(np.asarray(lim, dtype=np.result_type(np.zeros(1, np.float32), lim)))
    assert np.array_equal(split_kernels.envelope_argmin(lat_p, p_isg, base, k_cnt, lim), want)


def _envelope_numpy(p, rows, m, front, rear, p_req, n_ice, n_isg, p_elec_min_w):
    """split_candidates.three_actuator_envelope as numpy wrote it (before its kernel), with numpy's clip and arg-min."""
    from emsbench.optimal.split_candidates import _TOL_W, _linspace_rows, _machine_power_rows, isg_lattice
    veh, r, n_rows = p.vehicle, p.vehicle.isg_ratio, rows.size
    t_drag, t_max, i_lo, i_hi = front.t_drag, front.t_max, front.i_lo, front.i_hi
    t_ice = _linspace_rows(t_drag, t_max, n_ice)
    if veh.isg is not None:
        q, d_isg, k_min, k_cnt = isg_lattice(t_drag, t_max, i_lo, i_hi, r, n_ice, n_isg)
    else:
        d_ice = (t_max - t_drag) / (n_ice - 1)
        q = np.where(d_ice > 0, 1, 0).astype(np.int64)
        d_isg = np.where(d_ice > 0, d_ice / r, 1.0)
        k_min, k_cnt = np.zeros(n_rows, dtype=np.int64), np.ones(n_rows, dtype=np.int64)
    k_w = int(k_cnt.max())
    n_lat = int((n_ice - 1) * q.max() + k_w)

    def close(t_crank):
        t_e, good = _close_numpy(veh.gearbox, veh.rear, t_crank, rear.w[rows], rear.lo[rows], rear.hi[rows],
                                 rear.p_inertia_w[rows], front.tau_c, p_req, p_req < 0, front.slip, front.w_gb,
                                 front.pj_gb, _TOL_W)
        return rear.power_where(rows, t_e, good), t_e

    base = t_drag + r * k_min * d_isg
    lat_p, lat_t = close(base[:, None] + np.arange(n_lat)[None, :] * (r * d_isg)[:, None])
    kk = np.arange(k_w)
    valid = kk[None, :] < k_cnt[:, None]
    t_isg_grid = np.where(valid, np.clip((k_min[:, None] + kk[None, :]) * d_isg[:, None], i_lo[:, None],
                                         i_hi[:, None]), 0.0)
    if veh.isg is not None:
        p_isg = np.where(valid, _machine_power_rows(veh.isg, front.w_isg, t_isg_grid), np.inf)
    else:
        p_isg = np.where(valid, 0.0, np.inf)
    lat_best_base = np.arange(n_ice, dtype=np.int64)[None, :] * q[:, None]
    best = _full_argmin_numpy(lat_p, p_isg, lat_best_base, p_elec_min_w)
    p_best = np.take_along_axis(lat_p, lat_best_base + best, axis=1) + np.take_along_axis(p_isg, best, axis=1)
    t_isg_best = np.take_along_axis(t_isg_grid, best, axis=1)
    t_e_best = np.take_along_axis(lat_t, lat_best_base + best, axis=1)
    if veh.isg is not None:
        for t_lim in (i_lo, i_hi):
            pe, t_e = close(t_ice + r * t_lim[:, None])
            pe = pe + _machine_power_rows(veh.isg, front.w_isg, t_lim[:, None])
            pe = np.where(pe < p_elec_min_w, np.inf, pe)
            better = pe < p_best
            p_best = np.where(better, pe, p_best)
            t_isg_best = np.where(better, t_lim[:, None], t_isg_best)
            t_e_best = np.where(better, t_e, t_e_best)
    good = np.isfinite(p_best)
    pad = lambda a, fill: np.concatenate((a, np.full((n_rows, 1), fill) if fill is not None else a[:, -1:]), axis=1)  # noqa: E731
    return (pad(t_ice, None), pad(t_isg_best, None), pad(np.where(good, p_best, 0.0), 0.0), pad(t_e_best, None),
            np.concatenate((good, np.zeros((n_rows, 1), dtype=bool)), axis=1))


@pytest.fixture(scope="module")
def envelope_problems():
    """NEDC problems of spa_t8 and of its machines as P0 (a belt: no ISG map), P2 with K0 (the machine alone in
    gear) and without an upstream machine; per problem its ERAD-on in-gear modes and both rear axles."""
    from helpers import make_problem, topology_vehicle

    from emsbench.optimal.split_candidates import RearAxle as _RearAxle
    from emsbench.vehicle import load_builtin_vehicle
    out = []
    for veh in (load_builtin_vehicle("spa_t8"), topology_vehicle("p0", "p4"), topology_vehicle("p2+k0", "p4"),
                topology_vehicle(None, "p4")):
        p = make_problem(veh, "nedc")
        modes = [md.index for md in p.modes if md.gear != 0 and md.erad_on and p.allowed[:, md.index].any()]
        out.append((p, modes, {exact: _RearAxle(p, exact) for exact in (False, True)}))
    return out


@given(st.data())
@settings(max_examples=60, deadline=None)
def test_envelope_kernel_is_the_numpy_envelope(envelope_problems, data):
    """The compiled envelope writes what the numpy envelope returned, for all or a few (numpy's clip loop differs
    with at most two rows) intervals of a mode, other grids and charge limits, with the curves or exact losses."""
    from emsbench.optimal.split_candidates import FrontShafts as _FrontShafts
    from emsbench.optimal.split_candidates import three_actuator_envelope as _three_actuator_envelope
    p, modes, rears = data.draw(st.sampled_from(envelope_problems))
    m = data.draw(st.sampled_from(modes))
    allowed = np.flatnonzero(p.allowed[:, m])
    few = data.draw(st.lists(st.sampled_from(list(allowed)), min_size=1, max_size=3, unique=True))
    rows = allowed if data.draw(st.booleans()) else np.array(sorted(few), dtype=np.int64)
    n_ice, n_isg = data.draw(st.sampled_from([(41, 41), (5, 9), (21, 61), (2, 3)]))
    lim = data.draw(st.sampled_from([-60000.0, -20000.0, -3000.0, 0.0, -1e12]))
    rear = rears[data.draw(st.booleans())]
    front, p_req = _FrontShafts.of(p, m, rows), p.p_req_w[rows, m]
    aux = p.vehicle.aux_power_w
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        want = _envelope_numpy(p, rows, m, front, rear, p_req, n_ice, n_isg, lim)
    shape = (p.n_intervals, p.n_modes, n_ice + 1)
    out = tuple(np.zeros(shape) for _ in range(4)) + (np.zeros(shape, dtype=bool),)
    _three_actuator_envelope(p, rows, m, front, rear, p_req, n_ice, n_isg, lim, aux, out)
    pb, ti, ts, te, ok = (a[rows, m] for a in out)
    t_ice, t_isg, p_elec, t_e, good = want
    assert np.array_equal(ok, good)
    for got, exp in ((pb, aux + np.where(good, p_elec, 0.0)), (ti, t_ice), (ts, t_isg), (te, t_e)):
        assert _same(got, exp)


def _in_gear_numpy(front, md, rear, p_req, n_ice):
    """split_candidates.engine_in_gear_candidates as numpy wrote it (before its kernel): (t_ice, t_isg, machine power, ERAD
    torque or None, feasible), (R, n_ice + 1)."""
    from emsbench.optimal.split_candidates import _TOL_W, _linspace_rows
    veh, rows = front.vehicle, front.rows
    r = veh.isg_ratio
    braking = p_req < 0
    slip, tau_c, w_gb, pj_gb = front.slip, front.tau_c, front.w_gb, front.pj_gb
    t_drag, t_max, i_lo, i_hi = front.t_drag, front.t_max, front.i_lo, front.i_hi
    logic_rear = md.erad_on
    p_front_req = p_req
    if logic_rear:
        # ERAD torque by logic: the front axle gives all it can up to the engine's limit,
        # the ERAD the rest; while braking the ERAD regenerates first
        p_front_cap = np.where(w_gb > 0, front.power((-1,), t_max), 0.0)
        w = rear.w[rows]
        pje = rear.p_inertia_w[rows]
        t_brk = np.where(w > 0, np.maximum(comp.erad_torque_for_rear_power_nm(veh.rear, p_req, w, pje),
                                           rear.lo[rows]), 0.0)
        p_rear_brk = np.where(w > 0, comp.rear_wheel_power_w(veh.rear, t_brk, w, pje), 0.0)
        p_rear = np.where(braking, p_rear_brk, p_req - np.minimum(p_req, p_front_cap))
        t_e_fixed, ok_e = rear.torque_for(rows, p_rear, np.zeros_like(braking))
        p_front_req = p_req - np.where(braking, p_rear_brk, p_rear)
    # gearbox input torque that meets the front demand
    t_crank_req = comp.crank_torque_for_front_power_nm(veh.gearbox, p_front_req, w_gb, tau_c, pj_gb)
    # crank torque that passes no power to the front wheels (its inertia alone)
    t_crank_zero = comp.crank_torque_for_front_power_nm(veh.gearbox, np.zeros_like(p_front_req), w_gb,
                                                        tau_c, pj_gb)
    t_ice = _linspace_rows(t_drag, t_max, n_ice)
    # a slipping launch element passes no negative torque: where the decelerating gearbox
    # input alone pushes more than the (small, positive) demand to the wheels, the element
    # passes nothing and the brakes take the surplus, as while braking
    surplus = slip & ~braking & (t_crank_req < tau_c - 1e-9)
    p_release = np.maximum(-(front.pj_crank + pj_gb), 0.0)
    # extra candidate: ISG idle (engine alone), where the engine can do it
    t_alone = np.clip(np.where(braking, np.maximum(t_crank_req, t_drag), t_crank_req), t_drag, t_max)
    t_alone = np.where(surplus, np.clip(tau_c, t_drag, t_max), t_alone)
    t_ice = np.concatenate((t_ice, t_alone[:, None]), axis=1)
    if veh.isg is not None:
        t_isg_need = (t_crank_req[:, None] - t_ice) / r
        # braking: regenerate as much as the ISG can, the brakes take the rest
        t_isg_brk = np.clip(t_isg_need, i_lo[:, None],
                            np.minimum((t_crank_zero[:, None] - t_ice) / r, i_hi[:, None]))
        t_isg = np.where(braking[:, None], t_isg_brk, t_isg_need)
        t_isg = np.where(slip[:, None] & (braking | surplus)[:, None], (tau_c[:, None] - t_ice) / r, t_isg)
    else:
        t_isg = np.zeros_like(t_ice)
    t_crank = t_ice + r * t_isg
    good = (t_isg >= i_lo[:, None] - 1e-9) & (t_isg <= i_hi[:, None] + 1e-9)
    good &= np.where(slip[:, None], t_crank - tau_c[:, None] >= -1e-9, True)
    pfw = front.power((-1, 1), t_crank)
    pfr = p_front_req[:, None]
    tol = _TOL_W
    good &= np.where(braking[:, None], (pfw >= pfr - tol) & (pfw <= tol),
                     np.where(surplus[:, None],
                              (pfw >= pfr - tol) & (pfw <= pfr + p_release[:, None] + tol),
                              np.abs(pfw - pfr) <= tol + 1e-7 * np.abs(pfr)))
    p_elec = front.isg_power(np.clip(t_isg, i_lo[:, None], i_hi[:, None]))
    t_e_out = None
    if logic_rear:
        good &= ok_e[:, None]
        p_elec = p_elec + rear.power(rows, t_e_fixed)[:, None]
        t_e_out = t_e_fixed[:, None]
    return t_ice, t_isg, p_elec, t_e_out, good


@given(st.data())
@settings(max_examples=60, deadline=None)
def test_in_gear_kernel_is_the_numpy_candidates(envelope_problems, data):
    """The compiled engine-in-gear candidates (scenario 2, or 4 with the ERAD set by logic) are what numpy gave,
    for all or a few intervals of a mode, other grids, with a power-map ISG, a belt-driven one and none."""
    from emsbench.optimal.split_candidates import FrontShafts as _FrontShafts
    from emsbench.optimal.split_candidates import engine_in_gear_candidates as _engine_in_gear_candidates
    p, _, rears = data.draw(st.sampled_from(envelope_problems))
    modes = [md for md in p.modes if md.gear != 0 and p.allowed[:, md.index].any()]
    md = data.draw(st.sampled_from(modes))
    allowed = np.flatnonzero(p.allowed[:, md.index])
    few = data.draw(st.lists(st.sampled_from(list(allowed)), min_size=1, max_size=3, unique=True))
    rows = allowed if data.draw(st.booleans()) else np.array(sorted(few), dtype=np.int64)
    n_ice = data.draw(st.sampled_from([41, 5, 2, 61]))
    rear = rears[data.draw(st.booleans())]
    front, p_req = _FrontShafts.of(p, md.index, rows), p.p_req_w[rows, md.index]
    aux = p.vehicle.aux_power_w
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        t_ice, t_isg, p_elec, t_e, good = _in_gear_numpy(front, md, rear, p_req, n_ice)
    shape = (p.n_intervals, p.n_modes, n_ice + 1)
    out = tuple(np.zeros(shape) for _ in range(4)) + (np.zeros(shape, dtype=bool),)
    _engine_in_gear_candidates(front, md, rear, p_req, n_ice, aux, out)
    pb, ti, ts, te, ok = (a[rows, md.index] for a in out)
    assert np.array_equal(ok, good)
    t_e = np.zeros_like(ti) if t_e is None else np.broadcast_to(t_e, ti.shape)
    for got, exp in ((pb, aux + np.where(good, p_elec, 0.0)), (ti, t_ice), (ts, t_isg), (te, t_e)):
        assert _same(got, exp)


@given(st.data())
@settings(max_examples=200, deadline=None)
def test_in_gear_kernel_on_drawn_shafts(spa_t8, data):
    """The same on drawn shaft states of a few intervals: a slipping launch element with a surplus (the
    decelerating input pushing more than the demand), braking, standstill, signed zeros at the ISG's limits."""
    from types import SimpleNamespace

    from emsbench.optimal.split_candidates import FrontShafts as _FrontShafts
    from emsbench.optimal.split_candidates import engine_in_gear_candidates as _engine_in_gear_candidates
    n_rows = data.draw(st.integers(1, 4))

    def drawn(values):
        return _array(data.draw, (n_rows,), st.sampled_from(values))

    rows = np.arange(n_rows)
    t_drag, t_max = drawn([-30.0, -0.0, 0.0]), drawn([150.0, 0.0, 40.0])
    front = _FrontShafts(spa_t8, rows, drawn([100.0, 300.0]), drawn([0.0, 50.0, 200.0]), drawn([0.0, 150.0, 400.0]),
                         np.array(data.draw(st.lists(st.booleans(), min_size=n_rows, max_size=n_rows))),
                         drawn([-20.0, 0.0, 5.0, 30.0]), drawn([-500.0, 0.0, 300.0, 2000.0]),
                         drawn([-500.0, 0.0, 300.0, -3000.0]), t_drag, np.maximum(t_max, t_drag),
                         drawn([-100.0, -0.0, 0.0, -40.0]), drawn([100.0, 0.0, -0.0, 25.0]))
    p_req = drawn([-5000.0, -0.0, 0.0, 50.0, 3000.0, 1e-4, -1e-4])
    md = SimpleNamespace(index=0, erad_on=False)
    n_ice = data.draw(st.sampled_from([41, 5, 2]))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        t_ice, t_isg, p_elec, _, good = _in_gear_numpy(front, md, None, p_req, n_ice)
    out = tuple(np.zeros((n_rows, 1, n_ice + 1)) for _ in range(4)) + (np.zeros((n_rows, 1, n_ice + 1), dtype=bool),)
    _engine_in_gear_candidates(front, md, None, p_req, n_ice, 150.0, out)
    pb, ti, ts, te, ok = (a[:, 0] for a in out)
    assert np.array_equal(ok, good)
    for got, exp in ((pb, 150.0 + np.where(good, p_elec, 0.0)), (ti, t_ice), (ts, t_isg), (te, np.zeros_like(ti))):
        assert _same(got, exp)


@given(st.data())
@settings(max_examples=100, deadline=None)
def test_engine_fuel_power_is_the_components_formula(spa_t8, data):
    """The fuel map looked up row by row into the table's arrays is ``engine_fuel_rate_gps * lhv`` (drag, zero,
    signed zeros, beyond the map's axes)."""
    eng = spa_t8.engine
    n, k = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 5))
    rows = np.array(sorted(data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True))))
    w = _array(data.draw, (rows.size,), st.sampled_from([0.0, 80.0, 104.7, 250.0, 400.0, 1e4]))
    t = _array(data.draw, (n, 2, k), st.one_of(st.floats(-80.0, 500.0), st.sampled_from([0.0, -0.0, -1e-12, 1e4])))
    lhv = eng.fuel_lhv_jpkg / 1000.0
    out = np.zeros((n, 2, k))
    from emsbench.optimal.split_candidates import fuel_power_w as _fuel_power_w
    _fuel_power_w(eng, w, rows, 1, t, out, lhv)
    assert _same(out[rows, 1], comp.engine_fuel_rate_gps(eng, w[:, None], t[rows, 1]) * lhv)
    assert not out[:, 0].any()
