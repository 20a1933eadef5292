"""The worker: one run of a study, executed in any process (local pool or Dask).

:func:`execute_task` builds the problem of a :class:`RunTask` (vehicles and
cycles cached per process), solves and evaluates it, and returns a
:class:`TaskOutcome`; it never raises for a failing strategy, which is
recorded with its message and traceback.
"""

from __future__ import annotations

import json
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from emsbench.cycles import Cycle, shape_route
from emsbench.errors import EmsbenchError, InfeasibleError
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.results import RunResult
from emsbench.single import build_problem, run_one
from emsbench.strategy import Status
from emsbench.study.plan import RunTask, ScenarioEntry


@dataclass
class TaskOutcome:
    """What a worker hands back: the run and the text of its log (None when ok)."""

    run_id: str
    result: Any  # RunResult
    log: str | None = None


_CACHE_SIZE = 4
_problems: OrderedDict[str, Any] = OrderedDict()
_vehicles: OrderedDict[str, Any] = OrderedDict()


def _cached(cache: OrderedDict, key: str, build: Callable[[], Any]) -> Any:
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    value = build()
    cache[key] = value
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)
    return value


def resolve_study_vehicle(spec: Mapping[str, Any]):
    """The :class:`~emsbench.vehicle.Vehicle` of a vehicle spec ``{"name"|"path", "overrides"}``."""

    overrides = dict(spec.get("overrides") or {}) or None
    return resolve_vehicle(spec["path"] if "path" in spec else spec["name"], overrides)


def build_cycle(spec: Mapping[str, Any], label: str) -> Cycle:
    """The :class:`~emsbench.cycles.Cycle` of a cycle entry (parts, repeat, grade), named `label`."""
    parts = "+".join(spec["parts"])
    return shape_route(resolve_cycle(parts), label, repeat=int(spec.get("repeat", 1)),
                       grade_pct=spec.get("grade_pct"), source=parts)


def _problem(task: RunTask):

    def make():
        vkey = json.dumps(task.vehicle, sort_keys=True, default=str)
        vehicle = _cached(_vehicles, vkey, lambda: resolve_study_vehicle(task.vehicle))
        cycle = build_cycle(task.cycle, task.cycle_label)
        sc = ScenarioEntry(**task.scenario).scenario()
        try:
            return build_problem(cycle, vehicle, sc, task.dt_s)
        except InfeasibleError as exc:
            return exc  # remembered: every strategy on this problem is infeasible

    return _cached(_problems, task.problem_key(), make)


def one_line(text: str) -> str:
    return " ".join(str(text).split())


def execute_task(task: RunTask) -> TaskOutcome:
    """Run one task; never raises: an error becomes a ``failed`` (or ``infeasible``) result.

    This is what local worker processes and Dask workers call.
    """

    t0 = time.perf_counter()

    def failed(status: str, exc: BaseException) -> TaskOutcome:
        msg = one_line(f"{type(exc).__name__}: {exc}" if status == Status.FAILED else str(exc))
        result = RunResult(task.label, task.cycle_label, task.scenario["name"], status, msg,
                           solve_time_s=time.perf_counter() - t0, sweep=dict(task.sweep))
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return TaskOutcome(task.run_id, result, log_text(task, result, tb))

    if task.error:
        return failed(Status.FAILED, EmsbenchError(task.error))
    try:
        problem = _problem(task)
        if isinstance(problem, InfeasibleError):
            return failed(Status.INFEASIBLE, problem)
        strategy = make_strategy(task.strategy, task.options)
        result = run_one(strategy, problem, cycle_name=task.cycle_label, sweep=task.sweep)
    except InfeasibleError as exc:
        return failed(Status.INFEASIBLE, exc)
    except Exception as exc:  # noqa: BLE001 - any error of a strategy or the model is recorded
        return failed(Status.FAILED, exc)
    result.strategy = task.label
    log = None if result.status == Status.OK else log_text(task, result, None)
    return TaskOutcome(task.run_id, result, log)


def log_text(task: RunTask, result, tb: str | None) -> str:
    head = [f"run {task.run_id}",
            f"strategy {task.label} ({task.strategy}), options {json.dumps(task.options, default=str)}",
            f"cycle {task.cycle_label}, scenario {json.dumps(task.scenario)}",
            f"sweep {json.dumps(task.sweep, default=str)}, vehicle {json.dumps(task.vehicle, default=str)}",
            f"status {result.status}: {result.message}"]
    if tb:
        head += ["", tb.rstrip()]
    return "\n".join(head) + "\n"


# ---------------------------------------------------------------------------
# Client side: run a study
# ---------------------------------------------------------------------------
