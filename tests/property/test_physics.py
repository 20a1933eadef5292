"""Property tests of the model's invariants (battery, road load, inertia, losses, ledger)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from emsbench.cycles import resample
from emsbench.model.evaluator import evaluate
from emsbench.problem import Problem, Scenario
from emsbench.resolve import make_strategy
from emsbench.testing import cycles as random_cycles
from emsbench.vehicle import components as comp
from emsbench.vehicle.maps import Map1D
from emsbench.vehicle.params import Battery, Chassis, Gearbox

finite = dict(allow_nan=False, allow_infinity=False)


def _battery(u, r_d, r_c, eta):
    c = lambda x: Map1D(np.array([0.0, 1.0]), np.array([x, x]))  # noqa: E731
    return Battery(c(u), c(r_d), c(r_c), 30.0, eta, 1e9, 1e9, 1e9, 1e9, 0.0, 1e9, 0.0, 1.0)


@given(u=st.floats(200, 450), r_d=st.floats(0.01, 1.0), r_c=st.floats(0.01, 1.0),
       eta=st.floats(0.9, 1.0), frac=st.floats(-3.0, 0.999))
def test_battery_current_inverts_power(u, r_d, r_c, eta, frac):
    bat = _battery(u, r_d, r_c, eta)
    p_max = u * u / (4 * r_d)  # maximum power point, eq. 4.30 has no solution beyond
    p = frac * p_max
    i = float(comp.battery_current_a(bat, p, 0.5))
    assert np.isfinite(i)
    r = r_d if p >= 0 else r_c
    assert abs(i) <= u / (2 * r) * (1 + 1e-9) or p < 0
    assert float(comp.battery_terminal_power_w(bat, i, 0.5)) == np.float64(p) or \
        abs(float(comp.battery_terminal_power_w(bat, i, 0.5)) - p) <= 1e-9 * max(abs(p), 1.0)
    # SoC moves against the current
    step = float(comp.soc_step(bat, i, 1.0))
    assert np.sign(step) == -np.sign(i) or abs(i) < 1e-12  # (sub-normal currents underflow to 0)
    # chemical power is never less than the terminal power: the battery creates no energy
    assert float(comp.battery_chemical_power_w(bat, i, 0.5)) >= p - 1e-9 * max(abs(p), 1.0)
    # beyond the maximum power point there is no current
    assert np.isnan(comp.battery_current_a(bat, p_max * 1.001, 0.5))
    lo, hi = comp.battery_power_limits_w(bat, 0.5)
    assert hi <= p_max * (1 + 1e-12)


def _chassis(mass):
    return Chassis(mass, 0.35, 0.3, 2.5, 1.2, 0.009, 0.0002, 5.0)


@given(v1=st.floats(0.1, 60), dv=st.floats(0.01, 20), m=st.floats(500, 4000), dm=st.floats(1, 1000),
       g=st.floats(-0.2, 0.2), dg=st.floats(0.001, 0.1))
def test_road_load_grows_with_speed_mass_and_grade(v1, dv, m, dm, g, dg):
    c, c2 = _chassis(m), _chassis(m + dm)
    f = comp.road_load_force_n(c, v1, g)
    assert comp.road_load_force_n(c, v1 + dv, g) > f
    assert comp.road_load_force_n(c, v1, g + dg) > f
    if g >= 0:
        assert comp.road_load_force_n(c2, v1, g) > f


@given(p_in=st.floats(-2e5, 2e5, **finite), eta=st.floats(0.5, 1.0), spin=st.floats(0, 5),
       w=st.floats(0, 700))
def test_transmissions_create_no_energy(p_in, eta, spin, w):
    gb = Gearbox((1.0,), 1.0, eta, spin, 0.0)
    out = float(comp.gearbox_output_power_w(gb, p_in, w))
    assert p_in - out >= -1e-9 * max(1.0, abs(p_in))
    back = float(comp.gearbox_input_power_w(gb, out, w))
    assert abs(back - p_in) <= 1e-9 * max(1.0, abs(p_in))


@given(data=st.data())
@settings(max_examples=200)
def test_machines_and_engine_create_no_energy(spa_t8, data):
    for machine in (spa_t8.isg, spa_t8.rear.machine):
        w = data.draw(st.floats(0.0, machine.max_speed_radps))
        lo, hi = comp.machine_torque_limits_nm(machine, w)
        t = data.draw(st.floats(float(lo), float(hi)))
        assert float(comp.machine_electrical_power_w(machine, w, t)) >= t * w
    eng = spa_t8.engine
    w = data.draw(st.floats(eng.idle_speed_radps, eng.max_speed_radps))
    lo, hi = comp.engine_torque_limits_nm(eng, w)
    t = data.draw(st.floats(float(lo), float(hi)))
    fuel_power = float(comp.engine_fuel_rate_gps(eng, w, t)) * eng.fuel_lhv_jpkg / 1000
    assert fuel_power >= t * w
    if t > 0:
        assert t * w / fuel_power < 0.45  # a brake efficiency a petrol engine can have


baseline_options = st.fixed_dictionaries({
    "ice_on_power_kw": st.floats(5, 40), "ice_off_power_kw": st.floats(0, 5),
    "ice_on_speed_kmh": st.floats(30, 120), "ice_off_speed_kmh": st.floats(0, 30),
    "ice_min_on_s": st.floats(0, 10), "soc_gain_kw_per_pct": st.floats(0, 10),
    "charge_power_max_kw": st.floats(0, 30), "shift_min_rpm": st.floats(900, 2500),
    "shift_max_load": st.floats(0.3, 1.0)})


@given(cycle=random_cycles(max_samples=40), options=baseline_options,
       soc0=st.floats(0.2, 0.9), socf=st.floats(0.2, 0.9), dt=st.sampled_from([0.5, 1.0, 2.0]))
@settings(max_examples=40)
def test_ledger_closes_for_random_feasible_decisions(spa_t8, cycle, options, soc0, socf, dt):
    problem = Problem(resample(cycle, dt), spa_t8, Scenario(soc0, socf))
    try:
        problem.check_drivable()
        decisions = make_strategy("baseline_cdcs", options).solve(problem)
    except Exception as exc:  # noqa: BLE001 - only our own infeasibility verdicts may end a draw
        from emsbench.errors import InfeasibleError
        assert isinstance(exc, InfeasibleError)
        assume(False)
    ev = evaluate(problem, decisions)
    assume(ev.status == "ok")
    scale = max(ev.ledger["fuel_j"] + abs(ev.ledger["battery_chemical_j"]), 1.0)
    assert abs(ev.ledger["residual_j"]) <= 1e-6 * scale
    for key, value in ev.ledger.items():
        if key.startswith("loss_"):
            assert value >= -1e-9 * scale, key
    ts = ev.timeseries
    assert float(ts.p_brake_w.max()) <= 0
    np.testing.assert_allclose(ts.p_req_w, ts.p_wheel_front_w + ts.p_wheel_rear_w + ts.p_brake_w,
                               atol=1e-3)
