"""The ``emsbench`` command line.

Thin by design: each subcommand parses its arguments, calls the library (the
Python API's own steps and checks, :mod:`emsbench.inputs`) and prints.  The
parser is declared in :mod:`emsbench.cli.parser`, the subcommands are
:mod:`emsbench.cli.commands`; this module runs them.  Exit codes: 0 success, 1 when any run of a study failed or was
infeasible, 2 bad input (a one-line
``emsbench: error: ...`` naming the file, line or field; ``--debug`` shows
the traceback instead), 130 when interrupted.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import traceback
import warnings
from collections.abc import Sequence

from emsbench import PROJECT_NAME, faults, interrupts
from emsbench.cli.parser import build_parser
from emsbench.errors import EmsbenchError


#: seconds the interpreter's shutdown may take after Ctrl-C before the process ends regardless
SHUTDOWN_GRACE_S = 3.0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{PROJECT_NAME}: warning: {message}", file=sys.stderr if file is None else file)


def entry() -> None:
    """The ``emsbench`` program (console script and ``python -m emsbench``): :func:`main`, then exit.

    After Ctrl-C the exit code is 130 however the interrupt landed; once :func:`main` has returned, the
    work is over and a Ctrl-C changes nothing (the program ends with main's code).
    """
    interrupts.install()  # a Ctrl-C is raised again until it is taken (emsbench.interrupts)
    code = None
    try:
        code = main()
        faults.point("exit")
        # the interpreter's shutdown takes a second or more; a Ctrl-C then would raise in an exit handler
        # (a traceback) or, late in the shutdown, end the process by SIGINT with no message
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt as exc:  # landed as main returned: `code` is main's if it had returned
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if code is None:  # outside main's own handler (before its try, or as it returned): the one line here
            code = _interrupted(exc)
    interrupts.acknowledge()
    if code in (1, 2, 130):  # interrupted, or stopped by an error or a lost worker: the pool may be torn down
        # a Ctrl-C that landed inside code an extension ran through the C API (e.g. during an import)
        # leaves CPython's "unhandled KeyboardInterrupt" flag set although it was handled, and the
        # interpreter would then end itself by SIGINT instead of 130; running any code that way
        # clears the flag (CPython only; elsewhere nothing to clear)
        try:
            import ctypes
            ctypes.pythonapi.PyRun_SimpleString(b"pass")
        except (ImportError, AttributeError, OSError):
            pass
        # a worker stopped while it was writing its result leaves half a message in the pool's pipe,
        # and the interpreter's shutdown, which joins the pool's thread, would wait for the rest forever:
        # give the shutdown a few seconds, then end (everything a study keeps is written and closed)
        import threading

        # the interrupted process pool's exit handler may wake its thread through a pipe the pool already
        # closed (OSError EBADF, EOFError); the interpreter would print that as "Exception ignored ...
        # Traceback" although nothing is lost: after Ctrl-C (or a study stopped by an error or a dead worker,
        # which tear the pool down the same way) such teardown errors are not shown
        default_hook = sys.unraisablehook

        def _quiet_teardown(info) -> None:
            if not isinstance(info.exc_value, (OSError, EOFError)):
                default_hook(info)

        sys.unraisablehook = _quiet_teardown

        def _end() -> None:
            try:  # release the pool's semaphores as a normal exit would (else the resource tracker warns)
                from multiprocessing import util
                util._run_finalizers(0)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
            interrupts.exit_now(code)

        watchdog = threading.Timer(SHUTDOWN_GRACE_S, _end)
        watchdog.daemon = True
        watchdog.start()
        interrupts.end_process(code)  # the exit handlers, then the end, without the interpreter's finalisation
    # the interpreter's shutdown collects garbage several times over every object the imports made (numba's
    # and LLVM's, scipy's, xarray's): about 1 s after a solve. Frozen objects are left to the process's end
    # instead; exit handlers, thread joins, flushes and freeing by reference count happen as before
    gc.freeze()
    sys.exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return its exit code.

    Parameters
    ----------
    argv
        Arguments without the program name; ``sys.argv[1:]`` if ``None``.

    Returns
    -------
    int
        0 on success, 1 when a run of a study failed, 2 for bad input or usage
        (argparse), 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    for flag, value, variable in (("--max-intervals", args.max_intervals, "EMSBENCH_MAX_INTERVALS"),
                                  ("--max-runs", args.max_runs, "EMSBENCH_MAX_RUNS")):
        if value is not None:
            if value < 1:
                parser.error(f"{flag} must be a positive whole number")
            os.environ[variable] = str(value)  # emsbench.limits reads it; local workers inherit it
    try:
        with warnings.catch_warnings():
            if not args.debug:
                warnings.showwarning = _show_warning
            return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:  # one line, whatever was running (a study adds what it saved)
        return _interrupted(exc)
    except Exception as exc:
        if interrupts.pending():  # raised by C code in which a Ctrl-C landed (and which cleared it): the Ctrl-C
            return _interrupted(KeyboardInterrupt())
        if not isinstance(exc, EmsbenchError):
            raise
        if args.debug:
            traceback.print_exc()
        else:
            print(f"{PROJECT_NAME}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


def _interrupted(exc: KeyboardInterrupt) -> int:
    """Ctrl-C: exit code 130 and one line, with what a study says it saved."""
    interrupts.acknowledge()
    detail = " ".join(str(exc).split())
    sep = " " if detail.startswith("while ") else "; "
    print(f"{PROJECT_NAME}: interrupted" + (f"{sep}{detail}" if detail else ""), file=sys.stderr, flush=True)
    return 130
