"""Topologies as data: machine positions P0-P4, the clutch K0, DPM's engine and machine models."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import REPO_ROOT, make_problem, topology_vehicle

from emsbench.cycles import Cycle, load_builtin_cycle, resample
from emsbench.errors import InputError
from emsbench.model.evaluator import evaluate
from emsbench.model.powertrain import operating_point
from emsbench.optimal.split import build_split_table
from emsbench.problem import Problem, Scenario
from emsbench.resolve import make_strategy
from emsbench.vehicle import builtin_vehicle_path, load_builtin_vehicle, read_vehicle_tree, vehicle_from_tree
from emsbench.vehicle import components as comp
from emsbench.vehicle.modes import operating_modes


def _tree(name="spa_t8"):
    path = builtin_vehicle_path(name)
    tree, _ = read_vehicle_tree(path)
    return tree, path.parent


@pytest.fixture(scope="module")
def dpm():
    return load_builtin_vehicle("dpm_hev")


@pytest.fixture(scope="module")
def p2():
    return load_builtin_vehicle("p2_phev")


# ------------------------------------------------------------------ shipped vehicles and their modes

@pytest.mark.parametrize("name, topology, n_modes", [
    ("spa_t8", "P1+P4", 20), ("parallel_p1", "P1", 8), ("p2_phev", "P2 (K0)", 14), ("dpm_hev", "P2 (K0)", 12)])
def test_shipped_topologies_and_mode_counts(name, topology, n_modes):
    veh = load_builtin_vehicle(name)
    assert veh.topology == topology
    assert len(operating_modes(veh)) == n_modes


def test_p2_with_k0_drives_electrically_in_every_gear(p2):
    modes = operating_modes(p2)
    electric = [m for m in modes if not m.ice_on and m.gear > 0]
    assert [m.gear for m in electric] == [1, 2, 3, 4, 5, 6]
    # the thesis's order first (engine on in gears 0..n), key off last
    assert [m.ice_on for m in modes[:7]] == [True] * 7 and not modes[-1].ice_on and modes[-1].gear == 0


def test_p2_without_k0_has_no_electric_gear_modes():
    veh = topology_vehicle("p2", None)
    assert not any(not m.ice_on and m.gear > 0 for m in operating_modes(veh))


def test_a_downstream_machine_without_clutch_always_turns():
    veh = topology_vehicle("p1", "p3")
    modes = operating_modes(veh)
    assert all(m.erad_on for m in modes)
    assert veh.rear.reduction_ratio == pytest.approx(10.0)  # spa_t8's ERAD ratio, as P3 over the final drive


# ------------------------------------------------------------------ strict loader

@pytest.mark.parametrize("edit, message", [
    (lambda t: t.update(p2=t["isg"]), "at most one electric machine upstream of the gearbox"),
    (lambda t: t.update(p1=t["isg"]), "'p1' and 'isg' both describe the P1 machine"),
    (lambda t: t.update(k0_clutch=True), "the clutch K0 separates the engine from a P2 machine"),
    (lambda t: (t.pop("isg"), t.pop("rear")), "needs at least one electric machine"),
    (lambda t: t["rear"].pop("sync_efficiency"), "missing required key 'sync_efficiency'"),
    (lambda t: t.update(p3={k: v for k, v in t["rear"].items() if not k.startswith("reduction")}
                            | {"ratio": 3.0, "efficiency": 0.97}),
     "at most one electric machine downstream of the gearbox"),
    (lambda t: t["engine"].update(efficiency_over_speed={"file": "x.csv", "speed_rpm": "a", "efficiency": "b"}),
     "give exactly one of 'fuel_map', 'efficiency_curve' or 'efficiency_over_speed'"),
])
def test_impossible_combinations_are_refused(edit, message):
    tree, base = _tree()
    edit(tree)
    with pytest.raises(InputError, match=message):
        vehicle_from_tree(tree, base)


def test_efficiency_table_must_start_at_zero_torque(tmp_path):
    tree, base = _tree("dpm_hev")
    src = (base / tree["p2"]["efficiency_table"]["file"]).read_text()
    lines = [ln for ln in src.splitlines() if ln.startswith("#") or ",0," not in ln]
    (tmp_path / "eff.csv").write_text("\n".join(lines) + "\n")
    tree["p2"]["efficiency_table"]["file"] = str(tmp_path / "eff.csv")
    with pytest.raises(InputError, match="must start at 0"):
        vehicle_from_tree(tree, base)


# ------------------------------------------------------------------ DPM's models, from PARAMETERS.md's numbers

def _dpm_interp(w, xs, ys, hold):
    """DPM's 1-D rules: linear, extrapolated (or held constant outside)."""
    if hold:
        return float(np.interp(w, xs, ys))
    i = 0 if w < xs[0] else (len(xs) - 2 if w > xs[-1] else int(np.searchsorted(xs, w, side="right") - 1))
    i = min(i, len(xs) - 2)
    return ys[i] + (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]) * (w - xs[i])


WE = [112, 168, 224, 280, 336, 392, 447, 503]
TE0 = [22.24, 22.24, 22.47, 23.37, 24.65, 27.27, 29.85, 29.77]
ETA = [0.423, 0.420, 0.446, 0.445, 0.446, 0.445, 0.440, 0.423]
TMAX = [129, 163, 190, 194, 197, 199, 198, 196]


@pytest.mark.parametrize("w", [100.0, 105.0, 300.0, 447.0, 550.0, 600.0])
def test_dpm_engine_fuel_and_full_load(dpm, w):
    drag = _dpm_interp(w, WE, TE0, hold=True)
    eta = _dpm_interp(w, WE, ETA, hold=False)
    t_max_ind = _dpm_interp(w, WE, TMAX, hold=False)
    lo, hi = comp.engine_torque_limits_nm(dpm.engine, w)
    assert float(lo) == pytest.approx(-drag, rel=1e-12)
    assert float(hi) == pytest.approx(t_max_ind - drag, rel=1e-9)  # indicated limit = brake + drag
    for t in (-drag, -0.5 * drag, 0.0, 40.0, float(hi)):
        expected = max(t + drag, 0.0) * w / eta / 42.5e6 * 1000.0
        assert float(comp.engine_fuel_rate_gps(dpm.engine, w, t)) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_dpm_machine_from_its_efficiency_table(dpm):
    m = dpm.isg
    # w = 125 rad/s, |T| = 45 Nm: rows 100 and 150 rad/s, columns 40 and 50 Nm of the table: 81 81 / 85 85 %
    eta = 0.5 * (0.81 + 0.85)
    assert float(comp.machine_electrical_power_w(m, 125.0, 45.0)) == pytest.approx(45 * 125 / eta, rel=1e-12)
    assert float(comp.machine_electrical_power_w(m, 125.0, -45.0)) == pytest.approx(-45 * 125 * eta, rel=1e-12)
    lo, hi = comp.machine_torque_limits_nm(m, 175.0)
    assert (float(lo), float(hi)) == pytest.approx((-107.5, 107.5))


def test_dpm_battery_and_road_load(dpm):
    bat = dpm.battery
    assert bat.charge_current_max_a * bat.coulombic_efficiency == pytest.approx(125.0)
    f = comp.road_load_force_n(dpm.chassis, np.array([0.0, 10.0]))
    assert f == pytest.approx([0.0, 144.0 + 0.48 * 100.0])


def test_belt_driven_machine_folds_the_belt_into_its_map():
    veh = topology_vehicle("p0", None)
    inner = load_builtin_vehicle("spa_t8").isg
    w, eta = 300.0, 0.95
    assert float(comp.machine_electrical_power_w(veh.isg, w, 40.0)) == pytest.approx(
        float(comp.machine_electrical_power_w(inner, w, 40.0 / eta)), rel=1e-12)
    assert float(comp.machine_electrical_power_w(veh.isg, w, -40.0)) == pytest.approx(
        float(comp.machine_electrical_power_w(inner, w, -40.0 * eta)), rel=1e-12)
    assert float(veh.isg.max_torque_nm(w)) == pytest.approx(eta * float(inner.max_torque_nm(w)))
    assert veh.isg_ratio == 1.6


# ------------------------------------------------------------------ K0 open: the engine stands still

def test_k0_open_modes_carry_no_engine_speed_inertia_or_fuel(p2):
    p = make_problem(p2, "udds")
    ev = np.flatnonzero(p.electric_gear)
    assert ev.size == 6
    assert np.all(p.omega_crank_radps[:, ev] == 0.0)
    # the crank side's inertia power is the P2 rotor's alone, at the gearbox input speed
    wb = p.omega_gbin_boundary_radps[:, ev]
    rotor = 0.5 * p2.isg.inertia_kgm2 * np.diff(wb ** 2, axis=0) / p.dt_s
    np.testing.assert_allclose(p.p_inertia_crank_w[:, ev], rotor, rtol=1e-12, atol=1e-9)
    table = build_split_table(p)
    assert np.all(table.p_fuel_w[:, ev] == 0.0) and np.all(table.t_ice_nm[:, ev] == 0.0)
    # an engine torque in such a mode is refused by the shared physics
    i = int(np.argmax(p.allowed[:, ev[2]] & (p.speed_mps > 5)))
    op = operating_point(p, [i], [ev[2]], [10.0], [0.0], [0.0])
    assert not op.feasible()[0]


def test_engine_start_from_electric_driving_charges_the_engine_from_rest(p2):
    p = make_problem(p2, "udds")
    ev_g3 = p.mode_index(False, False, 3)
    ice_g3 = p.mode_index(True, False, 3)
    k = int(np.argmax(p.allowed[:, ev_g3] & p.allowed[:, ice_g3] & (p.speed_mps > 8)))
    crank, gbin = p.shaft_energy_change_j(k, ev_g3, ice_g3)
    w = p.omega_gbin_boundary_radps[k, ice_g3]
    assert float(crank) == pytest.approx(0.5 * p2.engine.inertia_kgm2 * w ** 2, rel=1e-12)  # the rotor kept its speed
    assert float(gbin) == 0.0


# ------------------------------------------------------------------ the thesis's cars keep their results

def _segment():
    c = load_builtin_cycle("nedc")
    k = (c.time_s >= 780) & (c.time_s <= 1180)
    return Cycle(name="nedc_eud", time_s=c.time_s[k] - c.time_s[k][0], speed_mps=c.speed_mps[k])


@pytest.mark.parametrize("vehicle_name", ["spa_t8", "parallel_p1"])
def test_p1_and_p1_p4_cars_keep_their_results(vehicle_name):
    """Figures computed before the topology generalisation (tests/data/make_topology_reference.py)."""
    ref = json.loads((REPO_ROOT / "tests" / "data" / "topology_reference.json").read_text())[vehicle_name]
    veh = load_builtin_vehicle(vehicle_name)
    p = Problem(resample(_segment(), 1.0), veh, Scenario(0.5, 0.5))
    assert p.n_modes == ref["n_modes"]
    for strat in ("ddp_ecms", "baseline_cdcs", "ecms", "global_dp"):
        dec = make_strategy(strat, {"soc_points": 201} if strat == "global_dp" else {}).solve(p)
        ev = evaluate(p, dec)
        assert ev.status == ref[strat]["status"]
        assert ev.metrics["fuel_g"] == pytest.approx(float(ref[strat]["fuel_g"]), rel=1e-9), strat
        assert ev.metrics["soc_final"] == pytest.approx(float(ref[strat]["soc_final"]), abs=1e-10), strat


def test_p1_car_speeds_do_not_depend_on_the_section_name():
    """``p1``/``p4`` are the same machines as the thesis's ``isg``/``rear``."""
    tree, base = _tree()
    tree["p1"], tree["p4"] = tree.pop("isg"), tree.pop("rear")
    a = make_problem(vehicle_from_tree(tree, base), "nedc")
    b = make_problem(load_builtin_vehicle("spa_t8"), "nedc")
    for name in ("p_req_w", "omega_isg_radps", "p_inertia_crank_w", "transition_fuel_g", "allowed"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
