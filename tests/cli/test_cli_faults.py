"""What happens when things go wrong during a study: Ctrl-C, a killed worker, an output that goes away,
a damaged run file.  Every finished run is kept, and a resume completes the study with the numbers of an
uninterrupted run."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from emsbench.results import read_run

STUDY = """
strategies: [baseline_cdcs, ddp_ecms]
cycles: [nedc, jp1015_dpm, udds]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
  cd: {soc_initial: 0.8, soc_final: 0.3}
outputs: {tables: false, plots: false, timeseries: false}
"""


def _start(study: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "emsbench", "run", str(study), "--no-progress", "--workers", "2",
                             "-o", str(out), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _metrics(out: Path) -> xr.Dataset:
    root = xr.open_datatree(out / "results.nc").to_dataset()
    return root[["fuel_g", "soc_final", "equivalent_fuel_g"]].load()


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> tuple[Path, xr.Dataset]:
    base = tmp_path_factory.mktemp("ref")
    (base / "s.yaml").write_text(STUDY)
    proc = _start(base / "s.yaml", base / "out")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return base / "s.yaml", _metrics(base / "out")


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def _readable_runs(out: Path) -> int:
    files = sorted((out / "runs").glob("*.nc"))
    for f in files:
        read_run(f)  # every file left behind opens
    return len(files)


def test_ctrl_c_at_random_moments(uninterrupted, tmp_path):
    study, expected = uninterrupted
    rng = random.Random(20261215)
    out = tmp_path / "out"
    for _ in range(4):
        proc = _start(study, out, "--resume")
        time.sleep(rng.uniform(0.3, 8.0))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode in (130, 0), err
        assert "Traceback" not in err and "Exception" not in err, err
        if proc.returncode == 130:
            assert err.strip().splitlines()[-1].startswith("emsbench: interrupted"), err
        _readable_runs(out)
    proc = _start(study, out, "--resume")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    _same(expected, _metrics(out))


def _wait_for_runs(out: Path, n: int, proc: subprocess.Popen, timeout_s: float = 120) -> None:
    deadline = time.time() + timeout_s
    while time.time() < deadline and proc.poll() is None:
        if len(list((out / "runs").glob("*.nc"))) >= n:
            return
        time.sleep(0.1)
    pytest.fail("the study did not write its first runs")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_worker_loses_only_its_runs(uninterrupted, tmp_path):
    study, expected = uninterrupted
    out = tmp_path / "out"
    proc = _start(study, out)
    _wait_for_runs(out, 2, proc)
    workers = [int(p.parent.name) for p in Path("/proc").glob("[0-9]*/stat")
               if p.read_text().rsplit(")", 1)[1].split()[1] == str(proc.pid)
               and "spawn_main" in (p.parent / "cmdline").read_text()]
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode in (0, 1), err  # 1: runs recorded as failed (the dead worker's and the pool's)
    assert "Traceback" not in err
    kept = _readable_runs(out)
    assert kept >= 2
    proc = _start(study, out, "--resume")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    _same(expected, _metrics(out))


def test_an_output_that_goes_away_stops_cleanly(uninterrupted, tmp_path):
    study, expected = uninterrupted
    out = tmp_path / "out"
    proc = _start(study, out)
    _wait_for_runs(out, 2, proc)
    (out / "runs").rename(out / "runs.moved")  # the folder vanishes and a file takes its name
    (out / "runs").write_text("in the way")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("s:")]
    assert lines[-1].startswith("emsbench: error: cannot write the run") and "--resume" in lines[-1], err
    assert "Traceback" not in err
    (out / "runs").unlink()
    (out / "runs.moved").rename(out / "runs")
    assert _readable_runs(out) >= 2
    proc = _start(study, out, "--resume")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    _same(expected, _metrics(out))


def test_resume_redoes_a_damaged_run_file(uninterrupted, tmp_path):
    study, expected = uninterrupted
    out = tmp_path / "out"
    proc = _start(study, out)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    victim = sorted((out / "runs").glob("baseline_cdcs--nedc--cs*.nc"))[0]
    # one bit of one stored SoC value (the time series are compressed: changed through the file's API, so the
    # file stays readable and only the digest can tell)
    with netCDF4.Dataset(victim, "a") as nc:
        names = list(nc.variables["timeseries_float64_name"][:])
        var = nc.variables["timeseries_float64"]
        row = np.array(var[names.index("soc")], dtype="<f8")
        row.view("<u8")[2] ^= np.uint64(0x10 << 24)
        var[names.index("soc")] = row
    assert read_run(victim)[0].timeseries["soc"].values[2] == row[2]  # stored, and unlike the digest
    proc = _start(study, out, "--resume")
    outp, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert "(1 computed, 11 reused)" in outp, outp
    _same(expected, _metrics(out))


def test_after_ctrl_c_a_thread_that_would_hang_the_shutdown_does_not_keep_the_process():
    """The pool's thread can wait forever for a result half written by a stopped worker; the
    interpreter's shutdown joins it.  After Ctrl-C the program ends anyway, with 130 and nothing more."""
    code = textwrap.dedent("""
        import threading
        from emsbench import cli
        from emsbench.cli import parser
        threading.Thread(target=threading.Event().wait).start()  # joined at shutdown, never ends
        cli.main = lambda argv=None: 130
        cli.entry()
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130 and proc.stderr == ""


def test_after_ctrl_c_the_pools_teardown_on_a_closed_pipe_prints_nothing():
    """At shutdown the process pool's exit handler wakes its thread through a pipe that the interrupted pool
    may already have closed (seen in test_ctrl_c_at_random_moments: OSError EBADF, printed as 'Exception
    ignored ... Traceback').  After Ctrl-C that teardown error is not shown: the program ends with 130 alone."""
    code = textwrap.dedent("""
        import threading
        from emsbench import cli
        from emsbench.cli import parser

        def closed_pipe():
            raise OSError(9, "Bad file descriptor")

        threading._register_atexit(closed_pipe)  # where concurrent.futures registers its exit handler
        cli.main = lambda argv=None: 130
        cli.entry()
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130 and proc.stderr == "", proc.stderr


@pytest.mark.parametrize("code", [0, 1, 2, 130])
def test_a_ctrl_c_during_the_interpreters_exit_changes_nothing(code):
    """Once the command has returned, the work is over: a Ctrl-C during the interpreter's shutdown (a second
    or more after a study) neither prints a traceback from an exit handler nor ends the process by SIGINT
    (seen in test_ctrl_c_at_random_moments: exit -2 with no line after the study had printed its table)."""
    script = textwrap.dedent(f"""
        import atexit, os, signal, time
        from emsbench import cli
        from emsbench.cli import parser

        def ctrl_c_at_exit():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the signal is delivered while the exit handlers run

        atexit.register(ctrl_c_at_exit)
        cli.main = lambda argv=None: {code}
        cli.entry()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == code and proc.stderr == "", proc.stderr


def test_a_ctrl_c_while_the_command_line_is_imported_is_one_line_and_130():
    """The program's first moments: a Ctrl-C while ``emsbench.cli`` and what it imports are loaded ends with
    130 and the one line, as during a command (the entry point imports the command line itself)."""
    script = textwrap.dedent("""
        import sys

        class CtrlC:
            def find_spec(self, name, path=None, target=None):
                if name == "emsbench.cli":
                    raise KeyboardInterrupt

        sys.meta_path.insert(0, CtrlC())
        from emsbench.__main__ import run
        run()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130 and proc.stderr == "emsbench: interrupted\n", proc.stderr


def test_the_installed_program_enters_through_the_guarded_entry_point():
    """The ``emsbench`` script and ``python -m emsbench`` both start with :func:`emsbench.__main__.run`."""
    from importlib.metadata import entry_points

    (script,) = [e for e in entry_points(group="console_scripts") if e.name == "emsbench"]
    assert script.value == "emsbench.__main__:run"


def test_a_ctrl_c_that_c_code_swallows_is_raised_again():
    """Some extension modules clear the error of code they call back (while they are imported, say), and the
    KeyboardInterrupt raised there is lost: the program went on (a study ran to its end after a Ctrl-C in its
    first seconds).  The command line raises it again until it is taken: exit 130, one line, within seconds."""
    script = textwrap.dedent("""
        import os, signal, sys, time
        from emsbench import cli
        from emsbench.cli import parser

        def swallowing_command(args):
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.5)
            except KeyboardInterrupt:
                pass  # as C code that clears the error
            time.sleep(30)  # the command goes on
            return 0

        parser.cmd_list = swallowing_command  # the parser binds each command's function
        sys.argv = ["emsbench", "list"]
        cli.entry()
    """)
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130 and proc.stderr == "emsbench: interrupted\n", proc.stderr
    assert time.monotonic() - started < 20


def test_a_ctrl_c_in_a_callback_python_cannot_raise_from_is_one_line_and_130():
    """A Ctrl-C that lands in a weakref callback (or a ``__del__``) run by the garbage collector cannot be
    raised there: Python printed it as "Exception ignored in ... KeyboardInterrupt" and went on (seen in
    scripts/stress_ctrl_c.py while the figures were drawn).  It is raised again, and nothing is printed
    but the one line."""
    script = textwrap.dedent("""
        import os, signal, sys, time, weakref
        from emsbench import cli
        from emsbench.cli import parser

        class Drawn:
            pass

        def command(args):
            def callback(ref):  # the signal's handler raises here: unraisable
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.5)

            drawn = Drawn()
            ref = weakref.ref(drawn, callback)
            del drawn  # the callback runs now
            time.sleep(30)  # the command goes on
            return 0

        parser.cmd_list = command  # the parser binds each command's function
        sys.argv = ["emsbench", "list"]
        cli.entry()
    """)
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 130 and proc.stderr == "emsbench: interrupted\n", proc.stderr
    assert time.monotonic() - started < 20


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the C library's exit handlers through ctypes")
@pytest.mark.parametrize("code", [1, 2, 130])
def test_an_interrupted_or_failed_command_ends_after_the_exit_handlers_without_the_finalisation(code):
    """After Ctrl-C (or an error, or a lost worker) the program runs threading's exit hooks (the process
    pool's) and the atexit handlers, as the interpreter's shutdown would, then ends with its code by
    ``os._exit``: the interpreter's finalisation, where a daemon thread still running crashed the process
    once in scripts/stress_ctrl_c.py (after the one line: "Fatal Python error: PyThreadState_Get ... Python
    runtime state: finalizing", exit -6), never comes.  The C library's exit handlers run only in that
    finalisation's ``exit()``, so one registered there marks it: ``abort`` would end the process by SIGABRT."""
    script = textwrap.dedent(f"""
        import atexit, ctypes, sys, threading
        from emsbench import cli
        from emsbench.cli import parser

        threading._register_atexit(lambda: sys.stderr.write("threading's exit hooks ran\\n"))
        atexit.register(lambda: sys.stderr.write("exit handlers ran\\n"))
        libc = ctypes.CDLL(None)
        libc.__cxa_atexit(ctypes.cast(libc.abort, ctypes.c_void_p), None, None)  # run by exit(), at the end
        cli.main = lambda argv=None: {code}
        cli.entry()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == code, proc.stderr
    assert proc.stderr == "threading's exit hooks ran\nexit handlers ran\n"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the C library's exit handlers through ctypes")
def test_the_finalisation_marker_of_the_test_above_works():
    """A command that succeeds ends through the interpreter's finalisation: there the marker aborts."""
    script = textwrap.dedent("""
        import ctypes
        from emsbench import cli
        from emsbench.cli import parser

        libc = ctypes.CDLL(None)
        libc.__cxa_atexit(ctypes.cast(libc.abort, ctypes.c_void_p), None, None)
        cli.main = lambda argv=None: 0
        cli.entry()
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == -6, (proc.returncode, proc.stderr)
