"""The plain-float forms used by forward controllers equal the vectorised physics bit for bit."""

from functools import cache

import numpy as np
import oracles as oracle
import pytest
from helpers import topology_vehicle
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.model.powertrain import ScalarBattery
from emsbench.resolve import resolve_vehicle
from emsbench.vehicle import components as comp

VEHICLES = ("spa_t8", "parallel_p1", "p2_phev", "dpm_hev")
finite = {"allow_nan": False, "allow_infinity": False}
vehicle = cache(resolve_vehicle)


def _same(a, b):
    return a == b or (np.isnan(a) and np.isnan(b))


@pytest.mark.parametrize("name", VEHICLES)
@settings(max_examples=100)
@given(soc=st.floats(-0.2, 1.2, **finite), p_w=st.floats(-4e5, 6e5, **finite))
def test_scalar_battery_equals_the_vectorised_battery(name, soc, p_w):
    bat = vehicle(name).battery
    sb = ScalarBattery(bat)
    u, r_d, r_c = sb.state(soc)
    assert (u, r_d, r_c) == (bat.ocv_v(soc), bat.r_discharge_ohm(soc), bat.r_charge_ohm(soc))
    assert sb.power_limits_w(u, r_d, r_c) == tuple(float(x) for x in oracle.battery_power_limits_w(bat, soc))
    cur = sb.current_a(p_w, u, r_d, r_c)
    assert _same(cur, float(oracle.battery_current_a(bat, p_w, soc)))
    if np.isfinite(cur):
        assert sb.soc_step(cur, 1.0) == float(comp.soc_step(bat, cur, 1.0))


def test_scalar_battery_at_the_table_points():
    bat = resolve_vehicle("spa_t8").battery
    sb = ScalarBattery(bat)
    for soc in bat.ocv_v.x.tolist() + bat.r_charge_ohm.x.tolist():
        assert sb.state(soc) == (bat.ocv_v(soc), bat.r_discharge_ohm(soc), bat.r_charge_ohm(soc))


def _machine_maps():
    out = []
    for name in VEHICLES:
        veh = vehicle(name)
        out += [(f"{name}-isg", veh.isg.electrical_power_w)] if veh.isg is not None else []
        out += [(f"{name}-rear", veh.rear.machine.electrical_power_w)] if veh.rear is not None else []
        out.append((f"{name}-fuel", veh.engine.fuel_rate_gps))
    p0 = topology_vehicle("p0", None)  # a belt-driven machine
    out.append(("p0-belt", p0.isg.electrical_power_w))
    return out


@pytest.mark.parametrize("label,table", _machine_maps(), ids=[m[0] for m in _machine_maps()])
@settings(max_examples=100)
@given(fx=st.floats(-0.1, 1.1, **finite), fy=st.floats(-0.1, 1.1, **finite), on_axis=st.booleans())
def test_a_maps_value_at_one_point_equals_its_vectorised_call(label, table, fx, fy, on_axis):
    x_axis = np.asarray(getattr(table, "x", None) if hasattr(table, "x") else table.inner.x)
    y_axis = np.asarray(getattr(table, "y", None) if hasattr(table, "y") else table.inner.y)
    if on_axis:  # exactly on the grid, where the interpolation switches cells
        x = float(x_axis[int(np.clip(fx, 0, 1) * (x_axis.size - 1))])
        y = float(y_axis[int(np.clip(fy, 0, 1) * (y_axis.size - 1))])
    else:
        x = float(x_axis[0] + fx * (x_axis[-1] - x_axis[0]))
        y = float(y_axis[0] + fy * (y_axis[-1] - y_axis[0]))
    assert _same(table.at(x, y), float(table(np.array([x]), np.array([y]))[0]))


@pytest.mark.parametrize("name", VEHICLES)
@settings(max_examples=100, deadline=None)
@given(soc=st.one_of(st.floats(-0.2, 1.2, **finite), st.just(float("nan"))), on_axis=st.integers(-1, 40))
def test_the_compiled_battery_state_is_np_interp(name, soc, on_axis):
    """The compiled battery state (emsbench.model.rules.battery_state, which ScalarBattery and the forward loop call)
    is np.interp of the three curves, also on the table points, outside the axis and at NaN."""
    from emsbench.model import rules
    bat = vehicle(name).battery
    m = rules.battery_model(bat)
    if 0 <= on_axis < m.lens[0]:
        soc = float(m.xs[0, on_axis])
    want = (bat.ocv_v(soc), bat.r_discharge_ohm(soc), bat.r_charge_ohm(soc))
    got = rules.battery_state(m.xs, m.ys, m.slopes, m.lens, m.shared_axis, soc)
    at = rules.battery_at(m, soc)
    assert all(_same(a, b) for a, b in zip(at[:3], want))
    assert all(_same(a, b) for a, b in zip(got, want))
