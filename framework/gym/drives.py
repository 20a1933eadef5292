"""The routes an environment drives: its inputs checked (each error naming its argument), each route's
problem, judged candidates and observation features built once, on first use."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from emsbench.errors import InputError
from emsbench.gym import observe
from emsbench.gym.episode import Episode, JudgedCandidates, judged_candidates
from emsbench.problem import Problem

#: the scenario's keys
SCENARIO_KEYS = ("soc_initial", "soc_final", "soc_min", "soc_max", "objective")
#: the objective's prices (a study's ``objective``; a NOx price needs a soak, which the environment does not run)
OBJECTIVE_KEYS = ("fuel_price_per_l", "electricity_price_per_kwh", "battery_price_per_kwh")


def check_choice(value: Any, allowed: Sequence[str], field: str) -> str:
    """``value`` if it is one of ``allowed``, else InputError naming ``field``."""
    if not isinstance(value, str) or value not in allowed:
        raise InputError(f"expected one of {', '.join(allowed)}; got {value!r}", field=field)
    return value


def _named(field: str, resolve, spec):
    """``resolve(spec)``, its InputError naming the argument ``field`` (the resolver's message after it)."""
    try:
        return resolve(spec)
    except InputError as exc:
        raise InputError(str(exc), field=field) from None


def scenario_of(spec: Mapping | None):
    """The :class:`~emsbench.problem.Scenario` of an environment's ``scenario`` mapping."""
    from emsbench.inputs import soc_fraction
    from emsbench.single import solve_scenario

    spec = {} if spec is None else spec
    if not isinstance(spec, Mapping):
        raise InputError(f"expected a mapping of {', '.join(SCENARIO_KEYS)}; got {type(spec).__name__}",
                         field="scenario")
    for key in spec:
        if key not in SCENARIO_KEYS:
            raise InputError(f"unknown key; known: {', '.join(SCENARIO_KEYS)}", field=f"scenario.{key}")
    values = {k: soc_fraction(spec.get(k), f"scenario.{k}") for k in SCENARIO_KEYS[:4]}
    scenario = solve_scenario(values["soc_initial"], values["soc_final"], values["soc_min"], values["soc_max"])
    if spec.get("objective") is None:
        return scenario
    return dataclasses.replace(scenario, objective=_objective(spec["objective"]))


def _objective(spec):
    """The :class:`~emsbench.problem.Objective` of a scenario's ``objective`` mapping of prices (each >= 0)."""
    from emsbench.problem import Objective

    if not isinstance(spec, Mapping):
        raise InputError(f"expected a mapping of {', '.join(OBJECTIVE_KEYS)}; got {type(spec).__name__}",
                         field="scenario.objective")
    prices = {}
    for key, value in spec.items():
        where = f"scenario.objective.{key}"
        if key not in OBJECTIVE_KEYS:
            raise InputError(f"unknown price; known: {', '.join(OBJECTIVE_KEYS)}", field=where)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise InputError(f"expected a price >= 0; got {value!r}", field=where)
        prices[key] = float(value)
    return Objective(**prices)


@dataclass
class Drive:
    """One route of an environment: its problem, judged candidates, episode and observation features."""

    name: str
    problem: Problem
    candidates: JudgedCandidates
    episode: Episode
    features: np.ndarray
    names: list[str]


class Drives:
    """An environment's routes, built on first use (the problem and its judged candidates: about a second
    for a WLTC on the thesis's car)."""

    def __init__(self, vehicle: Any, cycles: Any, *, scenario: Mapping | None, dt_s: float,
                 split: Sequence[int], preview: tuple[float, float]) -> None:
        from emsbench.cycles import Cycle
        from emsbench.inputs import time_step_s
        from emsbench.resolve import resolve_cycle, resolve_vehicle
        from emsbench.vehicle import Vehicle

        self.vehicle = vehicle if isinstance(vehicle, Vehicle) else _named("vehicle", resolve_vehicle, vehicle)
        specs = [cycles] if isinstance(cycles, (str, Cycle)) or not isinstance(cycles, Sequence) else list(cycles)
        if not specs:
            raise InputError("expected at least one cycle", field="cycles")
        self.cycles = [c if isinstance(c, Cycle) else _named("cycles", resolve_cycle, c) for c in specs]
        self.scenario = scenario_of(scenario)
        self.scenario.validate(self.vehicle)
        self.dt_s = time_step_s(dt_s, "dt_s")
        if (len(split) != 3 or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 3 <= n <= 401
                                   for n in split)):
            raise InputError(f"expected three torque grid sizes from 3 to 401; got {split!r}", field="split")
        self.split = tuple(int(n) for n in split)
        self.preview = _preview(preview)
        self._built: dict[int, Drive] = {}

    def __len__(self) -> int:
        return len(self.cycles)

    def index(self, name: Any) -> int:
        """The index of the cycle named ``name`` (InputError naming ``options.cycle`` if there is none)."""
        names = [c.name for c in self.cycles]
        if name not in names:
            raise InputError(f"unknown cycle {name!r}; this environment drives: {', '.join(names)}",
                             field="options.cycle")
        return names.index(name)

    def get(self, index: int) -> Drive:
        """The route ``index``, built the first time."""
        if index not in self._built:
            from emsbench.single import build_problem

            cycle = self.cycles[index]
            problem = build_problem(cycle, self.vehicle, self.scenario, self.dt_s)
            self._built[index] = drive_of(problem, cycle.name, self.split, self.preview)
        return self._built[index]


def costate_grid(values: Sequence[float] | None) -> np.ndarray:
    """The ``costate`` action's costates (default 21 from 1.5 to 4.5), checked: finite, > 0."""
    if values is None:
        return np.linspace(1.5, 4.5, 21)
    arr = np.asarray(values, dtype=float) if _numbers(values) else np.array([np.nan])
    if arr.ndim != 1 or not arr.size or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError(f"expected a list of costates > 0; got {values!r}", field="costates")
    return arr


def drive_of(problem: Problem, name: str, split: Sequence[int], preview: tuple[float, float]) -> Drive:
    """The :class:`Drive` of a built problem (the ``policy`` strategy's, on its study's problem)."""
    cands = judged_candidates(problem, *split)
    names = observe.observation_names(problem, *preview)
    return Drive(name, problem, cands, Episode(problem, cands), observe.route_features(problem, *preview), names)


def _numbers(values) -> bool:
    return isinstance(values, Sequence | np.ndarray) and not isinstance(values, str) and all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in values)


def _preview(preview: tuple[float, float]) -> tuple[float, float]:
    out = []
    for value, field in zip(preview, ("preview_s", "preview_step_s"), strict=True):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise InputError(f"expected a number of seconds >= 0; got {value!r}", field=field)
        out.append(float(value))
    if out[1] <= 0:
        raise InputError(f"expected a number of seconds > 0; got {preview[1]!r}", field="preview_step_s")
    return out[0], out[1]
