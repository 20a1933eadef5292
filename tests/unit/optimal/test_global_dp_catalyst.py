"""``global_dp`` with the catalyst's temperature as its second state (``temperature_state: catalyst``, a NOx price).

From a cold soak the catalyst converts little until it lights off; with the NOx priced through the conversion at
the catalyst's temperature the optimum runs the engine to heat it. Judged cold (fuel plus the priced tailpipe
NOx), that plan must cost less than the one that prices the NOx through the warm catalyst, and its read-out must
follow the judge's catalyst.
"""

from __future__ import annotations

import numpy as np
import pytest

from emsbench.errors import InputError
from emsbench.model.evaluator import evaluate
from emsbench.optimal.global_dp import solve_global
from emsbench.optimal.split import build_split_table
from emsbench.problem import Objective, Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.single import build_problem

NOX = Objective(fuel_price_per_l=1.8, nox_price_per_g=1.0)


@pytest.fixture(scope="module")
def cold_start():
    """The first 300 s of UDDS from a cold soak at 24 degC, NOx at 1 EUR/g (416 g of fuel a gram), its table and
    the plans with the warm catalyst and with the catalyst's temperature, judged."""
    veh = resolve_vehicle("prius_hev")
    full = build_problem(resolve_cycle("udds"), veh, Scenario(0.6, 0.6, soak="cold", ambient_c=24.0, objective=NOX))
    problem = full.segment(0, 300, 0.6, 0.6)
    problem.scenario = full.scenario
    table = build_split_table(problem)
    warm = solve_global(problem, table, 201)
    cat = solve_global(problem, table, 201, temp_points=21, temp_state="catalyst")
    return problem, (warm, evaluate(problem, warm.decisions)), (cat, evaluate(problem, cat.decisions))


def _judged(problem, ev):
    return ev.metrics["fuel_g"] + problem.scenario.nox_weight_g_per_g(problem.vehicle) * ev.metrics["nox_tailpipe_g"]


def test_heating_the_catalyst_costs_less_than_pricing_the_nox_warm(cold_start):
    """Measured: 358.7 g against 406.5 g judged (-12 %), 0.41 g of NOx against 0.55 g; the engine starts at once
    instead of after 20 s."""
    problem, (_, warm), (_, cat) = cold_start
    assert warm.ok and cat.ok
    assert _judged(problem, cat) < 0.92 * _judged(problem, warm)
    assert cat.metrics["nox_tailpipe_g"] < 0.8 * warm.metrics["nox_tailpipe_g"]
    first_on = [int(np.argmax(ev.timeseries["ice_on"].values > 0)) for ev in (warm, cat)]
    assert first_on[1] < first_on[0]


def test_the_read_out_follows_the_judges_catalyst(cold_start):
    _, _, (cat, ev) = cold_start
    planned = cat.decisions.info["planned_catalyst_temp_c"]
    np.testing.assert_allclose(planned[:-1], ev.timeseries["catalyst_temp_c"].values, rtol=0, atol=1e-9)
    assert planned[0] == 24.0 and cat.grid_c[0] == 24.0 and cat.grid_c[-1] > 400.0


def test_without_a_nox_price_the_catalyst_state_is_refused():
    problem = build_problem(resolve_cycle("udds"), resolve_vehicle("prius_hev"),
                            Scenario(0.6, 0.6, soak="cold", ambient_c=24.0))
    with pytest.raises(InputError) as exc:
        make_strategy("global_dp", {"temperature_state": "catalyst"}).solve(problem)
    assert exc.value.field == "temperature_state" and "nox_price_per_g" in str(exc.value)


def test_the_tables_say_the_optimum_minimises_the_priced_cost():
    """Where NOx (or wear) is priced, the gap in fuel can be negative: the table's note says why."""
    import xarray as xr

    from emsbench.results.tables import _priced_note

    priced = xr.Dataset({"nox_cost": ("strategy", [0.5, 0.4]), "wear_cost": ("strategy", [0.0, 0.0])})
    assert "fuel plus priced NOx (total_cost)" in _priced_note(priced)
    assert _priced_note(xr.Dataset({"nox_cost": ("strategy", [0.0, 0.0])})) == ""
    assert "NOx and wear" in _priced_note(priced.assign(wear_cost=("strategy", [0.1, 0.2])))
