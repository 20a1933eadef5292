"""An imperfect preview of a route: what a navigation system predicts, not what is driven.

:func:`preview_grid` turns the quasistatic grid of the route actually driven
into the one a predictive controller plans on.  The preview keeps the
driven route's clock (interval k of the preview predicts interval k of the
drive) and differs from it by

- a traffic factor on the speeds (0.9: the preview expects the traffic 10 %
  slower than it is driven);
- a time shift [s] (positive: the preview expects every event, a stop, an
  acceleration, that much later than it happens; the ends are held);
- noise on the speed trace [km/h] and on the grade [% grade]: white
  Gaussian noise smoothed by a Gaussian kernel whose standard deviation in
  time is ``noise_smoothing_s``, scaled to the stated standard deviation
  (a smooth, stationary error: a prediction is wrong by a few km/h for a
  while, not from one second to the next, which would turn into an
  acceleration noise no navigation system predicts); the speed noise acts
  only where the preview moves, so a predicted stop stays a stop, and the
  speed is clipped at zero.

The noise comes from ``numpy.random.default_rng(seed)``, so a preview is
reproducible from its seed.  A prescribed gear follows the time shift.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from emsbench.cycles.resample import QuasiStaticGrid


def smooth_noise(rng: np.random.Generator, n: int, dt_s: float, smoothing_s: float) -> np.ndarray:
    """``n`` samples, ``dt_s`` apart, of stationary Gaussian noise with unit variance, smoothed in time.

    White standard-normal noise convolved with a Gaussian kernel of standard
    deviation ``smoothing_s`` [s] (cut at 4 of them), normalised so that the
    result has unit variance; its autocorrelation at lag tau is
    exp(-tau^2 / (4 smoothing_s^2)).  ``smoothing_s`` = 0 gives white noise.
    """
    if smoothing_s <= 0 or n == 0:
        return rng.standard_normal(n)
    half = max(1, math.ceil(4.0 * smoothing_s / dt_s))
    t = np.arange(-half, half + 1) * dt_s
    kernel = np.exp(-0.5 * (t / smoothing_s) ** 2)
    kernel /= math.sqrt(float(np.sum(kernel ** 2)))
    return np.convolve(rng.standard_normal(n + 2 * half), kernel, mode="valid")


def preview_grid(grid: QuasiStaticGrid, *, traffic_factor: float = 1.0, time_shift_s: float = 0.0,
                 speed_noise_kmh: float = 0.0, grade_noise_pct: float = 0.0, noise_smoothing_s: float = 5.0,
                 seed: int = 0) -> QuasiStaticGrid:
    """The preview of ``grid`` (see the module docstring), on the same time intervals.

    Parameters
    ----------
    grid
        Quasistatic grid of the route driven.
    traffic_factor
        Factor on every previewed speed [-].
    time_shift_s
        Delay of the preview against the route [s] (negative: events expected early).
    speed_noise_kmh
        Standard deviation of the speed noise at the interval boundaries [km/h].
    grade_noise_pct
        Standard deviation of the grade noise at the interval midpoints [% grade, 100 tan(angle)].
    noise_smoothing_s
        Standard deviation in time of the kernel that smooths both noises [s] (0: white).
    seed
        Seed of the noise.

    Returns
    -------
    QuasiStaticGrid
        The previewed grid: boundary speeds, interval means, accelerations and grade recomputed.
    """
    dt = float(grid.dt_s)
    n = grid.n_intervals
    v_b = np.append(np.asarray(grid.speed_start_mps, dtype=float), float(grid.speed_end_mps[-1]))
    t_b = np.arange(n + 1) * dt
    t_mid = (np.arange(n) + 0.5) * dt
    grade = np.asarray(grid.grade_rad, dtype=float)
    gear = None if grid.gear is None else np.asarray(grid.gear)
    if time_shift_s:
        v_b = np.interp(t_b - time_shift_s, t_b, v_b)  # np.interp holds the end values
        grade = np.interp(t_mid - time_shift_s, t_mid, grade)
        if gear is not None:
            src = np.clip(np.round((t_b[:-1] - time_shift_s) / dt).astype(np.int64), 0, n - 1)
            gear = gear[src]
    v_b = v_b * float(traffic_factor)
    rng = np.random.default_rng(seed)
    speed_noise = smooth_noise(rng, n + 1, dt, noise_smoothing_s)
    grade_noise = smooth_noise(rng, n, dt, noise_smoothing_s)
    if speed_noise_kmh:
        v_b = np.where(v_b > 0, np.maximum(v_b + speed_noise * (speed_noise_kmh / 3.6), 0.0), v_b)
    if grade_noise_pct:
        grade = np.arctan(np.tan(grade) + grade_noise * (grade_noise_pct / 100.0))
    v0, v1 = v_b[:-1], v_b[1:]
    return dataclasses.replace(grid, name=f"{grid.name} (preview)", speed_start_mps=v0, speed_end_mps=v1,
                               speed_mps=0.5 * (v0 + v1), accel_mps2=(v1 - v0) / dt, grade_rad=grade,
                               gear=None if gear is None else gear.copy())
