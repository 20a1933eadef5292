"""A study's objective: the prices that make a run's cost, checked up front and reported by the judge."""

from __future__ import annotations

import numpy as np
import pytest

import emsbench
from emsbench.resolve import resolve_vehicle
from emsbench.study import StudyError, load_study
from emsbench.vehicle.components import battery_pack_energy_kwh as pack_energy_kwh

BASE = """name: obj
vehicle: {{name: {vehicle}}}
strategies: [ddp_ecms]
cycles: [udds]
scenarios:
  cs: {{soc_initial: 0.5, soc_final: 0.5}}
outputs: {{plots: false, tables: false}}
"""


def _study(tmp_path, extra: str, vehicle: str = "shev_rex"):
    path = tmp_path / "s.yaml"
    path.write_text(BASE.format(vehicle=vehicle) + extra)
    return path


@pytest.mark.parametrize("extra, key, words", [
    ("objective: {fuel_price_per_l: -1.0}\n", "objective.fuel_price_per_l", "greater than or equal to 0"),
    ("objective: {fuel_price_per_l: .nan}\n", "objective.fuel_price_per_l", "finite"),
    ("objective: {fuel_price_per_l: '1.8'}\n", "objective.fuel_price_per_l", "valid number"),
    ("objective: {fuel_price: 1.8}\n", "objective.fuel_price", "unknown"),
    ("sweeps: {parameters: {objective.wear_price: [1.0, 2.0]}}\n", "sweeps.parameters.objective.wear_price",
     "unknown price 'wear_price'"),
    ("sweeps: {parameters: {objective.battery_price_per_kwh: [100.0, -5.0]}}\n",
     "sweeps.parameters.objective.battery_price_per_kwh[1]", "finite number >= 0"),
])
def test_bad_prices_are_refused_with_the_key(tmp_path, extra, key, words):
    with pytest.raises(StudyError) as exc:
        load_study(_study(tmp_path, extra))
    text = str(exc.value)
    assert key in text and words in text, text


@pytest.mark.parametrize("extra", ["objective: {battery_price_per_kwh: 150.0}\n",
                                   "sweeps: {parameters: {objective.battery_price_per_kwh: [0.0, 150.0]}}\n"])
def test_a_battery_price_needs_a_wear_model(tmp_path, extra):
    with pytest.raises(StudyError, match="has no wear model"):
        load_study(_study(tmp_path, extra, vehicle="prius_hev"))


def test_without_an_objective_the_runs_and_their_hashes_are_as_before(tmp_path):
    """The objective is left out of a run's inputs where the study has none, so resume finds the runs saved
    before it existed (the hash of these inputs, computed by hand)."""
    import hashlib
    import json

    from emsbench import __version__

    study = load_study(_study(tmp_path, ""))
    (task,), _ = study.expand()
    assert "objective" not in task.scenario
    with_objective = load_study(_study(tmp_path, "objective: {fuel_price_per_l: 1.8}\n"))
    (priced,), _ = with_objective.expand()
    assert priced.scenario["objective"] == {"fuel_price_per_l": 1.8, "electricity_price_per_kwh": 0.0,
                                            "battery_price_per_kwh": 0.0, "currency": "EUR"}
    assert priced.inputs_hash != task.inputs_hash
    st = study.strategies[0]
    inputs = {"emsbench": __version__, "strategy": st.strategy, "strategy_version": [st.distribution, st.version],
              "options": st.resolved_options, "cycle": dict(study.cycles[0].spec(), file_sha256=[]),
              "scenario": {"name": "cs", "soc_initial": 0.5, "soc_final": 0.5, "soc_min": None, "soc_max": None,
                           "match_reference": False},
              "vehicle": dict(study.vehicle_spec(), file_sha256=None), "dt_s": 1.0}
    digest = hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode()).hexdigest()
    assert task.inputs_hash == digest


def test_the_judge_prices_fuel_electricity_and_wear(tmp_path):
    study = _study(tmp_path, "objective: {fuel_price_per_l: 1.8, electricity_price_per_kwh: 0.3, "
                             "battery_price_per_kwh: 150.0, currency: EUR}\n")
    run = emsbench.run_study(study, output=tmp_path / "out", executor="serial").to_dataset().squeeze()
    veh = resolve_vehicle("shev_rex")
    fuel = float(run.fuel_g) / 1000 / 0.749 * 1.8
    electricity = float(run.electric_energy_kwh) * 0.3
    # the pack: 21.6 Ah times its mean open-circuit voltage over SoC 0..1, by hand from its table
    soc = np.linspace(0, 1, 100001)
    energy_kwh = 21.6 * np.mean(veh.battery.ocv_v(soc)) / 1000
    assert pack_energy_kwh(veh.battery) == pytest.approx(energy_kwh, rel=1e-6)
    wear = float(run.capacity_loss_pct) / 20.0 * 150.0 * energy_kwh
    assert float(run.fuel_cost) == pytest.approx(fuel, rel=1e-12)
    assert float(run.electricity_cost) == pytest.approx(electricity, rel=1e-12)
    assert float(run.wear_cost) == pytest.approx(wear, rel=1e-5)
    assert float(run.total_cost) == pytest.approx(fuel + electricity + float(run.wear_cost), rel=1e-12)
    assert float(run.wear_cost) > 0


def _solve_priced(vehicle: str, cycle: str, price: float, strategy: str, options=None):
    from emsbench.model.evaluator import evaluate
    from emsbench.problem import Objective, Scenario
    from emsbench.resolve import make_strategy, resolve_cycle
    from emsbench.single import build_problem

    problem = build_problem(resolve_cycle(cycle), resolve_vehicle(vehicle),
                            Scenario(0.5, 0.5, objective=Objective(1.8, 0.3, price)))
    dec = make_strategy(strategy, options).solve(problem)
    return dec, evaluate(problem, dec)


@pytest.mark.parametrize("strategy", ["ddp_ecms", "ecms", "aecms", "global_dp"])
def test_at_zero_battery_price_the_decisions_are_todays(strategy):
    """An objective without a battery price changes no decision: bit for bit those without an objective."""
    from emsbench.model.evaluator import evaluate
    from emsbench.problem import Scenario
    from emsbench.resolve import make_strategy, resolve_cycle
    from emsbench.single import build_problem

    plain = build_problem(resolve_cycle("nedc"), resolve_vehicle("shev_rex"), Scenario(0.5, 0.5))
    ref = make_strategy(strategy).solve(plain)
    priced, ev = _solve_priced("shev_rex", "nedc", 0.0, strategy)
    for field in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm"):
        np.testing.assert_array_equal(getattr(priced, field), getattr(ref, field))
    assert ev.metrics["fuel_g"] == evaluate(plain, ref).metrics["fuel_g"]


def test_a_battery_price_trades_fuel_for_less_wear_and_ddp_ecms_stays_near_the_optimum():
    """The optimisers minimise fuel plus wear: a higher battery price, less capacity loss for more fuel; at each
    price ddp_ecms's total cost within 0.5 % of global_dp's (UDDS, the series car, 2001 SoC points)."""
    loss, fuel = [], []
    for price in (0.0, 1500.0, 6000.0):
        _, ddp = _solve_priced("shev_rex", "udds", price, "ddp_ecms")
        _, opt = _solve_priced("shev_rex", "udds", price, "global_dp", {"soc_points": 2001})
        assert ddp.ok and opt.ok
        assert abs(ddp.metrics["total_cost"] / opt.metrics["total_cost"] - 1.0) <= 0.005
        loss.append(opt.metrics["capacity_loss_pct"])
        fuel.append(opt.metrics["fuel_g"])
    assert loss[0] > loss[1] > loss[2] and fuel[0] < fuel[1] < fuel[2], (loss, fuel)


def test_a_battery_price_needs_a_fuel_price(tmp_path):
    with pytest.raises(StudyError, match="fuel_price_per_l must be above 0"):
        load_study(_study(tmp_path, "objective: {battery_price_per_kwh: 150.0}\n"))


@pytest.mark.parametrize("extra, vehicle, key, words", [
    ("objective: {fuel_price_per_l: 1.8, nox_price_per_g: 0.1}\n", "shev_rex", "objective.nox_price_per_g",
     "no engine.emissions"),
    ("objective: {fuel_price_per_l: 1.8, nox_price_per_g: 0.1}\n", "prius_hev", "scenarios.cs.soak",
     "needs a soak"),
    ("objective: {fuel_price_per_l: 1.8}\nsweeps: {parameters: {objective.nox_price_per_g: [0.0, 0.1]}}\n",
     "prius_hev", "scenarios.cs.soak", "needs a soak"),
    ("objective: {nox_price_per_g: 0.1}\n", "prius_hev", "objective.fuel_price_per_l", "must be above 0"),
    ("objective: {fuel_price_per_l: 1.8, nox_price_per_g: -0.1}\n", "prius_hev", "objective.nox_price_per_g",
     "greater than or equal to 0"),
])
def test_a_nox_price_needs_emissions_a_soak_and_a_fuel_price(tmp_path, extra, vehicle, key, words):
    with pytest.raises(StudyError) as exc:
        load_study(_study(tmp_path, extra, vehicle=vehicle))
    assert key in str(exc.value) and words in str(exc.value), str(exc.value)


def _solve_nox_priced(price: float, strategy: str):
    from emsbench.model.evaluator import evaluate
    from emsbench.problem import Objective, Scenario
    from emsbench.resolve import make_strategy, resolve_cycle
    from emsbench.single import build_problem

    problem = build_problem(resolve_cycle("udds"), resolve_vehicle("prius_hev"),
                            Scenario(0.6, 0.6, objective=Objective(1.8, 0.3, 0.0, "EUR", price), soak="cold",
                                     ambient_c=24.0))
    dec = make_strategy(strategy, _QUICK.get(strategy)).solve(problem)
    return dec, evaluate(problem, dec)


#: a coarse optimum: the test compares the optimum with itself at other prices (planning warm: the engine's
#: temperature as a state is tested in tests/unit/optimal/test_global_dp_thermal.py, with a NOx price there too)
_QUICK = {"global_dp": {"soc_points": 501, "refine": 0, "temperature_points": 0}}


@pytest.mark.parametrize("strategy", ["ddp_ecms", "global_dp"])
def test_a_nox_price_trades_fuel_for_less_nox_and_at_zero_changes_nothing(strategy):
    """At a NOx price of 0 the decisions are those without an objective (bit for bit); a higher price, less
    tailpipe NOx for more fuel; the run's cost carries the NOx at its price."""
    from emsbench.model.evaluator import evaluate
    from emsbench.problem import Scenario
    from emsbench.resolve import make_strategy, resolve_cycle
    from emsbench.single import build_problem

    plain = build_problem(resolve_cycle("udds"), resolve_vehicle("prius_hev"),
                          Scenario(0.6, 0.6, soak="cold", ambient_c=24.0))
    ref = make_strategy(strategy, _QUICK.get(strategy)).solve(plain)
    zero, at_zero = _solve_nox_priced(0.0, strategy)
    for field in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm"):
        np.testing.assert_array_equal(getattr(zero, field), getattr(ref, field))
    runs = [at_zero, _solve_nox_priced(1.0, strategy)[1]]
    nox = [ev.metrics["nox_tailpipe_g"] for ev in runs]
    fuel = [ev.metrics["fuel_g"] for ev in runs]
    assert nox[1] < 0.9 * nox[0] and fuel[1] > fuel[0], (nox, fuel)
    assert runs[1].metrics["nox_cost"] == pytest.approx(nox[1] * 1.0, rel=1e-12)
    m = runs[1].metrics
    assert m["total_cost"] == pytest.approx(m["fuel_cost"] + m["electricity_cost"] + m["wear_cost"] + m["nox_cost"],
                                            rel=1e-12)
    assert evaluate(plain, ref).metrics["fuel_g"] == runs[0].metrics["fuel_g"]
