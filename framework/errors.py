"""The project's own error types.

Every problem with user input ends in :class:`InputError` (exit code 2 on
the command line) with a message that names the file, line and column or
field; the CLI prints it as one line.
"""

from __future__ import annotations


class EmsbenchError(Exception):
    """Base class of all errors raised deliberately by emsbench."""


class InputError(EmsbenchError):
    """Bad user input: a file, a name, an option or a value.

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


class InfeasibleError(EmsbenchError):
    """The route cannot be driven by the vehicle, or a strategy found no feasible control."""
