"""Reliability at the edges: sizes and names are checked before any work, with one line and exit 2."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest


def _emsbench(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "emsbench", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300, env=env)


def _one_line_error(proc, *phrases):
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("emsbench: error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    for phrase in phrases:
        assert phrase in lines[0], lines[0]


def test_a_time_step_not_shorter_than_the_cycle_is_refused():
    _one_line_error(_emsbench("solve", "--strategy", "baseline_cdcs", "--cycle", "nedc", "--dt", "1180"),
                    "not shorter than the cycle's duration")


def test_too_many_intervals_are_refused_before_any_work_and_the_flag_lifts_the_limit(tmp_path):
    study = tmp_path / "big.yaml"
    study.write_text("strategies: [baseline_cdcs]\ncycles: [nedc*10000, udds]\n")
    _one_line_error(_emsbench("validate", str(study)), "'cycles[0]'", "exceed the limit of 100,000",
                    "--max-intervals")
    _one_line_error(_emsbench("solve", "--strategy", "baseline_cdcs", "--cycle", "udds", "--dt", "0.001"),
                    "exceed the limit")
    proc = _emsbench("--max-intervals", "20000000", "validate", str(study))
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("content, phrase", [
    ("time_s,speed_kmh\n0,0\n1,nan\n2,3\n", "line 3, 'speed_kmh'"),
    ("time,speed_kmh\n0,0\n1,2\n", "unknown column"),
    ("\x00\x01\x02binary", "cycle"),
])
def test_validate_reads_the_cycle_files(tmp_path, content, phrase):
    (tmp_path / "c.csv").write_bytes(content.encode("latin-1"))
    study = tmp_path / "s.yaml"
    study.write_text(textwrap.dedent("""
        strategies: [baseline_cdcs]
        cycles: [c.csv]
        """))
    _one_line_error(_emsbench("validate", str(study)), "'cycles[0]'", phrase)


def test_solve_refuses_a_cycle_name_netcdf_cannot_hold_before_solving(tmp_path):
    (tmp_path / "-dash.csv").write_text("time_s,speed_kmh\n0,0\n1,10\n2,0\n")
    _one_line_error(_emsbench("solve", "--strategy", "baseline_cdcs", "--cycle", str(tmp_path / "-dash.csv"),
                              "-o", str(tmp_path / "out")), "starts with '-'")
    assert not (tmp_path / "out").exists()


def test_an_output_location_that_cannot_be_a_folder_is_refused_before_any_work(tmp_path):
    (tmp_path / "afile").write_text("not a folder")
    study = tmp_path / "s.yaml"
    study.write_text("strategies: [baseline_cdcs]\ncycles: [nedc]\n")
    _one_line_error(_emsbench("run", str(study), "--no-progress", "-o", str(tmp_path / "afile")),
                    "exists and is not a folder")
    _one_line_error(_emsbench("solve", "--strategy", "baseline_cdcs", "--cycle", "nedc", "-o",
                              str(tmp_path / "afile" / "sub")), "is a file")
    assert (tmp_path / "afile").read_text() == "not a folder"


def test_a_huge_sweep_is_counted_and_refused_without_expanding_it(tmp_path):
    values = ", ".join(f"{10 + i * 0.01:.2f}" for i in range(400))
    study = tmp_path / "huge.yaml"
    study.write_text("strategies: [baseline_cdcs]\ncycles: [nedc]\nsweeps:\n  parameters:\n"
                     f"    strategy.baseline_cdcs.ice_on_power_kw: [{values}]\n"
                     f"    strategy.baseline_cdcs.ice_off_power_kw: [{values}]\n")
    _one_line_error(_emsbench("validate", str(study)), "160,000 results", "exceed the limit of 100,000",
                    "--max-runs")
    proc = _emsbench("--max-runs", "200000", "validate", str(study))
    assert proc.returncode == 0 and "= 160000 results" in proc.stdout, proc.stderr


def test_a_malformed_scheduler_address_is_bad_input(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text("strategies: [baseline_cdcs]\ncycles: [nedc]\n")
    _one_line_error(_emsbench("run", str(study), "--executor", "dask", "--scheduler", "::bad::", "-o",
                              str(tmp_path / "out")), "not a Dask scheduler address")


def _children(pid: int) -> list[int]:
    import pathlib
    out = []
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _running(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_do_not_outlive_a_killed_study(tmp_path):
    import os
    import signal
    import time
    study = tmp_path / "s.yaml"
    study.write_text("strategies:\n  dp: {strategy: global_dp, options: {soc_points: 4001}}\n"
                     "cycles: [wltc_class3b, udds]\n")
    proc = subprocess.Popen([sys.executable, "-m", "emsbench", "run", str(study), "--no-progress", "--workers", "2",
                             "-o", str(tmp_path / "out")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        workers = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = _children(proc.pid)
        assert workers, "no worker started"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.time() + 10
        while time.time() < deadline and any(_running(w) for w in workers):
            time.sleep(0.2)
        alive = [w for w in workers if _running(w)]
        assert not alive, f"workers {alive} outlived the study"
    finally:
        if proc.poll() is None:
            proc.kill()
