"""Drive cycles: loading, built-in standard cycles, routes and the quasi-static grid.

The shipped cycles and their provenance are described in ``data/PROVENANCE.md``.
"""

from emsbench.cycles.cycle import (ALLOWED_COLUMNS, Cycle, builtin_cycle_names, builtin_cycle_path, cycle_stats,
                                   load_builtin_cycle, load_cycle_csv)
from emsbench.cycles.resample import QuasiStaticGrid, resample
from emsbench.cycles.route import concatenate, parse_route, route_item, shape_route

__all__ = [
    "ALLOWED_COLUMNS",
    "Cycle",
    "QuasiStaticGrid",
    "builtin_cycle_names",
    "builtin_cycle_path",
    "concatenate",
    "cycle_stats",
    "load_builtin_cycle",
    "load_cycle_csv",
    "parse_route",
    "resample",
    "route_item",
    "shape_route",
]
