"""``emsbench bench --startup``: the start-up of the command line, timed as whole processes.

Each case is one ``emsbench`` command run as a fresh process
(``python -m emsbench ...`` with this interpreter), from its start to its
end: the interpreter's start, the imports, the plugins, the work and the
interpreter's shutdown.  Each command is run once untimed (numba's kernels
are compiled there if their code changed since the cache was written, and
the files are read into the operating system's cache), then ``repeat`` times;
the record holds the median, min and max wall time and the median processor
time (user + system) of those runs.  (No memory figure: a child's peak
resident set size as the kernel reports it includes its parent's at the
fork.)

Targets (issue 23), on a quiet machine: ``emsbench list`` and ``emsbench
cycles udds`` within 1 s, ``emsbench solve --strategy ddp_ecms --cycle
wltc_class3b`` within 2.5 s (its solve takes about 0.4 s of it).  On a
machine that other work shares, the wall times include waiting for the
processor; the processor times are the steadier figures then, and the table
notes the load average and the number of cores at the start.  It notes too
how many of the package's modules have a bytecode cache: where Python writes
none (``PYTHONDONTWRITEBYTECODE``) a source checkout's modules are compiled
in every process (about 0.1-0.2 s).  A benchmark reports; it does not fail a
test suite.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

from emsbench.text import format_table


@dataclass(frozen=True)
class StartupCase:
    """One command, timed as a whole process, and its target median wall time [s]."""

    args: tuple[str, ...]
    target_s: float

    @property
    def label(self) -> str:
        return "emsbench " + " ".join(self.args)


STARTUP_CASES: list[StartupCase] = [
    StartupCase(("list",), 1.0),
    StartupCase(("cycles", "udds"), 1.0),
    StartupCase(("solve", "--strategy", "ddp_ecms", "--cycle", "wltc_class3b"), 2.5),
]


def run_process(args: tuple[str, ...]) -> dict[str, Any]:
    """Run ``python -m emsbench *args`` once: wall and processor time [s], exit code, stderr."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "emsbench", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own processor time
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    proc.stderr.close()
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "returncode": proc.returncode, "stderr": err}


def run_startup_case(case: StartupCase, repeat: int = 5) -> dict[str, Any]:
    """Time one command: one untimed run, then `repeat` timed ones (see the module docstring)."""
    runs = [run_process(case.args) for _ in range(repeat + 1)][1:]
    walls = [r["wall_s"] for r in runs]
    record: dict[str, Any] = {
        "kind": "startup", "command": case.label, "repeat": repeat,
        "median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls),
        "cpu_median_s": statistics.median(r["cpu_s"] for r in runs), "status": "ok",
        "target_median_s": case.target_s,
    }
    failed = [r for r in runs if r["returncode"] != 0]
    if failed:
        last = (failed[0]["stderr"].strip().splitlines() or [""])[-1]
        record["status"] = "failed"
        record["failed"] = f"exit {failed[0]['returncode']}: {last}"
    record["meets_median_s"] = bool(not failed and record["median_s"] <= case.target_s)
    return record


def _cached_modules() -> tuple[int, int]:
    """(modules of the emsbench package with a current bytecode cache, all its modules)."""
    import importlib.util
    from pathlib import Path

    import emsbench
    import emsbench.plugins

    sources = [p for pkg in (emsbench, emsbench.plugins) for p in Path(pkg.__file__).parent.rglob("*.py")]
    cached = 0
    for src in sources:
        pyc = Path(importlib.util.cache_from_source(str(src)))
        cached += pyc.is_file() and pyc.stat().st_mtime >= src.stat().st_mtime
    return cached, len(sources)


def machine_note() -> dict[str, Any]:
    """What the figures depend on beyond the code: cores, load average, bytecode caches of the package."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    cached, modules = _cached_modules()
    return {"cores": os.cpu_count(), "load_average_1min": load, "bytecode_cached_modules": cached,
            "modules": modules, "writes_bytecode": not sys.flags.dont_write_bytecode}


def run_startup(cases: list[StartupCase] | None = None, repeat: int = 5, progress=None) -> list[dict[str, Any]]:
    """Every start-up case (default: :data:`STARTUP_CASES`); each record carries :func:`machine_note`."""
    note = machine_note()
    records = []
    for case in cases if cases is not None else STARTUP_CASES:
        if progress is not None:
            progress(f"bench: start-up, {case.label} x{repeat} (whole processes) ...")
        records.append({**run_startup_case(case, repeat), **note})
    return records


def format_startup(records: list[dict[str, Any]]) -> str:
    """Plain-text table of the start-up records."""
    if not records:
        return ""
    head = ["start-up (whole process)", "runs", "median [s]", "min [s]", "max [s]", "CPU [s]", "status", "target"]
    rows = []
    for r in records:
        target = f"median <= {r['target_median_s']:g} s " + ("ok" if r["meets_median_s"] else "MISSED")
        rows.append([r["command"], str(r["repeat"]), f"{r['median_s']:.2f}", f"{r['min_s']:.2f}",
                     f"{r['max_s']:.2f}", f"{r['cpu_median_s']:.2f}", r.get("failed", r["status"]), target])
    r = records[0]
    load = "unknown" if r["load_average_1min"] is None else f"{r['load_average_1min']:.1f}"
    missing = r["modules"] - r["bytecode_cached_modules"]
    caches = f"{r['bytecode_cached_modules']} of emsbench's {r['modules']} modules had a bytecode cache" + (
        " (PYTHONDONTWRITEBYTECODE: the others are compiled in every run)" if missing and not r["writes_bytecode"]
        else "")
    return (format_table(head, rows) + f"\nwall median of {r['repeat']} runs after one untimed; {r['cores']} cores, "
            f"load average {load} at the start (the targets are for a quiet machine); {caches}")
