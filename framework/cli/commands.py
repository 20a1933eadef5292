"""The subcommands of the command line: each takes the parsed arguments, calls the library and prints."""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from typing import Any


from emsbench import PROJECT_NAME, __version__, faults, interrupts
from emsbench.errors import InputError
from emsbench.text import format_table


KINDS = ("strategies", "cycles", "vehicles")
DEFAULT_VEHICLE = "spa_t8"
DESCRIPTION_WIDTH = 72  # characters of a description shown in `emsbench list` tables


# ---------------------------------------------------------------------------
# Output helpers
# ---------------------------------------------------------------------------

def _print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=2, ensure_ascii=False))


# ---------------------------------------------------------------------------
# Subcommands
# ---------------------------------------------------------------------------

def cmd_list(args: argparse.Namespace) -> int:
    """``emsbench list [KIND] [--json]``: registered items with their plugin and distribution."""
    from emsbench.registry import registries

    regs = registries()
    kinds = [args.kind] if args.kind else list(KINDS)
    listing = {}
    for kind in kinds:
        registry = getattr(regs, kind)
        listing[kind] = [{"name": e.name, registry.description_key: e.description,
                          "plugin": e.plugin, "distribution": e.distribution,
                          "version": e.version} for e in registry.entries()]
    if args.json:
        _print_json(listing)
        return 0
    blocks = []
    for kind, items in listing.items():
        key = getattr(regs, kind).description_key
        rows = [(d["name"], textwrap.shorten(d[key], DESCRIPTION_WIDTH, placeholder=" ..."),
                 d["plugin"], d["distribution"] or "", d["version"] or "") for d in items]
        table = format_table(("name", key, "plugin", "distribution", "version"), rows)
        blocks.append(f"{kind.capitalize()} ({len(rows)}):\n{table}")
    print("\n\n".join(blocks))
    return 0


def cmd_cycles(args: argparse.Namespace) -> int:
    """``emsbench cycles [NAME ...] [--json]``: duration, distance and speeds of cycles;
    ``emsbench cycles import TRACK.gpx -o CSV``: a recorded track as a cycle CSV."""
    from emsbench.cycles import cycle_stats
    from emsbench.registry import registries
    from emsbench.resolve import resolve_cycle

    if args.names[:1] == ["import"]:
        return _cycles_import(args)
    for flag, value in (("-o", args.output), ("--flat", args.flat), ("--filter", args.filter)):
        if value:
            raise InputError(f"{flag} goes with `emsbench cycles import TRACK.gpx -o CSV`", field=flag)
    specs = args.names or registries().cycles.names()
    stats = [cycle_stats(resolve_cycle(spec)) for spec in specs]
    if args.json:
        _print_json(stats)
        return 0
    rows = [(s["name"], f"{s['duration_s']:.0f}", f"{s['distance_km']:.3f}",
             f"{s['max_speed_kmh']:.1f}", f"{s['mean_speed_kmh']:.1f}") for s in stats]
    print(format_table(("name", "duration [s]", "distance [km]", "max speed [km/h]",
                        "mean speed [km/h]"), rows, numeric=(False, True, True, True, True)))
    return 0


def _cycles_import(args: argparse.Namespace) -> int:
    """``emsbench cycles import TRACK.gpx -o CSV [--flat] [--filter KEY=VALUE ...]``."""
    import hashlib
    from pathlib import Path

    from emsbench.cycles import GpxFilter, import_gpx, write_cycle_csv

    tracks = args.names[1:]
    if len(tracks) != 1:
        raise InputError(f"`cycles import` takes one GPX file, got {len(tracks)}", field="TRACK.gpx")
    if not args.output:
        raise InputError("`cycles import` needs -o CSV, the cycle file to write", field="-o")
    values: dict[str, Any] = {}
    for key, value in args.filter or []:
        if key in values:
            raise InputError("filter setting given twice", field=key)
        values[key] = value
    if args.flat:
        values["flat"] = True
    settings = GpxFilter.from_mapping(values)
    track = Path(tracks[0])
    result = import_gpx(track, settings=settings)
    digest = hashlib.sha256(track.read_bytes()).hexdigest()
    out = Path(args.output)
    comments = [f"cycle imported by {PROJECT_NAME} {__version__} (emsbench cycles import)",
                f"source: {track.resolve()}", f"source sha256: {digest}",
                "filter: " + ", ".join(f"{k}={v}" for k, v in settings.as_dict().items()),
                f"points: {result.summary()}",
                "grade: flat on purpose (--flat)" if settings.flat else
                "grade: from the track's elevation; speed along the road"]
    write_cycle_csv(result.cycle, out, comments)
    print(f"{track}: {result.summary()}", file=sys.stderr)
    print(f"written: {out}")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    """``emsbench solve``: one strategy on one cycle and vehicle; prints the metrics table."""
    from emsbench.api import solve_run
    from emsbench.inputs import option_values

    result = solve_run(args.strategy, args.cycle, vehicle=args.vehicle, soc_initial=args.soc_initial,
                       soc_final=args.soc_final, soc_min=args.soc_min, soc_max=args.soc_max, dt_s=args.dt,
                       options=option_values(args.option), output=args.output,
                       warm_up=(args.soak, args.ambient_c))
    print(result.table())
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """``emsbench run STUDY.yaml``: run a study; exit 1 if any run failed or was infeasible."""
    from emsbench.executors import make_executor
    from emsbench.results import check_output_dir
    from emsbench.study import load_study, run_study

    study = load_study(args.study)
    check_output_dir(args.output if args.output is not None else study.default_output_dir())
    executor = make_executor(args.executor, workers=args.workers, scheduler=args.scheduler)
    print(study.summary(), file=sys.stderr)
    outcome = run_study(study, args.output, executor=executor, resume=args.resume,
                        progress=not args.no_progress)
    try:
        faults.point("summary")
        if outcome.lost:
            print(f"{PROJECT_NAME}: error: {outcome.lost}", file=sys.stderr)
        print(outcome.summary())
        if outcome.tree is not None and not args.quiet:
            from emsbench.results.tables import summary_table

            print("\n" + summary_table(outcome.tree))
    except Exception:
        if not interrupts.pending():
            raise
        _study_complete(outcome)
    except KeyboardInterrupt:
        _study_complete(outcome)
    return outcome.exit_code


def _study_complete(outcome) -> None:
    """A Ctrl-C while the summary of a finished study is printed: everything is saved."""
    from emsbench.study.runner import StudyInterrupted

    interrupts.acknowledge()
    raise StudyInterrupted(f"while printing the summary; the study is complete, every file saved in "
                           f"{outcome.out_dir}") from None


def cmd_validate(args: argparse.Namespace) -> int:
    """``emsbench validate STUDY.yaml``: check a study file without running it."""
    from emsbench.study import StudyError, load_study

    try:
        study = load_study(args.study)
    except StudyError as exc:
        for err in exc.errors:
            print(f"{PROJECT_NAME}: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    print(f"{args.study}: ok; {study.summary()}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """``emsbench plot RESULTS.nc [-o DIR]``: write the PNG figures of a results file."""
    from pathlib import Path

    from emsbench.api import open_results
    from emsbench.results.figures import plot_results

    tree = open_results(args.results)  # the file, or the folder that holds results.nc
    path = Path(args.results)
    path = path / "results.nc" if path.is_dir() else path
    out = Path(args.output) if args.output else path.parent / "figures"
    report = plot_results(tree, out)
    for p in report.written:
        print(p)
    for note in report.skipped:
        print(f"note: {note}", file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``emsbench report RESULTS.nc [-o report.html]``: one self-contained HTML report of a results file."""
    from pathlib import Path

    from emsbench.api import open_results
    from emsbench.results import check_output_dir
    from emsbench.results.report import REPORT_NAME, write_report

    tree = open_results(args.results)  # a results.nc or the folder that holds one
    given = Path(args.results)
    source = given / "results.nc" if given.is_dir() else given
    out = Path(args.output) if args.output else source.parent / REPORT_NAME
    if out.is_dir():
        out = out / REPORT_NAME
    check_output_dir(out.parent)
    print(write_report(tree, out, source=source))
    return 0


# ---------------------------------------------------------------------------
# Parser and entry point
# ---------------------------------------------------------------------------


def cmd_bench(args: argparse.Namespace) -> int:
    """``emsbench bench``: speed and memory figures of the fixed benchmark problems."""
    from emsbench.bench.run import (
        BENCH_CASES,
        format_convergence,
        format_records,
        run_bench,
        run_convergence,
        write_json,
    )

    if args.study_overhead:
        return _bench_study_overhead(args)
    if args.growth:
        return _bench_growth(args)
    if args.startup:
        return _bench_startup(args)
    if args.env:
        return _bench_env(args)
    cases = BENCH_CASES
    if args.case:
        known = {c.label: c for c in BENCH_CASES}
        unknown = [c for c in args.case if c not in known]
        if unknown:
            raise InputError(f"unknown benchmark case(s) {', '.join(unknown)}; known: {', '.join(known)}",
                             field="--case")
        cases = [known[c] for c in args.case]
    progress = lambda msg: print(msg, file=sys.stderr)
    records = run_bench(cases, args.repeat, progress=progress)
    print(format_records(records))
    if not args.case:
        from emsbench.bench.startup import format_startup, run_startup

        startup = run_startup(repeat=args.repeat, progress=progress)
        print()
        print(format_startup(startup))
        records = records + startup
    if not args.case and not args.no_convergence:
        conv = run_convergence(progress=progress)
        print()
        print(format_convergence(conv))
        records = records + conv
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0


def _bench_env(args: argparse.Namespace) -> int:
    """``emsbench bench --env [N]``: see :mod:`emsbench.bench.env`."""
    from emsbench.bench.run import write_json

    try:
        from emsbench.bench.env import format_env_bench, run_env_bench

        records = run_env_bench(args.env, args.repeat, progress=lambda msg: print(msg, file=sys.stderr))
    except ModuleNotFoundError as exc:
        if exc.name != "gymnasium":
            raise
        raise InputError("the environment's benchmark needs Gymnasium: pip install 'emsbench[rl]'",
                         field="--env") from None
    print(format_env_bench(records))
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0


def _bench_study_overhead(args: argparse.Namespace) -> int:
    """``emsbench bench --study-overhead [RUNS]``: see :mod:`emsbench.bench.study`."""
    from emsbench.bench.run import write_json
    from emsbench.bench.study import format_study_overhead, run_study_overhead

    record = run_study_overhead(args.study_overhead, args.study_workers,
                                progress=lambda msg: print(msg, file=sys.stderr))
    print(format_study_overhead(record))
    if args.json:
        print(f"written: {write_json([record], args.json)}")
    return 0


def _bench_startup(args: argparse.Namespace) -> int:
    """``emsbench bench --startup``: see :mod:`emsbench.bench.startup`."""
    from emsbench.bench.run import write_json
    from emsbench.bench.startup import format_startup, run_startup

    records = run_startup(repeat=args.repeat, progress=lambda msg: print(msg, file=sys.stderr))
    print(format_startup(records))
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0


def _bench_growth(args: argparse.Namespace) -> int:
    """``emsbench bench --growth [K,...]``: see :mod:`emsbench.bench.growth`."""
    from emsbench.bench.growth import format_growth, run_growth
    from emsbench.bench.run import write_json

    records = run_growth(args.growth, progress=lambda msg: print(msg, file=sys.stderr))
    print(format_growth(records))
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0




