"""``ddp_ecms`` with the engine's temperature as a state of its mode DP (``temperature_points``, a scenario's soak).

From a cold soak at -7 degC on FTP-75 the cold engine burns 20 % more; planning the modes with the block's
temperature must then cost less, judged cold, than planning warm (measured: 0.88 g of equivalent fuel, 0.15 %),
and come within 0.01 % of ``global_dp``'s plan with the temperature (582.163 g, docs/validation/cold-start.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import without_cell_temperature

from emsbench.errors import InputError
from emsbench.model.evaluator import evaluate
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle
from emsbench.single import build_problem


@pytest.fixture(scope="module")
def prius():
    """The engine's warm-up alone (:func:`helpers.without_cell_temperature`)."""
    return without_cell_temperature("prius_hev")


def _judged(problem, options):
    return evaluate(problem, make_strategy("ddp_ecms", options).solve(problem))


def test_planning_the_modes_with_the_temperature_beats_planning_warm_in_the_cold(prius):
    problem = build_problem(resolve_cycle("ftp75"), prius, Scenario(0.6, 0.6, soak="cold", ambient_c=-7.0))
    warm, cold = (_judged(problem, {"temperature_points": pts}) for pts in (0, 31))
    assert warm.ok and cold.ok
    assert cold.metrics["equivalent_fuel_g"] < warm.metrics["equivalent_fuel_g"] - 0.5
    assert cold.metrics["fuel_g"] <= 582.163 * 1.0001  # global_dp with the temperature, judged cold


def test_without_a_soak_the_option_changes_nothing(prius):
    problem = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6))
    a, b = (make_strategy("ddp_ecms", {"temperature_points": pts}).solve(problem) for pts in (0, 31))
    for key in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm"):
        assert np.array_equal(getattr(a, key), getattr(b, key))


def test_bad_combinations_are_refused_naming_the_option(prius):
    for points in (1, 2):
        with pytest.raises(InputError, match="temperature_points"):
            make_strategy("ddp_ecms", {"temperature_points": points})
    problem = build_problem(resolve_cycle("udds"), prius, Scenario(0.6, 0.6, soak="cold", ambient_c=24.0))
    with pytest.raises(InputError, match="dwell times") as exc:
        make_strategy("ddp_ecms", {"temperature_points": 11, "min_ice_on_s": 5.0}).solve(problem)
    assert exc.value.field == "temperature_points"
