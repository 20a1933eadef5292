"""``emsbench bench``: speed and memory figures of a fixed set of problems.

Each case is a strategy on a built-in cycle with the default vehicle,
charge sustaining at SoC 0.5 on the 1 s grid.  The wall time covers the
strategy's complete ``solve`` (candidate tables, bisection and split
included; the problem set-up excluded), repeated ``repeat`` times; the
median is reported with the strategy's own median time per costate step and
its number of steps.  Peak memory is measured in one further run with
tracemalloc (Python and numpy allocations).

Targets (issue tracker): ``ddp_ecms`` on WLTC class 3b within 1.0 s median,
20 ms per bisection step and 1 GiB.  A benchmark reports figures; it does not
fail a test suite.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .evaluator import evaluate
from .problem import Scenario
from .registry import make_strategy, resolve_cycle, resolve_vehicle
from .solve import build_problem


@dataclass(frozen=True)
class BenchCase:
    """One benchmark problem."""

    strategy: str
    cycle: str
    options: dict = field(default_factory=dict)
    vehicle: str = "spa_t8"
    soc: float = 0.5
    dt_s: float = 1.0
    targets: dict = field(default_factory=dict)  # e.g. {"median_s": 1.0, "step_median_s": 0.02, "peak_mib": 1024}

    @property
    def label(self) -> str:
        return f"{self.strategy}/{self.cycle}"


#: The fixed set; later strategies append their own cases.
BENCH_CASES: list[BenchCase] = [
    BenchCase("ddp_ecms", "nedc"),
    BenchCase("ddp_ecms", "wltc_class3b", targets={"median_s": 1.0, "step_median_s": 0.02, "peak_mib": 1024.0}),
    BenchCase("baseline_cdcs", "wltc_class3b"),
    BenchCase("ddp_ecms_extended", "wltc_class3b", targets={"ratio_to_ddp_ecms": 30.0}),
]


def run_case(case: BenchCase, repeat: int = 5) -> dict[str, Any]:
    """Time one case; returns its record."""
    vehicle = resolve_vehicle(case.vehicle)
    problem = build_problem(resolve_cycle(case.cycle), vehicle, Scenario(case.soc, case.soc), case.dt_s)
    times, steps, step_medians = [], [], []
    decisions = None
    for _ in range(repeat):
        strategy = make_strategy(case.strategy, case.options)
        t0 = time.perf_counter()
        decisions = strategy.solve(problem)
        times.append(time.perf_counter() - t0)
        steps.append(decisions.info.get("bisection_steps", 0))
        step_medians.append(decisions.info.get("step_median_s", float("nan")))
    tracemalloc.start()
    try:
        make_strategy(case.strategy, case.options).solve(problem)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    ev = evaluate(problem, decisions)
    record: dict[str, Any] = {
        "strategy": case.strategy, "cycle": case.cycle, "vehicle": case.vehicle, "dt_s": case.dt_s,
        "intervals": problem.n_intervals, "modes": problem.n_modes, "repeat": repeat,
        "median_s": statistics.median(times), "min_s": min(times), "max_s": max(times),
        "step_median_s": float(np.nanmedian(step_medians)) if any(np.isfinite(step_medians)) else None,
        "steps": int(statistics.median(steps)), "peak_mib": peak / 2 ** 20,
        "status": ev.status, "fuel_g": ev.metrics["fuel_g"],
        "soc_error": ev.metrics["soc_final"] - case.soc,
    }
    for key, limit in case.targets.items():
        record[f"target_{key}"] = limit
        if key in record:
            record[f"meets_{key}"] = bool(record[key] is not None and record[key] <= limit)
    return record


def run_bench(cases: list[BenchCase] | None = None, repeat: int = 5, progress=None) -> list[dict[str, Any]]:
    """Run every case (default: :data:`BENCH_CASES`)."""
    records = []
    for case in cases if cases is not None else BENCH_CASES:
        if progress is not None:
            progress(f"bench: {case.label} x{repeat} ...")
        records.append(run_case(case, repeat))
    # relative targets: a case's median against ddp_ecms's on the same cycle
    ref = {r["cycle"]: r["median_s"] for r in records if r["strategy"] == "ddp_ecms"}
    for r in records:
        if "target_ratio_to_ddp_ecms" in r:
            base = ref.get(r["cycle"])
            r["ratio_to_ddp_ecms"] = r["median_s"] / base if base else None
            r["meets_ratio_to_ddp_ecms"] = bool(base and r["ratio_to_ddp_ecms"] <= r["target_ratio_to_ddp_ecms"])
    return records


def format_records(records: list[dict[str, Any]]) -> str:
    """Plain-text table of benchmark records."""
    header = ["case", "N", "median [s]", "step [ms]", "steps", "peak [MiB]", "status", "targets"]
    rows = []
    for r in records:
        met = [k[len("meets_"):] + ("" if v else " MISSED") for k, v in r.items() if k.startswith("meets_")]
        step = r["step_median_s"]
        rows.append([f"{r['strategy']}/{r['cycle']}", str(r["intervals"]), f"{r['median_s']:.3f}",
                     "-" if step is None else f"{step * 1e3:.1f}", str(r["steps"]), f"{r['peak_mib']:.1f}",
                     r["status"], ", ".join(f"{m} ok" if "MISSED" not in m else m for m in met) or "-"])
    widths = [max(len(h), *(len(row[j]) for row in rows)) for j, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.append(f"emsbench {__version__}, Python {platform.python_version()}, numpy {np.__version__}, "
                 f"{platform.machine()}")
    return "\n".join(lines)


def write_json(records: list[dict[str, Any]], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(records, indent=2) + "\n", encoding="utf-8")
    return path
