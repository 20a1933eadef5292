"""The command line's parser: every subcommand, option and help text (a declaration), and the argument types."""

from __future__ import annotations

import argparse
from typing import Any

import yaml

from emsbench import PROJECT_NAME, __version__
from emsbench.cli.commands import (DEFAULT_VEHICLE, KINDS, cmd_bench, cmd_cycles, cmd_list, cmd_plot, cmd_report, cmd_run,
                                   cmd_solve, cmd_validate)
from emsbench.errors import InputError
from emsbench.inputs import count, soc_fraction, time_step_s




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


def _argument(check, *args):
    """An argparse type of an :mod:`emsbench.inputs` checker: its message, as argparse prints it."""
    def parse(text: str):
        try:
            return check(text, None, *args)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.message) from None
    parse.__name__ = check.__name__
    return parse


def _soak(text: str) -> str | float:
    """``--soak``: cold, hot or a temperature [degC]."""
    if text in ("cold", "hot"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be cold, hot or a temperature in degC; got {text!r}") from None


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
    p.add_argument("--soc-initial", type=_argument(soc_fraction), metavar="X",
                   help="initial state of charge [-] (default: the scenario default)")
    p.add_argument("--soc-final", type=_argument(soc_fraction), metavar="Y",
                   help="target final state of charge [-] (default: the scenario default)")
    p.add_argument("--soc-min", type=_argument(soc_fraction), metavar="X",
                   help="lowest SoC of the scenario's window [-] (default: the battery's soc_min)")
    p.add_argument("--soc-max", type=_argument(soc_fraction), metavar="X",
                   help="highest SoC of the scenario's window [-] (default: the battery's soc_max)")
    p.add_argument("--dt", type=_argument(time_step_s), default=1.0, metavar="S",
                   help="time step of the quasistatic grid [s] (default: 1.0)")
    p.add_argument("--option", action="append", type=_key_value, metavar="KEY=VALUE",
                   help="strategy option; VALUE is read as YAML (repeatable)")
    p.add_argument("--soak", type=_soak, metavar="cold|hot|DEGC",
                   help="the engine's temperature at the start, for a vehicle with engine.thermal: cold (at the "
                        "ambient temperature), hot (warm) or degC (default: no warm-up, the engine warm throughout)")
    p.add_argument("--ambient-c", type=float, default=22.0, metavar="DEGC",
                   help="the ambient temperature of the warm-up [degC] (default: 22)")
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
    p.add_argument("--workers", type=_argument(count), metavar="N",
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
    p.add_argument("--repeat", type=_argument(count, "timed runs"), default=5, metavar="N",
                   help="timed runs per case (default 5)")
    p.add_argument("--case", action="append", metavar="STRATEGY/CYCLE", help="run only this case (repeatable; "
                   "skips the start-up and the grid convergence)")
    p.add_argument("--startup", action="store_true", help="instead: only the start-up cases, each command timed "
                   "as whole processes (--repeat runs after one untimed)")
    p.add_argument("--no-convergence", action="store_true", help="skip the grid convergence of global_dp")
    p.add_argument("--study-overhead", type=_run_count, nargs="?", const=100, metavar="RUNS",
                   help="instead: a study of RUNS variants of baseline_cdcs on UDDS (default 100; the target is "
                        "set for 1000): runs per second and the time beyond the strategies per run")
    p.add_argument("--study-workers", type=_argument(count), default=2, metavar="N",
                   help="local workers of --study-overhead (default 2)")
    p.add_argument("--growth", type=_multiples, nargs="?", const=(1, 2, 4, 8), metavar="K,...",
                   help="instead: ddp_ecms and global_dp (1001 SoC points) on wltc_class3b*k for each k "
                        "(default 1,2,4,8), each in a fresh process: time, peak memory, growth per interval")
    p.add_argument("--env", type=_argument(count, "environment copies"), nargs="?", const=2, metavar="N",
                   help="instead: the learning environment emsbench/PHEV-v0 (the extra emsbench[rl]) on "
                        "wltc_class3b: an episode per action interface, and N vectorised copies (default 2)")
    p.set_defaults(func=cmd_bench)
    return parser


def _run_count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of runs, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def _multiples(text: str) -> tuple[int, ...]:
    try:
        ks = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected route multiples such as 1,2,4,8, got {text!r}") from None
    if any(k < 1 for k in ks):
        raise argparse.ArgumentTypeError(f"route multiples must be at least 1, got {text!r}")
    return ks
