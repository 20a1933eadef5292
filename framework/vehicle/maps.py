"""Look-up maps: 1-D curves and 2-D tables on rectangular grids.

Both clip their arguments to the axis range (no extrapolation): a query
outside a map's axes is the caller's responsibility to mark infeasible
(speed and torque limits are checked separately, never by a map).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.model.lookup import map_at, map_points


def _check_axis(axis: np.ndarray, what: str) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    if axis.ndim != 1 or axis.size < 2:
        raise ValueError(f"{what}: an axis needs at least two points")
    if not np.all(np.isfinite(axis)):
        raise ValueError(f"{what}: axis contains NaN or infinite values")
    if not np.all(np.diff(axis) > 0):
        raise ValueError(f"{what}: axis is not strictly increasing")
    return axis


@dataclass(frozen=True, eq=False)
class Map1D:
    """Piecewise-linear curve y(x), clipped at the ends of ``x``."""

    x: np.ndarray
    y: np.ndarray
    name: str = "map"

    def __post_init__(self) -> None:
        x = _check_axis(self.x, self.name)
        y = np.asarray(self.y, dtype=float)
        if y.shape != x.shape:
            raise ValueError(f"{self.name}: {y.size} values for {x.size} axis points")
        if not np.all(np.isfinite(y)):
            raise ValueError(f"{self.name}: values contain NaN or infinite entries")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)

    def __call__(self, x):
        return np.interp(x, self.x, self.y)

    def scaled(self, factor_x: float = 1.0, factor_y: float = 1.0) -> "Map1D":
        return Map1D(self.x * factor_x, self.y * factor_y, self.name)


@dataclass(frozen=True, eq=False)
class Map2D:
    """Bilinear table z(x, y) on the grid ``x`` x ``y``, clipped at the edges.

    ``z`` has shape ``(len(x), len(y))``.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    name: str = "map"

    def __post_init__(self) -> None:
        x = _check_axis(self.x, f"{self.name} (first axis)")
        y = _check_axis(self.y, f"{self.name} (second axis)")
        z = np.asarray(self.z, dtype=float)
        if z.shape != (x.size, y.size):
            raise ValueError(f"{self.name}: table shape {z.shape} does not match axes "
                             f"({x.size}, {y.size})")
        if not np.all(np.isfinite(z)):
            raise ValueError(f"{self.name}: table contains NaN or infinite entries")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)

    def __call__(self, x, y):
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = map_points(self.x, self.y, self.z, xb.ravel(), yb.ravel())
        return out.reshape(xb.shape) if xb.ndim else out[0]

    def at(self, x: float, y: float) -> float:
        """The value at one point as a float: the compiled look-up of :meth:`__call__`
        (:func:`emsbench.model.lookup.map_at`), called on floats.

        For controllers that evaluate one point at a time, where numpy's
        per-call overhead would dominate.
        """
        return map_at(self.x, self.y, self.z, x, y)
