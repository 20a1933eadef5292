"""``emsbench bench --growth [K,...]``: how the optimisers' cost grows with the route.

``ddp_ecms`` and ``global_dp`` (1001 SoC points, all modes, no band
refinement) on ``wltc_class3b*k`` (the cycle driven k times), charge
sustaining at 0.5 on ``spa_t8``.  Every (strategy, k) runs in a fresh
Python process, so its peak resident set size is its own.  The record of
each holds:

- ``intervals``; ``solve_s`` (wall) and ``cpu_s`` (processor time) of one
  solve, the median of ``repeat`` solves for ``ddp_ecms``, one solve for
  ``global_dp``; the first solve of a process is not timed where it is
  repeated (the kernels load then);
- ``peak_mib``: Python's allocations during one more solve (tracemalloc),
  and ``max_rss_mib``, the process's peak resident set size (numpy's
  arrays, numba's compiler and the interpreter);
- ``per_interval_ms``: ``solve_s`` per interval, and ``growth``: that over
  the same at k = 1 (1.0 is linear growth).

A benchmark reports; it does not fail a test suite.
"""

from __future__ import annotations

import json
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from typing import Any

from emsbench.text import format_table

#: Route multiples of the growth table (docs/performance.md).
DEFAULT_MULTIPLES = (1, 2, 4, 8)
#: The strategies and their options.
STRATEGIES: dict[str, dict] = {"ddp_ecms": {}, "global_dp": {"soc_points": 1001, "refine": 0}}
#: Timed solves per process (``global_dp`` is timed once: at k = 8 a solve takes minutes).
REPEAT = {"ddp_ecms": 3, "global_dp": 1}


def measure(strategy: str, k: int) -> dict[str, Any]:
    """One (strategy, k) record, measured in this process (see the module docstring)."""
    from emsbench.problem import Scenario
    from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
    from emsbench.single import build_problem

    problem = build_problem(resolve_cycle(f"wltc_class3b*{k}"), resolve_vehicle("spa_t8"),
                            Scenario(0.5, 0.5), 1.0)
    repeat = REPEAT[strategy]
    if repeat > 1:
        make_strategy(strategy, STRATEGIES[strategy]).solve(problem)  # loads the kernels, not timed
    walls, cpus = [], []
    for _ in range(repeat):
        s = make_strategy(strategy, STRATEGIES[strategy])
        t0, c0 = time.perf_counter(), time.process_time()
        s.solve(problem)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    tracemalloc.start()
    try:
        make_strategy(strategy, STRATEGIES[strategy]).solve(problem)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return {"kind": "growth", "strategy": strategy, "cycle": f"wltc_class3b*{k}", "k": k,
            "intervals": problem.n_intervals, "options": STRATEGIES[strategy], "repeat": repeat,
            "solve_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "peak_mib": peak / 2 ** 20,
            "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_growth(multiples=DEFAULT_MULTIPLES, strategies=tuple(STRATEGIES), progress=None) -> list[dict[str, Any]]:
    """Every (strategy, k) in its own process; ``growth`` relative to the smallest k of each strategy."""
    records = []
    for strategy in strategies:
        for k in multiples:
            if progress is not None:
                progress(f"bench: growth, {strategy} on wltc_class3b*{k} ...")
            code = (f"import json; from emsbench.bench.growth import measure; "
                    f"print(json.dumps(measure({strategy!r}, {int(k)})))")
            done = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True)
            if done.returncode != 0:
                tail = done.stderr.strip().splitlines()[-1:] or [f"exit code {done.returncode}"]
                records.append({"kind": "growth", "strategy": strategy, "k": k, "failed": tail[0]})
                continue
            records.append(json.loads(done.stdout.strip().splitlines()[-1]))
    for strategy in strategies:
        mine = [r for r in records if r["strategy"] == strategy and "solve_s" in r]
        if not mine:
            continue
        base = min(mine, key=lambda r: r["k"])
        for r in mine:
            r["per_interval_ms"] = 1e3 * r["solve_s"] / r["intervals"]
            r["growth"] = r["per_interval_ms"] / base["per_interval_ms"]
    return records


def format_growth(records: list[dict[str, Any]]) -> str:
    """Plain-text table of the growth records."""
    head = ["strategy", "k", "intervals", "solve [s]", "CPU [s]", "per interval [ms]", "vs smallest k",
            "peak [MiB]", "max RSS [MiB]"]
    rows = []
    for r in records:
        if "failed" in r:
            rows.append([r["strategy"], str(r["k"]), "-", "-", "-", "-", "-", "-", f"failed: {r['failed']}"])
            continue
        rows.append([r["strategy"], str(r["k"]), str(r["intervals"]), f"{r['solve_s']:.3f}", f"{r['cpu_s']:.3f}",
                     f"{r['per_interval_ms']:.3f}", f"{r['growth']:.2f}", f"{r['peak_mib']:.0f}",
                     f"{r['max_rss_mib']:.0f}"])
    return ("growth: wltc_class3b*k, charge sustaining at 0.5 on spa_t8 (global_dp: 1001 SoC points, "
            "no refinement); 'vs smallest k': time per interval over that at the smallest k, 1.00 is linear\n"
            + format_table(head, rows))
