"""The ``emsbench`` command line.

Thin by design: each subcommand parses its arguments, calls the library and
prints.  Exit codes: 0 success, 1 when any run of a study failed or was
infeasible, 2 bad input (a one-line
``emsbench: error: ...`` naming the file, line or field; ``--debug`` shows
the traceback instead), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import sys
import textwrap
import traceback
import warnings
from collections.abc import Sequence
from typing import Any

import yaml

from emsbench import PROJECT_NAME, __version__
from emsbench.errors import EmsbenchError, InputError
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
    from emsbench.registry import registries, resolve_cycle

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


def _key_value(text: str) -> tuple[str, Any]:
    """Parse ``KEY=VALUE``; VALUE is read as YAML (``0.3`` -> float, ``true`` -> bool, ``a`` -> str)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, yaml.safe_load(value) if value.strip() else value
    except yaml.YAMLError as exc:
        raise argparse.ArgumentTypeError(f"option {key!r}: cannot read value {value!r}: "
                                         f"{getattr(exc, 'problem', None) or exc}") from None


def _fraction(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a state of charge in [0, 1], got {text!r}") from None
    if not 0.0 <= x <= 1.0:
        raise argparse.ArgumentTypeError(f"state of charge must be in [0, 1], got {text}")
    return x


def _positive(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not x > 0.0 or x == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return x


def cmd_solve(args: argparse.Namespace) -> int:
    """``emsbench solve``: one strategy on one cycle and vehicle; prints the metrics table."""
    from emsbench.registry import make_strategy, resolve_cycle, resolve_vehicle

    options: dict[str, Any] = {}
    for key, value in args.option or []:
        if key in options:
            raise InputError("option given twice", field=key)
        options[key] = value
    strategy = make_strategy(args.strategy, options)
    cycle = resolve_cycle(args.cycle)
    vehicle = resolve_vehicle(args.vehicle)
    from emsbench.results import check_output_dir, netcdf_name_problem  # after the inputs: bad input first
    from emsbench.single import run_solve
    if args.output:
        check_output_dir(args.output)
    problem = netcdf_name_problem(cycle.name) if args.output else None
    if problem is not None:
        raise InputError(f"the cycle's name {cycle.name!r} {problem}; it names its group in results.nc "
                         "(rename the file)", field="--cycle")

    result = run_solve(strategy, cycle, vehicle, soc_initial=args.soc_initial,
                       soc_final=args.soc_final, dt_s=args.dt, out_dir=args.output,
                       soc_min=args.soc_min, soc_max=args.soc_max)
    print(result.table())
    return 0


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of worker processes, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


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
    from emsbench import faults, interrupts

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
    from emsbench import interrupts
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

def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``emsbench`` with every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROJECT_NAME,
        description="Compare energy management strategies of plug-in hybrids on known routes.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error instead of a one-line message")
    parser.add_argument("--max-intervals", type=int, metavar="N",
                        help="largest number of intervals of one problem (default 100000, 27.8 h at 1 s); "
                             "raise it on purpose for longer routes (memory grows with it)")
    parser.add_argument("--max-runs", type=int, metavar="N",
                        help="largest number of results of one study (default 100000); raise it on purpose")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("list", help="list strategies, cycles and vehicles, with their plugins",
                       description="List registered strategies, cycles and vehicles (third-party "
                                   "plugins included) with the plugin, distribution and version "
                                   "providing each.")
    p.add_argument("kind", nargs="?", choices=KINDS, help="list only this kind")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("cycles", help="statistics of drive cycles; `cycles import` reads a GPX track",
                       usage="%(prog)s [NAME ...] [--json]\n       %(prog)s import TRACK.gpx -o CSV [--flat] "
                             "[--filter KEY=VALUE ...]",
                       description="Show duration, distance, maximum and mean speed of drive "
                                   "cycles (all registered cycles when none is given). "
                                   "`cycles import TRACK.gpx -o CSV` turns a recorded GPX track "
                                   "(timestamps, positions, elevation) into a cycle CSV with a grade "
                                   "column and a header recording the source, its SHA-256, the filter "
                                   "settings and the version.")
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="cycle name, CSV or GPX path or route spec such as 'udds+hwfet' or 'nedc*2'; "
                        "or `import TRACK.gpx`")
    p.add_argument("--json", action="store_true", help="print the statistics as a JSON list")
    p.add_argument("-o", "--output", metavar="CSV", help="with import: the cycle CSV to write")
    p.add_argument("--flat", action="store_true",
                   help="with import: drive the track flat (grade 0), e.g. one recorded without elevation")
    p.add_argument("--filter", action="append", type=_key_value, metavar="KEY=VALUE",
                   help="with import: a GPX filter setting (emsbench.cycles.GpxFilter, e.g. "
                        "elevation_smoothing_m=300; repeatable)")
    p.set_defaults(func=cmd_cycles)

    p = sub.add_parser("solve", help="run one strategy on one cycle and print its metrics",
                       description="Solve one cycle with one strategy, judge the decisions with "
                                   "the shared evaluator and print the metrics.")
    p.add_argument("--strategy", required=True, metavar="NAME", help="registered strategy name")
    p.add_argument("--cycle", required=True, metavar="NAME|PATH",
                   help="cycle name, CSV or GPX path (a recorded track) or route spec")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, metavar="NAME|PATH",
                   help=f"vehicle name or YAML path (default: {DEFAULT_VEHICLE})")
    p.add_argument("--soc-initial", type=_fraction, metavar="X",
                   help="initial state of charge [-] (default: the scenario default)")
    p.add_argument("--soc-final", type=_fraction, metavar="Y",
                   help="target final state of charge [-] (default: the scenario default)")
    p.add_argument("--soc-min", type=_fraction, metavar="X",
                   help="lowest SoC of the scenario's window [-] (default: the battery's soc_min)")
    p.add_argument("--soc-max", type=_fraction, metavar="X",
                   help="highest SoC of the scenario's window [-] (default: the battery's soc_max)")
    p.add_argument("--dt", type=_positive, default=1.0, metavar="S",
                   help="time step of the quasistatic grid [s] (default: 1.0)")
    p.add_argument("--option", action="append", type=_key_value, metavar="KEY=VALUE",
                   help="strategy option; VALUE is read as YAML (repeatable)")
    p.add_argument("-o", "--output", metavar="DIR", help="write results to DIR")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("run", help="run a study file (strategies x cycles x scenarios x sweeps)",
                       description="Run a study: every strategy on every cycle, scenario and "
                                   "sweep point, in parallel. Each finished run is saved at once "
                                   "in DIR/runs; results.nc, table.md, table.csv and figures/ "
                                   "are written at the end. Exit code 1 if any run failed or "
                                   "was infeasible.")
    p.add_argument("study", metavar="STUDY.yaml", help="study file")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output folder (default: runs/<study name> next to the study file)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local worker processes (default) or Dask distributed")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="worker processes (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (with --executor dask; default: a LocalCluster)")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished runs in DIR/runs and do only the missing or failed ones")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no results table at the end (the counts and paths are still printed)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("validate", help="check a study file without running it",
                       description="Check a study file: schema, strategy names and options, "
                                   "cycles, vehicle and overrides, scenarios and sweeps. Every "
                                   "problem is printed with its file, line and key.")
    p.add_argument("study", metavar="STUDY.yaml", help="study file")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("plot", help="write the figures of a results file",
                       description="Write PNG figures of a results.nc: SoC trajectories, "
                                   "actuators, bisection history, solution split, ERAD "
                                   "synchronisation and fuel against electric energy.")
    p.add_argument("results", metavar="RESULTS.nc", help="results file of `run` or `solve`")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="folder for the figures (default: figures/ next to RESULTS.nc)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("report", help="write one self-contained HTML report of a results file",
                       description="Write one HTML file with the study's description, its tables, every "
                                   "figure with its caption, the gap to the optimum and the provenance "
                                   "(vehicle, strategies and options, versions, inputs hash). Figures and "
                                   "styles are embedded: it opens without network, on a phone or a laptop.")
    p.add_argument("results", metavar="RESULTS.nc", help="results file of `run` or `solve` (or its folder)")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the HTML file, or a folder for report.html (default: report.html next to RESULTS.nc)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("bench", help="speed and memory figures of the fixed benchmark problems",
                       description="Run the fixed benchmark problems several times and print the "
                                   "median wall time, time per costate step, number of steps and "
                                   "peak memory of each; then the start-up of the command line (list, "
                                   "cycles udds, solve of ddp_ecms on wltc_class3b, each a whole process) "
                                   "and the grid convergence of global_dp (fuel at N, 2N and 4N SoC points "
                                   "on NEDC).")
    p.add_argument("--json", metavar="FILE", help="also write the records as a JSON list to FILE")
    p.add_argument("--repeat", type=_workers, default=5, metavar="N", help="timed runs per case (default 5)")
    p.add_argument("--case", action="append", metavar="STRATEGY/CYCLE", help="run only this case (repeatable; "
                   "skips the start-up and the grid convergence)")
    p.add_argument("--startup", action="store_true", help="instead: only the start-up cases, each command timed "
                   "as whole processes (--repeat runs after one untimed)")
    p.add_argument("--no-convergence", action="store_true", help="skip the grid convergence of global_dp")
    p.add_argument("--study-overhead", type=_run_count, nargs="?", const=100, metavar="RUNS",
                   help="instead: a study of RUNS variants of baseline_cdcs on UDDS (default 100; the target is "
                        "set for 1000): runs per second and the time beyond the strategies per run")
    p.add_argument("--study-workers", type=_workers, default=2, metavar="N",
                   help="local workers of --study-overhead (default 2)")
    p.add_argument("--growth", type=_multiples, nargs="?", const=(1, 2, 4, 8), metavar="K,...",
                   help="instead: ddp_ecms and global_dp (1001 SoC points) on wltc_class3b*k for each k "
                        "(default 1,2,4,8), each in a fresh process: time, peak memory, growth per interval")
    p.set_defaults(func=cmd_bench)
    return parser


def cmd_bench(args: argparse.Namespace) -> int:
    """``emsbench bench``: speed and memory figures of the fixed benchmark problems."""
    from emsbench.bench import BENCH_CASES, format_convergence, format_records, run_bench, run_convergence, write_json

    if args.study_overhead:
        return _bench_study_overhead(args)
    if args.growth:
        return _bench_growth(args)
    if args.startup:
        return _bench_startup(args)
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
        from emsbench.bench_startup import format_startup, run_startup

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


def _run_count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of runs, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def _bench_study_overhead(args: argparse.Namespace) -> int:
    """``emsbench bench --study-overhead [RUNS]``: see :mod:`emsbench.bench_study`."""
    from emsbench.bench import write_json
    from emsbench.bench_study import format_study_overhead, run_study_overhead

    record = run_study_overhead(args.study_overhead, args.study_workers,
                                progress=lambda msg: print(msg, file=sys.stderr))
    print(format_study_overhead(record))
    if args.json:
        print(f"written: {write_json([record], args.json)}")
    return 0


def _bench_startup(args: argparse.Namespace) -> int:
    """``emsbench bench --startup``: see :mod:`emsbench.bench_startup`."""
    from emsbench.bench import write_json
    from emsbench.bench_startup import format_startup, run_startup

    records = run_startup(repeat=args.repeat, progress=lambda msg: print(msg, file=sys.stderr))
    print(format_startup(records))
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0


def _multiples(text: str) -> tuple[int, ...]:
    try:
        ks = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected route multiples such as 1,2,4,8, got {text!r}") from None
    if any(k < 1 for k in ks):
        raise argparse.ArgumentTypeError(f"route multiples must be at least 1, got {text!r}")
    return ks


def _bench_growth(args: argparse.Namespace) -> int:
    """``emsbench bench --growth [K,...]``: see :mod:`emsbench.bench_growth`."""
    from emsbench.bench import write_json
    from emsbench.bench_growth import format_growth, run_growth

    records = run_growth(args.growth, progress=lambda msg: print(msg, file=sys.stderr))
    print(format_growth(records))
    if args.json:
        print(f"written: {write_json(records, args.json)}")
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{PROJECT_NAME}: warning: {message}", file=sys.stderr if file is None else file)


#: seconds the interpreter's shutdown may take after Ctrl-C before the process ends regardless
SHUTDOWN_GRACE_S = 3.0


def entry() -> None:
    """The ``emsbench`` program (console script and ``python -m emsbench``): :func:`main`, then exit.

    After Ctrl-C the exit code is 130 however the interrupt landed; once :func:`main` has returned, the
    work is over and a Ctrl-C changes nothing (the program ends with main's code).
    """
    from emsbench import faults, interrupts

    interrupts.install()  # a Ctrl-C is raised again until it is taken (emsbench.interrupts)
    code = None
    try:
        code = main()
        faults.point("exit")
        # the interpreter's shutdown takes a second or more; a Ctrl-C then would raise in an exit handler
        # (a traceback) or, late in the shutdown, end the process by SIGINT with no message
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt as exc:  # landed as main returned: `code` is main's if it had returned
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if code is None:  # outside main's own handler (before its try, or as it returned): the one line here
            code = _interrupted(exc)
    interrupts.acknowledge()
    if code in (2, 130):  # interrupted, or stopped by an error: the process pool may have been torn down
        # a Ctrl-C that landed inside code an extension ran through the C API (e.g. during an import)
        # leaves CPython's "unhandled KeyboardInterrupt" flag set although it was handled, and the
        # interpreter would then end itself by SIGINT instead of 130; running any code that way
        # clears the flag (CPython only; elsewhere nothing to clear)
        try:
            import ctypes
            ctypes.pythonapi.PyRun_SimpleString(b"pass")
        except (ImportError, AttributeError, OSError):
            pass
        # a worker stopped while it was writing its result leaves half a message in the pool's pipe,
        # and the interpreter's shutdown, which joins the pool's thread, would wait for the rest forever:
        # give the shutdown a few seconds, then end (everything a study keeps is written and closed)
        import threading

        # the interrupted process pool's exit handler may wake its thread through a pipe the pool already
        # closed (OSError EBADF, EOFError); the interpreter would print that as "Exception ignored ...
        # Traceback" although nothing is lost: after Ctrl-C (or a study stopped by an error, which tears the
        # pool down the same way) such teardown errors are not shown
        default_hook = sys.unraisablehook

        def _quiet_teardown(info) -> None:
            if not isinstance(info.exc_value, (OSError, EOFError)):
                default_hook(info)

        sys.unraisablehook = _quiet_teardown

        def _end() -> None:
            try:  # release the pool's semaphores as a normal exit would (else the resource tracker warns)
                from multiprocessing import util
                util._run_finalizers(0)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(code)

        watchdog = threading.Timer(SHUTDOWN_GRACE_S, _end)
        watchdog.daemon = True
        watchdog.start()
    # the interpreter's shutdown collects garbage several times over every object the imports made (numba's
    # and LLVM's, scipy's, xarray's): about 1 s after a solve. Frozen objects are left to the process's end
    # instead; exit handlers, thread joins, flushes and freeing by reference count happen as before
    gc.freeze()
    sys.exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return its exit code.

    Parameters
    ----------
    argv
        Arguments without the program name; ``sys.argv[1:]`` if ``None``.

    Returns
    -------
    int
        0 on success, 1 when a run of a study failed, 2 for bad input or usage
        (argparse), 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    for flag, value, variable in (("--max-intervals", args.max_intervals, "EMSBENCH_MAX_INTERVALS"),
                                  ("--max-runs", args.max_runs, "EMSBENCH_MAX_RUNS")):
        if value is not None:
            if value < 1:
                parser.error(f"{flag} must be a positive whole number")
            os.environ[variable] = str(value)  # emsbench.limits reads it; local workers inherit it
    try:
        with warnings.catch_warnings():
            if not args.debug:
                warnings.showwarning = _show_warning
            return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:  # one line, whatever was running (a study adds what it saved)
        return _interrupted(exc)
    except Exception as exc:
        from emsbench import interrupts

        if interrupts.pending():  # raised by C code in which a Ctrl-C landed (and which cleared it): the Ctrl-C
            return _interrupted(KeyboardInterrupt())
        if not isinstance(exc, EmsbenchError):
            raise
        if args.debug:
            traceback.print_exc()
        else:
            print(f"{PROJECT_NAME}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


def _interrupted(exc: KeyboardInterrupt) -> int:
    """Ctrl-C: exit code 130 and one line, with what a study says it saved."""
    from emsbench import interrupts

    interrupts.acknowledge()
    detail = " ".join(str(exc).split())
    sep = " " if detail.startswith("while ") else "; "
    print(f"{PROJECT_NAME}: interrupted" + (f"{sep}{detail}" if detail else ""), file=sys.stderr, flush=True)
    return 130
