"""``emsbench bench --env``: the environment's benchmark runs and reports (on a short route)."""

from __future__ import annotations

from emsbench.bench.env import format_env_bench, run_env_bench
from emsbench.cycles import Cycle, load_builtin_cycle


def test_the_environment_bench_reports_every_interface_and_vectorisation():
    c = load_builtin_cycle("udds")
    keep = c.time_s <= 60
    route = Cycle("udds_60s", c.time_s[keep], c.speed_mps[keep], source="udds, first 60 s")
    records = run_env_bench(num_envs=2, repeat=1, cycle=route)
    assert [r["action"] for r in records] == ["discrete", "continuous", "costate", "costate", "costate"]
    assert [r.get("vectorisation") for r in records[3:]] == ["sync", "async"]
    assert all(r["steps_per_s"] > 0 for r in records)
    assert records[0]["steps"] == 60 and records[3]["steps"] == 120
    text = format_env_bench(records)
    assert "udds_60s" in text and "async vector" in text and "steps/s" in text
