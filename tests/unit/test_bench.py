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
    from emsbench.bench import format_convergence, run_convergence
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
