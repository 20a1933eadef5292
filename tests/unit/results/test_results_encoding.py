"""Results at scale: discrete signals stored as small integers, time series compressed, values exact."""

from __future__ import annotations

import textwrap

import netCDF4
import numpy as np
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from emsbench.executors import SerialExecutor
from emsbench.model.evaluator import evaluate
from emsbench.results import RunResult, build_tree, read_run, write_results, write_run
from emsbench.results.encoding import pack_timeseries, read_flat_netcdf, unpack_timeseries, write_flat_netcdf
from emsbench.results.netcdf import run_file_intact
from emsbench.study import load_study, run_study

DISCRETE = ("mode", "gear", "ice_on", "erad_on")


def _run(problem, decisions, strategy="baseline_cdcs", status=None) -> RunResult:
    ev = evaluate(problem, decisions)
    if status == "failed":
        return RunResult(strategy, "nedc", "cs", "failed", "told to fail")
    return RunResult(strategy, "nedc", "cs", ev.status, ev.message, metrics=ev.metrics,
                     timeseries=ev.timeseries, solve_time_s=0.5,
                     info={"ledger": ev.ledger, "bisection_costate": np.array([2.0, 3.0, 2.5]),
                           "joined_at_interval": np.array([7]), "empty": np.array([])})


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view(np.uint64) if a.dtype == np.float64 else a


def test_run_file_stores_discrete_signals_as_int8_and_compresses_the_rest(tmp_path, nedc_problem, nedc_baseline):
    result = _run(nedc_problem, nedc_baseline)
    path = write_run(result, tmp_path / "one.nc", {"inputs_hash": "abc"})
    ts = result.timeseries
    with netCDF4.Dataset(path) as nc:
        ints = nc.variables["timeseries_int8"]
        assert ints.dtype == np.int8
        assert set(nc.variables["timeseries_int8_name"][:]) == set(DISCRETE)
        floats = nc.variables["timeseries_float64"]
        assert floats.filters()["zlib"] and floats.filters()["shuffle"]
        assert set(nc.variables["timeseries_float64_name"][:]) == {v for v in ts.data_vars if v not in DISCRETE}
    # today's layout stored these as float64 and int64 without compression
    raw_bytes = sum(np.asarray(ts[v].values).astype(np.float64).nbytes for v in ts.data_vars)
    assert path.stat().st_size < 0.45 * raw_bytes, (path.stat().st_size, raw_bytes)
    back, _ = read_run(path)
    for name in ts.data_vars:  # same type as evaluated, bit for bit
        assert back.timeseries[name].dtype == ts[name].dtype, name
        np.testing.assert_array_equal(_bits(back.timeseries[name].values), _bits(ts[name].values), err_msg=name)
    assert back.info["joined_at_interval"].dtype == np.array([7]).dtype
    assert back.info["empty"].size == 0
    plain = xr.open_datatree(path)  # a plain reader opens it
    assert "timeseries_float64" in plain.to_dataset()


def test_results_file_stores_discrete_signals_with_a_fill_value_and_reads_back_exactly(tmp_path, nedc_problem,
                                                                                       nedc_baseline):
    runs = [_run(nedc_problem, nedc_baseline, "a"), _run(nedc_problem, nedc_baseline, "b", status="failed")]
    tree = build_tree(runs, internals=True)
    path = write_results(tree, tmp_path / "results.nc")
    with netCDF4.Dataset(path) as nc:
        group = nc["timeseries"]["nedc"]
        for name in DISCRETE:
            var = group.variables[name]
            assert var.dtype == np.int8 and var.getncattr("_FillValue") == -128, name
            var.set_auto_mask(False)
            raw = var[:]
            assert (raw[1] == -128).all() and (raw[0] >= 0).all()  # the failed run is the fill value
        soc = group.variables["soc"]
        assert soc.dtype == np.float64 and soc.filters()["zlib"] and soc.filters()["shuffle"]
        assert not nc.variables["fuel_g"].filters()["zlib"]  # small: not worth a chunk index
    back = xr.open_datatree(path)
    expect, got = tree["timeseries/nedc"].to_dataset(), back["timeseries/nedc"].to_dataset()
    for name in expect.data_vars:
        x, y = expect[name].values, got[name].values
        if name in DISCRETE:
            assert y.dtype == np.float32  # decoded, NaN where no run
            np.testing.assert_array_equal(y.astype(np.float64), x, err_msg=name)
            assert np.isnan(y[1]).all()
        else:
            assert y.dtype == np.float64
            np.testing.assert_array_equal(_bits(y), _bits(x), err_msg=name)


finite_or_not = hnp.arrays(np.float64, st.integers(1, 300),
                           elements=st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))


@settings(max_examples=40, deadline=None)
@given(floats=finite_or_not, mode=st.lists(st.integers(-127, 127), min_size=1, max_size=300),
       gear=st.lists(st.integers(-2**40, 2**40), min_size=1, max_size=300), flag=st.lists(st.booleans(), min_size=1))
def test_packed_time_series_round_trip_bit_for_bit(tmp_path_factory, floats, mode, gear, flag):
    n = min(floats.size, len(mode), len(gear), len(flag))
    ts = xr.Dataset({"x_w": ("time", floats[:n], {"units": "W", "long_name": "power"}),
                     "mode": ("time", np.array(mode[:n], dtype=np.int64)),
                     "gear": ("time", np.array(gear[:n], dtype=np.int64)),
                     "on": ("time", np.array(flag[:n], dtype=bool))},
                    coords={"time_s": ("time", np.arange(n, dtype=float), {"units": "s"})}, attrs={"dt_s": 1.0})
    path = tmp_path_factory.mktemp("pack") / "t.nc"
    with netCDF4.Dataset(path, "w") as nc:
        write_flat_netcdf(pack_timeseries(ts), nc)
    with netCDF4.Dataset(path) as nc:
        back = unpack_timeseries(read_flat_netcdf(nc))
    assert list(back.data_vars) == list(ts.data_vars)
    for name in ts.variables:
        assert back[name].dtype == ts[name].dtype, name
        np.testing.assert_array_equal(_bits(back[name].values), _bits(ts[name].values), err_msg=name)
        assert back[name].attrs == ts[name].attrs


def test_resume_keeps_intact_compressed_run_files_and_redoes_a_damaged_one(tmp_path):
    speeds = np.concatenate([np.linspace(0, 40, 21), np.full(20, 40.0), np.linspace(40, 0, 20)])
    (tmp_path / "hill.csv").write_text("time_s,speed_kmh\n" + "".join(f"{i},{v:.3f}\n" for i, v in enumerate(speeds)))
    (tmp_path / "s.yaml").write_text(textwrap.dedent("""
        name: small
        strategies: {base: {strategy: baseline_cdcs}}
        cycles: [{path: hill.csv}]
        sweeps: {mode: grid, parameters: {strategy.base.ice_on_power_kw: [10, 20, 30]}}
        outputs: {tables: false, plots: false}
        """))
    study = load_study(tmp_path / "s.yaml")
    first = run_study(study, tmp_path / "out", executor=SerialExecutor(), progress=False)
    before = xr.open_datatree(first.results_path).load()
    files = sorted((tmp_path / "out" / "runs").glob("*.nc"))
    assert len(files) == 3 and all(run_file_intact(f) for f in files)
    again = run_study(study, tmp_path / "out", executor=SerialExecutor(), progress=False, resume=True)
    assert len(again.reused) == 3 and not again.computed
    # damage the compressed time series of one file: it is found and redone
    with netCDF4.Dataset(files[0], "a") as nc:
        var = nc.variables["timeseries_float64"]
        values = var[:]
        values[0, 5] += 1.0
        var[:] = values
    assert not run_file_intact(files[0])
    third = run_study(study, tmp_path / "out", executor=SerialExecutor(), progress=False, resume=True)
    assert len(third.computed) == 1 and len(third.reused) == 2
    after = xr.open_datatree(third.results_path).load()
    for group in ("/", "/timeseries/hill"):
        for name, var in before[group].to_dataset().data_vars.items():
            if name == "solve_time_s":
                continue
            np.testing.assert_array_equal(after[group].to_dataset()[name].values, var.values, err_msg=name)
