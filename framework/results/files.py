"""Output files written whole or not at all, and the errors of writing them.

Every file a study keeps (the run files, results.nc, table.md and table.csv, the figures, report.html) is
written under a temporary name in its own folder and renamed into place (``os.replace``, atomic within
one file system): a failure or a Ctrl-C leaves the earlier file or none, never part of one.  A failure
ends in :class:`~emsbench.errors.WriteError`, which names the file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from emsbench import faults
from emsbench.errors import WriteError

#: What writing a file can raise: ``OSError`` (creating, writing or renaming it: a full disk, a read-only
#: or vanished folder, no permission) and ``RuntimeError``, which the NetCDF library (netCDF4, the engine
#: every NetCDF file here is written with) raises with its own message for a failure inside the file, such
#: as "NetCDF: HDF error".
WRITE_ERRORS = (OSError, RuntimeError)


def readable(path: str | os.PathLike) -> None:
    """Give a temporary file the permissions of a normally created one (mkstemp makes it 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, point: str) -> Iterator[Path]:
    """A temporary path beside `path` to write the file to; renamed to `path` when the block ends, removed
    if it raises.  A write error of the block or the rename becomes :class:`WriteError`.

    `point` names the moment just before the rename for :func:`emsbench.faults.point` (the tests' faults).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise WriteError(path, exc) from None
    try:
        try:
            yield Path(tmp)
            faults.point(point)
            readable(tmp)
            os.replace(tmp, path)
        except WRITE_ERRORS as exc:
            raise WriteError(path, exc) from None
    finally:
        if os.path.exists(tmp):
            with contextlib.suppress(OSError):
                os.remove(tmp)


def write_text(path: str | os.PathLike, text: str, point: str) -> Path:
    """Write `text` (UTF-8) to `path` whole or not at all (:func:`atomic_path`)."""
    with atomic_path(path, point) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
