"""global_dp: the global optimum by DP over SoC grid and mode, judged by the shared evaluator."""

from __future__ import annotations

import textwrap

import matplotlib.image
import numpy as np
import pytest
from helpers import make_problem

from emsbench.errors import InfeasibleError
from emsbench.executors import LocalExecutor
from emsbench.model.evaluator import evaluate
from emsbench.resolve import make_strategy
from emsbench.results import open_results
from emsbench.results.figures import plot_results
from emsbench.results.plotting import DPI, FIGSIZE_IN
from emsbench.single import run_one
from emsbench.study import load_study, run_study

# a narrow window keeps the grid fine (6.25e-5 SoC per point) at a small cost; the CS optimum stays inside it
WINDOW = {"soc_min": 0.45, "soc_max": 0.55}


@pytest.fixture(scope="module")
def jp_runs(spa_t8):
    p = make_problem(spa_t8, "jp1015_dpm", 0.5, **WINDOW)
    out = {}
    # ddp_ecms with a tight SoC tolerance: ending 1e-3 below the target is priced at the vehicle's
    # default factor (2.8), below the route's marginal cost of charge (about 3.1), which is worth 0.1 %
    for name, opts in [("global_dp", {"soc_points": 1601, "refine": 0}), ("ddp_ecms", {"soc_tolerance": 1e-4}),
                       ("baseline_cdcs", {}),
                       ("ecms", {}), ("aecms", {})]:
        d = make_strategy(name, opts).solve(p)
        out[name] = (d, evaluate(p, d, equivalence_factor=spa_t8.equivalence_factor))
    return p, out


def test_decisions_are_accepted_and_the_soc_is_the_evaluators(jp_runs):
    p, runs = jp_runs
    d, ev = runs["global_dp"]
    assert ev.status == "ok", ev.message
    assert not ev.violations
    assert ev.metrics["soc_final"] >= 0.5 - 1e-12
    np.testing.assert_allclose(d.planned_soc[:-1], ev.timeseries.soc.values, rtol=0, atol=1e-10)
    assert d.info["readout_recoveries"] == 0
    # the DP's own cost-to-go at the start predicts the evaluated fuel to its grid's resolution
    assert d.info["dp_value_g"] == pytest.approx(ev.metrics["fuel_g"], rel=0.01)


def test_no_strategy_beats_the_optimum(jp_runs):
    """Every other strategy's equivalent fuel is at or above global_dp's, to the grid's resolution (0.1 %)."""
    _, runs = jp_runs
    opt = runs["global_dp"][1].metrics["equivalent_fuel_g"]
    for name, (_, ev) in runs.items():
        assert ev.ok, (name, ev.message)
        assert ev.metrics["equivalent_fuel_g"] >= opt * (1 - 1e-3), name
    # and ddp_ecms is close to it (thesis claim of near-optimality), the baseline is not
    assert runs["ddp_ecms"][1].metrics["equivalent_fuel_g"] <= opt * 1.01
    assert runs["baseline_cdcs"][1].metrics["equivalent_fuel_g"] > opt * 1.03


def test_unreachable_target_fails_with_a_message(spa_t8):
    # +0.1 SoC in the first 60 s needs ~58 kW of charging on average: above the battery's 50 kW limit
    p = make_problem(spa_t8, "jp1015_dpm", 0.5).segment(0, 60, 0.5, 0.6)
    with pytest.raises(InfeasibleError, match="cannot be reached"):
        make_strategy("global_dp", {"soc_points": 51}).solve(p)
    res = run_one(make_strategy("global_dp", {"soc_points": 51}), p)
    assert res.status == "failed" and "0.6" in res.message


def test_a_grid_too_coarse_for_the_route_says_so_not_that_the_target_is_unreachable():
    """The series car on UDDS, charge sustaining: at 201 SoC points the window's top erodes (regenerative
    braking charges in every option) down past the initial SoC, though the target is reachable from it; the
    error names the grid, and 501 points solve it."""
    from emsbench.resolve import resolve_vehicle

    p = make_problem(resolve_vehicle("shev_rex"), "udds", 0.5)
    with pytest.raises(InfeasibleError, match="more soc_points fit") as exc:
        make_strategy("global_dp", {"soc_points": 201, "refine": 0}).solve(p)
    assert "can be reached" in str(exc.value) and "201-point" in str(exc.value)
    assert make_strategy("global_dp", {"soc_points": 501, "refine": 0}).solve(p).mode.size == p.n_intervals


def test_studies_get_the_gap_to_the_optimum(tmp_path):
    study_file = tmp_path / "gap.yaml"
    study_file.write_text(textwrap.dedent("""\
        name: gap
        vehicle: {name: spa_t8}
        strategies:
          baseline: {strategy: baseline_cdcs}
          ddp_ecms:
          optimum: {strategy: global_dp, options: {soc_points: 201, refine: 1}}
        reference: baseline
        cycles: [jp1015_dpm]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5, soc_min: 0.45, soc_max: 0.55}
        outputs: {tables: true, plots: false, timeseries: false}
        """))
    study = load_study(study_file)
    run_study(study, tmp_path / "out", executor=LocalExecutor(1), progress=False)
    tree = open_results(tmp_path / "out" / "results.nc")
    ds = tree.to_dataset()
    assert ds.attrs["optimum_strategy"] == "optimum"
    gap = ds["gap_to_optimum_pct"].sel(cycle="jp1015_dpm", scenario="cs")
    eq = ds["equivalent_fuel_g"].sel(cycle="jp1015_dpm", scenario="cs")
    sel = dict(cycle="jp1015_dpm", scenario="cs", strategy="optimum")
    assert float(ds["soc_final"].sel(sel)) >= 0.5 - 1e-12  # global_dp ends at or above the target
    opt = float(ds["fuel_g"].sel(sel))  # its figure: its fuel, no credit for a surplus
    assert float(gap.sel(strategy="optimum")) == pytest.approx(100 * (float(eq.sel(strategy="optimum")) / opt - 1),
                                                               rel=1e-12)
    assert abs(float(gap.sel(strategy="optimum"))) < 0.05
    for s in ("baseline", "ddp_ecms"):
        want = 100 * (float(eq.sel(strategy=s)) / opt - 1)
        assert float(gap.sel(strategy=s)) == pytest.approx(want, rel=1e-12)
    assert float(gap.sel(strategy="baseline")) > float(gap.sel(strategy="ddp_ecms"))
    assert ds["gap_to_optimum_pct"].attrs["units"] == "%"
    table = (tmp_path / "out" / "table.md").read_text()
    assert "## Distance from the global optimum" in table and "optimum fuel [g]" in table
    report = plot_results(tree, tmp_path / "fig")
    png = tmp_path / "fig" / "gap_to_optimum_cs.png"
    assert png in report.written
    assert matplotlib.image.imread(png).shape[:2] == (int(FIGSIZE_IN[1] * DPI), int(FIGSIZE_IN[0] * DPI))


def test_no_gap_without_global_dp(nedc_problem, nedc_baseline):
    from emsbench.results import RunResult, build_tree
    ev = evaluate(nedc_problem, nedc_baseline)
    tree = build_tree([RunResult("baseline_cdcs", "nedc", "cs", ev.status, "", metrics=ev.metrics)],
                      timeseries=False)
    assert "gap_to_optimum_pct" not in tree.to_dataset()
    assert "optimum_strategy" not in tree.to_dataset().attrs


def test_band_refinement_never_worsens_and_stays_clear_of_its_edges(spa_t8):
    p = make_problem(spa_t8, "jp1015_dpm", 0.5)
    coarse = make_strategy("global_dp", {"soc_points": 201, "refine": 0}).solve(p)
    fine = make_strategy("global_dp", {"soc_points": 201, "refine": 1}).solve(p)
    ev_c, ev_f = evaluate(p, coarse), evaluate(p, fine)
    assert ev_c.ok and ev_f.ok
    assert ev_f.metrics["fuel_g"] <= ev_c.metrics["fuel_g"] + 1e-9
    lo, hi = fine.info["refine_band_min"], fine.info["refine_band_max"]
    assert lo[0] == p.soc_min and hi[0] == p.soc_max and len(lo) >= 2
    assert p.soc_min < lo[-1] < hi[-1] < p.soc_max  # the refined band is inside the window
    if fine.info["soc_grid_min"] > p.soc_min:  # the refined solution was kept: clear of its band's edges
        step = fine.info["soc_grid_step"]
        assert fine.planned_soc.min() >= fine.info["soc_grid_min"] + step
        assert fine.planned_soc.max() <= fine.info["soc_grid_max"] - step


def test_a_grid_that_would_not_fit_is_refused_before_allocation(spa_t8, monkeypatch):
    from emsbench.errors import InputError
    from emsbench.optimal.global_dp import memory_estimate_bytes
    from emsbench.resolve import make_strategy
    p = make_problem(spa_t8, "udds", 0.5)
    need = memory_estimate_bytes(p.n_intervals, p.n_modes, 1001)
    monkeypatch.setenv("EMSBENCH_MAX_MEMORY_GIB", str(0.5 * need / 2 ** 30))
    with pytest.raises(InputError, match="EMSBENCH_MAX_MEMORY_GIB raises the limit"):
        make_strategy("global_dp", {"soc_points": 1001}).solve(p)
