"""Figures: drawn from results.nc alone, of the documented size, skipped with a note when data are absent."""

from __future__ import annotations

import textwrap

import matplotlib.image
import numpy as np
import pytest

from emsbench.executors import SerialExecutor
from emsbench.results import open_results
from emsbench.results.figures import plot_results
from emsbench.results.plotting import DPI, FIGSIZE_IN
from emsbench.study import load_study, run_study

PNG_SHAPE = (int(FIGSIZE_IN[1] * DPI), int(FIGSIZE_IN[0] * DPI))
BISECTION = {"cs": ([2.0, 3.0, 2.5, 2.75], [-0.03, 0.02, -0.004, 0.001]),
             "low": ([2.0, 3.0, 2.5], [-0.02, 0.01, 0.0005])}


class WithInternals(SerialExecutor):
    """Runs in this process and adds what a DDP/ECMS strategy reports to the 'base' runs."""

    def run(self, fn, tasks):
        for task, outcome in super().run(fn, tasks):
            if task.label == "base":
                lam, err = BISECTION[task.scenario["name"]]
                outcome.result.info.update({
                    "bisection_costate": np.array(lam), "bisection_soc_error": np.array(err),
                    "split_times_s": np.array([25.0]), "segment_costates": np.array([2.4, 2.7])})
            yield task, outcome


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plots")
    v = np.concatenate([np.linspace(0, 40, 21), np.full(20, 40.0), np.linspace(40, 0, 20)])
    (tmp / "hill.csv").write_text("time_s,speed_kmh\n" + "".join(f"{i},{x:.3f}\n" for i, x in enumerate(v)))
    (tmp / "s.yaml").write_text(textwrap.dedent("""
        strategies:
          base: {strategy: baseline_cdcs}
          eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 5}}
        cycles: [{path: hill.csv}]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
          low: {soc_initial: 0.3, soc_final: 0.3, soc_min: 0.25}
        sweeps:
          parameters:
            strategy.eager.ice_on_speed_kmh: [20, 40, 70]
        """))
    outcome = run_study(load_study(tmp / "s.yaml"), tmp / "out", executor=WithInternals(),
                        progress=False)
    assert outcome.exit_code == 0
    return outcome


def test_internals_reach_the_file(results):
    tree = open_results(results.results_path)
    inner = tree["internals/hill"].to_dataset()
    lam = inner["bisection_costate"].sel(strategy="base").isel({"strategy.eager.ice_on_speed_kmh": 0})
    np.testing.assert_array_equal(lam.sel(scenario="low"), BISECTION["low"][0] + [np.nan])
    np.testing.assert_array_equal(lam.sel(scenario="cs"), BISECTION["cs"][0])
    assert np.isnan(inner["split_times_s"].sel(strategy="eager").values).all()


def test_every_kind_of_figure_is_written_at_the_documented_size(results):
    names = {p.name for p in results.figures}
    expected = {"soc_hill_cs.png", "soc_hill_low.png", "actuators_hill_cs_base.png",
                "actuators_hill_low_eager.png", "bisection_hill_cs.png", "bisection_hill_low.png",
                "solution_split_hill_cs_base.png", "erad_sync.png", "fuel_vs_energy_hill.png"}
    assert expected <= names
    assert "solution_split_hill_cs_eager.png" not in names  # eager reports no split
    assert any("solution split" in n for n in results.notes)
    for path in results.figures:
        image = matplotlib.image.imread(path)
        assert image.shape[:2] == PNG_SHAPE, path.name
        assert image[..., :3].std() > 0.01, path.name


def test_plots_from_the_file_alone_match_and_absent_data_are_noted(results, tmp_path):
    report = plot_results(results.results_path, tmp_path)
    assert sorted(p.name for p in report.written) == sorted(p.name for p in results.figures)
    assert any("solution split" in n for n in report.skipped)


def test_solve_results_can_be_plotted(tmp_path):
    import subprocess
    import sys
    (tmp_path / "c.csv").write_text("time_s,speed_kmh\n" + "".join(
        f"{i},{min(i, 30)}\n" for i in range(40)))
    proc = subprocess.run([sys.executable, "-m", "emsbench", "solve", "--strategy", "baseline_cdcs",
                           "--cycle", str(tmp_path / "c.csv"), "-o", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    report = plot_results(tmp_path / "results.nc", tmp_path / "figs")
    names = {p.name for p in report.written}
    assert {"soc_c_cs.png", "actuators_c_cs_baseline_cdcs.png", "erad_sync.png"} <= names


def test_sweep_figure_draws_each_strategy_against_the_swept_parameter(results):
    from emsbench.results.comparison_plots import plot_sweep, sweep_axes
    tree = open_results(results.results_path)
    root = tree.to_dataset()
    dim = "strategy.eager.ice_on_speed_kmh"
    assert [a[0] for a in sweep_axes(root)] == [dim]
    assert {"sweep_ice_on_speed_kmh_hill_cs.png", "sweep_ice_on_speed_kmh_hill_low.png"} <= {
        p.name for p in results.figures}
    fig, note = plot_sweep(tree, "hill", "cs", dim)
    assert note == ""
    fuel_ax, ratio_ax = fig.axes[0], fig.axes[1]
    lines = {ln.get_label(): ln for ln in fuel_ax.get_lines()}
    sel = {"cycle": "hill", "scenario": "cs"}
    for strat in ("base", "eager"):
        np.testing.assert_allclose(lines[strat].get_xdata(), [20, 40, 70])
        np.testing.assert_allclose(lines[strat].get_ydata(), root["fuel_g"].sel({**sel, "strategy": strat}).values)
    eq = root["equivalent_fuel_g"].sel(sel)
    ratio = {ln.get_label(): ln.get_ydata() for ln in ratio_ax.get_lines()}
    np.testing.assert_allclose(ratio["eager"], (eq.sel(strategy="eager") / eq.sel(strategy="base")).values)
    np.testing.assert_allclose(ratio["base"], 1.0)


def test_sweep_figure_of_a_zip_sweep_uses_its_first_parameter():
    import xarray as xr

    from emsbench.results.comparison_plots import plot_sweep, sweep_axes
    shape = (2, 1, 1, 3)
    dims = ("strategy", "cycle", "scenario", "sweep")
    fuel = np.arange(6.0).reshape(shape) + 10
    data = {v: (dims, fuel * k) for k, v in enumerate(("fuel_g", "equivalent_fuel_g", "ice_starts", "gear_shifts"), 1)}
    ds = xr.Dataset(data, coords={"strategy": ["a", "b"], "cycle": ["c"], "scenario": ["s"], "sweep": [0, 1, 2],
                                  "x.cost_g": ("sweep", [0.5, 1.0, 2.0]), "x.energy_j": ("sweep", [1, 2, 4])})
    tree = xr.DataTree(ds)
    tree.attrs["reference_strategy"] = "b"
    assert sweep_axes(ds) == [("x.cost_g", "sweep", {})]
    assert sweep_axes(ds.isel(sweep=[0, 1])) == []      # two values: no trend to draw
    fig, _ = plot_sweep(tree, "c", "s", "x.cost_g")
    ratio = {ln.get_label(): ln for ln in fig.axes[1].get_lines()}
    np.testing.assert_allclose(ratio["a"].get_xdata(), [0.5, 1.0, 2.0])
    np.testing.assert_allclose(ratio["a"].get_ydata(), np.array([10, 11, 12]) / np.array([13, 14, 15]))
    assert "with energy_j" in fig.get_suptitle()
