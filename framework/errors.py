"""The project's own error types.

Every problem with user input ends in :class:`InputError` (exit code 2 on
the command line) with a message that names the file, line and column or
field; the CLI prints it as one line.
"""

from __future__ import annotations


class EmsbenchError(Exception):
    """Base class of all errors raised deliberately by emsbench."""


class InputError(EmsbenchError, ValueError):
    """Bad user input: a file, a name, an option or a value.

    A ``ValueError``, so that code calling the Python API can catch it as one.

    Parameters
    ----------
    message
        What is wrong and, where possible, what is allowed.
    source
        The file (or other source) the input came from.
    line
        1-based line number in ``source``, if known.
    field
        Column, key or option name, if known.
    """

    def __init__(self, message: str, *, source: str | None = None,
                 line: int | None = None, field: str | None = None) -> None:
        self.message = message
        self.source = source
        self.line = line
        self.field = field
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.source:
            where.append(str(self.source))
        if self.line is not None:
            where.append(f"line {self.line}")
        if self.field:
            where.append(f"'{self.field}'")
        prefix = ", ".join(where)
        return f"{prefix}: {self.message}" if prefix else self.message


class InputErrors(InputError):
    """Several problems in one input (a vehicle or study file): ``errors`` holds each, in line order.

    Its message is the first problem and a count of the rest, on one line;
    ``errors`` lists them all (``emsbench validate`` prints each of a study's).
    """

    shown = 3
    hint = ""

    def __init__(self, errors: list[InputError]) -> None:
        self.errors = sorted(errors, key=lambda e: (e.line is None, e.line or 0))
        first = self.errors[0]
        super().__init__(first.message, source=first.source, line=first.line, field=first.field)

    def __str__(self) -> str:
        parts = [InputError.__str__(self.errors[0])]
        for err in self.errors[1:self.shown]:
            where = ", ".join(w for w in (f"line {err.line}" if err.line else "",
                                          f"'{err.field}'" if err.field else "") if w)
            parts.append(f"{where}: {err.message}" if where else err.message)
        text = "; ".join(parts)
        if len(self.errors) > self.shown:
            text += f"; and {len(self.errors) - self.shown} more{self.hint}"
        return text


class InfeasibleError(EmsbenchError):
    """The route cannot be driven by the vehicle, or a strategy found no feasible control."""


class WriteError(EmsbenchError):
    """An output file could not be written: the disk full, the folder read-only or gone, or a failure the
    NetCDF library reports itself (``RuntimeError: NetCDF: HDF error``).  Nothing was left under its name
    (:mod:`emsbench.results.files`).

    Parameters
    ----------
    path
        The file that was being written.
    reason
        The error that stopped it, or its text.
    """

    def __init__(self, path, reason: BaseException | str) -> None:
        self.path = path
        if isinstance(reason, BaseException):
            reason = getattr(reason, "strerror", None) or str(reason) or type(reason).__name__
        self.reason = " ".join(str(reason).split())
        super().__init__(f"cannot write {path}: {self.reason}")
