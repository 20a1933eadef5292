"""End to end: `emsbench solve` writes results.nc in the schema of docs/developer/design.md (Results)."""

import subprocess
import sys

import numpy as np
import xarray as xr

from emsbench.model.evaluator import TIMESERIES_VARIABLES
from emsbench.results import METRIC_VARIABLES


def test_solve_writes_netcdf_schema(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "emsbench", "solve", "--strategy", "baseline_cdcs",
                           "--cycle", "nedc", "-o", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "fuel [g]" in proc.stdout and "baseline_cdcs" in proc.stdout
    tree = xr.open_datatree(out / "results.nc")
    root = tree.to_dataset()
    for name in METRIC_VARIABLES:
        assert root[name].dims == ("strategy", "cycle", "scenario"), name
        assert "units" in root[name].attrs and root[name].attrs["long_name"]
    assert str(root["status"].values.item()) == "ok"
    for key in ("dt_s", "battery_capacity_ah", "vehicle_parameters", "vehicle_topology", "emsbench_version",
                "strategy_options"):
        assert key in root.attrs
    ts = tree["timeseries/nedc"].to_dataset()
    for name in TIMESERIES_VARIABLES:
        assert ts[name].dims == ("strategy", "scenario", "time"), name
        assert ts[name].attrs["units"] is not None
    # the identities can be checked from the file alone
    dt, q = root.attrs["dt_s"], root.attrs["battery_capacity_ah"] * 3600
    s = ts.isel(strategy=0, scenario=0)
    fuel = float(root["fuel_g"].values.item())
    assert abs(float(s.fuel_rate_gps.sum()) * dt - fuel) < 1e-9 * fuel
    soc = np.append(s.soc.values, float(root["soc_final"].values.item()))
    np.testing.assert_allclose(np.diff(soc), -s.i_batt_a.values * dt / q, atol=1e-12)
    np.testing.assert_allclose(s.p_req_w, s.p_wheel_front_w + s.p_wheel_rear_w + s.p_brake_w, atol=1e-3)


def test_round_trip_is_identical(tmp_path):
    from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
    from emsbench.results import open_results, write_results
    from emsbench.single import run_solve
    outcome = run_solve(make_strategy("baseline_cdcs"), resolve_cycle("udds"), resolve_vehicle("spa_t8"),
                        0.4, 0.4, 1.0, tmp_path)
    tree = open_results(outcome.path)
    path2 = write_results(tree, tmp_path / "again.nc")
    again = open_results(path2)
    assert tree.identical(again)


def test_infeasible_cycle_is_one_line_exit_2(tmp_path):
    csv = tmp_path / "rocket.csv"
    csv.write_text("time_s,speed_kmh\n0,0\n1,60\n2,120\n3,120\n")
    proc = subprocess.run([sys.executable, "-m", "emsbench", "solve", "--strategy", "baseline_cdcs",
                           "--cycle", str(csv), "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "interval 0" in proc.stderr and "kW" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_solve_poses_dpm_problems_with_a_soc_window(tmp_path):
    """DPM's own problem on its P2 example: both optimisers meet the target within 0.1 % SoC and keep the window."""
    from emsbench.cli import main
    runs = [("global_dp", "jp1015_dpm"), ("ddp_ecms", "jp1015_dpm"), ("ddp_ecms", "nedc_manual_qss")]
    fuel = {}
    for strategy, cycle in runs:
        out = tmp_path / f"{strategy}_{cycle}"
        assert main(["solve", "--strategy", strategy, "--vehicle", "dpm_hev", "--cycle", cycle,
                     "--soc-initial", "0.55", "--soc-final", "0.55", "--soc-min", "0.4", "--soc-max", "0.7",
                     "-o", str(out)]) == 0
        tree = xr.open_datatree(out / "results.nc")
        root = tree.to_dataset()
        assert str(root["status"].values.item()) == "ok"
        assert abs(float(root["soc_final"].values.item()) - 0.55) <= 1e-3
        soc = tree[f"timeseries/{cycle}"].to_dataset()["soc"].values
        assert soc.min() >= 0.4 - 1e-9 and soc.max() <= 0.7 + 1e-9
        fuel[strategy, cycle] = float(root["equivalent_fuel_g"].values.item())
    # the developed strategy within 0.5 % of the optimum on DPM's example
    assert fuel["ddp_ecms", "jp1015_dpm"] <= 1.005 * fuel["global_dp", "jp1015_dpm"]


def test_solve_refuses_a_window_that_excludes_the_targets(capsys):
    from emsbench.cli import main
    assert main(["solve", "--strategy", "ddp_ecms", "--cycle", "nedc", "--soc-initial", "0.5",
                 "--soc-min", "0.6", "--soc-max", "0.7"]) == 2
    assert "outside the SoC window" in capsys.readouterr().err
