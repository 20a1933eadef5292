"""`emsbench bench` reports figures in the documented record format (timing is not asserted)."""

import json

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
