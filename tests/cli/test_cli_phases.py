"""A Ctrl-C or a failed write in each phase of a study's life, chosen by phase (``emsbench.faults``), not by
clock: the real command line in a subprocess ends with one line that says what is saved (130 for Ctrl-C, 2
for a write), leaves no part of a file under its name, and ``--resume`` finishes the study without
computing the saved runs again, with the numbers of an uninterrupted run.  And one folder, one study: a
second study on the same output folder is refused while the first runs."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from emsbench.faults import FAIL_VARIABLE, INTERRUPT_VARIABLE
from emsbench.results import read_run

STUDY = """
name: phases
strategies: [baseline_cdcs]
cycles: [jp1015_dpm]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
  cd: {soc_initial: 0.8, soc_final: 0.3}
  low: {soc_initial: 0.4, soc_final: 0.4}
outputs: {tables: true, plots: true, timeseries: false, report: true}  # two figures: quick
"""
N_RUNS = 3
METRICS = ["fuel_g", "soc_final", "equivalent_fuel_g", "electric_energy_kwh", "ice_starts"]


def _run(study: Path, out: Path, *extra: str, env: dict[str, str] | None = None,
         timeout_s: float = 600) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k not in (INTERRUPT_VARIABLE, FAIL_VARIABLE)}
    return subprocess.run([sys.executable, "-m", "emsbench", "run", str(study), "--no-progress", "--workers", "1",
                           "-o", str(out), *extra], capture_output=True, text=True, timeout=timeout_s,
                          env={**environ, **(env or {})})


def _lines(err: str) -> list[str]:
    """stderr without the study's own first line ("phases: 1 strategy x ...")."""
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("phases: ")]


def _metrics(path: Path) -> xr.Dataset:
    with xr.open_datatree(path) as tree:
        return tree.to_dataset()[METRICS].load()


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    for name in METRICS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def _run_files(out: Path) -> dict[str, int]:
    """Each run file that opens as a run, with its modification time [ns]."""
    files = sorted((out / "runs").glob("*.nc"))
    for f in files:
        read_run(f)
    return {f.name: f.stat().st_mtime_ns for f in files}


def _no_partial_files(out: Path) -> None:
    assert sorted(out.rglob("*.tmp")) == [], "a temporary file was left behind"


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> tuple[Path, xr.Dataset, int]:
    base = tmp_path_factory.mktemp("phases")
    (base / "s.yaml").write_text(STUDY)
    proc = _run(base / "s.yaml", base / "out")
    assert proc.returncode == 0, proc.stderr
    figures = len(list((base / "out" / "figures").glob("*.png")))
    assert figures == 2 and (base / "out" / "report.html").is_file()
    return base / "s.yaml", _metrics(base / "out" / "results.nc"), figures


def _resume_completes(study: Path, out: Path, expected: xr.Dataset, figures: int, computed: int) -> None:
    before = _run_files(out)
    proc = _run(study, out, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"({computed} computed, {N_RUNS - computed} reused)" in proc.stdout, proc.stdout
    after = _run_files(out)
    assert len(after) == N_RUNS
    assert {name: after[name] for name in before} == before, "a saved run file was written again"
    _same(expected, _metrics(out / "results.nc"))
    for name in ("table.md", "table.csv", "report.html"):
        assert (out / name).is_file(), name
    assert len(list((out / "figures").glob("*.png"))) == figures
    _no_partial_files(out)


#: (point, runs saved, results.nc written, figures written: None for all) after a Ctrl-C there
CTRL_C = [
    ("runs", 0, False, 0),
    ("run_file:2", 1, False, 0),
    ("assembly", N_RUNS, False, 0),
    ("results_nc", N_RUNS, False, 0),
    ("table:2", N_RUNS, True, 0),
    ("figure:1", N_RUNS, True, 0),
    ("figure:2", N_RUNS, True, 1),
    ("figure:2:swallowed", N_RUNS, True, 1),  # matplotlib's "Invalid affine transformation matrix" instead
    ("report", N_RUNS, True, None),
    ("summary", N_RUNS, True, None),
]


@pytest.mark.parametrize(("point", "runs", "results", "figures"), CTRL_C, ids=[c[0] for c in CTRL_C])
def test_a_ctrl_c_in_each_phase_is_130_one_line_and_resume_finishes(uninterrupted, tmp_path, point, runs,
                                                                    results, figures):
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    proc = _run(study, out, env={INTERRUPT_VARIABLE: point})
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception" not in proc.stderr, proc.stderr
    (line,) = _lines(proc.stderr)
    assert line.startswith("emsbench: interrupted"), line
    assert len(_run_files(out)) == runs
    _no_partial_files(out)
    if results:  # written whole: the uninterrupted run's numbers
        _same(expected, _metrics(out / "results.nc"))
    else:
        assert not (out / "results.nc").exists()
    assert len(list((out / "figures").glob("*.png"))) == (n_figures if figures is None else figures)
    if point == "summary":  # the study had returned: everything is saved
        assert "the study is complete" in line and (out / "report.html").is_file(), line
        return
    assert f"--resume -o {out}" in line and f"{runs} " in line, line
    assert not (out / "report.html").exists()
    _resume_completes(study, out, expected, n_figures, computed=N_RUNS - runs)


def test_a_ctrl_c_after_the_command_returned_changes_nothing(uninterrupted, tmp_path):
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    proc = _run(study, out, env={INTERRUPT_VARIABLE: "exit"})
    assert proc.returncode == 0 and _lines(proc.stderr) == [], proc.stderr
    _same(expected, _metrics(out / "results.nc"))
    assert len(list((out / "figures").glob("*.png"))) == n_figures and (out / "report.html").is_file()


#: (point, the file that fails, runs saved) for a write failure injected there
FAILURES = [
    ("run_file:2", None, 1),  # netCDF4's RuntimeError("NetCDF: HDF error")
    ("results_nc", "results.nc", N_RUNS),  # likewise
    ("table:1", "table.md", N_RUNS),  # OSError: No space left on device
    ("table:2", "table.csv", N_RUNS),
    ("figure:2", None, N_RUNS),
    ("report", "report.html", N_RUNS),
]


@pytest.mark.parametrize(("point", "name", "runs"), FAILURES, ids=[f[0] for f in FAILURES])
def test_a_failed_write_in_each_phase_is_2_one_line_and_resume_finishes(uninterrupted, tmp_path, point, name,
                                                                        runs):
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    proc = _run(study, out, env={FAIL_VARIABLE: point})
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    (line,) = _lines(proc.stderr)
    assert line.startswith("emsbench: error: cannot write ") and f"--resume -o {out}" in line, line
    reason = "NetCDF: HDF error" if point in ("run_file:2", "results_nc") else "No space left on device"
    assert reason in line, line
    if name is not None:
        assert f"{out / name}: " in line and not (out / name).exists(), line
    assert len(_run_files(out)) == runs
    _no_partial_files(out)
    _resume_completes(study, out, expected, n_figures, computed=N_RUNS - runs)


@pytest.mark.parametrize("obstacle", ["results.nc", "table.md", "table.csv", "figures"])
def test_a_real_write_failure_names_the_file_and_resume_finishes(uninterrupted, tmp_path, obstacle):
    """What the operating system refuses: a folder where the file goes (or a file where the figures'
    folder goes)."""
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    out.mkdir()
    if obstacle == "figures":
        (out / obstacle).write_text("in the way")
    else:
        (out / obstacle).mkdir()
        (out / obstacle / "keep").write_text("")  # a folder that os.replace cannot replace
    proc = _run(study, out)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    (line,) = _lines(proc.stderr)
    assert line.startswith(f"emsbench: error: cannot write {out / obstacle}") and "--resume" in line, line
    assert len(_run_files(out)) == N_RUNS
    _no_partial_files(out)
    (out / obstacle).unlink() if obstacle == "figures" else shutil.rmtree(out / obstacle)
    _resume_completes(study, out, expected, n_figures, computed=0)


def test_a_failed_write_keeps_the_earlier_results_file_whole(uninterrupted, tmp_path):
    study, expected, _ = uninterrupted
    out = tmp_path / "out"
    assert _run(study, out).returncode == 0
    before = (out / "results.nc").read_bytes()
    proc = _run(study, out, "--resume", env={FAIL_VARIABLE: "results_nc"})
    assert proc.returncode == 2, proc.stderr
    assert (out / "results.nc").read_bytes() == before
    _no_partial_files(out)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_figures_folder_is_2_one_line(uninterrupted, tmp_path):
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    (out / "figures").chmod(0o555)
    try:
        proc = _run(study, out)
    finally:
        (out / "figures").chmod(0o755)
    assert proc.returncode == 2, proc.stderr
    (line,) = _lines(proc.stderr)
    assert line.startswith(f"emsbench: error: cannot write {out / 'figures'}") and "--resume" in line, line
    _resume_completes(study, out, expected, n_figures, computed=0)


# ---------------------------------------------------------------------------
# One folder, one study
# ---------------------------------------------------------------------------

OTHER_STUDY = """
name: other
strategies: [baseline_cdcs]
cycles: [nedc]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
outputs: {tables: false, plots: false}
"""


def _holding_the_lock(study: Path, out: Path) -> subprocess.Popen:
    """``emsbench run`` started and stopped (SIGSTOP) once it holds the lock of `out`."""
    proc = subprocess.Popen([sys.executable, "-m", "emsbench", "run", str(study), "--no-progress", "--workers", "1",
                             "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if (out / ".lock").read_text().startswith(f"pid {proc.pid}\n"):
                proc.send_signal(signal.SIGSTOP)
                return proc
        except OSError:
            pass
        time.sleep(0.02)
    proc.kill()
    pytest.fail(f"the study did not take the lock: {proc.communicate()}")


def test_a_second_study_on_the_same_folder_is_refused_naming_the_first(uninterrupted, tmp_path):
    study, expected, _ = uninterrupted
    other = tmp_path / "other.yaml"
    other.write_text(OTHER_STUDY)
    out = tmp_path / "out"
    first = _holding_the_lock(study, out)
    try:
        started = time.monotonic()
        second = _run(other, out, timeout_s=120)
        elapsed_s = time.monotonic() - started
    finally:
        first.send_signal(signal.SIGCONT)
    assert second.returncode == 2, second.stderr
    (line,) = [ln for ln in second.stderr.splitlines() if not ln.startswith("other: ")]
    assert line.startswith(f"emsbench: error: {out} is being written by another study (pid {first.pid}: "), line
    assert elapsed_s < 60  # at once: no run computed (a loaded machine starts a process in seconds)
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err  # the first study was not disturbed
    _same(expected, _metrics(out / "results.nc"))
    assert list((out / "runs").glob("baseline_cdcs--nedc*")) == []  # nothing of the second study
    # the lock is gone with its process: the other study may now use the folder
    assert _run(other, tmp_path / "out", timeout_s=600).returncode == 0


def test_a_lock_left_by_a_killed_study_does_not_block(uninterrupted, tmp_path):
    study, expected, n_figures = uninterrupted
    out = tmp_path / "out"
    first = _holding_the_lock(study, out)
    first.kill()
    first.communicate(timeout=60)
    assert (out / ".lock").read_text().startswith(f"pid {first.pid}\n")  # the file stays; its lock went
    proc = _run(study, out, "--resume")
    assert proc.returncode == 0, proc.stderr
    _same(expected, _metrics(out / "results.nc"))


def test_the_lock_is_released_when_a_study_raises_in_process(tmp_path):
    """Library use: run_study releases the folder however it ends (here: the executor fails at once)."""
    from emsbench.study import load_study, run_study
    from emsbench.study.lock import output_lock

    class Broken:
        def run(self, fn, tasks):
            raise RuntimeError("no workers")
            yield

    (tmp_path / "s.yaml").write_text(STUDY)
    with pytest.raises(RuntimeError, match="no workers"):
        run_study(load_study(tmp_path / "s.yaml"), tmp_path / "out", executor=Broken(), progress=False)
    with output_lock(tmp_path / "out"):  # would raise OutputLocked if the study still held it
        pass
