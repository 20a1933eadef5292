"""``python -m emsbench`` and the ``emsbench`` script: the command line of :mod:`emsbench.cli`.

:func:`run` imports the command line itself, so that a Ctrl-C that lands while it is being imported ends
the program like one during a command (exit 130 and one line) instead of a traceback.
"""

import signal
import sys


def run() -> None:
    """Import the command line and run it (:func:`emsbench.cli.entry`)."""
    from emsbench import interrupts

    interrupts.install()
    try:
        from emsbench.cli import entry
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # ending now: a second Ctrl-C changes nothing
        interrupts.acknowledge()
        print("emsbench: interrupted", file=sys.stderr, flush=True)
        interrupts.end_process(130)
    entry()


if __name__ == "__main__":
    run()
