"""Filtering a recorded track: time order, WGS84 geometry, position spikes, standstills, the grade.

The steps 1-6 of :mod:`emsbench.cycles.gpx`'s module docstring, each a function of numpy arrays and the
filter settings (a :class:`GpxFilter`); :func:`emsbench.cycles.gpx.track_to_cycle`
calls them in order.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from emsbench.errors import InputError

# --- filter settings (defaults of GpxFilter) -------------------------------------------------------
STANDSTILL_SPEED_MPS = 0.5     # below this filtered speed the car stands [m/s] (1.8 km/h)
STANDSTILL_MOVE_M = 5.0        # a movement shorter than this between two standstills is drift [m]
MAX_ACCEL_MPS2 = 8.0           # largest plausible acceleration, braking and cornering included [m/s^2]
SPIKE_TOLERANCE_M = 15.0       # position deviation beyond what max_accel allows that marks a spike [m]
MAX_SPEED_MPS = 75.0           # fastest plausible speed between two points [m/s] (270 km/h)
MAX_GAP_S = 120.0              # longest time between two kept points that is bridged [s]
POSITION_WINDOW_S = 9.0        # Savitzky-Golay window of the positions [s]
POSITION_POLYORDER = 4         # its polynomial order: exact for speeds cubic in time over the window
ELEVATION_STEP_M = 10.0        # bin length of the elevation profile along the distance [m]
ELEVATION_SMOOTHING_M = 200.0  # Savitzky-Golay window of the elevation profile [m]
ELEVATION_MEDIAN_POINTS = 5    # running median over this many points against elevation spikes [-]
MIN_POINTS = 10                # fewest usable points of a track [-]
GRID_STEP_S = 1.0              # time step of the resulting cycle [s]


@dataclass(frozen=True)
class GpxFilter:
    """Settings of the GPX filter (see the module docstring for what each does).

    Attributes
    ----------
    standstill_speed_mps
        Filtered speed below which the car stands [m/s].
    standstill_move_m
        A movement between two standstills shorter than this is drift of the fix [m].
    max_accel_mps2
        Largest plausible acceleration, braking and cornering included [m/s^2].
    spike_tolerance_m
        Position deviation beyond the acceleration bound that marks a spike [m].
    max_speed_mps
        Fastest plausible speed between an end point and its neighbour [m/s].
    max_gap_s
        Longest time between two kept points that is interpolated [s].
    position_window_s
        Savitzky-Golay window of the positions [s].
    elevation_step_m
        Bin length of the elevation profile [m].
    elevation_smoothing_m
        Savitzky-Golay window of the elevation profile [m].
    elevation_median_points
        Running median over this many points against elevation spikes [-] (1: none).
    min_points
        Fewest usable points [-].
    flat
        Drive the track flat (grade 0), ignoring its elevation or its lack of one.
    """

    standstill_speed_mps: float = STANDSTILL_SPEED_MPS
    standstill_move_m: float = STANDSTILL_MOVE_M
    max_accel_mps2: float = MAX_ACCEL_MPS2
    spike_tolerance_m: float = SPIKE_TOLERANCE_M
    max_speed_mps: float = MAX_SPEED_MPS
    max_gap_s: float = MAX_GAP_S
    position_window_s: float = POSITION_WINDOW_S
    elevation_step_m: float = ELEVATION_STEP_M
    elevation_smoothing_m: float = ELEVATION_SMOOTHING_M
    elevation_median_points: int = ELEVATION_MEDIAN_POINTS
    min_points: int = MIN_POINTS
    flat: bool = False

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "flat":
                if not isinstance(value, bool):
                    raise InputError(f"must be true or false, got {value!r}", field=f.name)
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"must be a finite number, got {value!r}", field=f.name)
            if f.name in ("elevation_median_points", "min_points") and value != int(value):
                raise InputError(f"must be a whole number, got {value!r}", field=f.name)
            if value < 0 or (value == 0 and f.name not in ("standstill_speed_mps", "standstill_move_m",
                                                              "spike_tolerance_m")):
                raise InputError(f"must be > 0, got {value!r}", field=f.name)
        if self.min_points < 3:
            raise InputError(f"must be at least 3, got {self.min_points}", field="min_points")

    @classmethod
    def from_mapping(cls, values: dict) -> GpxFilter:
        """Settings from ``{name: value}``; an unknown name is an InputError listing the known ones."""
        known = [f.name for f in dataclasses.fields(cls)]
        for key in values:
            if key not in known:
                raise InputError(f"unknown filter setting; known: {', '.join(known)}", field=str(key))
        return cls(**values)

    def as_dict(self) -> dict:
        """The settings as ``{name: value}``."""
        return dataclasses.asdict(self)


# WGS84 ellipsoid
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def longest_increasing(values: np.ndarray) -> np.ndarray:
    """Boolean mask of a longest strictly increasing subsequence of `values` (O(n log n)).

    Ties between equally long subsequences go to the one that keeps earlier values.
    """
    tails: list[float] = []          # smallest tail value of an increasing run of each length
    tail_idx: list[int] = []
    prev = np.full(values.size, -1, dtype=np.int64)
    for i, x in enumerate(values.tolist()):
        k = bisect.bisect_left(tails, x)
        if k == len(tails):
            tails.append(x)
            tail_idx.append(i)
        else:
            tails[k] = x
            tail_idx[k] = i
        prev[i] = tail_idx[k - 1] if k > 0 else -1
    keep = np.zeros(values.size, dtype=bool)
    i = tail_idx[-1] if tail_idx else -1
    while i >= 0:
        keep[i] = True
        i = prev[i]
    return keep


def unique_times(t: np.ndarray, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """Indices of the timed points, one per timestamp: a repeated time whose points are all at one place
    keeps the first; one whose points differ keeps none (which of them is right cannot be told)."""
    idx = np.flatnonzero(np.isfinite(t))
    order = idx[np.argsort(t[idx], kind="stable")]
    _, first, count = np.unique(t[order], return_index=True, return_counts=True)
    keep = np.zeros(t.size, dtype=bool)
    for f, c in zip(first, count):
        group = order[f:f + c]
        if c == 1 or (np.all(lat[group] == lat[group[0]]) and np.all(lon[group] == lon[group[0]])):
            keep[group.min()] = True
    return np.flatnonzero(keep)


def ecef_m(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Earth-centred Cartesian coordinates of points on the WGS84 ellipsoid (height 0) [m], shape (n, 3)."""
    lat = np.radians(lat_deg)
    lon = np.radians(lon_deg)
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    return np.column_stack((n * np.cos(lat) * np.cos(lon), n * np.cos(lat) * np.sin(lon),
                            n * (1.0 - WGS84_E2) * np.sin(lat)))


def path_length_m(lat_deg, lon_deg) -> float:
    """Length of the polyline through the points on the WGS84 ellipsoid [m] (sum of chords, see module doc)."""
    xyz = ecef_m(np.asarray(lat_deg, float), np.asarray(lon_deg, float))
    return float(np.sum(np.linalg.norm(np.diff(xyz, axis=0), axis=1)))


# ---------------------------------------------------------------------------
# Filtering
# ---------------------------------------------------------------------------

def drop_spikes(t: np.ndarray, xyz: np.ndarray, s: GpxFilter, min_points: int) -> np.ndarray:
    """Mask of the points kept after removing position spikes (see the module docstring, step 3)."""
    keep = np.ones(t.size, dtype=bool)
    for _ in range(t.size):
        idx = np.flatnonzero(keep)
        if idx.size < max(3, min_points):
            break
        tk, pk = t[idx], xyz[idx]
        t1, t2 = tk[1:-1] - tk[:-2], tk[2:] - tk[1:-1]
        w = (t1 / (t1 + t2))[:, None]
        dev = np.linalg.norm(pk[1:-1] - (pk[:-2] + w * (pk[2:] - pk[:-2])), axis=1)
        ratio = np.concatenate(([0.0], dev / (s.spike_tolerance_m + s.max_accel_mps2 * t1 * t2 / 2), [0.0]))
        end_speed = np.linalg.norm(pk[[1, -1]] - pk[[0, -2]], axis=1) / np.array([tk[1] - tk[0], tk[-1] - tk[-2]])
        ratio[[0, -1]] = end_speed / s.max_speed_mps
        bad = ratio > 1.0
        if not np.any(bad):
            break
        # drop local maxima only: a spike also displaces its neighbours' interpolation
        left = np.concatenate(([0.0], ratio[:-1]))
        right = np.concatenate((ratio[1:], [0.0]))
        worst = bad & (ratio >= left) & (ratio >= right)
        keep[idx[worst]] = False
    return keep


def standstill(v_mps: np.ndarray, s: GpxFilter) -> np.ndarray:
    """`v_mps` with the standstills set to 0 (module docstring, step 5).

    Below ``standstill_speed_mps`` the car stands; a run of samples at or above it that covers
    less than ``standstill_move_m`` (its speeds integrated over the run and one step either side)
    is drift of the fix around a standing car, and is set to 0 too.
    """
    v = np.where(v_mps < s.standstill_speed_mps, 0.0, v_mps)
    moving = np.concatenate(([False], v > 0, [False]))
    edges = np.flatnonzero(np.diff(moving.astype(np.int8)))
    for a, b in zip(edges[::2], edges[1::2]):
        if np.sum(v[a:b]) * GRID_STEP_S < s.standstill_move_m:
            v[a:b] = 0.0
    return v


def odd_window(length: float, step: float, n: int) -> int:
    """An odd Savitzky-Golay window of about `length` / `step` samples, at least 3, at most n (odd)."""
    w = max(3, round(length / step) | 1)
    if w > n:
        w = n if n % 2 else n - 1
    return w


def slope_along(s_grid_m: np.ndarray, s_pts_m: np.ndarray, ele_pts_m: np.ndarray, s: GpxFilter) -> np.ndarray:
    """dh/dx [-] at the distances `s_grid_m` from the point elevations (module docstring, step 6)."""
    total = float(s_grid_m[-1])
    n_bins = int(total // s.elevation_step_m)
    if n_bins < 3:
        return np.zeros_like(s_grid_m)
    k = int(s.elevation_median_points)
    if k > 1 and ele_pts_m.size >= k:
        pad = np.pad(ele_pts_m, (k // 2, k - 1 - k // 2), mode="edge")
        ele_pts_m = np.median(np.lib.stride_tricks.sliding_window_view(pad, k), axis=1)
    step = total / n_bins
    b = np.clip((s_pts_m / step).astype(np.int64), 0, n_bins - 1)
    count = np.bincount(b, minlength=n_bins)
    mean = np.bincount(b, weights=ele_pts_m, minlength=n_bins) / np.maximum(count, 1)
    centres = (np.arange(n_bins) + 0.5) * step
    filled = count > 0
    profile = np.interp(centres, centres[filled], mean[filled])
    w = odd_window(s.elevation_smoothing_m, step, n_bins)
    if w < 3:
        return np.zeros_like(s_grid_m)
    slope = savgol_filter(profile, w, min(2, w - 1), deriv=1, delta=step, mode="interp")
    return np.interp(s_grid_m, centres, slope)
