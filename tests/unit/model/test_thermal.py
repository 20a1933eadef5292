"""The engine's warm-up (``engine.thermal``, a scenario's ``soak``): the rules by hand, the judge's books, the FTP-75
bags, the warm engine unchanged, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import random_feasible_decisions, refusal_of_edited_vehicle
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import emsbench
from emsbench.model.evaluator import evaluate
from emsbench.model.heat_rules import cold_fuel_factor, engine_conductance_wpk, lumped_step
from emsbench.optimal.split import build_split_table
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.single import build_problem
from emsbench.vehicle.loader import builtin_vehicle_path, load_vehicle, vehicle_from_tree

DATA = Path(builtin_vehicle_path("prius_hev")).parent


@pytest.fixture(scope="module")
def prius():
    return resolve_vehicle("prius_hev")


def test_one_interval_of_the_block_by_hand():
    """The exact step against a numerical solution of C dT/dt = Q - G (T - T_amb), and its loss by the heat
    balance."""
    c, q, g, t_amb, t0, dt = 55523.0, 6000.0, 14.06, 24.0, 30.0, 40.0
    # the temperature and the heat lost to ambient, integrated together
    sol = solve_ivp(lambda _, y: [(q - g * (y[0] - t_amb)) / c, g * (y[0] - t_amb)], (0.0, dt), [t0, 0.0],
                    rtol=1e-12, atol=1e-12)
    t_end, lost = lumped_step(t0, q, t_amb, g, c, dt)
    assert t_end == pytest.approx(sol.y[0, -1], rel=1e-10)
    assert lost == pytest.approx(sol.y[1, -1], rel=1e-8)
    assert q * dt == pytest.approx(c * (t_end - t0) + lost, rel=1e-12)


def test_the_cold_fuel_factor_is_fastsims_efficiency_ratio(prius):
    """FASTSim's exponential efficiency coefficient max(min, 1 - exp(-(T - offset)/lag)) of the Prius's file, warm
    (the thermostat open, 90 degC) over cold."""
    th = prius.engine.thermal
    def coefficient(t_c):
        return max(th.efficiency_minimum, 1 - math.exp(-(t_c - th.efficiency_offset_c) / th.efficiency_lag_c))
    for t_c in (-7.0, 24.0, 60.0, 89.0):
        assert cold_fuel_factor(t_c, th.rule_parameters()) == pytest.approx(coefficient(90.0) / coefficient(t_c),
                                                                             rel=1e-14)
    assert cold_fuel_factor(95.0, th.rule_parameters()) == 1.0  # the map is the warm engine's
    # the conductance: h pi L^2/4, times 1 + the radiator's effectiveness with the thermostat open
    closed = th.htc_wpm2k * math.pi * th.convection_length_m ** 2 / 4
    assert engine_conductance_wpk(80.0, th.rule_parameters()) == pytest.approx(closed, rel=1e-14)
    assert engine_conductance_wpk(90.0, th.rule_parameters()) == pytest.approx(closed * (1 + th.radiator_effectiveness),
                                                                               rel=1e-14)


def _judged(vehicle, cycle, soak, strategy="ddp_ecms", ambient_c=24.0):
    problem = build_problem(resolve_cycle(cycle), vehicle, Scenario(0.6, 0.6, soak=soak, ambient_c=ambient_c))
    dec = make_strategy(strategy).solve(problem)
    return problem, dec, evaluate(problem, dec)


def test_the_judge_books_the_warm_up_and_ftp75s_bags(prius):
    _, dec, ev = _judged(prius, "ftp75", "cold")
    m, led, ds = ev.metrics, ev.ledger, ev.timeseries
    assert ev.ok
    # the heat ledger and the energy ledger close (the cold engine's extra fuel is the engine's loss)
    assert abs(led["heat_residual_j"]) <= 1e-9 * led["heat_block_j"]
    assert abs(led["residual_j"]) <= 1e-6 * led["fuel_j"]
    # the same decisions cost more fuel cold than warm (no soak), and their extra is the cold fuel
    warm = evaluate(build_problem(resolve_cycle("ftp75"), prius, Scenario(0.6, 0.6)), dec)
    assert m["fuel_g"] - warm.metrics["fuel_g"] == pytest.approx(m["cold_fuel_g"], rel=1e-9)
    assert m["cold_fuel_g"] > 0
    # the bags: FTP-75's three phases, their fuel the run's, their distances FTP-75's (5.78, 6.21, 5.78 km)
    assert sum(m[f"bag{b}_fuel_g"] for b in (1, 2, 3)) == pytest.approx(m["fuel_g"], rel=1e-12)
    assert [round(m[f"bag{b}_distance_km"], 2) for b in (1, 2, 3)] == [5.78, 6.21, 5.78]
    weighted_l = (0.43 * m["bag1_fuel_g"] + m["bag2_fuel_g"] + 0.57 * m["bag3_fuel_g"]) / 749.0
    km = 0.43 * m["bag1_distance_km"] + m["bag2_distance_km"] + 0.57 * m["bag3_distance_km"]
    assert m["ftp_weighted_l_per_100km"] == pytest.approx(100 * weighted_l / km, rel=1e-12)
    # the cold bag costs more than the hot one on the same trace; a cold start starts at ambient
    assert m["bag1_fuel_g"] > m["bag3_fuel_g"]
    temp = ds["engine_temp_c"].values
    assert temp[0] == 24.0 and np.all(temp >= 24.0 - 1e-9) and m["engine_temp_max_c"] <= 130.0
    # the 10-minute soak cools the engine before bag 3: interval 1369 starts cooler than interval 1368 ends
    assert temp[1369] < temp[1368]


def test_without_a_soak_nothing_changes(prius):
    """A vehicle with engine.thermal and a scenario without soak: the run of the file without the section."""
    tree = yaml.safe_load((DATA / "prius_hev.yaml").read_text())
    del tree["engine"]["thermal"]
    plain = vehicle_from_tree(tree, DATA, source="prius_hev without engine.thermal")
    for vehicle in (prius, plain):
        problem = build_problem(resolve_cycle("udds"), vehicle, Scenario(0.6, 0.6))
        ev = evaluate(problem, make_strategy("ddp_ecms").solve(problem))
        if vehicle is prius:
            ref = ev
    np.testing.assert_array_equal(ref.timeseries["fuel_rate_gps"].values, ev.timeseries["fuel_rate_gps"].values)
    assert ref.metrics == ev.metrics and ref.ledger == ev.ledger
    assert "engine_temp_c" not in ev.timeseries and "cold_fuel_g" not in ev.metrics


@settings(max_examples=15, deadline=None)
@given(start=st.integers(0, 1700), seed=st.integers(0, 2 ** 31 - 1), colder=st.floats(-20.0, 80.0),
       warmer_by=st.floats(0.5, 40.0), ambient_c=st.floats(-20.0, 40.0))
def test_a_colder_engine_never_burns_less_and_stays_in_range(prius, start, seed, colder, warmer_by, ambient_c):
    """Random decisions over 100 s of WLTC: the block's temperature stays between the lower of ambient and its
    start and the model's maximum, its heat ledger closes, and a colder start never lowers the fuel."""
    base = build_problem(resolve_cycle("wltc_class3b"), prius, Scenario(0.6, 0.6)).segment(start, start + 100, 0.6,
                                                                                             0.6)
    table = build_split_table(base)
    dec = random_feasible_decisions(base, table, seed)
    fuel = []
    for t0 in (colder, colder + warmer_by):
        problem = base.segment(0, base.n_intervals, 0.6, 0.6)
        problem.scenario = Scenario(0.6, 0.6, base.soc_min, base.soc_max, soak=float(t0), ambient_c=ambient_c)
        ev = evaluate(problem, dec)
        temp = ev.timeseries["engine_temp_c"].values
        assert np.all(temp >= min(ambient_c, t0) - 1e-9) and ev.metrics["engine_temp_max_c"] <= 130.0
        assert abs(ev.ledger["heat_residual_j"]) <= 1e-9 * max(ev.ledger["heat_block_j"], 1.0)
        fuel.append(ev.metrics["fuel_g"])
    assert fuel[0] >= fuel[1] - 1e-12


@pytest.mark.parametrize("change, key, words", [
    ({"heat_capacity_jpk": -1.0}, "engine.thermal.heat_capacity_jpk", "must be a number > 0"),
    ({"efficiency_minimum": 1.5}, "engine.thermal.efficiency_minimum", "must be a number"),
    ({"thermostat_opens_c": -300.0}, "engine.thermal.thermostat_opens_c", "must be a number > -273.15"),
    ({"efficiency_lag_c": ".nan"}, "engine.thermal.efficiency_lag_c", "number"),
    ({"max_temperature_c": 80.0}, "engine.thermal.max_temperature_c", "above the warm engine's temperature"),
    ({"heat_capacity_jpk": None}, "engine.thermal.heat_capacity_jpk", "missing required key"),
    ({"coolant_l": 5.0}, "engine.thermal.coolant_l", "unknown key"),
])
def test_a_bad_thermal_model_is_refused_with_file_line_and_key(tmp_path, change, key, words):
    def edit(tree):
        for k, v in change.items():
            if v is None:
                del tree["engine"]["thermal"][k]
            else:
                tree["engine"]["thermal"][k] = v

    path, msg = refusal_of_edited_vehicle(tmp_path, "prius_hev", edit)
    assert str(path) in msg and key in msg and words in msg and "line" in msg, msg


@pytest.mark.parametrize("scenario, vehicle, words", [
    ({"soak": "lukewarm"}, "prius_hev", "soak"),
    ({"soak": -300.0}, "prius_hev", "outside the model's range"),
    ({"soak": "cold", "ambient_c": -300.0}, "prius_hev", "ambient_c"),
    ({"soak": "cold"}, "spa_t8", "has no engine.thermal"),
])
def test_a_bad_soak_is_refused_naming_the_key(tmp_path, scenario, vehicle, words):
    study = {"name": "s", "vehicle": vehicle, "strategies": {"ddp_ecms": None}, "cycles": ["udds"],
             "scenarios": {"cold": {"soc_initial": 0.6, "soc_final": 0.6, **scenario}}}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study))
    from emsbench.study import load_study

    with pytest.raises(emsbench.EmsbenchError) as exc:
        load_study(path)
    msg = str(exc.value)
    assert "scenarios.cold" in msg and words in msg, msg


def test_the_tailpipe_is_the_engine_out_less_the_catalysts_conversion(prius):
    """FTP-75 cold: per interval, tailpipe = the ADVISOR engine-out map at the engine's speed and torque x (1 - the
    EX_SI conversion at the catalyst's temperature), by hand from the CSV files; the bags sum to the run."""
    import pandas as pd
    from scipy.interpolate import RegularGridInterpolator

    _, _, ev = _judged(prius, "ftp75", "cold")
    ds, m = ev.timeseries, ev.metrics
    out = pd.read_csv(DATA / "maps" / "engine_prius_FC_PRIUS_JPN_emissions_ORIGINAL.csv", comment="#")
    conv = pd.read_csv(DATA / "maps" / "catalyst_EX_SI_conversion_ORIGINAL.csv", comment="#")
    rpm, nm = np.unique(out.speed_rpm), np.unique(out.torque_Nm)
    temp = ds["catalyst_temp_c"].values
    assert temp[0] == 24.0 and np.all(temp >= 24.0 - 1e-9)
    t_nm = ds["t_ice_nm"].values
    burning = np.flatnonzero((ds["fuel_rate_gps"].values > 0) & (t_nm > 10.0))
    w_rpm = ds["p_ice_w"].values / np.where(t_nm > 10.0, t_nm, np.nan) * 60 / (2 * np.pi)  # the engine's speed
    for sp in ("hc", "co", "nox"):
        tail = ds[f"{sp}_tailpipe_gps"].values
        assert m[f"{sp}_tailpipe_g"] <= m[f"{sp}_engine_out_g"] and np.all(tail >= 0)
        assert sum(m[f"bag{b}_{sp}_tailpipe_g"] for b in (1, 2, 3)) == pytest.approx(m[f"{sp}_tailpipe_g"], rel=1e-12)
        assert m[f"{sp}_tailpipe_gpkm"] == pytest.approx(m[f"{sp}_tailpipe_g"] / m["distance_km"], rel=1e-12)
        table = out.pivot(index="speed_rpm", columns="torque_Nm", values=f"{sp}_g_s").to_numpy()
        look = RegularGridInterpolator((rpm, nm), table)
        for k in (burning[5], burning[len(burning) // 2]):  # warming and warm
            q = (np.clip(w_rpm[k], rpm[0], rpm[-1]), np.clip(t_nm[k], nm[0], nm[-1]))
            by_hand = float(look(np.array([q]))[0]) * (1 - np.interp(temp[k], conv.temperature_C, conv[sp]))
            assert tail[k] == pytest.approx(by_hand, rel=1e-9)


@pytest.mark.parametrize("edit, key, words", [
    ("conversion", "hc", "must not fall as the catalyst warms"),
    ("conversion_high", "co", "must be in [0, 1]"),
    ("engine_out", "nox_g_s", "must be >= 0"),
])
def test_bad_emission_data_is_refused_with_file_line_and_key(tmp_path, edit, key, words):
    maps = tmp_path / "maps"
    maps.mkdir()
    for f in (DATA / "maps").iterdir():
        (maps / f.name).symlink_to(f)
    name = ("catalyst_EX_SI_conversion_ORIGINAL.csv" if edit.startswith("conversion")
            else "engine_prius_FC_PRIUS_JPN_emissions_ORIGINAL.csv")
    lines = (DATA / "maps" / name).read_text().splitlines()
    data = [i for i, line in enumerate(lines) if line[:1].isdigit() or line[:1] == "-"]
    cells = lines[data[-2]].split(",")
    col = {"conversion": 1, "conversion_high": 2, "engine_out": 4}[edit]
    cells[col] = {"conversion": "0.1", "conversion_high": "1.5", "engine_out": "-0.01"}[edit]
    lines[data[-2]] = ",".join(cells)
    (maps / name).unlink()
    (maps / name).write_text("\n".join(lines) + "\n")
    (tmp_path / "car.yaml").write_text((DATA / "prius_hev.yaml").read_text())
    with pytest.raises(emsbench.InputError) as exc:
        load_vehicle(tmp_path / "car.yaml")
    msg = str(exc.value)
    assert name in msg and key in msg and words in msg and "line" in msg, msg


@pytest.mark.parametrize("points, words", [
    (0, "the gap is to the warm optimum"),
    (5, "global_dp keeps the better of its plans with and without the engine's temperature"),
])
def test_a_cold_studys_table_says_how_its_optimum_planned(tmp_path, points, words):
    """With a soak the gap column compares with global_dp: planning warm like the others (temperature_points 0)
    or with the engine's temperature as a state; the table says which."""
    from emsbench.results.tables import summary_table

    study = {"name": "cold", "vehicle": "prius_hev", "cycles": ["nedc"],
             "strategies": {"ddp_ecms": None, "global_dp": {"options": {
                 "soc_points": 201, "refine": 0, "temperature_points": points, "thermal_soc_points": 101}}},
             "scenarios": {"cold": {"soc_initial": 0.6, "soc_final": 0.6, "soak": "cold"}},
             "outputs": {"plots": False, "tables": False, "timeseries": False}}
    tree = emsbench.run_study(study, output=tmp_path / "out", progress=False)
    text = summary_table(tree)
    assert "gap:" in text and words in text, text
