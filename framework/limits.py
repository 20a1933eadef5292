"""The size limits of a problem, a study and a solve's memory, and the settings that move them.

Each limit has a default and an environment variable; the command line's
``--max-intervals`` and ``--max-runs`` set those variables (so local worker
processes inherit them).  Beyond a limit emsbench refuses with an
:class:`~emsbench.errors.InputError` that names the way past it.
"""

from __future__ import annotations

import os

from emsbench.errors import InputError

#: Intervals of one problem (27.8 h at 1 s): the problem's arrays alone take about 0.5 kB per interval and mode.
DEFAULT_MAX_INTERVALS = 100_000
#: Results of one study.
DEFAULT_MAX_RUNS = 100_000
#: Share of the machine's memory one solve may claim when ``EMSBENCH_MAX_MEMORY_GIB`` is not set.
MEMORY_SHARE = 0.75


def _setting(name: str, cast):
    """The environment variable `name` read with `cast`, or None when unset."""
    raw = os.environ.get(name)
    if not raw:
        return None
    try:
        return cast(raw)
    except ValueError:
        raise InputError(f"{name} must be a {'whole ' if cast is int else ''}number, got {raw!r}") from None


def max_intervals() -> int:
    """The interval limit in force: ``EMSBENCH_MAX_INTERVALS`` if set, else :data:`DEFAULT_MAX_INTERVALS`."""
    value = _setting("EMSBENCH_MAX_INTERVALS", int)
    return DEFAULT_MAX_INTERVALS if value is None else value


def max_runs() -> int:
    """The run limit in force: ``EMSBENCH_MAX_RUNS`` if set, else :data:`DEFAULT_MAX_RUNS`."""
    value = _setting("EMSBENCH_MAX_RUNS", int)
    return DEFAULT_MAX_RUNS if value is None else value


def memory_limit_bytes() -> float | None:
    """Memory one solve may claim [B]: ``EMSBENCH_MAX_MEMORY_GIB`` if set, else :data:`MEMORY_SHARE` of the
    machine's memory (None where the platform cannot say)."""
    gib = _setting("EMSBENCH_MAX_MEMORY_GIB", float)
    if gib is not None:
        return gib * 2 ** 30
    try:
        return MEMORY_SHARE * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None
