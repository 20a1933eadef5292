"""Running studies end to end: the shipped quickstart, local against Dask, failures and resume."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import xarray as xr
from helpers import REPO_ROOT

from emsbench.model.evaluator import TIMESERIES_VARIABLES
from emsbench.results import METRIC_VARIABLES, equivalent_fuel_g, open_results
from emsbench.results.plotting import DPI, FIGSIZE_IN
from emsbench.study import load_study, run_study

ROOT = REPO_ROOT
QUICKSTART = ROOT / "studies" / "quickstart.yaml"
PNG_SHAPE = (int(FIGSIZE_IN[1] * DPI), int(FIGSIZE_IN[0] * DPI))


def emsbench(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "emsbench", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def write_cycle(path: Path, speeds_kmh) -> Path:
    lines = ["time_s,speed_kmh"] + [f"{i},{v:.3f}" for i, v in enumerate(speeds_kmh)]
    path.write_text("\n".join(lines) + "\n")
    return path


def hill_speeds():
    """A 60 s drive: up to 40 km/h, hold, stop."""
    return np.concatenate([np.linspace(0, 40, 21), np.full(20, 40.0), np.linspace(40, 0, 20)])


# ---------------------------------------------------------------------------
# The shipped quickstart, once for the module
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def quickstart(tmp_path_factory):
    out = tmp_path_factory.mktemp("quickstart")
    t0 = time.perf_counter()
    proc = emsbench("run", str(QUICKSTART), "-o", str(out), "--workers", "2")
    elapsed = time.perf_counter() - t0
    return out, proc, elapsed


def test_quickstart_runs_to_the_end(quickstart):
    out, proc, _ = quickstart  # its time is a benchmark's figure, not a test's
    assert proc.returncode == 0, proc.stderr
    assert "16 ok" in proc.stdout and "0 failed" in proc.stdout
    assert "16/16" in proc.stderr  # the progress bar reached the end


def test_quickstart_results_have_the_documented_layout(quickstart):
    out, proc, _ = quickstart
    assert proc.returncode == 0, proc.stderr
    tree = open_results(out / "results.nc")
    root = tree.to_dataset()
    dims = ("strategy", "cycle", "scenario", "vehicle.battery.capacity_ah")
    for name in METRIC_VARIABLES:
        assert root[name].dims == dims, name
        assert root[name].attrs["long_name"]
    assert list(root["strategy"].values) == ["baseline", "ddp_ecms"]
    assert list(root["cycle"].values) == ["nedc", "udds"]
    assert list(root["scenario"].values) == ["cs", "depletion"]
    np.testing.assert_array_equal(root["vehicle.battery.capacity_ah"].values, [26.82, 35.0])
    assert set(map(str, root["status"].values.ravel())) == {"ok"}
    assert root.attrs["study_yaml"] == QUICKSTART.read_text()
    assert root.attrs["reference_strategy"] == "baseline"
    assert json.loads(root.attrs["vehicle_spec"])["name"] == "spa_t8"
    assert "battery" in root.attrs["vehicle_parameters"]
    assert json.loads(root.attrs["versions"])["emsbench"] == root.attrs["emsbench_version"]
    for cyc in ("nedc", "udds"):
        ts = tree[f"timeseries/{cyc}"].to_dataset()
        for name in TIMESERIES_VARIABLES:
            assert ts[name].dims == ("strategy", "scenario", "vehicle.battery.capacity_ah", "time")
    # the swept capacity is the one each run used: SoC steps by -I dt / Q with that Q
    ts = tree["timeseries/udds"].to_dataset()
    dt = root.attrs["dt_s"]
    socs = []
    for q_ah in root["vehicle.battery.capacity_ah"].values:
        s = ts.sel(strategy="baseline", scenario="cs", **{"vehicle.battery.capacity_ah": q_ah})
        soc_f = float(root["soc_final"].sel(strategy="baseline", cycle="udds", scenario="cs",
                                            **{"vehicle.battery.capacity_ah": q_ah}))
        soc = np.append(s.soc.values, soc_f)
        np.testing.assert_allclose(np.diff(soc), -s.i_batt_a.values * dt / (q_ah * 3600), atol=1e-12)
        socs.append(soc_f)
    assert socs[0] != socs[1]


def test_quickstart_equivalent_fuel_uses_the_vehicle_default_when_the_reference_has_no_costate(quickstart):
    from emsbench.resolve import resolve_vehicle
    out, proc, _ = quickstart
    root = open_results(out / "results.nc").to_dataset()
    assert np.isnan(root["costate"].sel(strategy="baseline").values).all()  # baseline_cdcs has no costate
    for q_ah in root["vehicle.battery.capacity_ah"].values:
        vehicle = resolve_vehicle("spa_t8", {"battery.capacity_ah": float(q_ah)})
        at = root.sel({"vehicle.battery.capacity_ah": q_ah, "strategy": "baseline"})
        np.testing.assert_array_equal(at["equivalence_factor"].values, vehicle.equivalence_factor)
        for cyc in at["cycle"].values:
            for scen in at["scenario"].values:
                r = at.sel(cycle=cyc, scenario=scen)
                expected = equivalent_fuel_g(float(r.fuel_g), float(r.soc_final), float(r.soc_target),
                                             vehicle, vehicle.equivalence_factor)
                assert float(r.equivalent_fuel_g) == pytest.approx(expected, rel=1e-12)


def test_quickstart_tables_and_figures(quickstart):
    out, proc, _ = quickstart
    table = (out / "table.md").read_text()
    assert "Absolute values" in table and "| nedc | cs | 26.82 | baseline | ok |" in table
    import pandas as pd
    frame = pd.read_csv(out / "table.csv")
    assert len(frame) == 16
    root = open_results(out / "results.nc").to_dataset()
    base = frame[frame.strategy == "baseline"]
    burnt = base["fuel_g"] > 0
    assert (base.loc[burnt, "fuel_ratio"] == 1.0).all()  # the reference against itself
    ddp = frame[frame.strategy == "ddp_ecms"]
    assert (ddp["equivalent_fuel_ratio"] < 1.0).all()  # the optimiser burns less (SoC-corrected)
    row = base[(base.cycle == "udds") & (base.scenario == "cs")].iloc[0]
    assert row["fuel_g"] == float(root["fuel_g"].sel(strategy="baseline", cycle="udds", scenario="cs")
                                  .isel({"vehicle.battery.capacity_ah": 0}))
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    for name in ("soc_nedc_cs.png", "soc_udds_depletion.png", "actuators_udds_cs_baseline.png",
                 "erad_sync.png", "fuel_vs_energy_nedc.png", "bisection_nedc_cs.png"):
        assert name in figures
        image = matplotlib.image.imread(out / "figures" / name)
        assert image.shape[:2] == PNG_SHAPE
        assert image[..., :3].std() > 0.01  # not blank
    assert "solution split figures skipped" in proc.stdout  # no run needed a split


def test_plot_command_redraws_from_the_file_alone(quickstart, tmp_path):
    out, _, _ = quickstart
    proc = emsbench("plot", str(out / "results.nc"), "-o", str(tmp_path / "figs"))
    assert proc.returncode == 0, proc.stderr
    again = sorted(p.name for p in (tmp_path / "figs").glob("*.png"))
    assert again == sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "solution split" in proc.stderr  # the skipped figures are named
    bad = emsbench("plot", str(tmp_path / "nothing.nc"))
    assert bad.returncode == 2 and "not found" in bad.stderr


# ---------------------------------------------------------------------------
# Local processes and Dask give the same numbers
# ---------------------------------------------------------------------------

def test_local_and_dask_executors_give_identical_results(tmp_path):
    from emsbench.executors import DaskExecutor, LocalExecutor
    write_cycle(tmp_path / "hill.csv", hill_speeds())
    path = tmp_path / "tiny.yaml"
    path.write_text(textwrap.dedent("""
        name: tiny
        strategies:
          base: {strategy: baseline_cdcs}
          eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 5}}
        cycles:
          - {path: hill.csv}
          - {path: hill.csv, grade_pct: 4, name: uphill}
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
          low: {soc_initial: 0.3, soc_final: 0.3}
        sweeps:
          parameters:
            strategy.eager.ice_on_speed_kmh: [20, 70]
        outputs: {plots: false}
        """))
    study = load_study(path)
    local = run_study(study, tmp_path / "local", executor=LocalExecutor(2), progress=False)
    dask = run_study(study, tmp_path / "dask", executor=DaskExecutor(workers=2), progress=False)
    assert local.exit_code == dask.exit_code == 0
    assert len(local.computed) == len(dask.computed) == 12  # 16 cells, base shared over the sweep
    a, b = open_results(local.results_path), open_results(dask.results_path)
    ra, rb = a.to_dataset(), b.to_dataset()
    for name in METRIC_VARIABLES:
        if name != "solve_time_s":
            xr.testing.assert_identical(ra[name], rb[name])
    for cyc in ("hill", "uphill"):
        xr.testing.assert_identical(a[f"timeseries/{cyc}"].to_dataset(), b[f"timeseries/{cyc}"].to_dataset())
    # the strategies differ, so the comparison is not between copies of one run
    assert not np.array_equal(ra["fuel_g"].sel(strategy="base").values,
                              ra["fuel_g"].sel(strategy="eager").values)
    # the grade was applied
    assert (ra["fuel_g"].sel(cycle="uphill") > ra["fuel_g"].sel(cycle="hill")).all()


def test_match_reference_scenarios_target_the_references_final_soc(tmp_path):
    from emsbench.executors import SerialExecutor
    write_cycle(tmp_path / "hill.csv", hill_speeds())
    path = tmp_path / "matched.yaml"
    path.write_text(textwrap.dedent("""
        strategies:
          base: {strategy: baseline_cdcs}
          eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 5}}
        cycles: [{path: hill.csv}]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
          matched: {soc_initial: 0.6, soc_final: 0.4, match_reference: true}
        outputs: {plots: false, tables: false}
        """))
    study = load_study(path)
    assert "4 distinct runs" in study.summary()
    first = run_study(study, tmp_path / "out", executor=SerialExecutor(), progress=False)
    assert first.exit_code == 0 and len(first.computed) == 4
    root = open_results(first.results_path).to_dataset().sel(cycle="hill")
    target = root["soc_target"]
    assert float(target.sel(strategy="base", scenario="matched")) == 0.4
    assert float(target.sel(strategy="eager", scenario="cs")) == 0.5
    base_final = float(root["soc_final"].sel(strategy="base", scenario="matched"))
    assert base_final != 0.4
    assert float(target.sel(strategy="eager", scenario="matched")) == base_final
    again = run_study(study, tmp_path / "out", executor=SerialExecutor(), progress=False, resume=True)
    assert again.computed == [] and len(again.reused) == 4


# ---------------------------------------------------------------------------
# Failures are recorded, the rest goes on; --resume redoes only what is missing
# ---------------------------------------------------------------------------

FLAKY_PLUGIN = '''
"""A test strategy: baseline_cdcs that can be told to fail, counts its solves and reports a costate."""
import os

from pydantic import Field

from emsbench import hookimpl
from emsbench.plugins.baseline_cdcs import BaselineCDCS, BaselineOptions



class FlakyOptions(BaselineOptions):
    fail_marker: str = Field("", description="raise while this file exists")
    counter: str = Field("", description="append a line per solve to this file")
    tag: str = Field("", description="written in the counter line")
    report_costate: float | None = Field(None, description="costate to report")


class Flaky(BaselineCDCS):
    name = "test_flaky"
    summary = "baseline_cdcs that fails on request (tests)"
    Options = FlakyOptions

    def solve(self, problem):
        o = self.options
        if o.counter:
            with open(o.counter, "a") as fh:
                fh.write(f"{o.tag} {problem.grid.name} {problem.scenario.name}\\n")
        if o.fail_marker and os.path.exists(o.fail_marker):
            raise RuntimeError("flaky strategy told to fail")
        decisions = super().solve(problem)
        if o.report_costate is not None:
            decisions.costate = o.report_costate
        return decisions


@hookimpl
def register_strategies(register):
    register(Flaky)
'''


@pytest.fixture
def flaky_env(tmp_path):
    """PYTHONPATH with a fake installed distribution providing the `test_flaky` strategy."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "emsbench_test_flaky.py").write_text(FLAKY_PLUGIN)
    info = site / "emsbench_test_flaky-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: emsbench-test-flaky\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[emsbench]\ntest_flaky = emsbench_test_flaky\n")
    return {"PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}


def counter_lines(path: Path) -> list[str]:
    return sorted(path.read_text().splitlines()) if path.exists() else []


def test_failed_and_infeasible_runs_are_recorded_and_resume_redoes_only_those_missing(tmp_path, flaky_env):
    write_cycle(tmp_path / "hill.csv", hill_speeds())
    write_cycle(tmp_path / "rocket.csv", [0, 60, 120, 120])  # 16 m/s^2: no mode can drive it
    marker, counter = tmp_path / "fail-now", tmp_path / "solves.txt"
    marker.touch()
    study = tmp_path / "faults.yaml"
    study.write_text(textwrap.dedent(f"""
        name: faults
        strategies:
          ref: {{strategy: test_flaky, options: {{counter: "{counter}", tag: ref, report_costate: 2.5}}}}
          bad: {{strategy: test_flaky, options: {{counter: "{counter}", tag: bad, fail_marker: "{marker}"}}}}
          plain: {{strategy: baseline_cdcs}}
        reference: ref
        cycles: [{{path: hill.csv}}, {{path: rocket.csv}}]
        outputs: {{plots: false}}
        """))
    out = tmp_path / "out"
    first = emsbench("run", str(study), "-o", str(out), "--workers", "2", env=flaky_env)
    assert first.returncode == 1, first.stderr
    root = open_results(out / "results.nc").to_dataset()
    status = root["status"].sel(scenario="cs")
    assert str(status.sel(strategy="ref", cycle="hill").item()) == "ok"
    assert str(status.sel(strategy="plain", cycle="hill").item()) == "ok"
    assert str(status.sel(strategy="bad", cycle="hill").item()) == "failed"
    assert set(map(str, status.sel(cycle="rocket").values)) == {"infeasible"}
    bad_msg = str(root["message"].sel(strategy="bad", cycle="hill", scenario="cs").item())
    assert bad_msg == "RuntimeError: flaky strategy told to fail"
    assert "not drivable" in str(root["message"].sel(strategy="ref", cycle="rocket", scenario="cs").item())
    assert np.isnan(float(root["fuel_g"].sel(strategy="bad", cycle="hill", scenario="cs")))
    logs = {p.name.split("--")[0] + "/" + p.name.split("--")[1]: p.read_text()
            for p in (out / "logs").glob("*.log")}
    assert set(logs) == {"bad/hill", "ref/rocket", "bad/rocket", "plain/rocket"}
    assert "Traceback" in logs["bad/hill"] and "RuntimeError: flaky strategy told to fail" in logs["bad/hill"]
    assert "failed" in first.stdout and "logs:" in first.stdout
    assert counter_lines(counter) == ["bad hill cs", "ref hill cs"]  # the rocket never reaches a solve

    # the study's equivalence factor is the reference's costate, for every strategy
    vehicle_q = root.attrs["battery_capacity_ah"]
    from emsbench.resolve import resolve_vehicle
    vehicle = resolve_vehicle("spa_t8")
    assert vehicle.battery.capacity_ah == vehicle_q
    for strat in ("ref", "plain"):
        r = root.sel(strategy=strat, cycle="hill", scenario="cs")
        assert float(r.equivalence_factor) == 2.5
        assert float(r.equivalent_fuel_g) == pytest.approx(equivalent_fuel_g(
            float(r.fuel_g), float(r.soc_final), float(r.soc_target), vehicle, 2.5), rel=1e-12)

    # fix the strategy and resume: only the failed run is redone
    marker.unlink()
    runs = out / "runs"
    mtimes = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.nc")}
    time.sleep(0.05)
    second = emsbench("run", str(study), "-o", str(out), "--resume", "--workers", "2", env=flaky_env)
    assert second.returncode == 1  # the rocket is still infeasible
    assert "1 computed, 5 reused" in second.stdout
    assert counter_lines(counter) == ["bad hill cs", "bad hill cs", "ref hill cs"]
    changed = {n for n, t in mtimes.items() if (runs / n).stat().st_mtime_ns != t}
    assert {n.split("--")[0] + "/" + n.split("--")[1] for n in changed} == {"bad/hill"}
    root = open_results(out / "results.nc").to_dataset()
    assert str(root["status"].sel(strategy="bad", cycle="hill", scenario="cs").item()) == "ok"
    assert not any(p.name.startswith("bad--hill") for p in (out / "logs").glob("*.log"))

    # an interrupted study: a run file is lost; resume redoes that run only
    lost = next(runs.glob("ref--hill--*.nc"))
    lost.unlink()
    third = emsbench("run", str(study), "-o", str(out), "--resume", "--no-progress", env=flaky_env)
    assert "1 computed, 5 reused" in third.stdout, third.stdout + third.stderr
    assert counter_lines(counter) == ["bad hill cs", "bad hill cs", "ref hill cs", "ref hill cs"]
    assert lost.exists()

    # a changed input is not taken from an old file
    study.write_text(study.read_text().replace("report_costate: 2.5", "report_costate: 2.0"))
    fourth = emsbench("run", str(study), "-o", str(out), "--resume", "--no-progress", env=flaky_env)
    assert "2 computed, 4 reused" in fourth.stdout  # ref on both cycles
    root = open_results(out / "results.nc").to_dataset()
    assert float(root["equivalence_factor"].sel(strategy="plain", cycle="hill", scenario="cs")) == 2.0
