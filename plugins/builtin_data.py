"""Built-in plugin: the shipped drive cycles and vehicle parameter sets.

Registered through the same hooks as any third-party plugin.  Cycles are
loaded only when used; their one-line descriptions come from the provenance
table shipped beside them (``emsbench/cycles/data/PROVENANCE.md``), the
vehicles' from the ``description`` key of their YAML files.
"""

from __future__ import annotations

import functools
import re
from importlib import resources
from pathlib import Path

import yaml

from emsbench import hookimpl

#: libyaml's parser where PyYAML has it (the same safe constructor and resolver, an eighth of the time: emsbench
#: list reads every shipped vehicle file for its description)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_PROVENANCE_ROW = re.compile(r"^\|\s*`(?P<file>[^`]+)\.csv`\s*\|(?P<cycle>[^|]*)\|")


def _cycle_descriptions() -> dict[str, str]:
    """Cycle name -> the "cycle" column of the provenance table (empty if unavailable)."""
    try:
        text = resources.files("emsbench.cycles").joinpath("data", "PROVENANCE.md").read_text("utf-8")
    except (FileNotFoundError, OSError):
        return {}
    found = {}
    for line in text.splitlines():
        m = _PROVENANCE_ROW.match(line.strip())
        if m:
            found.setdefault(m["file"], m["cycle"].replace("**", "").strip())
    return found


def _vehicle_description(path: Path) -> str:
    """The top-level ``description`` of a vehicle YAML file, or ``""``."""
    try:
        data = yaml.load(path.read_text("utf-8"), Loader=_LOADER)  # noqa: S506 - a safe loader
    except (OSError, yaml.YAMLError):
        return ""  # the error surfaces, with its location, when the vehicle is loaded
    desc = data.get("description", "") if isinstance(data, dict) else ""
    return desc.strip().splitlines()[0] if isinstance(desc, str) and desc.strip() else ""


@hookimpl
def register_cycles(register):
    """Register every shipped cycle, loaded lazily with :func:`emsbench.cycles.load_builtin_cycle`."""
    from emsbench.cycles import builtin_cycle_names, load_builtin_cycle

    descriptions = _cycle_descriptions()
    for name in builtin_cycle_names():
        register(name, functools.partial(load_builtin_cycle, name), descriptions.get(name, ""))


@hookimpl
def register_vehicles(register):
    """Register every shipped vehicle parameter set by the path of its YAML file."""
    from emsbench.vehicle import builtin_vehicle_names, builtin_vehicle_path

    for name in builtin_vehicle_names():
        path = Path(builtin_vehicle_path(name))
        register(name, path, _vehicle_description(path))
