"""`emsbench bench --startup`: its records and table (its timing is reported, never asserted)."""

import json

import emsbench.bench.startup as bs
from emsbench.bench.startup import STARTUP_CASES, StartupCase, format_startup, run_process, run_startup
from emsbench.cli import main


def _fake_runs(monkeypatch, walls, code=0):
    calls = []

    def fake(args):
        calls.append(args)
        return {"wall_s": walls[(len(calls) - 1) % len(walls)], "cpu_s": 0.25, "returncode": code, "stderr": "Traceback ...\nemsbench: error: broken" if code else ""}

    monkeypatch.setattr(bs, "run_process", fake)
    return calls


def test_each_command_is_run_once_untimed_then_repeat_times_and_compared_with_its_target(monkeypatch):
    calls = _fake_runs(monkeypatch, [9.0, 0.5, 0.7, 3.0])  # the first (untimed) run is the slow one
    (rec,) = run_startup([StartupCase(("list",), 1.0)], repeat=3)
    assert calls == [("list",)] * 4
    assert rec["command"] == "emsbench list" and rec["repeat"] == 3 and rec["kind"] == "startup"
    assert (rec["median_s"], rec["min_s"], rec["max_s"]) == (0.7, 0.5, 3.0)
    assert rec["cpu_median_s"] == 0.25 and rec["status"] == "ok"
    assert rec["target_median_s"] == 1.0 and rec["meets_median_s"] is True
    assert {"cores", "load_average_1min", "bytecode_cached_modules", "modules"} <= set(rec)
    assert "median <= 1 s ok" in format_startup([rec])


def test_a_failing_command_is_recorded_with_its_last_line(monkeypatch):
    _fake_runs(monkeypatch, [0.1], code=2)
    (rec,) = run_startup([StartupCase(("solve",), 2.5)], repeat=1)
    assert rec["status"] == "failed" and rec["failed"] == "exit 2: emsbench: error: broken"
    assert rec["meets_median_s"] is False and "exit 2" in format_startup([rec])


def test_the_cases_are_the_issue_s_commands_and_targets():
    assert [(c.label, c.target_s) for c in STARTUP_CASES] == [
        ("emsbench list", 1.0), ("emsbench cycles udds", 1.0),
        ("emsbench solve --strategy ddp_ecms --cycle wltc_class3b", 2.5)]


def test_a_real_process_reports_its_time_and_exit_code():
    ok = run_process(("--version",))
    assert ok["returncode"] == 0 and ok["wall_s"] > 0 and ok["cpu_s"] > 0
    assert run_process(("nosuch",))["returncode"] == 2


def test_bench_startup_runs_only_the_startup_cases(monkeypatch, tmp_path, capsys):
    calls = _fake_runs(monkeypatch, [0.5])
    out = tmp_path / "startup.json"
    assert main(["bench", "--startup", "--repeat", "1", "--json", str(out)]) == 0
    assert len(calls) == 2 * len(STARTUP_CASES)
    records = json.loads(out.read_text())
    assert [r["command"] for r in records] == [c.label for c in STARTUP_CASES]
    assert "start-up (whole process)" in capsys.readouterr().out
