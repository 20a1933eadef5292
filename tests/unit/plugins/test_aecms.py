"""aecms: real-time adaptive ECMS needs no knowledge of the future route."""

import numpy as np
import pytest
from helpers import make_problem

from emsbench.cycles import load_builtin_cycle, parse_route, resample
from emsbench.model.evaluator import evaluate
from emsbench.problem import Problem, Scenario
from emsbench.resolve import make_strategy


def test_decisions_do_not_depend_on_the_future(spa_t8):
    """Charge sustaining: the first cycle's decisions are the same whatever follows it."""
    short = Problem(resample(load_builtin_cycle("nedc"), 1.0), spa_t8, Scenario(0.5, 0.5))
    long = Problem(resample(parse_route("nedc+udds", load_builtin_cycle), 1.0), spa_t8, Scenario(0.5, 0.5))
    a = make_strategy("aecms").solve(short)
    b = make_strategy("aecms").solve(long)
    n = short.n_intervals
    np.testing.assert_array_equal(a.mode, b.mode[:n])
    np.testing.assert_allclose(a.t_ice_nm, b.t_ice_nm[:n])
    np.testing.assert_allclose(a.costate, b.costate[:n])


@pytest.mark.parametrize("cycle", ["nedc", "wltc_class3b"])
def test_charge_sustaining_holds_soc_and_is_feasible(spa_t8, cycle):
    p = make_problem(spa_t8, cycle, 0.5)
    ev = evaluate(p, make_strategy("aecms").solve(p))
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) < 0.03
    assert ev.timeseries.soc.values.min() > 0.45


def test_blended_reference_follows_distance(spa_t8):
    route = parse_route("wltc_class3b*3", load_builtin_cycle)
    p = Problem(resample(route, 1.0), spa_t8, Scenario(0.95, 0.15))
    d = make_strategy("aecms").solve(p)
    ev = evaluate(p, d)
    assert ev.status == "ok", ev.message
    ref = d.info["soc_reference"][:-1]
    soc = ev.timeseries.soc.values
    assert np.max(np.abs(soc - ref)) < 0.08  # it tracks the falling reference
    assert ev.metrics["soc_final"] < 0.25 and soc.min() >= p.soc_min
