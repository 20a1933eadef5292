"""Synthetic GPX tracks driven from a known cycle, for the tests of emsbench.cycles.gpx.

The positions are laid along a curved path by integrating the WGS84 metric
(meridian radius M and prime-vertical radius N at each latitude) in small
steps, a method independent of the Earth-centred chords the reader uses.
The road's grade is a known function of the distance along it; the track's
horizontal steps are the road steps times cos(grade), and its elevation the
integral of the grade over the horizontal distance.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

import numpy as np

A_M = 6378137.0
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)
T0 = dt.datetime(2026, 5, 4, 7, 30, 0, tzinfo=dt.UTC)
PATH_STEP_M = 0.5          # integration step of the path [m]


def grade_profile(s_m: np.ndarray, amplitude: float = 0.04, wavelength_m: float = 2500.0) -> np.ndarray:
    """The test roads' slope dh/dx [-] at road distance `s_m`: two sines, up to about 5.6 %."""
    s = np.asarray(s_m, float)
    return amplitude * np.sin(2 * math.pi * s / wavelength_m) + 0.4 * amplitude * np.sin(
        2 * math.pi * s / (0.37 * wavelength_m) + 1.0)


@dataclass
class Road:
    """A road laid on the ellipsoid: lat/lon/elevation at road distances `s_m` (every PATH_STEP_M)."""

    s_m: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    ele_m: np.ndarray

    def at(self, s_m):
        s = np.clip(np.asarray(s_m, float), 0.0, self.s_m[-1])
        return (np.interp(s, self.s_m, self.lat_deg), np.interp(s, self.s_m, self.lon_deg),
                np.interp(s, self.s_m, self.ele_m))


def lay_road(length_m: float, *, speed_at=None, lat0_deg: float = 57.7, lon0_deg: float = 11.9,
             radius_m: float = 120.0, lateral_accel_mps2: float = 3.0, bend_length_m: float = 900.0,
             grade=grade_profile, ele0_m: float = 50.0) -> Road:
    """A winding road: curvature sin(2 pi s / bend_length) / R, heading integrated from 30 deg.

    R is `radius_m`, or larger where the car drives fast: at least v^2 / `lateral_accel_mps2`, with
    v = `speed_at(s)` [m/s] (a road a car can drive at the cycle's speeds).
    """
    n = math.ceil(length_m / PATH_STEP_M) + 2
    s = np.arange(n) * PATH_STEP_M
    mid = s[:-1] + PATH_STEP_M / 2
    slope = grade(mid)
    dx = PATH_STEP_M / np.sqrt(1.0 + slope ** 2)           # horizontal length of each road step
    radius = np.full(mid.size, radius_m)
    if speed_at is not None:
        radius = np.maximum(radius, np.asarray(speed_at(mid)) ** 2 / lateral_accel_mps2)
    heading = math.radians(30.0) + np.concatenate(
        ([0.0], np.cumsum(np.sin(2 * math.pi * mid / bend_length_m) / radius * PATH_STEP_M)))
    head_mid = (heading[:-1] + heading[1:]) / 2
    lat = np.empty(n)
    lon = np.empty(n)
    lat[0], lon[0] = math.radians(lat0_deg), math.radians(lon0_deg)
    north, east = dx * np.cos(head_mid), dx * np.sin(head_mid)
    for k in range(n - 1):  # midpoint rule on the ellipsoid's metric
        phi = lat[k] + 0.5 * north[k] / _m(lat[k])
        lat[k + 1] = lat[k] + north[k] / _m(phi)
        lon[k + 1] = lon[k] + east[k] / (_n(phi) * math.cos(phi))
    ele = ele0_m + np.concatenate(([0.0], np.cumsum(slope * dx)))
    return Road(s, np.degrees(lat), np.degrees(lon), ele)


def _m(phi: float) -> float:
    return A_M * (1 - E2) / (1 - E2 * math.sin(phi) ** 2) ** 1.5


def _n(phi: float) -> float:
    return A_M / math.sqrt(1 - E2 * math.sin(phi) ** 2)


def distance_at(time_s: np.ndarray, speed_mps: np.ndarray, t_query_s: np.ndarray) -> np.ndarray:
    """Road distance [m] at `t_query_s` for the speed linearly interpolated between the cycle's samples."""
    t = np.asarray(time_s, float)
    v = np.asarray(speed_mps, float)
    s_k = np.concatenate(([0.0], np.cumsum(np.diff(t) * (v[1:] + v[:-1]) / 2)))
    q = np.clip(np.asarray(t_query_s, float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, q, side="right") - 1, 0, t.size - 2)
    tau = q - t[k]
    acc = (v[k + 1] - v[k]) / (t[k + 1] - t[k])
    return s_k[k] + v[k] * tau + acc * tau ** 2 / 2


def speed_along(time_s: np.ndarray, speed_mps: np.ndarray):
    """The function road distance [m] -> speed [m/s] of a cycle (highest speed where it stands)."""
    s_k = distance_at(time_s, speed_mps, time_s)
    s_u, first = np.unique(s_k, return_index=True)
    v_max = np.maximum.reduceat(np.asarray(speed_mps, float), first)
    return lambda s: np.interp(s, s_u, v_max)


def ar1(rng: np.random.Generator, t_s: np.ndarray, sigma: float, tau_s: float) -> np.ndarray:
    """Correlated noise (Ornstein-Uhlenbeck) of standard deviation `sigma` and time constant `tau_s`."""
    out = np.empty(t_s.size)
    out[0] = rng.normal(0, sigma)
    for k in range(1, t_s.size):
        rho = math.exp(-(t_s[k] - t_s[k - 1]) / tau_s)
        out[k] = rho * out[k - 1] + math.sqrt(1 - rho ** 2) * rng.normal(0, sigma)
    return out


def add_position_noise(lat_deg, lon_deg, east_m, north_m):
    """Shift points by `east_m`/`north_m` metres (local radii; exact enough for offsets of metres)."""
    phi = np.radians(lat_deg)
    m = A_M * (1 - E2) / (1 - E2 * np.sin(phi) ** 2) ** 1.5
    n = A_M / np.sqrt(1 - E2 * np.sin(phi) ** 2)
    return lat_deg + np.degrees(north_m / m), lon_deg + np.degrees(east_m / (n * np.cos(phi)))


def gpx_text(t_s, lat_deg, lon_deg, ele_m=None, *, with_time=True) -> str:
    """A GPX 1.1 document with one track segment of these points (times after T0)."""
    rows = []
    for k in range(len(lat_deg)):
        inner = ""
        if ele_m is not None and ele_m[k] is not None and np.isfinite(ele_m[k]):
            inner += f"<ele>{ele_m[k]:.2f}</ele>"
        if with_time and t_s[k] is not None and np.isfinite(t_s[k]):
            stamp = (T0 + dt.timedelta(seconds=float(t_s[k]))).isoformat(timespec="milliseconds")
            inner += f"<time>{stamp.replace('+00:00', 'Z')}</time>"
        rows.append(f'   <trkpt lat="{lat_deg[k]:.9f}" lon="{lon_deg[k]:.9f}">{inner}</trkpt>')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<gpx version="1.1" creator="emsbench tests" xmlns="http://www.topografix.com/GPX/1/1">\n'
            ' <trk><name>synthetic</name><trkseg>\n' + "\n".join(rows) + '\n </trkseg></trk>\n</gpx>\n')
