"""baseline_cdcs: feasible everywhere, rule behaviour as documented."""

import numpy as np
import pytest
from helpers import make_problem

from emsbench.cycles import builtin_cycle_names
from emsbench.model.evaluator import evaluate
from emsbench.resolve import make_strategy
from emsbench.testing import check_strategy_class


def test_contract():
    from emsbench.resolve import get_strategy
    check_strategy_class(get_strategy("baseline_cdcs"))


@pytest.mark.parametrize("cycle", builtin_cycle_names())
def test_feasible_charge_sustaining_on_every_builtin_cycle(spa_t8, cycle):
    p = make_problem(spa_t8, cycle, 0.5)
    ev = evaluate(p, make_strategy("baseline_cdcs").solve(p))
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) < 0.03  # it sustains around the target


@pytest.mark.parametrize("cycle", ["udds", "hwfet", "us06"])
def test_feasible_without_erad(p1_vehicle, cycle):
    p = make_problem(p1_vehicle, cycle, 0.5)
    ev = evaluate(p, make_strategy("baseline_cdcs").solve(p))
    assert ev.status == "ok", ev.message


def test_charge_depleting_then_sustaining(spa_t8):
    from emsbench.cycles import load_builtin_cycle, parse_route, resample
    from emsbench.problem import Problem, Scenario
    route = parse_route("wltc_class3b*2", load_builtin_cycle)
    p = Problem(resample(route, 1.0), spa_t8, Scenario(0.95, 0.25))
    d = make_strategy("baseline_cdcs").solve(p)
    ev = evaluate(p, d)
    assert ev.status == "ok", ev.message
    soc = ev.timeseries.soc.values
    ice = ev.timeseries.ice_on.values > 0
    first_start = int(np.argmax(ice))
    # electric driving first: the engine starts only where the ERAD or battery cannot cope
    # (65 kW) or above the electric top speed (125 km/h) ...
    assert soc[first_start] > 0.5
    v_first = ev.timeseries.speed_mps.values[first_start] * 3.6
    assert v_first > 120.0 or ev.timeseries.p_req_w.values[first_start] > 45e3
    # ... then the SoC is held near the sustain level
    assert abs(ev.metrics["soc_final"] - 0.25) < 0.03
    assert soc.min() >= p.soc_min


def test_ice_thresholds_move_engine_use(spa_t8):
    p = make_problem(spa_t8, "udds", 0.5)
    eager = evaluate(p, make_strategy("baseline_cdcs", {"ice_on_power_kw": 5, "ice_on_speed_kmh": 20,
                                                        "ice_off_power_kw": 1, "ice_off_speed_kmh": 5}).solve(p))
    lazy = evaluate(p, make_strategy("baseline_cdcs", {"ice_on_power_kw": 40}).solve(p))
    assert eager.timeseries.ice_on.sum() > lazy.timeseries.ice_on.sum()
