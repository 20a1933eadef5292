"""``global_dp`` with the engine's temperature as a second state (a scenario's ``soak``).

The read-out follows the judge's warm-up exactly (its planned temperature and fuel are the judge's); the plan
is never worse, judged cold, than the warm-blind optimum on the same grid, nor than random feasible decisions;
the boundary SoC does not depend on the temperature; without a soak nothing changes.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from helpers import without_cell_temperature
from hypothesis import given, settings
from hypothesis import strategies as st

import emsbench
from emsbench.errors import InputError
from emsbench.model.evaluator import equivalent_fuel_g, evaluate
from emsbench.optimal import global_dp_thermal as th
from emsbench.optimal.global_dp import _GlobalDP, solve_global
from emsbench.optimal.split import build_split_table
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle
from emsbench.single import build_problem

SOC_POINTS = 201


@pytest.fixture(scope="module")
def prius():
    """The engine's warm-up alone (:func:`helpers.without_cell_temperature`)."""
    return without_cell_temperature("prius_hev")


def _piece(vehicle, cycle, start, length, soak, ambient_c=24.0, window=None):
    """``length`` seconds of ``cycle`` from ``start``, charge sustaining at 0.6, with the soak (in the SoC
    ``window``, default the battery's)."""
    base = build_problem(resolve_cycle(cycle), vehicle, Scenario(0.6, 0.6))
    problem = base.segment(start, start + length, 0.6, 0.6)
    lo, hi = window or (base.soc_min, base.soc_max)
    problem.scenario = Scenario(0.6, 0.6, lo, hi, soak=soak, ambient_c=ambient_c)
    problem.soc_min, problem.soc_max = lo, hi
    return problem


@pytest.fixture(scope="module")
def cold_udds(prius):
    """The first 300 s of UDDS from a cold soak at 24 degC, its table and both optima."""
    problem = _piece(prius, "udds", 0, 300, "cold")
    table = build_split_table(problem)
    warm = solve_global(problem, table, SOC_POINTS)
    cold = solve_global(problem, table, SOC_POINTS, temp_points=21)
    return problem, table, warm, cold


def test_the_read_out_is_the_judges_warm_up(cold_udds):
    """The temperature the plan follows and the fuel it counts are the judge's of its decisions."""
    problem, _, _, cold = cold_udds
    ev = evaluate(problem, cold.decisions)
    planned = cold.decisions.info["planned_engine_temp_c"]
    judged = ev.timeseries["engine_temp_c"].values
    assert np.array_equal(planned[:-1], judged) and planned[-1] == ev.metrics["engine_temp_final_c"]
    assert cold.fuel_g == pytest.approx(ev.metrics["fuel_g"], rel=1e-12)
    assert ev.metrics["cold_fuel_g"] > 1.0  # the cold engine burns more: the test is not on a warm engine
    assert ev.status.value == "ok"


def test_never_worse_than_the_warm_blind_optimum_judged_cold(cold_udds):
    """Same candidates, same SoC grid: planning with the temperature does not lose to planning warm (by more
    than the grid's resolution)."""
    problem, _, warm, cold = cold_udds
    judged_warm = evaluate(problem, warm.decisions).metrics["fuel_g"]
    judged_cold = evaluate(problem, cold.decisions).metrics["fuel_g"]
    assert judged_cold <= judged_warm + _one_step_g(problem, SOC_POINTS)


def test_where_the_temperature_changes_nothing_it_is_the_warm_dp_bit_for_bit(prius):
    """Ambient above the thermostat's full opening and a hot start: the fuel factor is 1 at every reachable
    temperature, every grid temperature's value is the same, and the plan is the warm DP's (its pruned
    candidates cannot be optimal, so keeping them changes nothing)."""
    problem = _piece(prius, "wltc_class3b", 411, 150, "hot", ambient_c=95.0, window=(0.55, 0.65))
    table = build_split_table(problem)
    warm = solve_global(problem, table, SOC_POINTS)
    hot = solve_global(problem, table, SOC_POINTS, temp_points=11)
    assert hot.grid_c[0] == 90.0 and hot.grid_c[-1] > 95.0  # the hot start, the ambient above it
    assert hot.value_g == warm.value_g and hot.fuel_g == warm.fuel_g
    for key in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm"):
        assert np.array_equal(getattr(hot.decisions, key), getattr(warm.decisions, key))


def test_the_boundary_soc_does_not_depend_on_the_temperature(cold_udds):
    """The lowest SoC from which the target is reachable is the same at every grid temperature (the
    candidates' columns take their mode's), and the same as the warm DP's."""
    _, _, warm, cold = cold_udds
    b = cold.boundary_soc  # (N+1, T, M)
    assert np.array_equal(b, np.broadcast_to(b[:, :1, :], b.shape))
    assert np.array_equal(b[:, 0, :], warm.boundary_soc)


def test_a_warmer_engine_is_never_worth_more_fuel(cold_udds):
    """The cost-to-go never rises with the block's temperature (a warmer engine burns less now and later),
    where it is finite."""
    _, _, _, cold = cold_udds
    v = cold.values_g[::25]  # (n, T, S, M)
    fin = np.isfinite(v[:, :-1]) & np.isfinite(v[:, 1:])
    colder, warmer = v[:, :-1][fin], v[:, 1:][fin]
    assert fin.any() and np.all(warmer - colder <= 1e-9 * np.maximum(1.0, np.abs(colder)))


def _one_step_g(problem, points):
    """The fuel [g] worth one SoC grid step at the vehicle's equivalence factor: the grid's resolution."""
    veh = problem.vehicle
    step = (problem.soc_max - problem.soc_min) / (points - 1)
    return equivalent_fuel_g(0.0, 0.6 - step, 0.6, veh, veh.equivalence_factor)


@settings(max_examples=5, deadline=None)
@given(start=st.integers(0, 1600), start_c=st.floats(-10.0, 80.0), warmer_by=st.floats(5.0, 40.0),
       ambient_c=st.floats(-10.0, 35.0))
def test_on_drawn_pieces_of_wltc(prius, start, start_c, warmer_by, ambient_c):
    """150 s of WLTC class 3b in the SoC window [0.55, 0.65]: planning with the temperature is never dearer,
    judged cold, than planning warm on the same grid, and a colder start never lowers the optimum's fuel, each
    within the fuel of one SoC grid step (the grid's resolution: about 0.2 g, the cold start's effect here is
    grams)."""
    fuel = []
    for t0 in (start_c, start_c + warmer_by):
        problem = _piece(prius, "wltc_class3b", start, 150, float(t0), ambient_c, window=(0.55, 0.65))
        tol = _one_step_g(problem, SOC_POINTS)
        table = build_split_table(problem)
        warm = evaluate(problem, solve_global(problem, table, SOC_POINTS).decisions)
        cold = evaluate(problem, solve_global(problem, table, SOC_POINTS, temp_points=21).decisions)
        assert cold.status.value == "ok"
        assert cold.metrics["fuel_g"] <= warm.metrics["fuel_g"] + tol
        fuel.append(cold.metrics["fuel_g"])
    assert fuel[0] >= fuel[1] - tol


@pytest.mark.parametrize("soak", ["hot", 40.0])
def test_the_temperature_grid_spans_what_the_engine_can_reach(prius, soak):
    """From the colder of start and ambient to the hottest run (the most heat in every interval)."""
    problem = _piece(prius, "udds", 0, 200, soak)
    table = build_split_table(problem)
    dp = _GlobalDP(problem, table, SOC_POINTS, 2, prune=False)
    state = th.thermal_state(problem, table, dp.feasible, 7)
    start = problem.scenario.engine_start_c(prius)
    assert state.grid_c[0] == min(start, 24.0) and state.grid_c.size == 7
    sol = solve_global(problem, table, SOC_POINTS, temp_points=7)
    temp = sol.decisions.info["planned_engine_temp_c"]
    assert np.all(temp >= state.grid_c[0] - 1e-9) and np.all(temp <= state.grid_c[-1] + 1e-9)


def test_without_a_soak_the_temperature_grid_changes_nothing(prius):
    """No soak: temperature_points is not used and the decisions are those of the warm DP, bit for bit."""
    tree = {}
    for points in (0, 31):
        tree[points] = emsbench.solve("global_dp", "nedc", vehicle="prius_hev", soc_initial=0.6,
                                      options={"soc_points": 201, "refine": 0, "temperature_points": points})
    a, b = (next(n.ds for n in tree[k].subtree if n.ds is not None and "fuel_rate_gps" in n.ds) for k in (0, 31))
    assert np.array_equal(a["fuel_rate_gps"].values, b["fuel_rate_gps"].values)
    assert np.array_equal(a["soc"].values, b["soc"].values)


def test_bad_temperature_options_are_refused_naming_the_option():
    for points in (1, 2, -1):
        with pytest.raises(InputError, match="temperature_points"):
            make_strategy("global_dp", {"temperature_points": points})


def test_a_grid_that_does_not_fit_is_refused_before_it_is_allocated(prius, monkeypatch):
    monkeypatch.setenv("EMSBENCH_MAX_MEMORY_GIB", "0.05")
    problem = _piece(prius, "udds", 0, 300, "cold")
    table = build_split_table(problem)
    with pytest.raises(InputError, match="temperature points") as exc:
        solve_global(problem, table, SOC_POINTS, temp_points=31)
    assert exc.value.field == "temperature_points"
    solve_global(problem, table, SOC_POINTS, temp_points=0)  # the warm grid fits


def test_the_strategy_keeps_the_better_plan_judged_cold(cold_udds):
    """With a soak global_dp solves with the temperature and warm (on soc_points) and returns the plan the judge
    charges less; its internals carry both costs."""
    problem, _, _, _ = cold_udds
    for soc_points in (101, 401):  # a coarse warm grid loses to the temperature's plan, a fine one may win
        dec = make_strategy("global_dp", {"soc_points": soc_points, "thermal_soc_points": 101, "refine": 0,
                                          "temperature_points": 7}).solve(problem)
        costs = (dec.info["temperature_plan_cost"], dec.info["warm_plan_cost"])
        assert evaluate(problem, dec).metrics["fuel_g"] == min(costs)
        assert dec.info["plans_with_temperature"] == int(costs[0] <= costs[1])
        assert dec.info["soc_points"] == (101 if costs[0] <= costs[1] else soc_points)
        assert dec.message.startswith("kept the ") and f"{min(costs):.3f} g judged cold" in dec.message


def test_at_prices_of_zero_the_plan_with_the_temperature_is_the_unpriced_one(cold_udds):
    """A study's objective with a NOx and a battery price of 0: global_dp's choice between its two plans is by
    fuel alone, so its decisions are those without an objective, bit for bit; a NOx price is charged in its
    choice (the message's costs are fuel plus the tailpipe NOx in fuel)."""
    from emsbench.problem import Objective

    problem, _, _, _ = cold_udds
    options = {"soc_points": 101, "thermal_soc_points": 101, "refine": 0, "temperature_points": 7}
    plain = make_strategy("global_dp", options).solve(problem)
    priced = copy.copy(problem)
    priced.scenario = dataclasses.replace(problem.scenario, objective=Objective(1.8, 0.3, 0.0, "EUR", 0.0))
    zero = make_strategy("global_dp", options).solve(priced)
    for key in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm"):
        assert np.array_equal(getattr(zero, key), getattr(plain, key))
    assert zero.info["temperature_plan_cost"] == plain.info["temperature_plan_cost"]
    priced.scenario = dataclasses.replace(problem.scenario, objective=Objective(1.8, 0.3, 0.0, "EUR", 1.0))
    dear = make_strategy("global_dp", options).solve(priced)
    ev = evaluate(priced, dear)
    weight = priced.scenario.nox_weight_g_per_g(priced.vehicle)
    assert min(dear.info["temperature_plan_cost"], dear.info["warm_plan_cost"]) == pytest.approx(
        ev.metrics["fuel_g"] + weight * ev.metrics["nox_tailpipe_g"], rel=1e-12)
