"""Names and paths to strategies, cycles and vehicles: the one resolver, relative to a base folder.

The command line and the Python API resolve from the current folder, a study from its own folder
(:mod:`emsbench.study.validation` asks :func:`cycle_file` the same question before it loads anything,
so a study is refused or accepted by the rule that later loads its cycles).  Registered names come from
the plugins' registries (:mod:`emsbench.registry`).
"""

from __future__ import annotations

from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from emsbench.cycles.route import CYCLE_FILE_SUFFIXES
from emsbench.errors import InputError
from emsbench.registry import registries
from emsbench.strategy import Strategy

if TYPE_CHECKING:  # pragma: no cover
    from emsbench.cycles import Cycle
    from emsbench.vehicle import Vehicle



def cycle_file(name: str, base_dir: str | PathLike | None = None) -> Path | None:
    """The file a cycle name means, or None for a registered cycle.

    The one rule: a name ending in ``.csv`` or ``.gpx``, or naming an existing file (relative to
    `base_dir`, default the current folder), is a file; anything else is a registered cycle's name.
    The file need not exist (the loader reports it missing, naming it).
    """
    text = str(name).strip()
    path = Path(text) if base_dir is None else Path(base_dir) / text
    if text.lower().endswith(CYCLE_FILE_SUFFIXES) or path.is_file():
        return path
    return None


def resolve_cycle(spec: str | PathLike, base_dir: str | PathLike | None = None) -> Cycle:
    """Turn a cycle name, CSV or GPX path or route spec into a :class:`~emsbench.cycles.Cycle`.

    - an existing file: read with :func:`emsbench.cycles.load_cycle_file` (a ``.gpx`` track or a CSV);
    - a spec containing ``+`` or ``*`` (``"udds+hwfet"``, ``"wltc_class3b*3"``,
      ``"a.csv+b.gpx"``): a route whose parts are resolved by this function;
    - a path ending in ``.csv`` or ``.gpx``: a file (reported missing);
    - anything else: a registered cycle.

    Relative paths are taken from `base_dir` (default: the current folder).

    Raises
    ------
    InputError
        For a missing or malformed file (naming it), a bad route, or an
        unknown name (listing the known cycles).
    """
    from emsbench.cycles import load_cycle_file, parse_route

    text = str(spec).strip()
    whole = Path(text) if base_dir is None else Path(base_dir) / text
    if whole.is_file():
        return load_cycle_file(str(whole))
    if "+" in text or "*" in text:  # a route, also of cycle files ("a.csv+b.gpx")
        return parse_route(text, lambda part: resolve_cycle(part, base_dir))
    path = cycle_file(text, base_dir)
    if path is not None:
        return load_cycle_file(str(path))  # reports the missing file
    return registries().cycles.load(text)


def resolve_vehicle(name_or_path: str | PathLike, overrides: Mapping[str, Any] | None = None,
                    base_dir: str | PathLike | None = None) -> Vehicle:
    """Turn a vehicle name or YAML path into a :class:`~emsbench.vehicle.Vehicle`.

    An existing file or a name ending in ``.yaml`` / ``.yml`` is read with
    :func:`emsbench.vehicle.load_vehicle` (relative to `base_dir`, default the current folder);
    anything else is a registered vehicle.  `overrides` are applied in both cases.

    Raises
    ------
    InputError
        For a missing or invalid file (naming it) or an unknown name
        (listing the known vehicles).
    """
    text = str(name_or_path).strip()
    path = Path(text) if base_dir is None else Path(base_dir) / text
    if path.is_file() or path.suffix.lower() in (".yaml", ".yml"):
        if not path.is_file():
            raise InputError("vehicle file not found", source=str(path))
        from emsbench.vehicle import load_vehicle

        return load_vehicle(path, overrides=overrides)
    return registries().vehicles.load(text, overrides)


def get_strategy(name: str) -> type[Strategy]:
    """The strategy class registered as `name` (InputError listing the known ones if unknown)."""
    return registries().strategies.get(name)


def make_strategy(name: str, options: Mapping[str, Any] | None = None) -> Strategy:
    """Instantiate the strategy registered as `name` with validated `options`.

    Parameters
    ----------
    name
        Registered strategy name.
    options
        Option values by name; missing ones take their defaults.

    Returns
    -------
    Strategy

    Raises
    ------
    InputError
        For an unknown strategy (listing the known ones) or invalid options:
        the message names the strategy and the bad option field(s) and lists
        the allowed options with their defaults.
    """
    cls = get_strategy(name)
    if options is not None and not isinstance(options, Mapping):
        raise InputError(f"options must be a mapping of option name to value, got "
                         f"{type(options).__name__}", source=f"strategy {name}")
    problems = cls.Options.problems(dict(options or {}))
    if problems:
        text = "; ".join(msg if len(problems) == 1 else f"{where}: {msg}" for where, msg in problems)
        raise InputError(f"{text}; allowed options: {cls.Options.describe()}", source=f"strategy {name}",
                         field=", ".join(w or "options" for w, _ in problems))
    return cls(dict(options or {}))
