"""The cells' temperature (``battery.thermal``, a scenario's ``soak``): the rules by hand, the judge's replay and
heat ledger, the resistance at the start temperature that the optimisers plan with, the wear at the cells'
temperature, nothing changed without the model, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import refusal_of_edited_vehicle
from hypothesis import given, settings
from hypothesis import strategies as st

import emsbench
from emsbench.model import rules
from emsbench.model.evaluator import evaluate
from emsbench.model.heat_rules import (
    battery_conductance_wpk,
    battery_interval,
    lumped_step,
    resistance_temperature_factor,
)
from emsbench.model.powertrain import battery_trajectory, operating_point
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.single import build_problem
from emsbench.vehicle import components as comp
from emsbench.vehicle.loader import builtin_vehicle_path, vehicle_from_tree

DATA = Path(builtin_vehicle_path("prius_hev")).parent


@pytest.fixture(scope="module")
def prius():
    return resolve_vehicle("prius_hev")


def _variant(edit, label):
    tree = yaml.safe_load((DATA / "prius_hev.yaml").read_text())
    edit(tree)
    return vehicle_from_tree(tree, DATA, source=f"prius_hev {label}")


@pytest.fixture(scope="module")
def plan_24c(prius):
    """ddp_ecms's decisions on UDDS from a cold soak at 24 degC."""
    problem = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6, soak="cold", ambient_c=24.0))
    return problem, make_strategy("ddp_ecms").solve(problem)


def test_the_resistance_factor_is_arrhenius_through_the_files_points(prius):
    """At the file's points the factor is the file's; between two, ln f is linear in 1/T; beyond the ends, the end
    segment's law; it falls as the cells warm."""
    th = prius.battery.thermal
    inv_t, ln_f = th.rule_parameters()[4:]
    for t_c, f in zip(th.factor_temperatures_c, th.resistance_factors, strict=True):
        assert resistance_temperature_factor(t_c, inv_t, ln_f) == pytest.approx(f, rel=1e-13)
    # halfway in 1/T between 1 and 26 degC: the geometric mean of their factors
    t_mid = 1.0 / (0.5 / 274.15 + 0.5 / 299.15) - 273.15
    assert resistance_temperature_factor(t_mid, inv_t, ln_f) == pytest.approx(math.sqrt(1.9918 * 0.9740), rel=1e-12)
    # -7 degC: the 1-26 degC segment's activation energy extrapolated
    slope = math.log(0.9740 / 1.9918) / (1 / 299.15 - 1 / 274.15)
    assert resistance_temperature_factor(-7.0, inv_t, ln_f) == pytest.approx(
        1.9918 * math.exp(slope * (1 / 266.15 - 1 / 274.15)), rel=1e-12)
    assert resistance_temperature_factor(25.0, inv_t, ln_f) == pytest.approx(1.0, abs=2e-4)  # the table's
    grid = np.linspace(-10.0, 50.0, 121)
    assert np.all(np.diff([resistance_temperature_factor(t, inv_t, ln_f) for t in grid]) < 0)


def test_the_fan_runs_above_its_temperature_while_driving(prius):
    cell = prius.battery.thermal.rule_parameters()
    assert battery_conductance_wpk(34.9, True, cell) == 6.041
    assert battery_conductance_wpk(35.1, True, cell) == 34.78
    assert battery_conductance_wpk(45.0, False, cell) == 6.041  # key off: still air
    assert battery_interval(40.0, 300.0, 24.0, 1.0, cell) == lumped_step(40.0, 300.0, 24.0, 34.78, 31933.0, 1.0)


def test_the_judge_replays_the_cells_by_hand_and_its_heat_ledger_closes(prius, plan_24c):
    """The first 300 intervals by hand: the battery's state at the interval-start SoC, both resistances times the
    factor at the interval-start temperature, eq. 4.30's current, the loss heating the cells; the heat ledger
    closes and the battery's loss in the energy ledger is the heat."""
    problem, dec = plan_24c
    ev = evaluate(problem, dec)
    assert ev.ok
    table = prius.battery  # the file's resistances (25 degC); the problem's battery is rebased to 24 degC
    cell = table.thermal.rule_parameters()
    op = operating_point(problem, np.arange(problem.n_intervals), dec.mode, dec.t_ice_nm, dec.t_isg_nm,
                         dec.t_erad_nm)
    bt = battery_trajectory(problem, op.mode, op.p_isg_el_w + op.p_erad_el_w)
    assert not np.any(bt.t_sync_s > 0)  # no synchronisation on this car: the terminal energy is p dt
    soc, t_c = 0.6, 24.0
    for i in range(300):
        f = resistance_temperature_factor(t_c, cell[4], cell[5])
        u = float(table.ocv_v(soc))
        r_d, r_c = f * float(table.r_discharge_ohm(soc)), f * float(table.r_charge_ohm(soc))
        p = float(bt.p_base_w[i])
        cur = rules.battery_current_dir(p, u, r_d, r_c)
        q = rules.effective_current_a(cur, table.coulombic_efficiency) * problem.dt_s
        heat = u * q - p * problem.dt_s
        assert heat >= -1e-9
        soc -= q / table.capacity_as
        t_c, _ = lumped_step(t_c, heat / problem.dt_s, 24.0, battery_conductance_wpk(t_c, True, cell), cell[0],
                             problem.dt_s)
        assert bt.soc[i + 1] == pytest.approx(soc, abs=1e-13)
        assert bt.cells.temp_c[i + 1] == pytest.approx(t_c, abs=1e-10)
    led, m = ev.ledger, ev.metrics
    assert abs(led["heat_battery_residual_j"]) <= 1e-9 * led["heat_battery_j"]
    assert led["heat_battery_j"] == pytest.approx(led["loss_battery_j"], rel=1e-12)
    assert abs(led["residual_j"]) <= 1e-6 * led["fuel_j"]
    assert m["battery_temp_initial_c"] == 24.0 and m["battery_temp_final_c"] > 27.0
    np.testing.assert_array_equal(ev.timeseries["battery_temp_c"].values, bt.cells.temp_c[:-1])
    assert ev.timeseries["resistance_factor"].attrs["units"] == "1"


def test_the_optimisers_plan_with_the_resistance_at_the_start_temperature(prius):
    """The problem's battery is the file's with the cells at the soak's temperature (what every optimiser plans
    with); the judge's resistance at any temperature is the file's times its factor either way; a cold pack's
    power limits are tighter."""
    cold = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6, soak="cold", ambient_c=-7.0))
    warm = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6))
    assert warm.vehicle is prius
    th, th0 = cold.vehicle.battery.thermal, prius.battery.thermal
    f7 = resistance_temperature_factor(-7.0, *th0.rule_parameters()[4:])
    assert f7 == pytest.approx(2.576, rel=1e-3)
    np.testing.assert_allclose(cold.vehicle.battery.r_discharge_ohm.y, f7 * prius.battery.r_discharge_ohm.y,
                               rtol=1e-15)
    for t_c in (-7.0, 10.0, 30.0):
        assert f7 * resistance_temperature_factor(t_c, *th.rule_parameters()[4:]) == pytest.approx(
            resistance_temperature_factor(t_c, *th0.rule_parameters()[4:]), rel=1e-13)
    lo_c, hi_c = comp.battery_power_limits_w(cold.vehicle.battery, 0.6)
    lo_w, hi_w = comp.battery_power_limits_w(prius.battery, 0.6)
    assert hi_c < 0.5 * hi_w and lo_c > lo_w  # about 6.0 kW instead of 15.4 kW of discharge


def test_a_factor_of_one_is_the_battery_without_a_temperature(prius, plan_24c):
    """Cells whose resistance does not change with temperature give the SoC of the run without battery.thermal
    (the fixed point over the horizon; here interval by interval)."""
    _, dec = plan_24c
    flat = _variant(lambda t: t["battery"]["thermal"]["resistance_factor"].update(factor=[1.0, 1.0, 1.0]), "flat")
    plain = _variant(lambda t: t["battery"].pop("thermal"), "without battery.thermal")
    runs = [evaluate(build_problem(resolve_cycle("udds"), v, Scenario(0.6, 0.6, soak="cold", ambient_c=24.0)), dec)
            for v in (flat, plain)]
    np.testing.assert_allclose(runs[0].timeseries["soc"].values, runs[1].timeseries["soc"].values, rtol=0, atol=1e-13)
    assert runs[0].metrics["fuel_g"] == runs[1].metrics["fuel_g"]
    assert "battery_temp_c" not in runs[1].timeseries and "heat_battery_j" not in runs[1].ledger


@settings(max_examples=12, deadline=None)
@given(colder=st.floats(-5.0, 28.0), warmer_by=st.floats(0.5, 20.0), ambient_c=st.floats(-10.0, 30.0))
def test_colder_cells_lose_more_and_stay_between_their_bounds(plan_24c, colder, warmer_by, ambient_c):
    """The same decisions from two start temperatures: the colder cells' resistance is higher all the way, so they
    end at a lower SoC with more heat; each stays between the lower of ambient and its start and its start plus
    all its heat over its heat capacity, and its heat ledger closes."""
    base, dec = plan_24c
    out = []
    for t0 in (colder, colder + warmer_by):
        problem = base.segment(0, base.n_intervals, 0.6, 0.6)
        problem.scenario = Scenario(0.6, 0.6, base.soc_min, base.soc_max, soak=float(t0), ambient_c=ambient_c)
        ev = evaluate(problem, dec)
        temp, led = ev.timeseries["battery_temp_c"].values, ev.ledger
        assert np.all(temp >= min(ambient_c, t0) - 1e-9)
        assert np.all(temp <= max(ambient_c, t0) + led["heat_battery_j"] / 31933.0 + 1e-9)
        assert abs(led["heat_battery_residual_j"]) <= 1e-9 * led["heat_battery_j"]
        out.append((ev.metrics["soc_final"], led["heat_battery_j"]))
    (soc_cold, heat_cold), (soc_warm, heat_warm) = out
    assert soc_cold <= soc_warm + 1e-12 and heat_cold >= heat_warm - 1e-6


def test_the_wear_is_the_rules_at_the_cells_temperature(prius, plan_24c):
    """With battery.wear and battery.thermal, each interval wears at its cells' start temperature (Wang et al.'s
    Arrhenius term), not at the wear model's constant 25 degC."""
    _, dec = plan_24c
    worn = _variant(lambda t: t["battery"].update(wear={"model": "wang2011", "temperature_c": 25.0}), "with wear")
    problem = build_problem(resolve_cycle("udds"), worn, Scenario(0.6, 0.6, soak="cold", ambient_c=24.0))
    ev = evaluate(problem, dec)
    loss = ev.timeseries["capacity_loss_pct"].values
    i_eff, temp = ev.timeseries["i_batt_a"].values, ev.timeseries["battery_temp_c"].values
    bat = problem.vehicle.battery
    wear = bat.wear.rule_parameters(bat.capacity_ah)
    for k in np.flatnonzero(np.abs(i_eff) > 1.0)[::97]:
        at = (*wear[:3], temp[k] + 273.15, *wear[4:])
        assert loss[k] == pytest.approx(rules.interval_wear_of_charge_pct(i_eff[k], 1.0, bat.coulombic_efficiency,
                                                                          1.0, at), rel=1e-12)
    at_25 = rules.interval_wear_of_charge_pct
    constant = sum(at_25(i, 1.0, bat.coulombic_efficiency, 1.0, wear) for i in i_eff)
    assert ev.metrics["capacity_loss_pct"] > constant * 1.02  # the cells run warmer than 25 degC for most of UDDS


def test_global_dps_read_out_steps_the_cells_as_the_judge(prius):
    """global_dp's values are those of the pack at its start temperature; its read-out charges each interval the
    resistance of the cells' temperature then, so the SoC it plans is the judge's and ends at the target."""
    problem = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6, soak="cold", ambient_c=15.0))
    dec = make_strategy("global_dp", {"temperature_points": 0, "soc_points": 401, "refine": 0}).solve(problem)
    ev = evaluate(problem, dec)
    assert ev.ok and ev.metrics["battery_temp_final_c"] > 20.0
    judged = np.append(ev.timeseries["soc"].values, ev.metrics["soc_final"])
    np.testing.assert_allclose(dec.planned_soc, judged, rtol=0, atol=1e-9)
    assert 0.6 - 1e-9 <= ev.metrics["soc_final"] <= 0.6 + 0.002


def test_a_car_without_an_engine_model_warms_its_cells_alone(prius):
    """A soak with battery.thermal and no engine.thermal (shev_rex, its LFP pack given prius_hev's cell model as a
    fixture): the judge warms the cells and wears them at their temperature; the engine is warm (no cold fuel)."""
    tree = yaml.safe_load((DATA / "shev_rex.yaml").read_text())
    tree["battery"]["thermal"] = yaml.safe_load((DATA / "prius_hev.yaml").read_text())["battery"]["thermal"]
    car = vehicle_from_tree(tree, DATA, source="shev_rex with prius_hev's battery.thermal")
    assert car.engine.thermal is None and car.battery.wear is not None
    problem = build_problem(resolve_cycle("udds"), car, Scenario(0.5, 0.5, soak="cold", ambient_c=20.0))
    ev = evaluate(problem, make_strategy("ddp_ecms").solve(problem))
    assert ev.ok and "cold_fuel_g" not in ev.metrics and "engine_temp_c" not in ev.timeseries
    assert ev.metrics["battery_temp_initial_c"] == 20.0 and ev.metrics["battery_temp_final_c"] > 20.5
    warm = evaluate(build_problem(resolve_cycle("udds"), car, Scenario(0.5, 0.5)), ev.decisions)
    # the cells warm above the wear model's constant 20 degC: Wang et al.'s Arrhenius term wears them more
    assert ev.metrics["capacity_loss_pct"] > warm.metrics["capacity_loss_pct"]


@pytest.mark.parametrize("edit, key, words", [
    (lambda t: t.update(heat_capacity_jpk=0.0), "battery.thermal.heat_capacity_jpk", "must be a number > 0"),
    (lambda t: t["resistance_factor"].update(factor=[1.9, 1.0, 1.2]), "battery.thermal.resistance_factor.factor[2]",
     "must not rise as the cells warm"),
    (lambda t: t["resistance_factor"].update(temperature_c=[1, 40, 26]),
     "battery.thermal.resistance_factor.temperature_c[2]", "increase strictly"),
    (lambda t: t["resistance_factor"].update(factor=[2.0, 1.0]), "battery.thermal.resistance_factor.factor",
     "one factor per temperature"),
    (lambda t: t["resistance_factor"].update(factor=[2.0, ".nan", 0.7]), "battery.thermal.resistance_factor.factor",
     "number"),
    (lambda t: t["resistance_factor"].update(temperature_c=[-300, 26, 40]),
     "battery.thermal.resistance_factor.temperature_c", "> -273.15"),
    (lambda t: t.update(fan_conductance_wpk=1.0), "battery.thermal.fan_conductance_wpk", "cannot cool less"),
    (lambda t: t.update(max_temperature_c=30.0), "battery.thermal.max_temperature_c", "must hold the fan's"),
    (lambda t: t.update(coolant="air"), "battery.thermal.coolant", "unknown key"),
])
def test_a_bad_cell_model_is_refused_with_file_line_and_key(tmp_path, edit, key, words):
    path, msg = refusal_of_edited_vehicle(tmp_path, "prius_hev", lambda tree: edit(tree["battery"]["thermal"]))
    assert str(path) in msg and key in msg and words in msg and "line" in msg, msg


def test_a_soak_outside_the_cells_range_is_refused(tmp_path):
    study = {"name": "s", "vehicle": "prius_hev", "strategies": {"ddp_ecms": None}, "cycles": ["udds"],
             "scenarios": {"arctic": {"soc_initial": 0.6, "soc_final": 0.6, "soak": "cold", "ambient_c": -20.0}}}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study))
    from emsbench.study import load_study

    with pytest.raises(emsbench.EmsbenchError) as exc:
        load_study(path)
    msg = str(exc.value)
    assert "scenarios.arctic" in msg and "battery's start temperature -20" in msg and "battery.thermal" in msg, msg
