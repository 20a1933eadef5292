"""The ``emsbench`` command line.

Thin by design: each subcommand parses its arguments, calls the library and
prints.  Exit codes: 0 success, 2 bad input (a one-line
``emsbench: error: ...`` naming the file, line or field; ``--debug`` shows
the traceback instead), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
import traceback
import warnings
from collections.abc import Sequence
from typing import Any

import yaml

from emsbench import PROJECT_NAME, __version__
from emsbench.errors import EmsbenchError, InputError

KINDS = ("strategies", "cycles", "vehicles")
DEFAULT_VEHICLE = "spa_t8"
DESCRIPTION_WIDTH = 72  # characters of a description shown in `emsbench list` tables


# ---------------------------------------------------------------------------
# Output helpers
# ---------------------------------------------------------------------------

def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]],
                 numeric: Sequence[bool] | None = None) -> str:
    """Plain-text table with aligned columns; `numeric` columns are right-aligned."""
    numeric = list(numeric or [False] * len(headers))
    cells = [[str(h) for h in headers]] + [["" if c is None else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) if num else c.ljust(w)
                       for c, w, num in zip(row, widths, numeric)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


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
    """``emsbench cycles [NAME ...] [--json]``: duration, distance and speeds of cycles."""
    from emsbench.cycles import cycle_stats
    from emsbench.registry import registries, resolve_cycle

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
    from emsbench.solve import run_solve  # after the inputs, so bad input is reported first

    result = run_solve(strategy, cycle, vehicle, soc_initial=args.soc_initial,
                       soc_final=args.soc_final, dt_s=args.dt, out_dir=args.output)
    print(result.table())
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("list", help="list strategies, cycles and vehicles, with their plugins",
                       description="List registered strategies, cycles and vehicles (third-party "
                                   "plugins included) with the plugin, distribution and version "
                                   "providing each.")
    p.add_argument("kind", nargs="?", choices=KINDS, help="list only this kind")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("cycles", help="duration, distance and speeds of drive cycles",
                       description="Show duration, distance, maximum and mean speed of drive "
                                   "cycles (all registered cycles when none is given).")
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="cycle name, CSV path or route spec such as 'udds+hwfet' or 'nedc*2'")
    p.add_argument("--json", action="store_true", help="print the statistics as a JSON list")
    p.set_defaults(func=cmd_cycles)

    p = sub.add_parser("solve", help="run one strategy on one cycle and print its metrics",
                       description="Solve one cycle with one strategy, judge the decisions with "
                                   "the shared evaluator and print the metrics.")
    p.add_argument("--strategy", required=True, metavar="NAME", help="registered strategy name")
    p.add_argument("--cycle", required=True, metavar="NAME|PATH",
                   help="cycle name, CSV path or route spec")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, metavar="NAME|PATH",
                   help=f"vehicle name or YAML path (default: {DEFAULT_VEHICLE})")
    p.add_argument("--soc-initial", type=_fraction, metavar="X",
                   help="initial state of charge [-] (default: the scenario default)")
    p.add_argument("--soc-final", type=_fraction, metavar="Y",
                   help="target final state of charge [-] (default: the scenario default)")
    p.add_argument("--dt", type=_positive, default=1.0, metavar="S",
                   help="time step of the quasistatic grid [s] (default: 1.0)")
    p.add_argument("--option", action="append", type=_key_value, metavar="KEY=VALUE",
                   help="strategy option; VALUE is read as YAML (repeatable)")
    p.add_argument("-o", "--output", metavar="DIR", help="write results to DIR")
    p.set_defaults(func=cmd_solve)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{PROJECT_NAME}: warning: {message}", file=sys.stderr if file is None else file)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return its exit code.

    Parameters
    ----------
    argv
        Arguments without the program name; ``sys.argv[1:]`` if ``None``.

    Returns
    -------
    int
        0 on success, 2 for bad input or usage (argparse), 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            if not args.debug:
                warnings.showwarning = _show_warning
            return int(args.func(args) or 0)
    except EmsbenchError as exc:
        if args.debug:
            traceback.print_exc()
        else:
            print(f"{PROJECT_NAME}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROJECT_NAME}: interrupted", file=sys.stderr)
        return 130
