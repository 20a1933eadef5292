"""`emsbench bench` reports figures in the documented record format (timing is not asserted)."""

import json

import pytest

from emsbench.cli import main


def test_bench_json_records(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--case", "ddp_ecms/nedc", "--repeat", "1", "--json", str(out)]) == 0
    records = json.loads(out.read_text())
    assert len(records) == 1
    r = records[0]
    for key in ("strategy", "cycle", "median_s", "step_median_s", "steps", "peak_mib"):
        assert key in r
    assert r["strategy"] == "ddp_ecms" and r["cycle"] == "nedc"
    assert r["status"] == "ok" and r["steps"] >= 2 and r["peak_mib"] > 0
    assert "ddp_ecms/nedc" in capsys.readouterr().out


def test_bench_unknown_case_is_bad_input(capsys):
    assert main(["bench", "--case", "nosuch/case"]) == 2
    assert "known:" in capsys.readouterr().err


def test_grid_convergence_records_and_the_dp_cost_falls_as_the_grid_is_refined():
    from emsbench.bench.run import format_convergence, run_convergence
    records = run_convergence("jp1015_dpm", (51, 101, 201))
    assert [r["soc_points"] for r in records] == [51, 101, 201]
    assert all(r["status"] == "ok" for r in records)
    steps = [r["soc_grid_step"] for r in records]
    assert steps[0] == pytest.approx(2 * steps[1]) and steps[1] == pytest.approx(2 * steps[2])
    dp = [r["dp_value_g"] for r in records]
    assert dp[0] > dp[1] > dp[2]  # the DP cost-to-go converges from above (interpolation blurs the optimum)
    assert records[1]["change_fuel_g"] == records[1]["fuel_g"] - records[0]["fuel_g"]
    text = format_convergence(records)
    assert "grid convergence" in text and "201" in text


def _forward_case():
    from emsbench.bench.run import BenchCase
    return BenchCase("baseline_cdcs", "hwfet", evaluate=True, targets={"ratio_to_fastsim": 1.0})


def test_a_forward_case_times_solve_plus_evaluate_against_fastsim_when_it_is_installed():
    import importlib.util

    from emsbench.bench.run import format_records, run_bench
    records = run_bench([_forward_case()], repeat=1)
    case = next(r for r in records if r.get("kind") is None)
    fastsim = [r for r in records if r.get("kind") == "fastsim"]
    assert case["timed"] == "solve+evaluate" and case["status"] == "ok"
    assert [r["cycle"] for r in fastsim] == ["hwfet"]  # measured in the same run, only the cycles compared
    if importlib.util.find_spec("fastsim") is None:
        assert "not installed" in fastsim[0]["skipped"] and case["ratio_to_fastsim"] is None
    else:
        assert fastsim[0]["repeat"] == 7 and fastsim[0]["steps"] > 700 and fastsim[0]["median_s"] > 0
        assert case["ratio_to_fastsim"] == case["median_s"] / fastsim[0]["median_s"]
        assert "x FASTSim" in format_records(records)


def test_without_fastsim_the_comparison_is_skipped_with_a_note(monkeypatch):
    import sys

    from emsbench.bench.run import attach_fastsim_ratios, format_records, run_fastsim
    monkeypatch.setitem(sys.modules, "fastsim", None)  # import fails as if it were not installed
    skipped = run_fastsim(["udds", "hwfet", "nedc"])
    assert [r["cycle"] for r in skipped] == ["udds", "hwfet"]  # FASTSim has no file of NEDC
    assert all("not installed" in r["skipped"] for r in skipped)
    rec = {"strategy": "baseline_cdcs", "cycle": "udds", "median_s": 0.01, "target_ratio_to_fastsim": 1.0,
           "intervals": 1369, "step_median_s": None, "steps": 0, "peak_mib": 1.0, "status": "ok"}
    attach_fastsim_ratios([rec], skipped)
    assert rec["ratio_to_fastsim"] is None and "not installed" in rec["fastsim_note"]
    assert "meets_ratio_to_fastsim" not in rec
    assert "skipped" in format_records([rec] + skipped)


def test_each_case_is_first_solved_untimed_on_the_start_of_its_route(monkeypatch):
    """The kernels compile in a warm-up on the first WARM_UP_S of the route, before the timed runs."""
    import emsbench.bench.run as bench

    sizes = []
    real = bench.make_strategy

    def recording(name, options):
        strategy = real(name, options)
        solve = strategy.solve
        strategy.solve = lambda problem: (sizes.append(problem.n_intervals), solve(problem))[1]
        return strategy

    monkeypatch.setattr(bench, "make_strategy", recording)
    record = bench.run_case(bench.BenchCase("ddp_ecms", "nedc"), repeat=2)
    assert sizes[0] == round(bench.WARM_UP_S) < sizes[1] == record["intervals"] == 1180
    assert len(sizes) == 1 + 2 + 1  # warm-up, the timed runs, the traced run


def test_an_informative_case_gets_its_fastsim_ratio_and_fuel_but_no_verdict():
    from emsbench.bench.run import BENCH_CASES, attach_fastsim_ratios, format_records
    coarse = [c for c in BENCH_CASES if c.fastsim]
    assert {c.label for c in coarse} == {"aecms/udds:split11x11", "aecms/hwfet:split11x11"}
    assert all(c.options == {"n_ice_torque": 11, "n_isg_torque": 11} and not c.targets for c in coarse)
    rec = {"strategy": "aecms", "cycle": "udds", "median_s": 0.05, "compare_fastsim": True, "split_grid": "11x11",
           "fuel_g": 523.25, "intervals": 1369, "step_median_s": None, "steps": 0, "peak_mib": 1.0, "status": "ok"}
    attach_fastsim_ratios([rec], [{"kind": "fastsim", "cycle": "udds", "median_s": 0.04}])
    assert rec["ratio_to_fastsim"] == 0.05 / 0.04 and "meets_ratio_to_fastsim" not in rec
    line = next(x for x in format_records([rec]).splitlines() if x.startswith("aecms/udds:split11x11"))
    assert "1.25 x FASTSim" in line and "fuel 523.2 g, no target" in line and "MISSED" not in line
