"""`emsbench bench --growth`: its records and table (its timing is reported, never asserted)."""

import argparse
import re

import pytest

from emsbench.bench.growth import format_growth, run_growth
from emsbench.cli.parser import _multiples


def test_growth_is_per_interval_time_relative_to_the_smallest_route_and_a_failed_process_is_recorded(monkeypatch):
    import emsbench.bench.growth as bg

    def fake_run(cmd, check, capture_output, text):  # the measuring process: solve time grows with k squared
        k = int(re.search(r"measure\('\w+', (\d+)\)", cmd[-1]).group(1))
        if "global_dp" in cmd[-1]:
            return argparse.Namespace(returncode=1, stdout="", stderr="Traceback ...\nMemoryError: out of memory")
        rec = {"kind": "growth", "strategy": "ddp_ecms", "k": k, "intervals": 1800 * k, "solve_s": 0.5 * k * k,
               "cpu_s": 0.5 * k * k, "peak_mib": 100.0 * k, "max_rss_mib": 300.0}
        return argparse.Namespace(returncode=0, stdout="noise\n" + bg.json.dumps(rec) + "\n", stderr="")

    monkeypatch.setattr(bg.subprocess, "run", fake_run)
    records = run_growth((2, 4), strategies=("ddp_ecms", "global_dp"))
    ddp = [r for r in records if r["strategy"] == "ddp_ecms"]
    assert [r["growth"] for r in ddp] == [1.0, 2.0]  # relative to k = 2, the smallest asked for
    assert ddp[0]["per_interval_ms"] == pytest.approx(1e3 * 2.0 / 3600)
    failed = [r for r in records if r["strategy"] == "global_dp"]
    assert [r["failed"] for r in failed] == ["MemoryError: out of memory"] * 2
    table = format_growth(records)
    assert "failed: MemoryError" in table and "2.00" in table


def test_a_real_measuring_process_reports_its_route_and_memory():
    (rec,) = run_growth((1,), strategies=("ddp_ecms",))
    assert "failed" not in rec, rec
    assert rec["intervals"] == 1800 and rec["cycle"] == "wltc_class3b*1" and rec["growth"] == 1.0
    assert 0 < rec["peak_mib"] < rec["max_rss_mib"]


@pytest.mark.parametrize("text", ["1,x", "0,2", ""])
def test_route_multiples_must_be_positive_integers(text):
    with pytest.raises(argparse.ArgumentTypeError):
        _multiples(text)
