"""The arguments of the command line and of the Python API, each kind checked by one function.

Each checker takes the value (a string from the command line, any object from Python) and the name of the
field it came from, and returns the value or raises :class:`~emsbench.errors.InputError` with the one
wording of its kind.  The command line turns them into argparse types (``emsbench.cli``), the Python API
calls them directly, so a bad state of charge reads the same in a shell and in a notebook.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from emsbench.errors import InputError


def soc_fraction(value: Any, field: str) -> float | None:
    """A state of charge [-] in [0, 1] (None passes)."""
    if value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected a state of charge in [0, 1], got {value!r}", field=field) from None
    if not 0.0 <= x <= 1.0:
        raise InputError(f"state of charge must be in [0, 1], got {value}", field=field)
    return x


def time_step_s(value: Any, field: str = "dt_s") -> float:
    """A time step [s]: a finite number > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected a number of seconds, got {value!r}", field=field) from None
    if not 0.0 < x < math.inf:
        raise InputError(f"must be a finite number > 0, got {value}", field=field)
    return x


def count(value: Any, field: str, what: str = "worker processes") -> int:
    """A whole number >= 1 (of worker processes, timed runs...): an int, or its decimal text."""
    if isinstance(value, str) and value.strip().lstrip("+").isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"expected a number of {what}, got {value!r}", field=field)
    if value < 1:
        raise InputError(f"must be at least 1, got {value}", field=field)
    return value


def option_values(pairs: Iterable[tuple[str, Any]] | None) -> dict[str, Any]:
    """Strategy options from ``(name, value)`` pairs (``--option KEY=VALUE``), each name once."""
    options: dict[str, Any] = {}
    for key, value in pairs or []:
        if key in options:
            raise InputError("option given twice", field=key)
        options[key] = value
    return options


def results_group_problem(name: str, what: str = "the cycle's name",
                          fix: str = "rename the file or the cycle") -> str | None:
    """What is wrong with `name` as the name of a cycle's group in results.nc, or None if nothing is."""
    from emsbench.results import netcdf_name_problem

    problem = netcdf_name_problem(name)
    if problem is None:
        return None
    return f"{what} {name!r} {problem}; it names the cycle's group in results.nc ({fix})"


def results_group_name(name: str, field: str) -> None:
    """A cycle's name that will name its group in results.nc must be a NetCDF name."""
    problem = results_group_problem(name)
    if problem is not None:
        raise InputError(problem, field=field)
