"""Recorded routes: a GPX track (timestamps, positions, elevation) turned into a drive cycle.

The XML is read with gpxpy; everything after that is numpy/scipy:

1. **Time.** Points without a timestamp are dropped.  Of the rest, the
   longest run with strictly increasing time is kept (a longest increasing
   subsequence), so a repeated timestamp keeps one of its points and a
   timestamp that jumps back (or far ahead) drops the one point out of line,
   not the rest of the track.
2. **Distance.** Positions go to Earth-centred Cartesian coordinates on the
   WGS84 ellipsoid (height 0).  The straight chord between two points on the
   ellipsoid is shorter than the geodesic between them by less than
   d^3 / (24 R^2): 3e-12 m for a 40 m step, 2.5e-6 m for a 1 km gap, 1e-7 of
   the distance for a 10 km gap.  So the distances are geodesic on WGS84 to
   far better than the GPS measures them.  (gpxpy's own distances, on a
   sphere of the equatorial radius, are off by up to 0.7 %, by 0.05-0.25 % at
   58 deg N depending on the heading: the tolerance of a fuel comparison.)
3. **Spikes.** A point is a spike when it lies further from the straight
   interpolation between its neighbours than a vehicle could move:
   ``spike_tolerance_m`` plus ``max_accel_mps2 * t1 * t2 / 2`` (the largest
   deviation of any path whose acceleration, lateral included, stays within
   the limit; t1, t2 the time steps to its neighbours).  The worst spikes are
   dropped first, and the test is repeated until none is left.  An end point
   that would need more than ``max_speed_mps`` to reach its neighbour is
   dropped too.
4. **Missing points.** The positions are interpolated linearly in time onto
   the cycle's 1 s grid; a gap longer than ``max_gap_s`` between two kept
   points is refused (a logger paused while the car drove on).
5. **Speed.** A Savitzky-Golay filter (quadratic, ``position_window_s``)
   gives the velocity vector at each second; its length is the horizontal
   speed.  Below ``standstill_speed_mps`` the car stands (GPS drift while
   parked would otherwise count as creeping).
6. **Grade.** Elevations (spikes removed by a running median over
   ``elevation_median_points`` points) are averaged into bins of
   ``elevation_step_m`` along the distance driven, so standing still
   averages the jitter instead of making a slope; a Savitzky-Golay filter
   over ``elevation_smoothing_m`` of distance gives the slope dh/dx, the
   grade angle is atan(dh/dx).  The speed along the road is the horizontal
   speed times sqrt(1 + (dh/dx)^2).

A track without elevation is an error, unless ``flat=True`` (``emsbench
cycles import --flat``) says on purpose that it is to be driven flat: a
hilly route read as flat gives plausible but wrong fuel figures.
"""

from __future__ import annotations

import datetime as dt
import math
import pathlib
import re
from dataclasses import dataclass
from os import PathLike

import gpxpy
import gpxpy.gpx
import numpy as np
from scipy.interpolate import Akima1DInterpolator
from scipy.signal import savgol_filter

from emsbench.cycles.cycle import Cycle, read_text
from emsbench.cycles.track import (
    GRID_STEP_S,
    POSITION_POLYORDER,
    GpxFilter,
    drop_spikes,
    ecef_m,
    longest_increasing,
    odd_window,
    slope_along,
    standstill,
    unique_times,
)
from emsbench.errors import InputError

_TRKPT = re.compile(r"<(?:[A-Za-z_][\w.-]*:)?trkpt\b")


@dataclass(frozen=True, eq=False)
class GpxImport:
    """A GPX track read into a cycle, with what the filter did.

    Attributes
    ----------
    cycle
        The drive cycle on a 1 s grid (speed along the road, grade angle).
    settings
        The filter settings used.
    points_read
        Track points in the file.
    dropped_without_time, dropped_time_order, dropped_spikes
        Points dropped: no timestamp; a repeated or out-of-order timestamp; a position spike.
    points_without_elevation
        Kept points without an elevation (bridged in the profile).
    longest_gap_s
        Longest time between two kept points [s].
    """

    cycle: Cycle
    settings: GpxFilter
    points_read: int
    dropped_without_time: int
    dropped_time_order: int
    dropped_spikes: int
    points_without_elevation: int
    longest_gap_s: float

    def summary(self) -> str:
        """One line: points read, dropped and why, the longest gap, the distance."""
        kept = self.points_read - self.dropped_without_time - self.dropped_time_order - self.dropped_spikes
        return (f"{self.points_read} points, {kept} kept (dropped: {self.dropped_without_time} without time, "
                f"{self.dropped_time_order} repeated or out-of-order time, {self.dropped_spikes} position "
                f"spikes; {self.points_without_elevation} without elevation), longest gap "
                f"{self.longest_gap_s:g} s, {self.cycle.distance_m / 1000:.3f} km in {self.cycle.duration_s:g} s")


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------

def _point_lines(text: str, n_points: int) -> list[int | None]:
    """1-based line of each ``<trkpt`` in document order (gpxpy's order); None where they do not tally."""
    starts = [m.start() for m in _TRKPT.finditer(text)]
    if len(starts) != n_points:
        return [None] * n_points
    lines, line, at = [], 1, 0
    for pos in starts:
        line += text.count("\n", at, pos)
        lines.append(line)
        at = pos
    return lines


def _parse(path: pathlib.Path, src: str) -> tuple[list, list[int | None]]:
    text = read_text(path, src, "GPX file")
    try:
        gpx = gpxpy.parse(text)
    except gpxpy.gpx.GPXXMLSyntaxException as exc:
        detail = str(exc).removeprefix("Error parsing XML: ")
        m = re.search(r"line (\d+)", detail)
        raise InputError(f"not readable as XML: {detail}", source=src,
                         line=int(m.group(1)) if m else None) from None
    except (gpxpy.gpx.GPXException, ValueError) as exc:
        raise InputError(f"not a valid GPX file: {exc}", source=src) from None
    points = [p for trk in gpx.tracks for seg in trk.segments for p in seg.points]
    if not points:
        what = " (it has only route points or waypoints, which carry no driving times)" \
            if gpx.routes or gpx.waypoints else ""
        raise InputError(f"no track points (<trkpt>){what}", source=src)
    return points, _point_lines(text, len(points))


def _utc(t: dt.datetime) -> dt.datetime:
    """`t` with a zone; GPX times are UTC, so a time without one is read as UTC."""
    return t.replace(tzinfo=dt.UTC) if t.tzinfo is None else t


def track_to_cycle(time_s: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray, ele_m: np.ndarray, *,
                   name: str, source: str, lines: list[int | None] | None = None,
                   settings: GpxFilter | None = None) -> GpxImport:
    """Filter a recorded track and resample it onto a 1 s drive cycle (the module docstring's steps).

    Parameters
    ----------
    time_s
        Timestamp of each point [s] (any origin), NaN where a point has none.
    lat_deg, lon_deg
        WGS84 latitude and longitude [deg].
    ele_m
        Elevation [m], NaN where a point has none.
    name, source
        Name and source of the resulting cycle (`source` also names the file in errors).
    lines
        Source line of each point, for error messages.
    settings
        Filter settings (default :class:`GpxFilter`).

    Returns
    -------
    GpxImport

    Raises
    ------
    InputError
        For a track without time, without elevation (unless ``settings.flat``), with fewer than
        ``settings.min_points`` usable points, positions out of range, or a gap longer than
        ``settings.max_gap_s``.
    """
    s = GpxFilter() if settings is None else settings
    t_all = np.asarray(time_s, float)
    lat_all, lon_all = np.asarray(lat_deg, float), np.asarray(lon_deg, float)
    ele_all = np.asarray(ele_m, float)
    lines = [None] * t_all.size if lines is None else list(lines)
    _check_track(t_all, lat_all, lon_all, ele_all, s, source, lines)
    kept, xyz, counts = _usable_points(t_all, lat_all, lon_all, s, source)
    t = t_all[kept] - t_all[kept[0]]
    gaps = np.diff(t)
    j = int(np.argmax(gaps))
    if gaps[j] > s.max_gap_s:
        where = f" (lines {lines[kept[j]]} and {lines[kept[j + 1]]})" if lines[kept[j]] else ""
        raise InputError(f"{gaps[j]:g} s without a point between points {kept[j] + 1} and {kept[j + 1] + 1}"
                         f"{where}, more than max_gap_s = {s.max_gap_s:g} s", source=source,
                         line=lines[kept[j]])
    n = math.floor(t[-1] / GRID_STEP_S + 1e-9) + 1
    if n < 3:
        raise InputError(f"the track lasts only {t[-1]:g} s", source=source)
    grid = np.arange(n) * GRID_STEP_S
    v_h = _horizontal_speed(t, xyz, grid, s)
    ele_kept = ele_all[kept]
    has_ele = np.isfinite(ele_kept)
    if not s.flat and has_ele.sum() < 2:
        raise InputError(f"only {int(has_ele.sum())} of the {kept.size} usable points have an elevation, so the "
                         "grade is unknown; import the track with `--flat` to drive it flat on purpose",
                         source=source)
    if s.flat:
        slope = np.zeros(n)
    else:
        s_grid = np.concatenate(([0.0], np.cumsum((v_h[1:] + v_h[:-1]) / 2 * GRID_STEP_S)))
        s_pts = np.interp(t[has_ele], grid, s_grid)
        slope = slope_along(s_grid, s_pts, ele_kept[has_ele], s)
    cycle = Cycle(name=name, time_s=grid, speed_mps=v_h * np.sqrt(1.0 + slope ** 2),
                  grade_rad=np.arctan(slope), source=source)
    return GpxImport(cycle=cycle, settings=s, points_read=int(t_all.size), **counts,
                     points_without_elevation=0 if s.flat else int((~has_ele).sum()),
                     longest_gap_s=float(gaps[j]))


def _check_track(t_all: np.ndarray, lat_all: np.ndarray, lon_all: np.ndarray, ele_all: np.ndarray, s: GpxFilter,
                 source: str, lines: list[int | None]) -> None:
    """Refuse positions out of range, a track without time, or without elevation unless it is driven flat."""
    bad_pos = ~(np.isfinite(lat_all) & np.isfinite(lon_all) & (np.abs(lat_all) <= 90) & (np.abs(lon_all) <= 180))
    if np.any(bad_pos):
        k = int(np.argmax(bad_pos))
        raise InputError(f"point {k + 1}: latitude {lat_all[k]:g} / longitude {lon_all[k]:g} out of range",
                         source=source, line=lines[k])
    if not np.any(np.isfinite(t_all)):
        raise InputError("the track has no timestamps (<time> in its points): speeds cannot be derived",
                         source=source)
    if not s.flat and not np.any(np.isfinite(ele_all)):
        raise InputError("the track has no elevation (<ele> in its points), so its grade is unknown; "
                         "import it with `emsbench cycles import TRACK.gpx --flat -o route.csv` to drive it "
                         "flat on purpose", source=source)


def _usable_points(t_all: np.ndarray, lat_all: np.ndarray, lon_all: np.ndarray, s: GpxFilter,
                   source: str) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Steps 1-3: the kept points' indices, their ECEF positions [m] and the counts of the dropped ones."""
    timed = np.isfinite(t_all)
    idx = unique_times(t_all, lat_all, lon_all)
    order = longest_increasing(t_all[idx])
    idx_ordered = idx[order]
    xyz = ecef_m(lat_all[idx_ordered], lon_all[idx_ordered])
    spike_keep = drop_spikes(t_all[idx_ordered], xyz, s, s.min_points)
    kept = idx_ordered[spike_keep]
    counts = {"dropped_without_time": int((~timed).sum()), "dropped_time_order": int(timed.sum() - idx_ordered.size),
              "dropped_spikes": int((~spike_keep).sum())}
    if kept.size < s.min_points:
        raise InputError(f"too few usable points: {kept.size} of {t_all.size} (at least {s.min_points} with "
                         f"increasing timestamps are needed; {counts['dropped_without_time']} have no time, "
                         f"{counts['dropped_time_order']} a repeated or out-of-order one, "
                         f"{counts['dropped_spikes']} are position spikes)", source=source)
    return kept, xyz[spike_keep], counts


def _horizontal_speed(t: np.ndarray, xyz: np.ndarray, grid: np.ndarray, s: GpxFilter) -> np.ndarray:
    """Steps 4-5: positions on the 1 s grid, their Savitzky-Golay velocity's length, standstills at 0 [m/s]."""
    pos = Akima1DInterpolator(t, xyz, axis=0, method="makima")(grid)
    w = odd_window(s.position_window_s, GRID_STEP_S, grid.size)
    vel = savgol_filter(pos, w, min(POSITION_POLYORDER, w - 1), deriv=1, delta=GRID_STEP_S, axis=0,
                        mode="interp")
    return standstill(np.linalg.norm(vel, axis=1), s)


def import_gpx(path: str | PathLike, name: str | None = None, settings: GpxFilter | None = None) -> GpxImport:
    """Read a GPX file's track points (all tracks and segments, in file order) into a cycle.

    Parameters
    ----------
    path
        The GPX file.
    name
        Cycle name; defaults to the file stem.
    settings
        Filter settings (default :class:`GpxFilter`).

    Returns
    -------
    GpxImport

    Raises
    ------
    InputError
        For a missing or unreadable file, XML that does not parse (with its line), no track points,
        and whatever :func:`track_to_cycle` refuses; each message names the file.
    """
    p = pathlib.Path(path)
    src = str(path)
    points, lines = _parse(p, src)
    timed = [q.time for q in points if q.time is not None]
    t0 = _utc(timed[0]) if timed else None
    t = np.array([np.nan if q.time is None else (_utc(q.time) - t0).total_seconds() for q in points], dtype=float)
    lat = np.array([q.latitude for q in points], dtype=float)
    lon = np.array([q.longitude for q in points], dtype=float)
    ele = np.array([np.nan if q.elevation is None else q.elevation for q in points], dtype=float)
    return track_to_cycle(t, lat, lon, ele, name=p.stem if name is None else name, source=src, lines=lines,
                          settings=settings)


def load_cycle_gpx(path: str | PathLike, name: str | None = None, settings: GpxFilter | None = None) -> Cycle:
    """The drive cycle of a GPX track (:func:`import_gpx` with the default filter); ``source`` is `path`."""
    return import_gpx(path, name=name, settings=settings).cycle
