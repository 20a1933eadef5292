"""Named points of a study's life where the tests make a Ctrl-C land or a write fail, by phase, not by clock.

Two environment variables, read once per process (nothing happens without them):

``EMSBENCH_TEST_INTERRUPT_AT=POINT[:N][:swallowed]``
    The N-th time (default the first) the program passes POINT it sends SIGINT to itself and waits for
    the signal's handler to raise ``KeyboardInterrupt`` there, as if Ctrl-C had been pressed at that
    moment.  With ``swallowed`` the interrupt is taken by the code it lands in, which raises
    ``ValueError("Invalid affine transformation matrix")`` instead, as matplotlib's compiled
    converters do when a Ctrl-C lands inside them (the handler's Ctrl-C is still waiting).
``EMSBENCH_TEST_FAIL_AT=POINT[:N][:KIND]``
    The N-th time the program passes POINT it raises the error of a failed write: KIND ``hdf``, the NetCDF
    library's ``RuntimeError("NetCDF: HDF error")`` (the default at ``run_file`` and ``results_nc``), or
    ``enospc``, ``OSError`` "No space left on device" (the default elsewhere).

The points (:data:`POINTS`), in the order of a study's life: ``runs`` (before the runs are sent to the
executor), ``run_file`` (each run file, written to its temporary name and not yet renamed into place),
``assembly`` (the runs are done; before their files are read back), ``results_nc`` (results.nc written
to its temporary name, not yet in place), ``table`` (each of table.md and table.csv, likewise),
``figure`` (each figure file, likewise), ``report`` (report.html, likewise), ``summary`` (the study has
returned; the command prints its summary) and ``exit`` (the command has returned; the program ends).
"""

from __future__ import annotations

import errno
import os
import signal
import time

#: Where a fault can be injected (see the module's description).
POINTS = ("runs", "run_file", "assembly", "results_nc", "table", "figure", "report", "summary", "exit")
INTERRUPT_VARIABLE = "EMSBENCH_TEST_INTERRUPT_AT"
FAIL_VARIABLE = "EMSBENCH_TEST_FAIL_AT"
#: seconds an injected SIGINT may take to reach its handler before the program goes on without it
DELIVERY_WAIT_S = 5.0

_plan: dict[str, tuple[str, int, str]] | None = None  # point -> (action, occurrence, option)
_passed: dict[str, int] = {}


def _parse(variable: str, action: str) -> dict[str, tuple[str, int, str]]:
    text = os.environ.get(variable, "").strip()
    if not text:
        return {}
    point, _, rest = text.partition(":")
    count, _, option = rest.partition(":")
    if point not in POINTS:
        raise ValueError(f"{variable}: unknown point {point!r}; known: {', '.join(POINTS)}")
    return {point: (action, int(count) if count else 1, option)}


def _load() -> dict[str, tuple[str, int, str]]:
    global _plan
    if _plan is None:
        _plan = {**_parse(FAIL_VARIABLE, "fail"), **_parse(INTERRUPT_VARIABLE, "interrupt")}
    return _plan


def point(name: str) -> None:
    """The program passes the point `name`: inject the fault planned there, if any (else nothing)."""
    plan = _load()
    if name not in plan:
        return
    _passed[name] = _passed.get(name, 0) + 1
    action, occurrence, option = plan[name]
    if _passed[name] != occurrence:
        return
    if action == "fail":
        kind = option or ("hdf" if name in ("run_file", "results_nc") else "enospc")
        if kind == "hdf":
            raise RuntimeError("NetCDF: HDF error")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    if option == "swallowed":
        try:
            _ctrl_c()
        except KeyboardInterrupt:  # taken by the code it landed in, which reports its own error instead
            raise ValueError("Invalid affine transformation matrix") from None
    _ctrl_c()


def _ctrl_c() -> None:
    """SIGINT to this process, as a Ctrl-C; its handler raises KeyboardInterrupt while this waits."""
    os.kill(os.getpid(), signal.SIGINT)
    deadline = time.monotonic() + DELIVERY_WAIT_S
    while time.monotonic() < deadline:
        time.sleep(0.01)
