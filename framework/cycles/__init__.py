"""Drive cycles: loading (CSV, recorded GPX tracks), built-in standard cycles, routes and the quasi-static grid.

The shipped cycles and their provenance are described in ``data/PROVENANCE.md``.

The GPX names (:mod:`emsbench.cycles.gpx`, which needs gpxpy and scipy's filters) are imported when
first used, so that commands that read no track do not pay for them.
"""

from emsbench.cycles.cycle import (ALLOWED_COLUMNS, Cycle, builtin_cycle_names, builtin_cycle_path, cycle_stats,
                                   load_builtin_cycle, load_cycle_csv, write_cycle_csv)
from emsbench.cycles.resample import QuasiStaticGrid, resample
from emsbench.cycles.route import CYCLE_FILE_SUFFIXES, concatenate, load_cycle_file, parse_route, route_item, shape_route

#: names of :mod:`emsbench.cycles.gpx`, imported on first use (PEP 562)
_GPX = ("GpxFilter", "GpxImport", "import_gpx", "load_cycle_gpx")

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


def __getattr__(name: str):
    """The GPX names, imported from :mod:`emsbench.cycles.gpx` when first used."""
    if name in _GPX:
        from emsbench.cycles import gpx

        value = globals()[name] = getattr(gpx, name)
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_GPX))
