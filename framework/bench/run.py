"""``emsbench bench``: speed and memory figures of a fixed set of problems.

Each case is a strategy on a built-in cycle with the default vehicle,
charge sustaining at SoC 0.5 on the 1 s grid.  The wall time covers the
strategy's complete ``solve`` (candidate tables, bisection and split
included; the problem set-up excluded), repeated ``repeat`` times; the
median is reported with the strategy's own median time per costate step and
its number of steps.  Peak memory is measured in one further run with
tracemalloc (Python and numpy allocations).  Before the timed runs each case
is solved once, untimed, on the first :data:`WARM_UP_S` seconds of its
route, so that numba's compilation of the kernels (seconds, once per change
of their code; then cached on disk) is never in a figure.

Targets (issue 14): ``ddp_ecms`` on WLTC class 3b, bisection included, within
0.4 s median, 20 ms per bisection step and 1 GiB, at the default split
resolution; ``global_dp`` on WLTC class 3b with 1001 SoC points over the
window and all 20 modes within 15 s and 2 GiB (one timed run, then the traced
one).  The same at 2001 and 4001 points (cases ``global_dp/wltc_class3b@2001``
and ``@4001``) has no target: it shows what a finer grid costs.  A benchmark
reports figures; it does not fail a test suite.

Forward strategies (``baseline_cdcs``, ``aecms``, ``ddp_ecms_replay``) on
UDDS and HWFET are timed over solve *plus evaluate* (``evaluate=True``),
what a user's forward simulation of a cycle costs, and compared with FASTSim
(:func:`run_fastsim`): FASTSim 3.1's 2016 Prius on its own UDDS and HWFET
files, ``SimDrive.walk()``, median of 7, measured in the same run.  The
target is a ratio emsbench / FASTSim of at most 1.0 (issue tracker; aim
0.2).  FASTSim is no dependency: without it the comparison is skipped with a
note.

Start-up (issue 23, :mod:`emsbench.bench.startup`): ``emsbench list``,
``emsbench cycles udds`` and ``emsbench solve`` of ``ddp_ecms`` on WLTC
class 3b, each timed as whole processes (targets 1, 1 and 2.5 s); ``emsbench
bench --startup`` runs only these.

Grid convergence (:data:`CONVERGENCE`): ``global_dp`` on NEDC, charge
sustaining, at N, 2N and 4N SoC points over the window (no band
refinement): the evaluated fuel and the DP's own cost-to-go at each, and the
change from the coarser grid.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
import tracemalloc
import warnings
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from emsbench import __version__
from emsbench.errors import EmsbenchError
from emsbench.model.evaluator import evaluate
from emsbench.problem import Objective, Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.single import build_problem
from emsbench.text import format_table


@dataclass(frozen=True)
class BenchCase:
    """One benchmark problem."""

    strategy: str
    cycle: str
    options: dict = field(default_factory=dict)
    vehicle: str = "spa_t8"
    soc: float = 0.5
    soc_min: float | None = None  # the scenario's SoC window (default: the battery's)
    soc_max: float | None = None
    dt_s: float = 1.0
    targets: dict = field(default_factory=dict)  # e.g. {"median_s": 1.0, "step_median_s": 0.02, "peak_mib": 1024}
    repeat: int | None = None  # fixed number of timed runs for a long case (default: the command's --repeat)
    evaluate: bool = False  # time solve plus the evaluator's judgement (a forward simulation's full cost)
    fastsim: bool = False  # report the ratio to FASTSim on the same cycle without a target (an informative case)
    battery_price_per_kwh: float = 0.0  # a study objective's battery price (fuel 1.80, electricity 0.30 per kWh)
    soak: str | None = None  # the engine's warm-up (a vehicle with engine.thermal), at 24 degC ambient

    @property
    def label(self) -> str:
        return case_label(self.strategy, self.cycle, self.vehicle, self.soc_points, _split_grid(self.options),
                          self.battery_price_per_kwh, self.warm_up)

    @property
    def soc_points(self) -> int:
        """The SoC grid's points (global_dp's ``thermal_soc_points`` with a soak)."""
        return self.options.get("thermal_soc_points", 201) if self.soak else self.options.get("soc_points", 1001)

    @property
    def warm_up(self) -> str | None:
        """``x<temperature points>:<soak>`` with a soak (global_dp's temperature grid), else None."""
        return f"x{self.options.get('temperature_points', 31)}:{self.soak}" if self.soak else None

    def scenario(self) -> Scenario:
        """The case's charge-sustaining scenario, with the objective of its battery price and its soak."""
        objective = Objective(1.8, 0.3, self.battery_price_per_kwh) if self.battery_price_per_kwh > 0 else None
        return Scenario(self.soc, self.soc, self.soc_min, self.soc_max, objective=objective, soak=self.soak,
                        ambient_c=24.0)


def _split_grid(options: dict) -> str | None:
    """``n_ice x n_isg`` where a case sets the power split's grid (else None: the default 41 x 41)."""
    if "n_ice_torque" not in options and "n_isg_torque" not in options:
        return None
    return f"{options.get('n_ice_torque', 41)}x{options.get('n_isg_torque', 41)}"


def case_label(strategy: str, cycle: str, vehicle: str = "spa_t8", soc_points: int = 1001,
               split_grid: str | None = None, battery_price_per_kwh: float = 0.0, warm_up: str | None = None) -> str:
    """``strategy/cycle[/vehicle][@points][x<temperature points>:<soak>][:split<n>x<m>][:wear<price>]``: a case's
    name in the bench's table and for ``--case``."""
    return (f"{strategy}/{cycle}" + ("" if vehicle == "spa_t8" else f"/{vehicle}")
            + ("" if soc_points == 1001 and not warm_up else f"@{soc_points}") + (warm_up or "")
            + (f":split{split_grid}" if split_grid else "")
            + (f":wear{battery_price_per_kwh:g}" if battery_price_per_kwh > 0 else ""))


#: The fixed set; later strategies append their own cases.
BENCH_CASES: list[BenchCase] = [
    BenchCase("ddp_ecms", "nedc"),
    BenchCase("ddp_ecms", "wltc_class3b", targets={"median_s": 0.4, "step_median_s": 0.02, "peak_mib": 1024.0}),
    BenchCase("baseline_cdcs", "wltc_class3b"),
    BenchCase("ddp_ecms_extended", "wltc_class3b", targets={"ratio_to_ddp_ecms": 30.0}),
    BenchCase("global_dp", "wltc_class3b", options={"soc_points": 1001, "refine": 0}, repeat=1,
              targets={"median_s": 15.0, "peak_mib": 2048.0}),
    BenchCase("global_dp", "wltc_class3b", options={"soc_points": 2001, "refine": 0}, repeat=1),
    BenchCase("global_dp", "wltc_class3b", options={"soc_points": 4001, "refine": 0}, repeat=1),
    # DPM's own problem on its P2 example (12 modes, prescribed gears): charge sustaining at 0.55 in [0.4, 0.7]
    BenchCase("ddp_ecms", "jp1015_dpm", vehicle="dpm_hev", soc=0.55, soc_min=0.4, soc_max=0.7),
    BenchCase("global_dp", "jp1015_dpm", options={"soc_points": 1001, "refine": 0}, vehicle="dpm_hev", soc=0.55,
              soc_min=0.4, soc_max=0.7, repeat=3),
    # the power-split and the series car (issue 25): a power-split ddp_ecms solve at most 3 times the parallel
    # car's; global_dp at 2001 points, where the series car's optimum converges (docs/validation/topologies.md)
    *(BenchCase("ddp_ecms", "wltc_class3b", vehicle=v, targets={"ratio_to_ddp_ecms": 3.0} if v == "prius_hev" else {})
      for v in ("prius_hev", "shev_rex")),
    *(BenchCase("global_dp", "wltc_class3b", options={"soc_points": pts, "refine": 0}, vehicle=v, repeat=1)
      for v in ("prius_hev", "shev_rex") for pts in (1001, 2001)),
    # the battery's wear priced (issue 26): global_dp's exact wear stage cost against the same case without it
    BenchCase("global_dp", "wltc_class3b", options={"soc_points": 2001, "refine": 0}, vehicle="shev_rex", repeat=1,
              battery_price_per_kwh=1500.0),
    # the engine's temperature as a second state (issue 27): WLTC class 3b from a cold soak at 201 SoC points and
    # a growing temperature grid (target: 31 points in under 2 minutes and 4 GiB)
    *(BenchCase("global_dp", "wltc_class3b", options={"temperature_points": pts, "refine": 0}, vehicle="prius_hev",
                soc=0.6, soak="cold", repeat=1, targets={"median_s": 120.0, "peak_mib": 4096.0} if pts == 31 else {})
      for pts in (11, 21, 31, 41)),
    # forward strategies, solve + evaluate, against FASTSim's forward simulation of the same cycle
    *(BenchCase(s, c, evaluate=True, targets={"ratio_to_fastsim": 1.0})
      for s in ("baseline_cdcs", "aecms", "ddp_ecms_replay") for c in ("udds", "hwfet")),
    # the learned agent (issue 28): the policy strategy with the shipped reference agent, solve + evaluate
    BenchCase("policy", "wltc_class3b", evaluate=True),
    # informative: aecms on a coarser power split (other decisions, so no target): what the ratio costs in fuel
    *(BenchCase("aecms", c, options={"n_ice_torque": 11, "n_isg_torque": 11}, evaluate=True, fastsim=True)
      for c in ("udds", "hwfet")),
]

#: FASTSim's comparison: its vehicle and, per emsbench cycle, its own file of that cycle.
FASTSIM_VEHICLE = "2016_TOYOTA_Prius_Two.yaml"
FASTSIM_CYCLES = {"udds": "udds.csv", "hwfet": "hwfet.csv"}
FASTSIM_REPEAT = 7

#: Seconds of the route solved once, untimed, before a case's timed runs (the kernels' compilation).
WARM_UP_S = 120.0

#: Grid convergence of global_dp: (cycle, SoC points N, 2N, 4N).
CONVERGENCE: tuple[str, tuple[int, ...]] = ("nedc", (501, 1001, 2001))


def warm_up(case: BenchCase, problem) -> None:
    """Solve (and evaluate) the case once on the first :data:`WARM_UP_S` of its route, untimed: the kernels
    are compiled or loaded from their cache here.  A warm-up that fails (a target the short route cannot
    meet) is ignored; the timed runs report their own status."""
    stop = max(2, min(problem.n_intervals, round(WARM_UP_S / problem.dt_s)))
    part = problem.segment(0, stop, problem.scenario.soc_initial, problem.scenario.soc_initial)
    try:
        decisions = make_strategy(case.strategy, case.options).solve(part)
        evaluate(part, decisions)
    except EmsbenchError:
        pass


def run_case(case: BenchCase, repeat: int = 5) -> dict[str, Any]:
    """Time one case; returns its record."""
    vehicle = resolve_vehicle(case.vehicle)
    problem = build_problem(resolve_cycle(case.cycle), vehicle,
                            case.scenario(), case.dt_s)
    warm_up(case, problem)
    times, steps, step_medians = [], [], []
    decisions = None
    repeat = case.repeat or repeat
    for _ in range(repeat):
        strategy = make_strategy(case.strategy, case.options)
        t0 = time.perf_counter()
        decisions = strategy.solve(problem)
        if case.evaluate:
            evaluate(problem, decisions)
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
        "timed": "solve+evaluate" if case.evaluate else "solve",
        "median_s": statistics.median(times), "min_s": min(times), "max_s": max(times),
        "step_median_s": float(np.nanmedian(step_medians)) if any(np.isfinite(step_medians)) else None,
        "steps": int(statistics.median(steps)), "peak_mib": peak / 2 ** 20,
        "status": ev.status, "fuel_g": ev.metrics["fuel_g"],
        "soc_error": ev.metrics["soc_final"] - case.soc,
    }
    if "soc_points" in decisions.info:
        record["soc_points"] = int(decisions.info["soc_points"])
    if _split_grid(case.options):
        record["split_grid"] = _split_grid(case.options)
    if case.battery_price_per_kwh > 0:
        record["battery_price_per_kwh"] = case.battery_price_per_kwh
    if case.warm_up:
        record["warm_up"] = case.warm_up
    if case.fastsim:
        record["compare_fastsim"] = True
    for key, limit in case.targets.items():
        record[f"target_{key}"] = limit
        if key in record:
            record[f"meets_{key}"] = bool(record[key] is not None and record[key] <= limit)
    return record


def run_fastsim(cycles, repeat: int = FASTSIM_REPEAT) -> list[dict[str, Any]]:
    """FASTSim's forward simulation of its 2016 Prius on its own files of ``cycles`` (emsbench names).

    One record per cycle (``kind: fastsim``): the median, min and max wall
    time of ``SimDrive.walk()`` over ``repeat`` runs, the simulation built
    beforehand.  Without FASTSim installed each record is ``skipped`` with a
    note instead.
    """
    cycles = [c for c in cycles if c in FASTSIM_CYCLES]
    try:
        import fastsim
    except ImportError:
        note = "fastsim is not installed (pip install fastsim==3.1.0 to compare); no ratio"
        return [{"kind": "fastsim", "cycle": c, "skipped": note} for c in cycles]
    veh = fastsim.Vehicle.from_resource(FASTSIM_VEHICLE)
    records = []
    for c in cycles:
        cyc = fastsim.Cycle.from_resource(FASTSIM_CYCLES[c])
        times = []
        for _ in range(repeat):
            sd = fastsim.SimDrive(veh, cyc)
            with warnings.catch_warnings():  # 3.1 calls walk() deprecated in favour of run(); the same work
                warnings.simplefilter("ignore", DeprecationWarning)
                t0 = time.perf_counter()
                sd.walk()
                times.append(time.perf_counter() - t0)
        records.append({"kind": "fastsim", "cycle": c, "vehicle": FASTSIM_VEHICLE.removesuffix(".yaml"),
                        "fastsim_version": metadata.version("fastsim"), "steps": int(cyc.len()), "repeat": repeat,
                        "median_s": statistics.median(times), "min_s": min(times), "max_s": max(times)})
    return records


def attach_fastsim_ratios(records: list[dict[str, Any]], fastsim_records: list[dict[str, Any]]) -> None:
    """Set ``ratio_to_fastsim`` (median over FASTSim's median on the same cycle) on the records that target it
    or ask for it (``compare_fastsim``); ``meets_ratio_to_fastsim`` only where there is a target."""
    ref = {r["cycle"]: r for r in fastsim_records}
    for r in records:
        if "target_ratio_to_fastsim" not in r and not r.get("compare_fastsim"):
            continue
        f = ref.get(r["cycle"])
        if f is None or "median_s" not in f:
            r["ratio_to_fastsim"] = None
            r["fastsim_note"] = f["skipped"] if f is not None else "no FASTSim file of this cycle"
            r.pop("meets_ratio_to_fastsim", None)
            continue
        r["fastsim_median_s"] = f["median_s"]
        r["ratio_to_fastsim"] = r["median_s"] / f["median_s"]
        if "target_ratio_to_fastsim" in r:
            r["meets_ratio_to_fastsim"] = bool(r["ratio_to_fastsim"] <= r["target_ratio_to_fastsim"])


def run_bench(cases: list[BenchCase] | None = None, repeat: int = 5, progress=None) -> list[dict[str, Any]]:
    """Run every case (default: :data:`BENCH_CASES`); FASTSim's records follow where a case compares with it."""
    records = []
    cases = cases if cases is not None else BENCH_CASES
    fastsim_cycles = list(dict.fromkeys(c.cycle for c in cases if "ratio_to_fastsim" in c.targets or c.fastsim))
    fastsim_records = []
    if fastsim_cycles:
        if progress is not None:
            progress(f"bench: FASTSim {', '.join(fastsim_cycles)} x{FASTSIM_REPEAT} ...")
        fastsim_records = run_fastsim(fastsim_cycles)
    for case in cases:
        if progress is not None:
            progress(f"bench: {case.label} x{case.repeat or repeat} ...")
        records.append(run_case(case, repeat))
    # relative targets: a case's median against ddp_ecms's on the same cycle with the default (parallel) car
    ref = {r["cycle"]: r["median_s"] for r in records
           if r["strategy"] == "ddp_ecms" and r.get("vehicle", "spa_t8") == "spa_t8"}
    for r in records:
        if "target_ratio_to_ddp_ecms" in r:
            base = ref.get(r["cycle"])
            r["ratio_to_ddp_ecms"] = r["median_s"] / base if base else None
            r["meets_ratio_to_ddp_ecms"] = bool(base and r["ratio_to_ddp_ecms"] <= r["target_ratio_to_ddp_ecms"])
    attach_fastsim_ratios(records, fastsim_records)
    return records + fastsim_records


def run_convergence(cycle: str | None = None, points: tuple[int, ...] | None = None,
                    progress=None) -> list[dict[str, Any]]:
    """global_dp at each SoC resolution (no band refinement), charge sustaining at 0.5: one record each."""
    cyc, pts = CONVERGENCE
    cycle, points = cycle or cyc, points or pts
    problem = build_problem(resolve_cycle(cycle), resolve_vehicle("spa_t8"), Scenario(0.5, 0.5), 1.0)
    records: list[dict[str, Any]] = []
    for n in points:
        if progress is not None:
            progress(f"bench: grid convergence, global_dp/{cycle} at {n} SoC points ...")
        t0 = time.perf_counter()
        d = make_strategy("global_dp", {"soc_points": n, "refine": 0}).solve(problem)
        elapsed = time.perf_counter() - t0
        ev = evaluate(problem, d)
        rec = {"kind": "convergence", "strategy": "global_dp", "cycle": cycle, "soc_points": n,
               "soc_grid_step": d.info["soc_grid_step"], "solve_s": elapsed, "status": ev.status,
               "fuel_g": ev.metrics["fuel_g"], "equivalent_fuel_g": ev.metrics["equivalent_fuel_g"],
               "soc_final": ev.metrics["soc_final"], "dp_value_g": d.info["dp_value_g"]}
        if records:
            prev = records[-1]
            rec["change_fuel_g"] = rec["fuel_g"] - prev["fuel_g"]
            rec["change_dp_value_g"] = rec["dp_value_g"] - prev["dp_value_g"]
        records.append(rec)
    return records


def format_convergence(records: list[dict[str, Any]]) -> str:
    """Plain-text table of the grid-convergence records."""
    if not records:
        return ""
    head = ["SoC points", "step [-]", "fuel [g]", "change [g]", "equiv. fuel [g]", "DP cost-to-go [g]",
            "change [g]", "solve [s]", "status"]
    rows = [[str(r["soc_points"]), f"{r['soc_grid_step']:.2e}", f"{r['fuel_g']:.2f}",
             f"{r['change_fuel_g']:+.2f}" if "change_fuel_g" in r else "-", f"{r['equivalent_fuel_g']:.2f}",
             f"{r['dp_value_g']:.2f}", f"{r['change_dp_value_g']:+.2f}" if "change_dp_value_g" in r else "-",
             f"{r['solve_s']:.1f}", r["status"]] for r in records]
    title = (f"grid convergence: global_dp on {records[0]['cycle']}, charge sustaining at 0.5, "
             "uniform grid over the SoC window, no band refinement")
    return title + "\n" + format_table(head, rows)


def format_records(records: list[dict[str, Any]]) -> str:
    """Plain-text table of benchmark records."""
    header = ["case", "N", "median [s]", "step [ms]", "steps", "peak [MiB]", "status", "targets"]
    rows = []
    fastsim = [r for r in records if r.get("kind") == "fastsim"]
    for r in records:
        if r.get("kind") is not None:
            continue
        met = [k[len("meets_"):] + ("" if v else " MISSED") for k, v in r.items() if k.startswith("meets_")]
        step = r["step_median_s"]
        case = case_label(r["strategy"], r["cycle"], r.get("vehicle", "spa_t8"), r.get("soc_points", 1001),
                          r.get("split_grid"), r.get("battery_price_per_kwh", 0.0), r.get("warm_up"))
        if r.get("timed") == "solve+evaluate":
            case += " (+eval)"
        targets = ", ".join(f"{m} ok" if "MISSED" not in m else m for m in met)
        if r.get("ratio_to_fastsim") is not None:
            targets = f"{r['ratio_to_fastsim']:.2f} x FASTSim" + (f"; {targets}" if targets else "")
        if r.get("compare_fastsim"):  # an informative case: its fuel beside the time it buys
            targets += f"{'; ' if targets else ''}fuel {r['fuel_g']:.1f} g, no target"
        rows.append([case, str(r["intervals"]), f"{r['median_s']:.3f}",
                     "-" if step is None else f"{step * 1e3:.1f}", str(r["steps"]), f"{r['peak_mib']:.1f}",
                     r["status"], targets or "-"])
    for f in fastsim:
        rows.append([f"FASTSim {f.get('vehicle', '')}/{f['cycle']}".replace(" /", " "), str(f.get("steps", "-")),
                     f"{f['median_s']:.3f}" if "median_s" in f else "-", "-", "-", "-",
                     "skipped" if "skipped" in f else "ok", f.get("skipped", "SimDrive.walk(), median of 7")])
    return (format_table(header, rows) + f"\nemsbench {__version__}, Python {platform.python_version()}, "
            f"numpy {np.__version__}, {platform.machine()}")


def write_json(records: list[dict[str, Any]], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(records, indent=2) + "\n", encoding="utf-8")
    return path
