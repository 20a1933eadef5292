"""The output folder's lock: one study at a time writes a folder.

:func:`output_lock` holds an exclusive lock (``fcntl.flock``) on ``OUT/.lock`` for a study's whole life,
and the file records the holder's process id and command.  A second study on the same folder is refused
at once with :class:`OutputLocked` (exit 2), naming the holder.  The lock belongs to the open file, so it
is released on every way out of the process, ``kill -9`` included; a lock file left behind blocks nothing.
Where ``fcntl`` is missing (not POSIX) there is no lock.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from emsbench.errors import EmsbenchError, WriteError

#: The lock file in an output folder.
LOCK_NAME = ".lock"
#: seconds to wait for the holder's record when it has the lock but has not written the record yet
RECORD_WAIT_S = 1.0


class OutputLocked(EmsbenchError):
    """Another process holds the output folder's lock (its message names the process)."""


@contextlib.contextmanager
def output_lock(out: str | os.PathLike) -> Iterator[Path]:
    """Hold the lock of the output folder `out` (created) while the block runs; yields the lock file."""
    out = Path(out)
    path = out / LOCK_NAME
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield path
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise WriteError(path, exc) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputLocked(f"{out} is being written by another study ({_holder(path)}); wait for it to end "
                               "or choose another output folder (-o)") from None
        record = f"pid {os.getpid()}\ncommand {shlex.join(getattr(sys, 'orig_argv', sys.argv))}\n"
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, record.encode(), 0)
        except OSError as exc:
            raise WriteError(path, exc) from None
        yield path
    finally:
        os.close(fd)  # releases the lock


def _holder(path: Path) -> str:
    """The holder's record, as "pid N: COMMAND" (waiting a moment for a holder that has just taken the lock)."""
    deadline = time.monotonic() + RECORD_WAIT_S
    while True:
        try:
            fields = dict(line.split(" ", 1) for line in path.read_text().splitlines() if " " in line)
        except (OSError, UnicodeDecodeError, ValueError):
            fields = {}
        if "pid" in fields or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if "pid" not in fields:
        return "a process that has not said which"
    return f"pid {fields['pid']}" + (f": {fields['command']}" if fields.get("command") else "")
