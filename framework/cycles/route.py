"""Routes: cycles driven end to end, written as ``"udds+hwfet*2"``."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence

import numpy as np

from emsbench.cycles.cycle import Cycle, load_cycle_csv
from emsbench.errors import InputError

#: file suffixes read as cycle files (lower case): a cycle CSV, a recorded GPX track
CYCLE_FILE_SUFFIXES = (".csv", ".gpx")

MAX_REPEAT = 10_000
_ITEM = re.compile(r"^(?P<name>[^*]+?)(?:\*(?P<k>[^*]*))?$")


def concatenate(cycles: Sequence[Cycle], name: str) -> Cycle:
    """Drive cycles one after the other.

    Each next cycle is shifted in time so that its first sample lies one
    sampling step (the last step of the previous cycle) after the previous
    cycle's last sample; for 1 Hz cycles the next one starts 1 s later.

    Parameters
    ----------
    cycles
        The parts, in driving order (at least one).
    name
        Name of the result.

    Returns
    -------
    Cycle
        If any part has a grade, parts without one are flat (0 rad).  Gears
        are kept only if every part prescribes them.

    Raises
    ------
    InputError
        For an empty sequence, or if some parts prescribe gears and others do not.
    """
    cycles = list(cycles)
    if not cycles:
        raise InputError("cannot concatenate an empty list of cycles", field=name)
    with_gear = [c.gear is not None for c in cycles]
    if any(with_gear) and not all(with_gear):
        free = [c.name for c in cycles if c.gear is None]
        raise InputError("cannot mix cycles with prescribed gears and cycles with free gears "
                         f"(free: {', '.join(free)})", field=name)
    times, end = [], None
    for c in cycles:
        if end is None:
            times.append(c.time_s)
        else:
            times.append(c.time_s - c.time_s[0] + end)
        end = times[-1][-1] + (c.time_s[-1] - c.time_s[-2])
    grade = None
    if any(c.grade_rad is not None for c in cycles):
        grade = np.concatenate([c.grade_rad if c.grade_rad is not None else np.zeros(c.n_samples)
                                for c in cycles])
    gear = np.concatenate([c.gear for c in cycles]) if all(with_gear) else None
    return Cycle(name=name, time_s=np.concatenate(times),
                 speed_mps=np.concatenate([c.speed_mps for c in cycles]),
                 grade_rad=grade, gear=gear, source=" + ".join(c.source or c.name for c in cycles))


def load_cycle_file(path: str, name: str | None = None) -> Cycle:
    """A cycle file: a GPX track (``.gpx``, :func:`emsbench.cycles.gpx.load_cycle_gpx`) or a cycle CSV."""
    if str(path).lower().endswith(".gpx"):
        from emsbench.cycles.gpx import load_cycle_gpx  # gpxpy and scipy's filters only when a track is read

        return load_cycle_gpx(path, name=name)
    return load_cycle_csv(path, name=name)


def route_item(item: str) -> tuple[str, int]:
    """One item of a route spec: ``NAME`` or ``NAME*K`` -> (NAME, K), the one grammar of routes.

    K is an integer 1..:data:`MAX_REPEAT`.  Used by :func:`parse_route` and by
    the study validation, so both accept and refuse the same specs.

    Raises
    ------
    InputError
        For an empty or malformed item or a bad repeat count.
    """
    m = _ITEM.match(item) if item else None
    if m is None:
        raise InputError(f"{item!r} is empty or malformed; expected NAME or NAME*K")
    k_txt = m.group("k")
    if k_txt is None:
        return m.group("name"), 1
    if k_txt.isascii() and k_txt.isdigit() and 0 < int(k_txt) <= MAX_REPEAT:
        return m.group("name"), int(k_txt)
    raise InputError(f"repeat count in {item!r} must be an integer 1..{MAX_REPEAT}")


def parse_route(spec: str, resolve: Callable[[str], Cycle]) -> Cycle:
    """Build a route from a spec such as ``"wltc_class3b*3"`` or ``"udds + hwfet*2"``.

    Grammar: items separated by ``+``; each item is ``NAME`` or ``NAME*K`` with
    K a positive integer (NAME driven K times).  Whitespace is ignored.

    Parameters
    ----------
    spec
        The route spec.
    resolve
        Maps a part's name (or path) to a :class:`Cycle`: :func:`emsbench.resolve.resolve_cycle`
        passes itself (files, the plugins' cycles), ``load_builtin_cycle`` takes the shipped ones only.

    Returns
    -------
    Cycle
        The parts concatenated (:func:`concatenate`); name and source are the
        spec without whitespace.

    Raises
    ------
    InputError
        For an empty item or a bad repeat count (naming the spec), and
        whatever `resolve` raises for unknown names.
    """
    compact = re.sub(r"\s+", "", str(spec))
    if not compact:
        raise InputError("empty route", field=str(spec))
    parts: list[Cycle] = []
    cache: dict[str, Cycle] = {}
    for i, item in enumerate(compact.split("+"), start=1):
        try:
            nm, k = route_item(item)
        except InputError as exc:
            raise InputError(f"route item {i}: {exc.message}", field=compact) from None
        if nm not in cache:
            cache[nm] = resolve(nm)
        parts.extend([cache[nm]] * k)
    route = concatenate(parts, name=compact)
    return Cycle(name=compact, time_s=route.time_s, speed_mps=route.speed_mps,
                 grade_rad=route.grade_rad, gear=route.gear, source=compact)


def shape_route(route: Cycle, name: str, *, repeat: int = 1, grade_pct: float | None = None,
                source: str | None = None) -> Cycle:
    """A study's cycle entry from its route: driven `repeat` times, optionally on a constant grade.

    Parameters
    ----------
    route
        The resolved route (:func:`emsbench.resolve.resolve_cycle`).
    name
        Name of the result (the entry's label).
    repeat
        How many times the route is driven end to end (:func:`concatenate`).
    grade_pct
        A constant road grade [%] replacing the route's own (angle = atan(pct/100)); ``None`` keeps it.
    source
        Source recorded when the route has none.

    Returns
    -------
    Cycle
    """
    if repeat > 1:
        route = concatenate([route] * int(repeat), name=name)
    grade = route.grade_rad
    if grade_pct is not None:
        grade = np.full(route.time_s.shape, math.atan(float(grade_pct) / 100.0))
    return Cycle(name=name, time_s=route.time_s, speed_mps=route.speed_mps, grade_rad=grade,
                 gear=route.gear, source=route.source or source)
