"""Assembly: run files -> ``results.nc``, the tables and the figures.

The equivalent fuel of every run is re-priced with the reference strategy's
costate (:func:`emsbench.results.reprice_equivalent_fuel`), the root
attributes are the shared provenance (:func:`emsbench.results.provenance_attrs`)
plus the study file, and the ``/vehicle`` group holds what the figures need.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import xarray as xr

from emsbench import __version__, faults, interrupts
from emsbench.errors import EmsbenchError, WriteError
from emsbench.resolve import get_strategy
from emsbench.results import (
    build_tree,
    provenance_attrs,
    read_run,
    reprice_equivalent_fuel,
    vehicle_group,
    write_results,
)
from emsbench.results.figures import plot_results
from emsbench.results.plotting import PlotReport
from emsbench.results.report import REPORT_NAME, write_report
from emsbench.results.tables import write_tables
from emsbench.results.netcdf import DIGEST_ATTR, run_file_intact
from emsbench.strategy import USABLE_STATUSES, Status
from emsbench.study.plan import RunPoint, RunTask, Study, coords_key
from emsbench.study.schema import STATUSES
from emsbench.study.worker import resolve_study_vehicle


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
    tree: Any = None  # the results tree written to results_path
    report: Path | None = None  # report.html (outputs.report)
    lost: str | None = None  # why runs were lost with the executor (a Dask scheduler gone): one line for stderr

    @property
    def exit_code(self) -> int:
        """1 when any run failed or was infeasible, else 0 (target_missed counts as ok)."""
        return 1 if self.counts.get(Status.FAILED, 0) or self.counts.get(Status.INFEASIBLE, 0) else 0

    def summary(self) -> str:
        total = sum(self.counts.values())
        parts = ", ".join(f"{self.counts.get(s, 0)} {s}" for s in STATUSES)
        lines = [f"{total} runs: {parts} ({len(self.computed)} computed, {len(self.reused)} reused)"]
        for run_id, status, message in self.failures[:10]:
            lines.append(f"  {status}: {run_id}: {message}")
        if len(self.failures) > 10:
            lines.append(f"  ... and {len(self.failures) - 10} more (see {self.out_dir / 'logs'})")
        if self.failures:
            lines.append(f"logs: {self.out_dir / 'logs'}")
        if self.counts.get(Status.TARGET_MISSED):
            lines.append("note: target_missed runs are kept (their SoC missed the target); see "
                         "the status and message variables")
        if self.results_path is not None:
            lines.append(f"results: {self.results_path}")
        for p in self.tables:
            lines.append(f"table: {p}")
        if self.figures:
            lines.append(f"figures: {len(self.figures)} in {self.figures[0].parent}")
        if self.report is not None:
            lines.append(f"report: {self.report}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def run_file_path(out_dir: Path, run_id: str) -> Path:
    return out_dir / "runs" / f"{run_id}.nc"


def run_file_finished(path: Path, inputs_hash: str) -> bool:
    """True if `path` holds a finished run of these inputs (failed runs are redone)."""

    if not path.is_file():
        return False
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            attrs = dict(ds.attrs)
    except Exception:  # noqa: BLE001 - a damaged file is simply redone
        return False
    if not (attrs.get("inputs_hash") == inputs_hash and attrs.get("run_status") in (
            Status.OK, Status.TARGET_MISSED, Status.INFEASIBLE)):
        return False
    # its data as written: a file whose bytes were damaged since is redone (files without a digest,
    # written before it existed, are trusted as before)
    return DIGEST_ATTR not in attrs or run_file_intact(path)


def reference_targets(study: Study, out: Path) -> dict[tuple, float]:
    """The reference's evaluated final SoC per (cycle, scenario, sweep point), from its run files."""

    tasks, points = study.expand(None)
    by_id = {t.run_id: t for t in tasks}
    targets: dict[tuple, float] = {}
    for p in points:
        if p.label != study.reference or p.run_id not in by_id:
            continue
        path = run_file_path(out, p.run_id)
        if not path.is_file():
            continue
        result, _ = read_run(path)
        if result.status in USABLE_STATUSES and "soc_final" in result.metrics:
            targets[(p.cycle, p.scenario, coords_key(p.sweep))] = float(result.metrics["soc_final"])
    return targets


def assemble_study(study: Study, out_dir: str | os.PathLike, tasks: list[RunTask] | None = None,
                   points: list[RunPoint] | None = None, *, computed: Iterable[str] = (),
                   reused: Iterable[str] = (), in_memory: Mapping[str, Any] | None = None) -> StudyOutcome:
    """Build ``results.nc``, the tables and the figures from the run files in ``out_dir/runs``.

    The equivalent fuel of every run is recomputed here with the study's
    equivalence factor: the reference strategy's costate for the same cycle,
    scenario and sweep point, or the vehicle's default
    (``vehicle.equivalence_factor``) when the reference has none.

    ``in_memory`` are runs already in memory by run id (the runner's, whose
    files it has just written: the same values as read back); the others
    are read from their files.

    Every file is written whole or not at all (:mod:`emsbench.results.files`).  A Ctrl-C raises
    :class:`StudyInterrupted` and a failure to write :class:`StudyWriteError`, each with one line that
    says what is written and that ``--resume`` finishes the rest from the run files.
    """
    progress = _Progress(Path(out_dir))
    try:
        return _assemble(study, progress, tasks, points, list(computed), list(reused), in_memory)
    except KeyboardInterrupt:
        interrupts.acknowledge()
        raise StudyInterrupted(f"while {progress.stage}; {progress.saved(study)}") from None
    except WriteError as exc:
        if interrupts.pending():  # the library's own error for a Ctrl-C that landed inside it
            interrupts.acknowledge()
            raise StudyInterrupted(f"while {progress.stage}; {progress.saved(study)}") from None
        raise StudyWriteError(f"{exc}; {progress.saved(study, fix=True)}") from None
    except Exception:
        if interrupts.pending():  # e.g. matplotlib's ValueError for a Ctrl-C that landed in its C++ code
            interrupts.acknowledge()
            raise StudyInterrupted(f"while {progress.stage}; {progress.saved(study)}") from None
        raise


class StudyWriteError(EmsbenchError):
    """A file of the study could not be written: the study stopped, keeping every file written before."""


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study; its message says what is saved and how to resume."""


@dataclass
class _Progress:
    """What the assembly has written so far, for the line of an interrupt or a write failure."""

    out: Path
    stage: str = "assembling the results"
    runs: int | None = None  # the study's runs, once known
    failed: int | None = None  # runs whose status is failed (a resume computes them again), once known
    results: Path | None = None
    tables: list[Path] = field(default_factory=list)
    figures: PlotReport = field(default_factory=PlotReport)
    figures_done: bool = False
    report: Path | None = None

    def saved(self, study: Study, fix: bool = False) -> str:
        outputs = study.outputs
        written = [p.name for p in ([self.results] if self.results else []) + self.tables]
        if self.figures.written:
            n = len(self.figures.written)
            written.append(f"{n} figure{'s' if n != 1 else ''} in {self.out / 'figures'}")
        if self.report is not None:
            written.append(self.report.name)
        missing = [] if self.results else ["results.nc"]
        if outputs.tables:
            missing += [n for n in ("table.md", "table.csv") if n not in written]
        if outputs.plots and not self.figures_done:
            missing.append("the other figures" if self.figures.written else "the figures")
        if outputs.report and self.report is None:
            missing.append(REPORT_NAME)
        runs = (f"the {self.runs} runs are saved in {self.out / 'runs'}" if self.runs is not None
                else f"the runs are saved in {self.out / 'runs'}")
        text = runs + (f"; written: {', '.join(written)}" if written else "")
        text += f"; not written: {', '.join(missing)}" if missing else ""
        again = ("the finished runs are not computed again" if self.failed is None
                 else f"its {self.failed} failed runs are computed again, no other" if self.failed
                 else "no run is computed again")
        return text + f"; {'fix the folder, then ' if fix else ''}finish with --resume -o {self.out} ({again})"


def _assemble(study: Study, progress: _Progress, tasks: list[RunTask] | None, points: list[RunPoint] | None,
              computed: list[str], reused: list[str], in_memory: Mapping[str, Any] | None) -> StudyOutcome:
    out = progress.out
    if tasks is None or points is None:
        tasks, points = study.expand(reference_targets(study, out) if study.matches_reference
                                     else None)
    by_id = {t.run_id: t for t in tasks}
    progress.runs = len(by_id)
    faults.point("assembly")
    loaded: dict[str, Any] = {}
    missing = []
    for run_id in by_id:
        path = run_file_path(out, run_id)
        if not path.is_file():
            missing.append(run_id)
            continue
        if in_memory is not None and run_id in in_memory:
            loaded[run_id] = in_memory[run_id]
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
    counts = {s: 0 for s in STATUSES}
    failures = []
    for run_id, r in loaded.items():
        counts[r.status] = counts.get(r.status, 0) + 1
        if r.status in ("failed", "infeasible"):
            failures.append((run_id, r.status, r.message))
    progress.failed = counts.get(Status.FAILED, 0)
    tree = _study_tree(study, results, {t.run_id: t.inputs_hash for t in tasks})
    progress.stage = "writing results.nc"
    results_path = progress.results = write_results(tree, out / "results.nc")
    outcome = StudyOutcome(out, results_path, counts, computed, reused, failures, tree=tree)
    if study.outputs.tables:
        progress.stage = "writing the tables"
        outcome.tables = write_tables(tree, out, layout=study.outputs.table_layout,
                                      costate_reference=study.costate_reference, written=progress.tables)
    if study.outputs.plots:
        progress.stage = "writing the figures"
        report = plot_results(tree, out / "figures", report=progress.figures)
        progress.figures_done = True
        outcome.figures, outcome.notes = report.written, report.skipped
    if study.outputs.report:  # the figures just written are embedded as they are, else drawn for it
        progress.stage = "writing the report"
        outcome.report = progress.report = write_report(
            tree, out / REPORT_NAME, source=results_path, figures=outcome.figures if study.outputs.plots else None,
            notes=outcome.notes)
    return outcome


def _equivalent_fuel(study: Study, results: list) -> None:
    """Re-price every result's equivalent fuel with the reference's costate (results.compare)."""

    vehicles: dict[str, Any] = {}
    points = {json.dumps(sp.coords, sort_keys=True, default=str): sp for sp in study.sweep_points()}

    def vehicle_at(sweep: dict):
        # keyed by the vehicle itself: a sweep of strategy options shares one vehicle over all its points
        spec = study.vehicle_spec(points[json.dumps(sweep, sort_keys=True, default=str)])
        key = json.dumps(spec, sort_keys=True, default=str)
        if key not in vehicles:
            vehicles[key] = resolve_study_vehicle(spec)
        return vehicles[key]

    reprice_equivalent_fuel(results, study.reference, vehicle_at)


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


def _study_tree(study: Study, results: list, inputs_hashes: dict[str, str]):


    vehicle = resolve_study_vehicle(study.vehicle)
    scen = {}
    for s in study.scenarios:
        lo, hi = s.scenario().window(vehicle)
        scen[s.name] = {**s.spec(), "soc_min": lo, "soc_max": hi}
    attrs = provenance_attrs(
        title=f"emsbench study: {study.name}", vehicle=vehicle,
        strategies={e.label: {"strategy": e.strategy, "options": e.options} for e in study.strategies},
        scenarios=scen, dt_s=study.dt_s,
        study_name=study.name,
        study_description=study.description,
        study_file=str(study.path.resolve()) if study.path is not None else "",
        study_yaml=study.text,
        study_sha256=hashlib.sha256(study.text.encode()).hexdigest(),
        versions=json.dumps(_versions(study)),
        vehicle_spec=json.dumps(study.vehicle, default=str),
        cycles=json.dumps({c.label: c.spec() for c in study.cycles}),
        sweeps=json.dumps({"mode": study.sweep_mode, "parameters": study.sweep_parameters}),
        costate_reference=study.costate_reference or "",
        table_layout=study.outputs.table_layout,
        # every run's inputs hash (as in its run file) and one hash over them all
        inputs_hashes=json.dumps(inputs_hashes, sort_keys=True),
        inputs_sha256=hashlib.sha256(json.dumps(inputs_hashes, sort_keys=True).encode()).hexdigest(),
    )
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
    sync = vehicle_group(vehicle)
    if sync is not None:
        nodes["/vehicle"] = sync
    return xr.DataTree.from_dict(nodes)
