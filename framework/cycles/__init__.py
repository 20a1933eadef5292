"""Drive cycles: loading (CSV, recorded GPX tracks), built-in standard cycles, routes and the quasi-static grid.

The shipped cycles and their provenance are described in ``data/PROVENANCE.md``.
"""

from emsbench.cycles.cycle import (ALLOWED_COLUMNS, Cycle, builtin_cycle_names, builtin_cycle_path, cycle_stats,
                                   load_builtin_cycle, load_cycle_csv, write_cycle_csv)
from emsbench.cycles.gpx import GpxFilter, GpxImport, import_gpx, load_cycle_gpx
from emsbench.cycles.resample import QuasiStaticGrid, resample
from emsbench.cycles.route import CYCLE_FILE_SUFFIXES, concatenate, load_cycle_file, parse_route, route_item, shape_route

__all__ = [
    "ALLOWED_COLUMNS",
    "CYCLE_FILE_SUFFIXES",
    "Cycle",
    "GpxFilter",
    "GpxImport",
    "QuasiStaticGrid",
    "builtin_cycle_names",
    "builtin_cycle_path",
    "concatenate",
    "cycle_stats",
    "import_gpx",
    "load_builtin_cycle",
    "load_cycle_csv",
    "load_cycle_file",
    "load_cycle_gpx",
    "parse_route",
    "resample",
    "route_item",
    "shape_route",
    "write_cycle_csv",
]
