"""A Ctrl-C that is never lost: the command line's SIGINT handler raises ``KeyboardInterrupt`` again until
the program has taken it.

Python raises ``KeyboardInterrupt`` wherever the main thread is when the signal arrives.  Where that is
inside C code that calls back into Python and then clears the error (some extension modules do this
while they are imported, or while they look for optional parts), the exception is gone and the program
goes on as if nothing had been pressed (seen as a study that ran on after a Ctrl-C during its start).
So after a Ctrl-C the handler that :func:`install` sets (``emsbench.cli.entry`` does) interrupts the main
thread again every :data:`REPEAT_S` seconds until code that handles the interrupt calls
:func:`acknowledge`: the study runner, the executors' clean-up, the command line's own handler.  Where
Python cannot raise it at all (a weakref callback, a ``__del__`` run by the garbage collector) it would
print "Exception ignored in ..."; :func:`install` keeps that quiet, as the interrupt is raised again.

Library use (``emsbench.solve``, ``run_study``) installs nothing: Python's own handler stays, and
:func:`acknowledge` does nothing.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading

#: seconds between a Ctrl-C that no code has taken and the next KeyboardInterrupt
REPEAT_S = 1.0

_lock = threading.RLock()  # re-entrant: the handler runs in the main thread, also inside acknowledge()
_waiting: threading.Event | None = None  # the Ctrl-C not yet taken; set when it is


def install() -> None:
    """Handle SIGINT in this process's main thread: KeyboardInterrupt, raised again until acknowledged."""
    if getattr(signal.getsignal(signal.SIGINT), "emsbench_handler", False):
        return
    main = threading.main_thread().ident

    def again(taken: threading.Event) -> None:
        while not taken.wait(REPEAT_S):
            with _lock:
                if not taken.is_set():
                    signal.pthread_kill(main, signal.SIGINT)

    def handler(signum, frame) -> None:
        global _waiting
        with _lock:
            if _waiting is None:
                _waiting = threading.Event()
                threading.Thread(target=again, args=(_waiting,), name="emsbench-ctrl-c", daemon=True).start()
        raise KeyboardInterrupt

    handler.emsbench_handler = True
    signal.signal(signal.SIGINT, handler)
    # a Ctrl-C that lands in code whose errors Python cannot raise (a weakref callback or a __del__ run by
    # the garbage collector, e.g. while matplotlib draws) is "unraisable": Python would print it as
    # "Exception ignored in ... KeyboardInterrupt" and go on. It is not lost (it is raised again, see
    # above), so it is not printed either
    default_hook = sys.unraisablehook

    def unraisable(info) -> None:
        if not isinstance(info.exc_value, KeyboardInterrupt):
            default_hook(info)

    sys.unraisablehook = unraisable


def acknowledge() -> None:
    """The interrupt has been taken: raise it no more (nothing to do where :func:`install` was not called,
    or no Ctrl-C is waiting)."""
    global _waiting
    with _lock:
        if _waiting is not None:
            _waiting.set()
            _waiting = None


def pending() -> bool:
    """True while a Ctrl-C is waiting to be taken: an error raised now is most likely its consequence (C code
    that cleared the ``KeyboardInterrupt`` and reported an error of its own, such as matplotlib's
    ``ValueError: Invalid affine transformation matrix``), and is to be handled as the interrupt."""
    with _lock:
        return _waiting is not None and not _waiting.is_set()


def end_process(code: int) -> None:
    """End the process with ``code`` after an interrupt or an error: what the interpreter's shutdown does up
    to its exit handlers, then ``os._exit``.

    The shutdown joins the threads that are not daemons and runs threading's exit hooks (the process pool's,
    which stops its workers) and the ``atexit`` handlers (multiprocessing's, logging's), as it would; then,
    instead of the interpreter's own finalisation, the streams are flushed and the process ends.  That last
    stage is where a daemon thread still running (this module's Ctrl-C repeater, a pool's queue feeder) can
    crash the process ("Fatal Python error: PyThreadState_Get ... Python runtime state: finalizing", seen
    once in 136 interrupted studies of scripts/stress_ctrl_c.py, after the one line, as exit -6); it frees
    nothing that a study keeps, which is written and closed by then.
    """
    try:
        threading._shutdown()  # the interpreter's first step of its shutdown (CPython's and PyPy's)
    except Exception:  # noqa: BLE001 - on the way out: the exit handlers and the exit still come
        pass
    atexit._run_exitfuncs()  # errors are reported as the interpreter would (sys.unraisablehook)
    exit_now(code)


def exit_now(code: int) -> None:
    """Flush the standard streams and end the process with ``code`` at once (``os._exit``)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(code)
