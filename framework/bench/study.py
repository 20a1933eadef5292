"""``emsbench bench --study-overhead [RUNS]``: what a study costs beyond its strategies.

A sweep of `runs` variants of ``baseline_cdcs`` on UDDS (its option
``ice_on_power_kw`` from 15 to 35 kW; the problem is the same for every
run) is run as a study on local worker processes, in a temporary folder,
with the run files, ``results.nc`` and the tables; no figures.  The record
holds:

- ``wall_s`` and ``runs_per_s`` of the whole study (process start, problem
  building, the runs, the run files, the assembly of ``results.nc``);
- ``strategy_s``: the strategies' own time, the sum of the runs'
  ``solve_time_s``;
- ``overhead_per_run_ms``: the wall time the study spends beyond its
  strategies, per run, ``(wall_s - strategy_s / workers) / runs`` (target:
  at most 20 ms), and ``overhead_share``, its share of the wall time;
- ``assemble_s``: of that, the assembly (run files -> ``results.nc`` and the
  tables), timed once more on the finished folder;
- ``cpu_main_s`` and ``cpu_workers_s``: processor time of the study's
  process and of its workers (the workers' includes the strategies);
- ``strategy_cpu_per_run_ms``: the strategy's processor time per solve,
  measured in this process on three of the sweep's values, and
  ``overhead_cpu_per_run_ms``, the processor time of the study beyond it,
  ``(cpu_main_s + cpu_workers_s) / runs - strategy_cpu_per_run_ms``;
- ``results_bytes``, ``run_files_bytes`` and their ``bytes_per_run``.

On a machine that other work shares, the wall figures include waiting for
the processor; the processor times are the steadier figures then.  A
benchmark reports; it does not fail a test suite.
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from emsbench.executors import LocalExecutor
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.results import open_results
from emsbench.single import build_problem
from emsbench.study import load_study, run_study
from emsbench.study.assemble import assemble_study
from emsbench.text import format_table

#: Default number of runs of ``emsbench bench --study-overhead`` without a count.
DEFAULT_RUNS = 100
#: Target of the study overhead per run [ms] (issue tracker).
TARGET_OVERHEAD_MS = 20.0


def overhead_study_text(runs: int, cycle: str = "udds") -> str:
    """The study file of the benchmark: `runs` values of ``ice_on_power_kw`` for ``baseline_cdcs``."""
    values = [round(15.0 + 20.0 * i / max(runs - 1, 1), 6) for i in range(runs)]
    return (f"name: study_overhead\n"
            f"description: {runs} variants of baseline_cdcs on {cycle} (emsbench bench --study-overhead)\n"
            "vehicle: spa_t8\n"
            "strategies:\n  baseline: {strategy: baseline_cdcs}\n"
            f"cycles: [{cycle}]\n"
            "sweeps:\n  mode: grid\n  parameters:\n"
            f"    strategy.baseline.ice_on_power_kw: {values}\n"
            "outputs: {tables: true, plots: false}\n")


def _cpu_s(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def _bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def run_study_overhead(runs: int = DEFAULT_RUNS, workers: int = 2, cycle: str = "udds",
                       progress=None) -> dict[str, Any]:
    """Run the overhead study (see the module docstring) and return its record."""
    if runs < 1 or workers < 1:
        raise ValueError("runs and workers must be >= 1")
    with tempfile.TemporaryDirectory(prefix="emsbench-study-overhead-") as tmp:
        path = Path(tmp) / "study_overhead.yaml"
        path.write_text(overhead_study_text(runs, cycle), encoding="utf-8")
        out = Path(tmp) / "out"
        if progress is not None:
            progress(f"bench: study overhead, {runs} runs of baseline_cdcs on {cycle} on {workers} workers ...")
        main0, children0 = _cpu_s(resource.RUSAGE_SELF), _cpu_s(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        study = load_study(path)
        outcome = run_study(study, out, executor=LocalExecutor(workers), progress=False)
        wall = time.perf_counter() - t0
        cpu_main = _cpu_s(resource.RUSAGE_SELF) - main0
        cpu_workers = _cpu_s(resource.RUSAGE_CHILDREN) - children0
        t1 = time.perf_counter()
        assemble_study(study, out)
        assemble = time.perf_counter() - t1
        tree = open_results(outcome.results_path)
        solve = np.asarray(tree["solve_time_s"].values, dtype=float)
        statuses = {str(s) for s in np.asarray(tree["status"].values).ravel()}
        results_bytes = outcome.results_path.stat().st_size
        run_bytes = _bytes(out / "runs")
    strategy_cpu = _strategy_cpu_s(runs, cycle)
    strategy = float(np.nansum(solve))
    overhead = wall - strategy / workers
    record: dict[str, Any] = {
        "kind": "study_overhead", "strategy": "baseline_cdcs", "cycle": cycle, "runs": runs, "workers": workers,
        "wall_s": wall, "runs_per_s": runs / wall, "strategy_s": strategy,
        "strategy_per_run_ms": 1e3 * strategy / runs,
        "overhead_per_run_ms": 1e3 * overhead / runs, "overhead_share": overhead / wall,
        "assemble_s": assemble, "cpu_main_s": cpu_main, "cpu_workers_s": cpu_workers,
        "strategy_cpu_per_run_ms": 1e3 * strategy_cpu,
        "overhead_cpu_per_run_ms": 1e3 * ((cpu_main + cpu_workers) / runs - strategy_cpu),
        "results_bytes": results_bytes, "run_files_bytes": run_bytes,
        "results_bytes_per_run": results_bytes / runs, "run_file_bytes_per_run": run_bytes / runs,
        "status": ",".join(sorted(statuses)),
        "target_overhead_per_run_ms": TARGET_OVERHEAD_MS,
    }
    record["meets_overhead_per_run_ms"] = bool(record["overhead_per_run_ms"] <= TARGET_OVERHEAD_MS)
    return record


def _strategy_cpu_s(runs: int, cycle: str) -> float:
    """Mean processor time [s] of one ``baseline_cdcs`` solve at three of the sweep's option values."""
    problem = build_problem(resolve_cycle(cycle), resolve_vehicle("spa_t8"), Scenario(0.5, 0.5), 1.0)
    times = []
    for kw in sorted({15.0, 25.0, 35.0} if runs > 2 else {15.0}):
        strategy = make_strategy("baseline_cdcs", {"ice_on_power_kw": kw})
        t0 = time.process_time()
        strategy.solve(problem)
        times.append(time.process_time() - t0)
    return float(np.mean(times))


def format_study_overhead(record: dict[str, Any]) -> str:
    """Plain-text table of one study-overhead record."""
    r = record
    head = ["runs", "workers", "wall [s]", "runs/s", "strategy [ms/run]", "overhead [ms/run]", "share",
            "assemble [s]", "CPU strategy [ms/run]", "CPU overhead [ms/run]", "results.nc [kB/run]",
            "run files [kB/run]"]
    row = [str(r["runs"]), str(r["workers"]), f"{r['wall_s']:.1f}", f"{r['runs_per_s']:.2f}",
           f"{r['strategy_per_run_ms']:.1f}", f"{r['overhead_per_run_ms']:.1f}"
           + ("" if r["meets_overhead_per_run_ms"] else " MISSED"), f"{r['overhead_share']:.1%}",
           f"{r['assemble_s']:.2f}", f"{r['strategy_cpu_per_run_ms']:.1f}", f"{r['overhead_cpu_per_run_ms']:.1f}",
           f"{r['results_bytes_per_run'] / 1e3:.1f}", f"{r['run_file_bytes_per_run'] / 1e3:.1f}"]
    return (f"study overhead: {r['strategy']} on {r['cycle']}, a sweep of {r['runs']} option values "
            f"(target: at most {r['target_overhead_per_run_ms']:.0f} ms per run beyond the strategies)\n"
            + format_table(head, [row]))
