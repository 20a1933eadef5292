"""Parts of a :class:`~emsbench.problem.Problem` whose fields declare the axis they are indexed by.

A field is declared with :func:`per_interval` (its first axis is the route's N intervals),
:func:`per_boundary` (the N + 1 interval boundaries) or :func:`fixed` (the same for every interval: per
mode, per mode pair, or a constant).  :meth:`Part.segment` cuts exactly the declared per-interval and
per-boundary fields, so a new array is never sliced by accident (nor one left whole whose first axis happens
to have N entries); :meth:`Part.check` refuses a part whose declared axes do not match the arrays' shapes.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

INTERVAL = "interval"
BOUNDARY = "boundary"
FIXED = "fixed"


def per_interval() -> Any:
    """A field indexed ``[interval, ...]``: N entries along its first axis."""
    return dataclasses.field(metadata={"axis": INTERVAL})


def per_boundary() -> Any:
    """A field indexed ``[boundary, ...]``: N + 1 entries along its first axis (may be None)."""
    return dataclasses.field(metadata={"axis": BOUNDARY})


def fixed() -> Any:
    """A field that does not depend on the interval (per mode, per mode pair, a constant)."""
    return dataclasses.field(metadata={"axis": FIXED})


@dataclasses.dataclass(frozen=True, eq=False)
class Part:
    """A part of the problem; subclasses are frozen dataclasses whose every field is declared."""

    @classmethod
    def axes(cls) -> dict[str, str]:
        """Field name -> its axis (:data:`INTERVAL`, :data:`BOUNDARY` or :data:`FIXED`)."""
        out = {}
        for f in dataclasses.fields(cls):
            if "axis" not in f.metadata:
                raise TypeError(f"{cls.__name__}.{f.name} declares no axis (per_interval, per_boundary or fixed)")
            out[f.name] = f.metadata["axis"]
        return out

    def check(self, n_intervals: int) -> None:
        """Raise ValueError if a per-interval or per-boundary field has the wrong length."""
        want = {INTERVAL: n_intervals, BOUNDARY: n_intervals + 1}
        for name, axis in self.axes().items():
            value = getattr(self, name)
            if axis in want and value is not None and np.shape(value)[:1] != (want[axis],):
                raise ValueError(f"{type(self).__name__}.{name} is declared per {axis} but has shape "
                                 f"{np.shape(value)} for {n_intervals} intervals")

    def segment(self, start: int, stop: int) -> Part:
        """This part for intervals ``start:stop`` (boundaries ``start:stop + 1``)."""
        cut = {}
        for name, axis in self.axes().items():
            value = getattr(self, name)
            if value is None or axis == FIXED:
                continue
            cut[name] = value[start:stop] if axis == INTERVAL else value[start:stop + 1]
        return dataclasses.replace(self, **cut)

    def fields(self) -> dict[str, Any]:
        """Field name -> value."""
        return {name: getattr(self, name) for name in self.axes()}
