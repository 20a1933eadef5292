"""``emsbench bench --env``: the environment's benchmark runs and reports (on a short route)."""

from __future__ import annotations

from helpers import cycle_piece

from emsbench.bench.env import format_env_bench, run_env_bench


def test_the_environment_bench_reports_every_interface_and_vectorisation():
    records = run_env_bench(num_envs=2, repeat=1, cycle=cycle_piece("udds", 60))
    assert [r["action"] for r in records] == ["discrete", "continuous", "costate", "costate", "costate"]
    assert [r.get("vectorisation") for r in records[3:]] == ["sync", "async"]
    assert all(r["steps_per_s"] > 0 for r in records)
    assert records[0]["steps"] == 60 and records[3]["steps"] == 120
    text = format_env_bench(records)
    assert "udds_60s" in text and "async vector" in text and "steps/s" in text
