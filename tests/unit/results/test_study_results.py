"""Results of studies: equivalent fuel, per-run files and the strategies' internals."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from emsbench.model.evaluator import evaluate
from emsbench.results import RunResult, build_tree, equivalent_fuel_g, open_results, read_run, write_results, write_run


@pytest.mark.parametrize("lam", [0.0, 2.2, 3.7])
def test_equivalent_fuel_is_the_evaluators(spa_t8, nedc_problem, nedc_baseline, lam):
    ev = evaluate(nedc_problem, nedc_baseline, equivalence_factor=lam)
    m = ev.metrics
    assert abs(m["soc_final"] - m["soc_target"]) > 1e-4  # the correction is not zero here
    got = equivalent_fuel_g(m["fuel_g"], m["soc_final"], m["soc_target"], spa_t8, lam)
    assert got == pytest.approx(m["equivalent_fuel_g"], rel=1e-12, abs=1e-9)


def test_run_files_round_trip_exactly(tmp_path, nedc_problem, nedc_baseline):
    ev = evaluate(nedc_problem, nedc_baseline)
    result = RunResult("baseline_cdcs", "nedc", "cs", ev.status, "a message", metrics=ev.metrics,
                       timeseries=ev.timeseries, solve_time_s=1.25,
                       sweep={"vehicle.battery.capacity_ah": 26.82},
                       info={"ledger": ev.ledger, "bisection_costate": np.array([2.0, 3.0, 2.5]),
                             "iterations": 3, "note": "text"})
    path = write_run(result, tmp_path / "runs" / "one.nc", {"inputs_hash": "abc"})
    back, attrs = read_run(path)
    assert attrs["inputs_hash"] == "abc"
    for name in ("strategy", "cycle", "scenario", "status", "message", "solve_time_s", "sweep"):
        assert getattr(back, name) == getattr(result, name), name
    assert back.metrics == pytest.approx(result.metrics, rel=0, abs=0, nan_ok=True)
    xr.testing.assert_identical(back.timeseries, result.timeseries)
    np.testing.assert_array_equal(back.info["bisection_costate"], [2.0, 3.0, 2.5])
    assert back.info["iterations"] == 3 and back.info["note"] == "text"
    assert back.info["ledger"] == pytest.approx(result.info["ledger"], rel=0, abs=0)


def _result(strategy, scenario, fuel, info):
    return RunResult(strategy, "c1", scenario, "ok", metrics={"fuel_g": fuel, "soc_final": 0.5},
                     info=info)


def test_internals_and_ledger_groups_are_nan_padded(tmp_path):
    runs = [
        _result("a", "s1", 1.0, {"bisection_costate": [2.0, 3.0], "iterations": 2,
                                 "ledger": {"fuel_j": 10.0}}),
        _result("a", "s2", 2.0, {"bisection_costate": [2.0, 2.5, 2.2, 2.3], "iterations": 4}),
        _result("b", "s1", 3.0, {"ledger": {"fuel_j": 30.0, "aux_j": 5.0}}),
        _result("b", "s2", 4.0, {}),
    ]
    tree = build_tree(runs, internals=True)
    path = write_results(tree, tmp_path / "r.nc")
    back = open_results(path)
    inner = back["internals/c1"].to_dataset()
    lam = inner["bisection_costate"]
    assert lam.dims == ("strategy", "scenario", "bisection_costate_index")
    np.testing.assert_array_equal(lam.sel(strategy="a", scenario="s1"), [2.0, 3.0, np.nan, np.nan])
    np.testing.assert_array_equal(lam.sel(strategy="a", scenario="s2"), [2.0, 2.5, 2.2, 2.3])
    assert np.isnan(lam.sel(strategy="b").values).all()
    np.testing.assert_array_equal(inner["iterations"].sel(strategy="a"), [2.0, 4.0])
    ledger = back["ledger"].to_dataset()
    assert ledger["fuel_j"].dims == ("strategy", "cycle", "scenario")
    assert float(ledger["fuel_j"].sel(strategy="b", cycle="c1", scenario="s1")) == 30.0
    assert np.isnan(float(ledger["aux_j"].sel(strategy="a", cycle="c1", scenario="s1")))
    # without internals=True the layout of `emsbench solve` is unchanged
    assert set(build_tree(runs).children) == set()
