"""ddp_ecms (thesis chapter 5): targets met in the evaluator, better than the baseline, split, bisection exits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import make_problem

from emsbench.model.evaluator import evaluate
from emsbench.problem import Problem, Scenario
from emsbench.resolve import make_strategy
from emsbench.vehicle.maps import Map1D

CS_CYCLES = ["nedc", "wltc_class3b", "udds", "hwfet"]


@pytest.fixture(scope="module")
def cs_runs(spa_t8):
    out = {}
    for cyc in CS_CYCLES:
        p = make_problem(spa_t8, cyc, 0.5)
        d = make_strategy("ddp_ecms").solve(p)
        out[cyc] = (p, d, evaluate(p, d))
    return out


@pytest.mark.parametrize("cycle", CS_CYCLES)
def test_charge_sustaining_meets_target_in_the_evaluator(cs_runs, cycle):
    p, d, ev = cs_runs[cycle]
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) <= 1e-3
    # the iteration history is kept, and the costate reported is the one of the last step
    hist = d.info["bisection_costate"]
    assert len(hist) == d.info["bisection_steps"] >= 2
    assert ev.metrics["costate"] == pytest.approx(float(np.mean(d.costate)))


@pytest.mark.parametrize("cycle", CS_CYCLES)
def test_less_fuel_than_the_baseline_at_equal_soc_use(cs_runs, cycle):
    p, d, ev = cs_runs[cycle]
    base = make_strategy("baseline_cdcs").solve(p)
    lam = ev.metrics["costate"]
    ev_b = evaluate(p, base, equivalence_factor=lam)
    ev_d = evaluate(p, d, equivalence_factor=lam)
    assert ev_b.status == "ok"
    assert ev_d.metrics["equivalent_fuel_g"] < ev_b.metrics["equivalent_fuel_g"]


def test_planned_and_evaluated_agree_with_an_soc_independent_battery(spa_t8):
    bat = spa_t8.battery
    flat = lambda v: Map1D(np.array([0.0, 1.0]), np.array([v, v]))  # noqa: E731
    const_bat = dataclasses.replace(bat, ocv_v=flat(340.0), r_discharge_ohm=flat(0.12), r_charge_ohm=flat(0.12))
    veh = dataclasses.replace(spa_t8, battery=const_bat)
    p = make_problem(veh, "nedc", 0.5)
    d = make_strategy("ddp_ecms").solve(p)
    ev = evaluate(p, d)
    assert ev.status == "ok", ev.message
    assert ev.metrics["fuel_g"] == pytest.approx(d.info["planned_fuel_g"], rel=1e-6)
    # with a linear battery (no resistance, no coulombic loss) the planned and evaluated SoC
    # trajectories differ only by their offset
    ideal = dataclasses.replace(const_bat, r_discharge_ohm=flat(1e-9), r_charge_ohm=flat(1e-9),
                                coulombic_efficiency=1.0)
    p0 = make_problem(dataclasses.replace(spa_t8, battery=ideal), "nedc", 0.5)
    d0 = make_strategy("ddp_ecms").solve(p0)
    ev0 = evaluate(p0, d0)
    soc = np.append(ev0.timeseries.soc.values, ev0.metrics["soc_final"])
    # except at the interval where two solutions are joined (its new transition is the evaluator's)
    steps, planned_steps = np.diff(soc), np.diff(d0.planned_soc)
    joined = np.atleast_1d(d0.info.get("joined_at_interval", []))
    keep = np.ones(steps.size, dtype=bool)
    keep[joined[joined >= 0].astype(int)] = False
    np.testing.assert_allclose(steps[keep], planned_steps[keep], atol=1e-12)


def test_solution_split_keeps_soc_in_a_tightened_window(spa_t8, cs_runs):
    """Thesis 7.4: NEDC charge sustaining with a manipulated lower SoC limit."""
    p, d, ev = cs_runs["nedc"]
    soc = ev.timeseries.soc.values
    lo = 0.5 - 0.6 * (0.5 - soc.min())
    p2 = Problem(p.grid, spa_t8, Scenario(0.5, 0.5, soc_min=lo))
    d2 = make_strategy("ddp_ecms").solve(p2)
    ev2 = evaluate(p2, d2)
    assert ev2.status == "ok", ev2.message
    assert ev2.timeseries.soc.values.min() >= lo - 1e-9
    assert len(d2.info["segment_costates"]) > 1
    assert len(d2.info["split_times_s"]) == len(d2.info["segment_costates"]) - 1
    assert abs(ev2.metrics["soc_final"] - 0.5) <= 1e-3
    # constrained: never cheaper than the unconstrained optimum (up to the target tolerance)
    lam = ev.metrics["costate"]
    assert evaluate(p2, d2, equivalence_factor=lam).metrics["equivalent_fuel_g"] >= \
        evaluate(p, d, equivalence_factor=lam).metrics["equivalent_fuel_g"] * (1 - 1e-3)
    # without the split the same window is violated
    d3 = make_strategy("ddp_ecms", {"solution_split": False}).solve(p2)
    assert evaluate(p2, d3).status == "infeasible"


def test_jump_without_join_is_target_missed(cs_runs):
    """NEDC's SoC-costate relation jumps across the target (thesis 8.1)."""
    p, d, ev = cs_runs["nedc"]
    d2 = make_strategy("ddp_ecms", {"mix_at_jump": False}).solve(p)
    ev2 = evaluate(p, d2)
    if d2.status == "ok":
        pytest.skip("no jump across the target on this model version")
    assert ev2.status == "target_missed"
    lo, hi = d2.info["nearest_below_soc_error"], d2.info["nearest_above_soc_error"]
    assert lo < 0 < hi
    assert d2.info["nearest_above_costate"] - d2.info["nearest_below_costate"] < 1e-5
    # the closer of the two is kept
    assert abs(ev2.metrics["soc_final"] - 0.5) == pytest.approx(min(-lo, hi), abs=1e-9)


def test_iteration_limit_is_an_exit(spa_t8):
    p = make_problem(spa_t8, "udds", 0.5)
    d = make_strategy("ddp_ecms", {"max_iterations": 2, "costate_initial": 1.5}).solve(p)
    assert d.status == "target_missed"
    assert d.info["bisection_steps"] == 2
    assert "2 solves" in d.message


def test_planned_matching_meets_the_planned_initial_soc(spa_t8):
    p = make_problem(spa_t8, "wltc_class3b", 0.5)
    d = make_strategy("ddp_ecms", {"match": "planned"}).solve(p)
    assert abs(d.info["planned_soc0"] - 0.5) <= 1e-3


def test_full_depletion_records_planned_and_evaluated(spa_t8):
    from emsbench.cycles import load_builtin_cycle, parse_route, resample
    route = parse_route("wltc_class3b*3", load_builtin_cycle)
    p = Problem(resample(route, 1.0), spa_t8, Scenario(0.95, 0.15))
    d = make_strategy("ddp_ecms").solve(p)
    ev = evaluate(p, d)
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.15) <= 1e-3
    assert ev.timeseries.soc.values.min() >= p.soc_min - 1e-9
    # the thesis's planned xi_0 (battery at the mean SoC) differs from the real initial SoC
    assert "planned_soc0" in d.info and abs(d.info["planned_soc0"] - 0.95) > 1e-4


@pytest.mark.parametrize("opts", [{"min_ice_on_s": 20.0}, {"min_gear_dwell_s": 5.0},
                                  {"min_ice_on_s": 10.0, "min_gear_dwell_s": 4.0}])
def test_driveability_minimums_are_enforced_exactly(spa_t8, cs_runs, opts):
    from emsbench.optimal.ddp import dwell_ok
    p, d0, ev0 = cs_runs["nedc"]
    d = make_strategy("ddp_ecms", opts).solve(p)
    ev = evaluate(p, d, equivalence_factor=ev0.metrics["costate"])
    assert ev.status in ("ok", "target_missed"), ev.message
    a = int(np.ceil(opts.get("min_ice_on_s", 0.0) / p.dt_s))
    g = int(np.ceil(opts.get("min_gear_dwell_s", 0.0) / p.dt_s))
    assert dwell_ok(p.ice_on, p.gear, d.mode, a, g, p.initial_mode)
    # the unconstrained optimum breaks at least one of the minimums, and obeying them costs fuel
    assert not dwell_ok(p.ice_on, p.gear, d0.mode, a, g, p.initial_mode)
    ref = evaluate(p, d0, equivalence_factor=ev0.metrics["costate"])
    assert ev.metrics["equivalent_fuel_g"] >= ref.metrics["equivalent_fuel_g"] * (1 - 1e-3)
