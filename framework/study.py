"""Study files: the schema, validation with file/line/key errors, expansion and the runner.

A study file is YAML; :class:`StudySpec` and the models it refers to are its
schema.  Every mapping is strict (an unknown key is an error naming the keys
allowed there), choices are literals, and each strategy's ``options`` are
validated against that strategy's own ``Options`` class.  Errors name the
file, the line and the dotted key.

Example (``studies/quickstart.yaml`` is a complete one)::

    name: quickstart
    vehicle: {name: spa_t8, overrides: {auxiliary.power_w: 700}}
    dt_s: 1.0
    strategies:
      baseline: {strategy: baseline_cdcs}
      eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 15}}
    reference: baseline
    cycles: [nedc, "wltc_class3b*2", {route: "udds+hwfet", name: city_highway},
             {path: data/hill.csv}, {route: nedc, grade_pct: 2.0, name: nedc_uphill}]
    scenarios:
      cs: {soc_initial: 0.5, soc_final: 0.5}
      depletion: {soc_initial: 0.9, soc_final: 0.3}
    sweeps:
      mode: grid
      parameters:
        vehicle.battery.capacity_ah: [26.82, 35.0]
        strategy.eager.ice_on_power_kw: [10, 15, 20]
    outputs: {tables: true, plots: true, timeseries: true}

:func:`load_study` reads and validates a file into a :class:`Study`;
:meth:`Study.runs` expands it into one :class:`RunTask` per distinct run
(strategy x cycle x scenario x sweep point; a run that a sweep parameter
does not affect is done once); :func:`run_study` executes them with an
executor of :mod:`emsbench.executors`, writes each finished run to
``OUT/runs/<run-id>.nc`` as it arrives, and assembles ``results.nc``,
``table.md``/``table.csv`` and the figures at the end.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
import platform
import re
import sys
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (BaseModel, ConfigDict, Discriminator, Field, StrictBool, StrictFloat,
                      StrictInt, StrictStr, Tag, ValidationError, field_validator, model_validator)

from emsbench import __version__
from emsbench.errors import EmsbenchError, InfeasibleError, InputError

DEFAULT_VEHICLE = "spa_t8"
MAX_REPEAT = 10_000
_LABEL = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_ROUTE_ITEM = re.compile(r"^(?P<name>[^*]+?)(?:\*(?P<k>[^*]*))?$")
_STATUSES = ("ok", "target_missed", "infeasible", "failed")


# ---------------------------------------------------------------------------
# Schema
# ---------------------------------------------------------------------------

class _Strict(BaseModel):
    """Frozen, strict (no type coercion such as "0.5" -> 0.5), unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class VehicleSpec(_Strict):
    """The vehicle of a study: a registered name or a YAML file, with parameter overrides.

    Written as a mapping or as a plain string: ``vehicle: spa_t8`` names a
    registered vehicle, ``vehicle: my_car.yaml`` a file (relative to the
    study file).
    """

    name: StrictStr | None = Field(None, description="registered vehicle name (default: spa_t8)")
    path: StrictStr | None = Field(None, description="vehicle YAML file, relative to the study file")
    overrides: dict[str, Any] = Field(default_factory=dict, description=(
        "dotted-key parameter replacements such as battery.capacity_ah: 35"))

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, value: Any) -> Any:
        if isinstance(value, str):
            return {"path": value} if value.lower().endswith((".yaml", ".yml")) else {"name": value}
        return value

    @model_validator(mode="after")
    def _one_source(self) -> "VehicleSpec":
        if self.name is not None and self.path is not None:
            raise ValueError("give either 'name' or 'path', not both")
        return self


class StrategySpec(_Strict):
    """One strategy of a study under its label.

    In the mapping form (``strategies: {label: {strategy: NAME, options:
    {...}}}``) ``strategy`` defaults to the label and an empty entry
    (``baseline_cdcs:``) takes every default; a plain string value is the
    strategy name.  In the list form each item is a strategy name or a
    mapping with ``strategy``, optional ``label`` (default: the strategy
    name) and ``options``.
    """

    strategy: StrictStr | None = Field(None, description="registered strategy name (default: the label)")
    label: StrictStr | None = Field(None, description="label in results and tables (list form only)")
    options: dict[str, Any] = Field(default_factory=dict, description=(
        "options, validated against the strategy's own Options class"))

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, value: Any) -> Any:
        if value is None:
            return {}
        if isinstance(value, str):
            return {"strategy": value}
        return value


class CycleSpec(_Strict):
    """One drive cycle or route of a study.

    A plain string is a registered cycle name, a CSV path (relative to the
    study file) or a route spec: parts joined with ``+``, each ``NAME`` or
    ``NAME*K`` (driven K times), e.g. ``"udds+hwfet*2"``.
    """

    route: StrictStr | list[StrictStr] | None = Field(None, description=(
        "cycle name or route spec, or a list of parts driven one after the other"))
    path: StrictStr | None = Field(None, description="cycle CSV file, relative to the study file")
    name: StrictStr | None = Field(None, description="label in results (default: derived from the spec)")
    repeat: StrictInt = Field(1, ge=1, le=MAX_REPEAT, description="drive the whole route this many times")
    grade_pct: float | None = Field(None, gt=-100, lt=100, description=(
        "constant road grade [%] replacing the cycle's own grade (uphill > 0)"))

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, value: Any) -> Any:
        if isinstance(value, str):
            return {"route": value}
        return value

    @model_validator(mode="after")
    def _one_source(self) -> "CycleSpec":
        if (self.route is None) == (self.path is None):
            raise ValueError("give exactly one of 'route' and 'path'")
        if isinstance(self.route, list) and not self.route:
            raise ValueError("'route' lists no parts")
        return self


class ScenarioSpec(_Strict):
    """Initial SoC, final-SoC target and (optionally) the SoC window of a named scenario."""

    soc_initial: float = Field(ge=0, le=1, description="SoC at the start [-]")
    soc_final: float = Field(ge=0, le=1, description="final-SoC target [-]")
    soc_min: float | None = Field(None, ge=0, le=1, description=(
        "lower SoC limit [-] (default: the battery's)"))
    soc_max: float | None = Field(None, ge=0, le=1, description=(
        "upper SoC limit [-] (default: the battery's)"))
    match_reference: StrictBool = Field(False, description=(
        "the other strategies' final-SoC target is the reference strategy's evaluated final SoC "
        "on the same cycle and sweep point (thesis 7.2: the production controller sets the "
        "depletion the others must match); soc_final is then the reference's own target"))
    cycles: list[StrictStr] | None = Field(None, description=(
        "run this scenario only on these cycles (labels as in `cycles`); default: on every cycle. "
        "Cycle x scenario pairs left out are NaN with status 'not run' in the results"))


SweepValue = StrictBool | StrictInt | StrictFloat | StrictStr


class SweepSpec(_Strict):
    """Parameters to sweep: ``vehicle.<dotted key>`` or ``strategy.<label>.<option>``.

    ``grid`` runs every combination (one result dimension per parameter,
    named by its key); ``zip`` runs the i-th values together (all lists of
    one length; one dimension ``sweep`` with each parameter as a coordinate
    along it).
    """

    mode: Literal["grid", "zip"] = Field("grid", description="grid: all combinations; zip: i-th values together")
    parameters: dict[str, Annotated[list[SweepValue], Field(min_length=1)]] = Field(
        description="parameter key -> list of values")


class OutputSpec(_Strict):
    """What a study writes besides ``results.nc`` and the per-run files."""

    tables: StrictBool = Field(True, description="write table.md and table.csv")
    plots: StrictBool = Field(True, description="write the PNG figures into figures/")
    timeseries: StrictBool = Field(True, description="store the time series in results.nc")
    table_layout: Literal["ratios", "scenarios", "both"] = Field("ratios", description=(
        "ratios: thesis Tables 7.1-7.6 (each strategy relative to the reference, rows cycle x "
        "scenario); scenarios: Tables 7.7-7.9 (rows strategy, per scenario: m_f relative to the "
        "reference, costate relative to costate_reference, SoC-use difference); both"))
    costate_reference: StrictStr | None = Field(None, description=(
        "strategy label the costate column of the scenarios layout is relative to "
        "(default: the first strategy after the reference)"))


def _strategies_tag(value: Any) -> str:
    return "[list]" if isinstance(value, list) else "{mapping}"


StrategiesField = Annotated[
    Annotated[dict[str, StrategySpec], Tag("{mapping}")] | Annotated[list[StrategySpec], Tag("[list]")],
    Discriminator(_strategies_tag)]


class StudySpec(_Strict):
    """A study file: which strategies, cycles, scenarios and sweeps to run and what to write."""

    name: StrictStr | None = Field(None, description="study name (default: the file name without suffix)")
    description: StrictStr = Field("", description="free text, stored in results.nc")
    vehicle: VehicleSpec = Field(default_factory=VehicleSpec, description="vehicle by name or path, with overrides")
    dt_s: float = Field(1.0, gt=0, allow_inf_nan=False, description=(
        "time step of the quasistatic grid [s]"))
    strategies: StrategiesField = Field(description="label -> strategy and options (or a list)")
    reference: StrictStr | None = Field(None, description=(
        "label of the reference strategy of the tables and of the equivalence factor "
        "(default: the first strategy)"))
    cycles: Annotated[list[CycleSpec], Field(min_length=1)] = Field(description="cycles and routes")
    scenarios: dict[str, ScenarioSpec] = Field(
        default_factory=lambda: {"cs": ScenarioSpec(soc_initial=0.5, soc_final=0.5)},
        description="name -> scenario (default: cs, charge sustaining at 0.5)")
    sweeps: SweepSpec | None = Field(None, description="swept parameters")
    outputs: OutputSpec = Field(default_factory=OutputSpec, description="what to write")

    @field_validator("scenarios")
    @classmethod
    def _some_scenario(cls, value: dict) -> dict:
        if not value:
            raise ValueError("at least one scenario is needed")
        return value


#: The model that each mapping of a study file is validated with, by dotted-key pattern.
_SECTIONS: list[tuple[re.Pattern, type[BaseModel]]] = [
    (re.compile(r"^$"), StudySpec),
    (re.compile(r"^vehicle$"), VehicleSpec),
    (re.compile(r"^strategies(\.[^.\[]+|\[\d+\])$"), StrategySpec),
    (re.compile(r"^cycles\[\d+\]$"), CycleSpec),
    (re.compile(r"^scenarios\.[^.\[]+$"), ScenarioSpec),
    (re.compile(r"^sweeps$"), SweepSpec),
    (re.compile(r"^outputs$"), OutputSpec),
]


# ---------------------------------------------------------------------------
# Errors with file, line and key
# ---------------------------------------------------------------------------

class StudyError(InputError):
    """One or more problems in a study file; ``errors`` holds each as an :class:`InputError`."""

    def __init__(self, errors: list[InputError]) -> None:
        self.errors = sorted(errors, key=lambda e: (e.line is None, e.line or 0))
        first = self.errors[0]
        super().__init__(first.message, source=first.source, line=first.line, field=first.field)

    def __str__(self) -> str:
        shown = 3
        parts = [InputError.__str__(self.errors[0])]
        for err in self.errors[1:shown]:
            where = ", ".join(w for w in (f"line {err.line}" if err.line else "",
                                          f"'{err.field}'" if err.field else "") if w)
            parts.append(f"{where}: {err.message}" if where else err.message)
        text = "; ".join(parts)
        if len(self.errors) > shown:
            text += f"; and {len(self.errors) - shown} more (emsbench validate lists them all)"
        return text


class _Collector:
    """Gathers errors about dotted keys of one study file and maps keys to lines."""

    def __init__(self, source: str, lines: dict[str, int]) -> None:
        self.source = source
        self.lines = lines
        self.errors: list[InputError] = []

    def line(self, key: str) -> int | None:
        while True:
            if key in self.lines:
                return self.lines[key]
            cut = max(key.rfind("."), key.rfind("["))
            if cut <= 0:
                return self.lines.get(key) if key else None
            key = key[:cut]

    def add(self, key: str, message: str) -> None:
        self.errors.append(InputError(message, source=self.source, line=self.line(key),
                                      field=key or None))

    def check(self) -> None:
        if self.errors:
            raise StudyError(self.errors)


def _loc_key(loc: tuple, data: Any) -> str:
    """Dotted key of a pydantic error location, walking the data to skip union tags."""
    key, node = "", data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(part, int) and isinstance(node, list) and 0 <= part < len(node):
            key, node = f"{key}[{part}]", node[part]
        elif isinstance(part, str) and isinstance(node, dict) and part in node:
            key, node = (f"{key}.{part}" if key else part), node[part]
        elif last and isinstance(part, str) and isinstance(node, dict):
            key, node = (f"{key}.{part}" if key else part), None  # a missing key
        # else: a tag of a union or validator; it names no key of the file
    return key


def _allowed_keys(parent: str) -> list[str] | None:
    for pattern, model in _SECTIONS:
        if pattern.match(parent):
            return list(model.model_fields)
    return None


def _pydantic_errors(exc: ValidationError, data: Any, out: _Collector, prefix: str = "",
                     allowed: Callable[[str], list[str] | None] = _allowed_keys,
                     what: str = "key") -> None:
    seen: set[str] = set()
    for err in exc.errors(include_url=False):
        key = _loc_key(err["loc"], data)
        full = f"{prefix}.{key}" if prefix and key else (prefix or key)
        if full in seen:
            continue  # the other branches of a union say the same
        seen.add(full)
        kind = err["type"]
        if kind == "extra_forbidden":
            parent = key.rsplit(".", 1)[0] if "." in key else ""
            if key.endswith("]"):
                parent = key
            names = allowed(parent)
            msg = f"unknown {what}" + (f"; allowed {what}s: {', '.join(names)}" if names else "")
        elif kind == "missing":
            msg = f"required {what} is missing"
        elif kind == "value_error":
            msg = str(err["msg"]).removeprefix("Value error, ")
        elif full == "strategies" and kind in ("dict_type", "list_type"):
            msg = "must be a mapping of label to strategy, or a list of strategies"
        else:
            shown = err.get("input")
            text = repr(shown)
            text = text if len(text) <= 40 else text[:37] + "..."
            msg = f"{err['msg']} (got {text})" if kind != "union_tag_invalid" else err["msg"]
        out.add(full, msg)


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------

def read_study_tree(path: str | os.PathLike) -> tuple[dict, dict[str, int], str]:
    """Parse a study YAML file into a plain tree, the line of every dotted key and its text.

    Raises
    ------
    InputError
        If the file cannot be read, is not valid YAML (with the line of the
        syntax error), has duplicate or non-name keys, or is not a mapping.
    """
    from emsbench.vehicle.loader import read_yaml_tree  # the line-recording YAML reader

    tree, lines, text = read_yaml_tree(path, "study")
    source = str(path)
    if not isinstance(tree, dict):
        raise InputError("a study file must be a mapping of keys such as name, strategies, cycles",
                         source=source, line=1)
    return tree, lines, text


# ---------------------------------------------------------------------------
# The validated study
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class StrategyEntry:
    """A strategy of the study: label, registered name, options as given, validated options."""

    label: str
    strategy: str
    options: dict[str, Any]
    resolved_options: dict[str, Any]
    key: str  # dotted key in the study file (for error messages)
    distribution: str | None = None
    version: str | None = None


@dataclass(frozen=True)
class CycleEntry:
    """A cycle of the study: label, route parts (CSV paths absolute), repeat and grade."""

    label: str
    parts: tuple[str, ...]
    repeat: int = 1
    grade_pct: float | None = None
    files: tuple[str, ...] = ()  # CSV files the parts read

    def spec(self) -> dict[str, Any]:
        return {"parts": list(self.parts), "repeat": self.repeat, "grade_pct": self.grade_pct}


@dataclass(frozen=True)
class ScenarioEntry:
    """A named scenario of the study."""

    name: str
    soc_initial: float
    soc_final: float
    soc_min: float | None = None
    soc_max: float | None = None
    match_reference: bool = False
    cycles: tuple[str, ...] | None = None

    def applies_to(self, cycle_label: str) -> bool:
        return self.cycles is None or cycle_label in self.cycles

    def scenario(self):
        from emsbench.problem import Scenario

        return Scenario(self.soc_initial, self.soc_final, self.soc_min, self.soc_max, name=self.name)

    def spec(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SweepPoint:
    """One point of the sweep: its coordinates, vehicle overrides and strategy options."""

    coords: dict[str, Any]
    vehicle: dict[str, Any]  # dotted vehicle key -> value
    strategy: dict[str, dict[str, Any]]  # label -> option -> value


@dataclass
class RunTask:
    """Everything a worker needs for one run (plain data, picklable)."""

    run_id: str
    inputs_hash: str
    label: str
    strategy: str
    options: dict[str, Any]
    cycle: dict[str, Any]
    cycle_label: str
    scenario: dict[str, Any]
    vehicle: dict[str, Any]
    dt_s: float
    sweep: dict[str, Any]
    error: str | None = None  # set when the run cannot start (a reference target is missing)

    def problem_key(self) -> str:
        return json.dumps([self.cycle, self.scenario, self.vehicle, self.dt_s], sort_keys=True,
                          default=str)


@dataclass(frozen=True)
class RunPoint:
    """One cell of the results: which task fills it and at which coordinates."""

    label: str
    cycle: str
    scenario: str
    sweep: dict[str, Any]
    run_id: str


@dataclass
class Study:
    """A validated study (see the module docstring); build it with :func:`load_study`."""

    name: str
    description: str
    path: Path | None
    text: str
    vehicle: dict[str, Any]  # {"name"|"path": ..., "overrides": {...}}
    dt_s: float
    strategies: list[StrategyEntry]
    reference: str
    cycles: list[CycleEntry]
    scenarios: list[ScenarioEntry]
    sweep_mode: Literal["grid", "zip"] | None
    sweep_parameters: dict[str, list[Any]]
    outputs: OutputSpec
    costate_reference: str | None
    file_hashes: dict[str, str] = field(default_factory=dict)

    # ------------------------------------------------------------ sweeps
    @property
    def sweep_dims(self) -> list[str]:
        """Result dimensions of the sweep: one per parameter (grid) or ``sweep`` (zip)."""
        if not self.sweep_parameters:
            return []
        return list(self.sweep_parameters) if self.sweep_mode == "grid" else ["sweep"]

    def sweep_points(self) -> list[SweepPoint]:
        """Every point of the sweep (one empty point without sweeps)."""
        params = self.sweep_parameters
        if not params:
            return [SweepPoint({}, {}, {})]
        keys = list(params)
        if self.sweep_mode == "grid":
            combos = [dict(zip(keys, values)) for values in itertools.product(*params.values())]
            coords = combos
        else:
            n = len(next(iter(params.values())))
            combos = [{k: params[k][i] for k in keys} for i in range(n)]
            coords = [{"sweep": i} for i in range(n)]
        points = []
        for combo, coord in zip(combos, coords):
            veh: dict[str, Any] = {}
            strat: dict[str, dict[str, Any]] = {}
            for k, v in combo.items():
                head, _, rest = k.partition(".")
                if head == "vehicle":
                    veh[rest] = v
                else:
                    label, _, option = rest.partition(".")
                    strat.setdefault(label, {})[option] = v
            points.append(SweepPoint(coord, veh, strat))
        return points

    def vehicle_spec(self, point: SweepPoint | None = None) -> dict[str, Any]:
        """The vehicle of a sweep point: the study's, with the point's overrides on top."""
        spec = copy.deepcopy(self.vehicle)
        if point is not None:
            spec["overrides"] = {**spec.get("overrides", {}), **point.vehicle}
        return spec

    # ------------------------------------------------------------ expansion
    @property
    def matches_reference(self) -> bool:
        """True if some scenario takes its target from the reference's runs (two phases)."""
        return any(s.match_reference for s in self.scenarios)

    def expand(self, targets: Mapping[tuple, float] | None = None
               ) -> tuple[list[RunTask], list[RunPoint]]:
        """The distinct runs and the result cells they fill.

        Tasks are ordered so runs sharing a problem (cycle, scenario, vehicle)
        are adjacent; a cell whose run does not depend on a sweep parameter
        (e.g. another strategy's option) shares the task of the other cells.

        Parameters
        ----------
        targets
            For scenarios with ``match_reference``: the reference's final SoC
            by ``(cycle, scenario, sweep coordinates as JSON)``.  Without it
            the runs that need one are left out (the first phase).
        """
        tasks: dict[str, RunTask] = {}
        points: list[RunPoint] = []
        for sp in self.sweep_points():
            veh = self.vehicle_spec(sp)
            veh_hash = dict(veh, file_sha256=self.file_hashes.get(veh.get("path", ""), None))
            for cyc in self.cycles:
                cyc_hash = dict(cyc.spec(), file_sha256=[self.file_hashes.get(f) for f in cyc.files])
                for sc in self.scenarios:
                    if not sc.applies_to(cyc.label):
                        continue
                    for st in self.strategies:
                        scenario, error = sc.spec(), None
                        scenario.pop("cycles", None)
                        if sc.match_reference and st.label != self.reference:
                            if targets is None:
                                continue
                            target = targets.get((cyc.label, sc.name, _coords_key(sp.coords)))
                            if target is None or not math.isfinite(target):
                                target = math.nan
                                error = (f"the reference strategy {self.reference!r} has no final "
                                         "SoC to match (its run did not finish)")
                            scenario["soc_final"] = float(target)
                        opts = {**st.options, **sp.strategy.get(st.label, {})}
                        resolved = {**st.resolved_options, **sp.strategy.get(st.label, {})}
                        inputs = {"emsbench": __version__, "strategy": st.strategy,
                                  "strategy_version": [st.distribution, st.version],
                                  "options": resolved, "cycle": cyc_hash, "scenario": scenario,
                                  "vehicle": veh_hash, "dt_s": self.dt_s}
                        digest = hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str)
                                                .encode()).hexdigest()
                        run_id = "--".join([_slug(st.label), _slug(cyc.label), _slug(sc.name),
                                            digest[:12]])
                        if run_id not in tasks:
                            tasks[run_id] = RunTask(run_id, digest, st.label, st.strategy, opts,
                                                    cyc.spec(), cyc.label, scenario, veh,
                                                    self.dt_s, dict(sp.coords), error)
                        points.append(RunPoint(st.label, cyc.label, sc.name, dict(sp.coords), run_id))
        ordered = sorted(tasks.values(), key=lambda t: t.problem_key())
        return ordered, points

    def summary(self) -> str:
        """One line: what the study runs."""
        tasks, points = self.expand(_AnyTarget() if self.matches_reference else None)
        n_sweep = len(self.sweep_points())

        def n(k: int, word: str, plural: str | None = None) -> str:
            return f"{k} {word if k == 1 else (plural or word + 's')}"

        text = (f"{self.name}: {n(len(self.strategies), 'strategy', 'strategies')} x "
                f"{n(len(self.cycles), 'cycle')} x {n(len(self.scenarios), 'scenario')}")
        if self.sweep_parameters:
            text += f" x {n(n_sweep, 'sweep point')} ({self.sweep_mode})"
        text += f" = {n(len(points), 'result')}, {n(len(tasks), 'distinct run')}"
        return text

    def default_output_dir(self) -> Path:
        """``runs/<name>`` next to the study file (in the working directory without a file)."""
        base = self.path.parent if self.path is not None else Path.cwd()
        return base / "runs" / self.name


class _AnyTarget(dict):
    """Targets for counting runs before the reference has run."""

    def get(self, key, default=None):
        return 0.5


def _coords_key(coords: Mapping[str, Any]) -> str:
    return json.dumps(dict(coords), sort_keys=True, default=str)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)).strip("_") or "x"


def _sha256_file(path: str) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------

def load_study(path: str | os.PathLike) -> Study:
    """Read and validate a study file.

    Beyond the schema this resolves strategy names (listing the known
    ones), validates options with each strategy's ``Options`` class, checks
    that cycle names are registered and CSV files exist (without loading
    the registered cycles), loads the vehicle with its overrides and each
    swept vehicle value, and checks every scenario against the vehicle's
    SoC window.

    Raises
    ------
    StudyError
        Listing every problem found, each with the file, line and dotted key.
    InputError
        If the file cannot be read or is not valid YAML.
    """
    path = Path(path)
    tree, lines, text = read_study_tree(path)
    return study_from_tree(tree, lines, text=text, source=str(path), base_dir=path.parent,
                           default_name=path.stem, path=path)


def study_from_tree(tree: dict, lines: dict[str, int] | None = None, *, text: str = "",
                    source: str = "<study>", base_dir: str | os.PathLike = ".",
                    default_name: str = "study", path: Path | None = None) -> Study:
    """Validate a parsed study tree (see :func:`load_study`)."""
    from emsbench.registry import _describe_options, registries

    out = _Collector(source, lines or {})
    base_dir = Path(base_dir)
    try:
        spec = StudySpec.model_validate(tree)
    except ValidationError as exc:
        _pydantic_errors(exc, tree, out)
        out.check()
        raise  # pragma: no cover - check() raised
    regs = registries()

    # name
    name = spec.name if spec.name is not None else default_name
    if not _NAME.match(name):
        out.add("name", f"study name {name!r} must be letters, digits, '_', '-' or '.' "
                        "(it names the output folder)")

    # strategies
    entries: list[StrategyEntry] = []
    if isinstance(spec.strategies, dict):
        items = [(label, s, f"strategies.{label}") for label, s in spec.strategies.items()]
        for label, s, key in items:
            if s.label is not None:
                out.add(f"{key}.label", "'label' is only used in the list form; the key is the label")
    else:
        items = [((s.label or s.strategy or ""), s, f"strategies[{i}]")
                 for i, s in enumerate(spec.strategies)]
        for (_, s, key) in items:
            if s.strategy is None:
                out.add(f"{key}.strategy", "required key is missing")
    if not items:
        out.add("strategies", "at least one strategy is needed")
    seen: dict[str, str] = {}
    for label, s, key in items:
        strategy = s.strategy or label
        if not label:
            continue
        if not _LABEL.match(label):
            out.add(key, f"strategy label {label!r} must start with a letter and contain only "
                         "letters, digits, '_' and '-'")
        if label in seen:
            out.add(key, f"strategy label {label!r} is used twice (first at {seen[label]})")
            continue
        seen[label] = key
        if strategy not in regs.strategies:
            out.add(f"{key}.strategy" if s.strategy else key,
                    f"unknown strategy {strategy!r}; known strategies: "
                    f"{', '.join(regs.strategies.names()) or 'none'}")
            continue
        reg = regs.strategies.entry(strategy)
        cls = reg.obj
        try:
            resolved = cls.Options.model_validate(s.options).model_dump(mode="json")
        except ValidationError as exc:
            hint = f"{_describe_options(cls.Options)} (strategy {strategy!r})"
            _pydantic_errors(exc, s.options, out, prefix=f"{key}.options",
                             allowed=lambda _p, h=hint: [h], what="option")
            continue
        entries.append(StrategyEntry(label, strategy, dict(s.options), resolved, key,
                                     reg.distribution, reg.version))
    labels = [e.label for e in entries]
    reference = spec.reference if spec.reference is not None else (labels[0] if labels else "")
    if spec.reference is not None and spec.reference not in seen:
        out.add("reference", f"unknown strategy label {spec.reference!r}; labels: {', '.join(seen)}")
    cref = spec.outputs.costate_reference
    if cref is not None and cref not in seen:
        out.add("outputs.costate_reference",
                f"unknown strategy label {cref!r}; labels: {', '.join(seen)}")
    if cref is None:
        others = [lb for lb in labels if lb != reference]
        cref = others[0] if others else (reference or None)

    # cycles
    cycles: list[CycleEntry] = []
    file_hashes: dict[str, str] = {}
    for i, c in enumerate(spec.cycles):
        key = f"cycles[{i}]"
        entry = _check_cycle(c, key, base_dir, regs, out)
        if entry is None:
            continue
        for f in entry.files:
            digest = _sha256_file(f)
            if digest:
                file_hashes[f] = digest
        if any(e.label == entry.label for e in cycles):
            out.add(f"{key}.name" if c.name else key,
                    f"cycle label {entry.label!r} is used twice; give one of them a 'name'")
            continue
        cycles.append(entry)

    # vehicle
    vspec = spec.vehicle
    vehicle_desc: dict[str, Any] = {"overrides": dict(vspec.overrides)}
    if vspec.path is not None:
        vpath = (base_dir / vspec.path).resolve()
        vehicle_desc["path"] = str(vpath)
        if not vpath.is_file():
            out.add("vehicle.path", f"vehicle file not found: {vpath}")
        else:
            file_hashes[str(vpath)] = _sha256_file(str(vpath)) or ""
    else:
        vname = vspec.name or DEFAULT_VEHICLE
        vehicle_desc["name"] = vname
        if vname not in regs.vehicles:
            out.add("vehicle.name" if vspec.name else "vehicle",
                    f"unknown vehicle {vname!r}; known vehicles: {', '.join(regs.vehicles.names())}")
    vehicle = None
    if not any(e.field and e.field.startswith("vehicle") for e in out.errors):
        vehicle = _load_vehicle_checked(vehicle_desc, {}, "vehicle.overrides", out)

    # scenarios
    scenarios: list[ScenarioEntry] = []
    for sname, sc in spec.scenarios.items():
        key = f"scenarios.{sname}"
        if not _LABEL.match(sname):
            out.add(key, f"scenario name {sname!r} must start with a letter and contain only "
                         "letters, digits, '_' and '-'")
            continue
        entry = ScenarioEntry(sname, float(sc.soc_initial), float(sc.soc_final),
                              None if sc.soc_min is None else float(sc.soc_min),
                              None if sc.soc_max is None else float(sc.soc_max),
                              sc.match_reference, None if sc.cycles is None else tuple(sc.cycles))
        if entry.cycles is not None:
            known = [c.label for c in cycles]
            for lab in entry.cycles:
                if lab not in known:
                    out.add(f"{key}.cycles", f"unknown cycle label {lab!r}; the study's cycles are: "
                                             f"{', '.join(known)}")
        if vehicle is not None:
            try:
                entry.scenario().validate(vehicle)
            except InputError as exc:
                sub = exc.field if exc.field in ScenarioSpec.model_fields else None
                out.add(f"{key}.{sub}" if sub else key, exc.message)
        scenarios.append(entry)

    # sweeps
    params: dict[str, list[Any]] = {}
    mode = spec.sweeps.mode if spec.sweeps is not None else None
    if spec.sweeps is not None:
        by_label = {e.label: e for e in entries}
        lengths = set()
        if not spec.sweeps.parameters:
            out.add("sweeps.parameters", "lists no parameters")
        for pkey, values in spec.sweeps.parameters.items():
            key = f"sweeps.parameters.{pkey}"
            lengths.add(len(values))
            kinds = {("number" if isinstance(v, (int, float)) and not isinstance(v, bool)
                      else type(v).__name__) for v in values}
            if len(kinds) > 1:
                out.add(key, f"values must be all of one kind, got {', '.join(sorted(kinds))}")
                continue
            norm = [float(v) if isinstance(v, int) and not isinstance(v, bool) and kinds == {"number"}
                    and any(isinstance(x, float) for x in values) else v for v in values]
            if len(set(norm)) != len(norm):
                out.add(key, "values must be distinct (each is a coordinate of the results)")
                continue
            head, _, rest = pkey.partition(".")
            if head == "vehicle" and rest:
                if vehicle is not None:
                    for j, v in enumerate(norm):
                        if _load_vehicle_checked(vehicle_desc, {rest: v}, f"{key}[{j}]", out,
                                                 swept=rest) is None:
                            break
            elif head == "strategy" and rest.count(".") >= 1:
                label, _, option = rest.partition(".")
                if label not in seen:
                    out.add(key, f"unknown strategy label {label!r}; labels: {', '.join(seen)}")
                    continue
                if label not in by_label:
                    continue  # its strategy already has an error
                st = by_label[label]
                cls = regs.strategies.get(st.strategy)
                if option not in cls.Options.model_fields:
                    out.add(key, f"strategy {st.strategy!r} has no option {option!r}; allowed "
                                 f"options: {_describe_options(cls.Options)}")
                    continue
                for j, v in enumerate(norm):
                    try:
                        cls.Options.model_validate({**st.options, option: v})
                    except ValidationError as exc:
                        errs = exc.errors(include_url=False)
                        out.add(f"{key}[{j}]", f"{errs[0]['msg']} (got {v!r})")
                        break
            else:
                out.add(key, "a swept parameter is 'vehicle.<dotted key>' (e.g. "
                             "vehicle.battery.capacity_ah) or 'strategy.<label>.<option>'")
                continue
            params[pkey] = norm
        if mode == "zip" and len(lengths) > 1:
            out.add("sweeps.parameters", f"mode zip needs value lists of one length, got "
                                         f"lengths {', '.join(str(n) for n in sorted(lengths))}")
    out.check()
    return Study(name=name, description=spec.description, path=path, text=text,
                 vehicle=vehicle_desc, dt_s=float(spec.dt_s), strategies=entries,
                 reference=reference, cycles=cycles, scenarios=scenarios,
                 sweep_mode=mode if params else None, sweep_parameters=params,
                 outputs=spec.outputs, costate_reference=cref, file_hashes=file_hashes)


def _check_cycle(c: CycleSpec, key: str, base_dir: Path, regs, out: _Collector) -> CycleEntry | None:
    """Resolve the parts of a cycle entry without loading registered cycles."""
    n_before = len(out.errors)
    if c.path is not None:
        raw_parts: list[tuple[str, str]] = [(c.path, f"{key}.path")]
        is_path = True
    elif isinstance(c.route, list):
        raw_parts = [(p, f"{key}.route[{j}]") for j, p in enumerate(c.route)]
        is_path = False
    else:
        route_key = f"{key}.route" if f"{key}.route" in out.lines else key
        raw_parts = [(p, route_key) for p in re.sub(r"\s+", "", c.route or "").split("+")]
        is_path = False
    parts: list[str] = []
    files: list[str] = []
    label_parts: list[str] = []
    for text, pkey in raw_parts:
        text = text.strip()
        if is_path:
            name, k_txt = text, None
        else:
            m = _ROUTE_ITEM.match(text) if text else None
            if m is None:
                out.add(pkey, f"route part {text!r} is empty or malformed; expected NAME or NAME*K")
                continue
            name, k_txt = m.group("name"), m.group("k")
            if k_txt is not None and not (k_txt.isascii() and k_txt.isdigit()
                                          and 0 < int(k_txt) <= MAX_REPEAT):
                out.add(pkey, f"repeat count in {text!r} must be an integer 1..{MAX_REPEAT}")
                continue
        candidate = base_dir / name
        if is_path or name.lower().endswith(".csv") or candidate.is_file():
            full = candidate.resolve()
            if not full.is_file():
                out.add(pkey, f"cycle file not found: {full}")
                continue
            if "+" in str(full) or "*" in str(full):
                out.add(pkey, "a cycle file's path must not contain '+' or '*'")
                continue
            files.append(str(full))
            parts.append(str(full) + (f"*{k_txt}" if k_txt else ""))
            label_parts.append(full.stem + (f"*{k_txt}" if k_txt else ""))
        elif name in regs.cycles:
            parts.append(text)
            label_parts.append(text)
        else:
            out.add(pkey, f"unknown cycle {name!r}; known cycles: {', '.join(regs.cycles.names())} "
                          "(or a CSV file)")
    if len(out.errors) > n_before:
        return None
    label = c.name
    if label is None:
        label = "+".join(label_parts)
        if c.repeat > 1:
            label = f"({label})*{c.repeat}" if ("+" in label or "*" in label) else f"{label}*{c.repeat}"
        if c.grade_pct is not None:
            label += f"@{float(c.grade_pct):g}%"
    if "/" in label or not label.strip():
        out.add(f"{key}.name" if c.name else key, f"cycle label {label!r} must not be empty or "
                                                   "contain '/'")
        return None
    return CycleEntry(label, tuple(parts), int(c.repeat),
                      None if c.grade_pct is None else float(c.grade_pct), tuple(files))


def _load_vehicle_checked(desc: dict, extra: dict, key: str, out: _Collector, swept: str | None = None):
    from emsbench.registry import registries
    from emsbench.vehicle import load_vehicle

    overrides = {**desc.get("overrides", {}), **extra}
    try:
        if "path" in desc:
            return load_vehicle(desc["path"], overrides=overrides or None)
        return registries().vehicles.load(desc["name"], overrides or None)
    except InputError as exc:
        field_ = exc.field
        sub = key
        if swept is None and field_ in overrides:
            sub = f"{key}.{field_}"
        where = f" (in {exc.source})" if exc.source and exc.field not in overrides else ""
        message = exc.message.removesuffix(" (value set by override)") if swept else exc.message
        out.add(sub, f"{message}{where}")
        return None
    except EmsbenchError as exc:
        out.add(key, str(exc))
        return None


# ---------------------------------------------------------------------------
# Worker side: one run
# ---------------------------------------------------------------------------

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
    from emsbench.registry import resolve_vehicle

    overrides = dict(spec.get("overrides") or {}) or None
    return resolve_vehicle(spec["path"] if "path" in spec else spec["name"], overrides)


def build_cycle(spec: Mapping[str, Any], label: str):
    """The :class:`~emsbench.cycles.Cycle` of a cycle entry (parts, repeat, grade), named `label`."""
    import numpy as np

    from emsbench.cycles import Cycle, concatenate
    from emsbench.registry import resolve_cycle

    route = resolve_cycle("+".join(spec["parts"]))
    if spec.get("repeat", 1) > 1:
        route = concatenate([route] * int(spec["repeat"]), name=label)
    grade = route.grade_rad
    if spec.get("grade_pct") is not None:
        grade = np.full(route.time_s.shape, math.atan(float(spec["grade_pct"]) / 100.0))
    return Cycle(name=label, time_s=route.time_s, speed_mps=route.speed_mps, grade_rad=grade,
                 gear=route.gear, source=route.source or "+".join(spec["parts"]))


def _problem(task: RunTask):
    from emsbench.solve import build_problem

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


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def execute_task(task: RunTask) -> TaskOutcome:
    """Run one task; never raises: an error becomes a ``failed`` (or ``infeasible``) result.

    This is what local worker processes and Dask workers call.
    """
    from emsbench.registry import make_strategy
    from emsbench.results import RunResult
    from emsbench.solve import run_one

    t0 = time.perf_counter()

    def failed(status: str, exc: BaseException) -> TaskOutcome:
        msg = _one_line(f"{type(exc).__name__}: {exc}" if status == "failed" else str(exc))
        result = RunResult(task.label, task.cycle_label, task.scenario["name"], status, msg,
                           solve_time_s=time.perf_counter() - t0, sweep=dict(task.sweep))
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return TaskOutcome(task.run_id, result, _log_text(task, result, tb))

    if task.error:
        return failed("failed", EmsbenchError(task.error))
    try:
        problem = _problem(task)
        if isinstance(problem, InfeasibleError):
            return failed("infeasible", problem)
        strategy = make_strategy(task.strategy, task.options)
        result = run_one(strategy, problem, cycle_name=task.cycle_label, sweep=task.sweep)
    except InfeasibleError as exc:
        return failed("infeasible", exc)
    except Exception as exc:  # noqa: BLE001 - any error of a strategy or the model is recorded
        return failed("failed", exc)
    result.strategy = task.label
    log = None if result.status == "ok" else _log_text(task, result, None)
    return TaskOutcome(task.run_id, result, log)


def _log_text(task: RunTask, result, tb: str | None) -> str:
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

@dataclass
class StudyOutcome:
    """What :func:`run_study` did."""

    out_dir: Path
    results_path: Path | None
    counts: dict[str, int]
    computed: list[str]  # run ids computed in this call
    reused: list[str]    # run ids taken from earlier calls (--resume)
    failures: list[tuple[str, str, str]]  # (run id, status, message)
    tables: list[Path] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        """1 when any run failed or was infeasible, else 0 (target_missed counts as ok)."""
        return 1 if self.counts.get("failed", 0) or self.counts.get("infeasible", 0) else 0

    def summary(self) -> str:
        total = sum(self.counts.values())
        parts = ", ".join(f"{self.counts.get(s, 0)} {s}" for s in _STATUSES)
        lines = [f"{total} runs: {parts} ({len(self.computed)} computed, {len(self.reused)} reused)"]
        for run_id, status, message in self.failures[:10]:
            lines.append(f"  {status}: {run_id}: {message}")
        if len(self.failures) > 10:
            lines.append(f"  ... and {len(self.failures) - 10} more (see {self.out_dir / 'logs'})")
        if self.failures:
            lines.append(f"logs: {self.out_dir / 'logs'}")
        if self.counts.get("target_missed"):
            lines.append("note: target_missed runs are kept (their SoC missed the target); see "
                         "the status and message variables")
        if self.results_path is not None:
            lines.append(f"results: {self.results_path}")
        for p in self.tables:
            lines.append(f"table: {p}")
        if self.figures:
            lines.append(f"figures: {len(self.figures)} in {self.figures[0].parent}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _run_file(out_dir: Path, run_id: str) -> Path:
    return out_dir / "runs" / f"{run_id}.nc"


def _finished(path: Path, inputs_hash: str) -> bool:
    """True if `path` holds a finished run of these inputs (failed runs are redone)."""
    import xarray as xr

    if not path.is_file():
        return False
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            attrs = dict(ds.attrs)
    except Exception:  # noqa: BLE001 - a damaged file is simply redone
        return False
    return attrs.get("inputs_hash") == inputs_hash and attrs.get("run_status") in (
        "ok", "target_missed", "infeasible")


def run_study(study: Study, out_dir: str | os.PathLike | None = None, *, executor=None,
              resume: bool = False, progress: bool = True,
              stream=None) -> StudyOutcome:
    """Run every distinct run of `study` and assemble the results.

    Parameters
    ----------
    study
        From :func:`load_study`.
    out_dir
        Output folder (default :meth:`Study.default_output_dir`).
    executor
        An executor of :mod:`emsbench.executors` (default: local worker
        processes, one per core).
    resume
        Keep the runs already in ``out_dir/runs`` whose recorded inputs hash
        matches and whose status is not ``failed``; compute only the others.

    With a ``match_reference`` scenario the study runs in two phases: first
    everything but the runs that need the reference's final SoC, then those.
    progress
        Show a progress bar (runs done, failed, ETA) on `stream` (stderr).

    Returns
    -------
    StudyOutcome
        ``exit_code`` is 1 if any run failed or was infeasible.
    """
    from emsbench.executors import LocalExecutor
    from emsbench.results import write_run

    stream = sys.stderr if stream is None else stream
    out = Path(out_dir) if out_dir is not None else study.default_output_dir()
    (out / "runs").mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    executor = executor if executor is not None else LocalExecutor()
    file_attrs = {"study_name": study.name, "emsbench_version": __version__}
    computed: list[str] = []
    reused: list[str] = []
    n_failed = 0
    bar = None
    total = len(study.expand(_AnyTarget() if study.matches_reference else None)[0])
    phases = [None, "targets"] if study.matches_reference else [None]
    try:
        for phase in phases:
            targets = _reference_targets(study, out) if phase == "targets" else None
            tasks, points = study.expand(targets)
            done = set(computed) | set(reused)
            fresh = [t for t in tasks if t.run_id not in done]
            reused += [t.run_id for t in fresh
                       if resume and _finished(_run_file(out, t.run_id), t.inputs_hash)]
            todo = [t for t in fresh if t.run_id not in set(reused)]
            if bar is None:
                bar = _progress_bar(total, len(reused), study.name, stream, progress and bool(todo))
            elif todo:
                bar.update(len(reused) - (bar.n - len(computed)))
            for task, outcome in executor.run(execute_task, todo):
                if isinstance(outcome, BaseException):  # the worker itself died
                    outcome = _worker_died(task, outcome)
                result = outcome.result
                log_path = out / "logs" / f"{task.run_id}.log"
                if outcome.log:
                    log_path.write_text(outcome.log, encoding="utf-8")
                elif log_path.exists():
                    log_path.unlink()
                write_run(result, _run_file(out, task.run_id),
                          {**file_attrs, "run_id": task.run_id, "inputs_hash": task.inputs_hash})
                computed.append(task.run_id)
                if result.status in ("failed", "infeasible"):
                    n_failed += 1
                if bar is not None:
                    bar.set_postfix_str(f"failed={n_failed}", refresh=False)
                    bar.update(1)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        print(f"emsbench: {len(computed) + len(reused)} of {total} runs are saved in "
              f"{out / 'runs'}; continue with --resume -o {out}", file=stream)
        raise
    finally:
        if bar is not None:
            bar.close()
    return assemble_study(study, out, tasks, points, computed=computed, reused=reused)


def _reference_targets(study: Study, out: Path) -> dict[tuple, float]:
    """The reference's evaluated final SoC per (cycle, scenario, sweep point), from its run files."""
    from emsbench.results import read_run

    tasks, points = study.expand(None)
    by_id = {t.run_id: t for t in tasks}
    targets: dict[tuple, float] = {}
    for p in points:
        if p.label != study.reference or p.run_id not in by_id:
            continue
        path = _run_file(out, p.run_id)
        if not path.is_file():
            continue
        result, _ = read_run(path)
        if result.status in ("ok", "target_missed") and "soc_final" in result.metrics:
            targets[(p.cycle, p.scenario, _coords_key(p.sweep))] = float(result.metrics["soc_final"])
    return targets


def _progress_bar(total: int, initial: int, name: str, stream, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, initial=initial, desc=name, unit="run", file=stream,
                mininterval=0.5, dynamic_ncols=True, postfix="failed=0",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} runs "
                           "[{elapsed}<{remaining}{postfix}]")


def _worker_died(task: RunTask, exc: BaseException) -> TaskOutcome:
    from emsbench.results import RunResult

    msg = _one_line(f"worker failed: {type(exc).__name__}: {exc}")
    result = RunResult(task.label, task.cycle_label, task.scenario["name"], "failed", msg,
                       sweep=dict(task.sweep))
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return TaskOutcome(task.run_id, result, _log_text(task, result, tb))


def assemble_study(study: Study, out_dir: str | os.PathLike, tasks: list[RunTask] | None = None,
                   points: list[RunPoint] | None = None, *, computed: Iterable[str] = (),
                   reused: Iterable[str] = ()) -> StudyOutcome:
    """Build ``results.nc``, the tables and the figures from the run files in ``out_dir/runs``.

    The equivalent fuel of every run is recomputed here with the study's
    equivalence factor: the reference strategy's costate for the same cycle,
    scenario and sweep point, or the vehicle's default
    (``vehicle.equivalence_factor``) when the reference has none.
    """
    from emsbench.results import read_run, write_results

    out = Path(out_dir)
    if tasks is None or points is None:
        tasks, points = study.expand(_reference_targets(study, out) if study.matches_reference
                                     else None)
    by_id = {t.run_id: t for t in tasks}
    loaded: dict[str, Any] = {}
    missing = []
    for run_id in by_id:
        path = _run_file(out, run_id)
        if not path.is_file():
            missing.append(run_id)
            continue
        loaded[run_id], _ = read_run(path)
    if missing:
        raise EmsbenchError(f"{len(missing)} run file(s) missing in {out / 'runs'} (first: "
                            f"{missing[0]}); run the study again with --resume")
    results = []
    for p in points:
        r = dataclasses.replace(loaded[p.run_id], strategy=p.label, cycle=p.cycle,
                                scenario=p.scenario, sweep=dict(p.sweep),
                                metrics=dict(loaded[p.run_id].metrics))
        results.append(r)
    _equivalent_fuel(study, results)
    counts = {s: 0 for s in _STATUSES}
    failures = []
    for run_id, r in loaded.items():
        counts[r.status] = counts.get(r.status, 0) + 1
        if r.status in ("failed", "infeasible"):
            failures.append((run_id, r.status, r.message))
    tree = _study_tree(study, results)
    results_path = write_results(tree, out / "results.nc")
    outcome = StudyOutcome(out, results_path, counts, list(computed), list(reused), failures)
    if study.outputs.tables:
        from emsbench.tables import write_tables

        outcome.tables = write_tables(tree, out, layout=study.outputs.table_layout,
                                      costate_reference=study.costate_reference)
    if study.outputs.plots:
        from emsbench.plotting import plot_results

        report = plot_results(tree, out / "figures")
        outcome.figures, outcome.notes = report.written, report.skipped
    return outcome


def _equivalent_fuel(study: Study, results: list) -> None:
    """Recompute ``equivalent_fuel_g`` and ``equivalence_factor`` of every result in place."""
    from emsbench.results import equivalent_fuel_g

    vehicles: dict[str, Any] = {}
    points = {json.dumps(sp.coords, sort_keys=True, default=str): sp for sp in study.sweep_points()}

    def vehicle_at(sweep: dict):
        key = json.dumps(sweep, sort_keys=True, default=str)
        if key not in vehicles:
            vehicles[key] = resolve_study_vehicle(study.vehicle_spec(points[key]))
        return vehicles[key]

    ref = {(r.cycle, r.scenario, json.dumps(r.sweep, sort_keys=True, default=str)): r
           for r in results if r.strategy == study.reference}
    for r in results:
        fuel, soc_f, target = (r.metrics.get(k) for k in ("fuel_g", "soc_final", "soc_target"))
        if fuel is None or soc_f is None or target is None:
            continue
        vehicle = vehicle_at(r.sweep)
        rr = ref.get((r.cycle, r.scenario, json.dumps(r.sweep, sort_keys=True, default=str)))
        lam = rr.metrics.get("costate", math.nan) if rr is not None else math.nan
        if not (lam is not None and math.isfinite(lam)):
            lam = vehicle.equivalence_factor
        r.metrics["equivalence_factor"] = float(lam)
        r.metrics["equivalent_fuel_g"] = equivalent_fuel_g(fuel, soc_f, target, vehicle, lam)


def _versions(study: Study) -> dict[str, Any]:
    import importlib.metadata as md

    def v(dist: str) -> str | None:
        try:
            return md.version(dist)
        except md.PackageNotFoundError:
            return None

    return {"emsbench": __version__, "python": platform.python_version(),
            **{d: v(d) for d in ("numpy", "scipy", "xarray", "netCDF4", "pydantic", "pluggy")},
            "strategies": {e.label: {"strategy": e.strategy, "distribution": e.distribution,
                                     "version": e.version} for e in study.strategies}}


def _study_tree(study: Study, results: list):
    import numpy as np
    import xarray as xr

    from emsbench.registry import get_strategy
    from emsbench.results import build_tree
    from emsbench.vehicle.modes import erad_sync_curve

    vehicle = resolve_study_vehicle(study.vehicle)
    scen = {}
    for s in study.scenarios:
        lo, hi = s.scenario().window(vehicle)
        scen[s.name] = {**s.spec(), "soc_min": lo, "soc_max": hi}
    attrs: dict[str, Any] = {
        "title": f"emsbench study: {study.name}",
        "study_name": study.name,
        "study_description": study.description,
        "study_file": str(study.path.resolve()) if study.path is not None else "",
        "study_yaml": study.text,
        "study_sha256": hashlib.sha256(study.text.encode()).hexdigest(),
        "emsbench_version": __version__,
        "versions": json.dumps(_versions(study)),
        "vehicle_name": vehicle.name,
        "vehicle_source": vehicle.source,
        "vehicle_spec": json.dumps(study.vehicle, default=str),
        "vehicle_parameters": yaml.safe_dump(vehicle.parameters, sort_keys=False),
        "strategy_options": json.dumps({e.label: {"strategy": e.strategy, "options": e.options}
                                        for e in study.strategies}, default=str),
        "scenarios": json.dumps(scen),
        "cycles": json.dumps({c.label: c.spec() for c in study.cycles}),
        "sweeps": json.dumps({"mode": study.sweep_mode, "parameters": study.sweep_parameters}),
        "costate_reference": study.costate_reference or "",
        "table_layout": study.outputs.table_layout,
        "dt_s": study.dt_s,
        "battery_capacity_ah": vehicle.battery.capacity_ah,
        "coulombic_efficiency": vehicle.battery.coulombic_efficiency,
    }
    optimum = next((e.label for e in study.strategies if get_strategy(e.strategy).global_optimum), None)
    tree = build_tree(results, reference_strategy=study.reference, attrs=attrs,
                      timeseries=study.outputs.timeseries, internals=True, optimum=optimum)
    nodes = {node.path: node.to_dataset(inherit=False) for node in tree.subtree}
    root = nodes["/"]
    for dim in study.sweep_dims:
        root[dim].attrs.update({"long_name": f"swept parameter {dim}" if dim != "sweep"
                                else "sweep point (mode zip)"})
    if study.sweep_mode == "zip":
        for key, values in study.sweep_parameters.items():
            root = root.assign_coords({key: ("sweep", list(values),
                                             {"long_name": f"swept parameter {key}"})})
    nodes["/"] = root
    if vehicle.rear is not None:
        omega, t_sync = erad_sync_curve(vehicle.rear)
        nodes["/vehicle"] = xr.Dataset(
            {"erad_sync_time_s": ("erad_speed", np.asarray(t_sync),
                                  {"units": "s", "long_name": "ERAD synchronisation time from "
                                                              "standstill (thesis eq. 5.8-5.9)"})},
            coords={"erad_speed_radps": ("erad_speed", np.asarray(omega),
                                         {"units": "rad/s", "long_name": "ERAD speed"})},
            attrs={"note": "of the study's vehicle without sweep overrides"})
    return xr.DataTree.from_dict(nodes)
