"""What a learned policy sees and how its action becomes a control: the environment's and the ``policy``
strategy's one definition (numpy only).

The observation (:func:`observation_names`) is, at the start of each interval: the interval's mean speed
[m/s], its acceleration [m/s^2] and grade [-], the SoC [-] and its distance above the scenario's final
target [-], the time [s] and the distance [m] to the route's end, the previous interval's mode (one-hot over
the vehicle's modes) and, with a preview, the speeds [m/s] every ``preview_step_s`` over the next
``preview_s`` seconds (the last speed repeated beyond the route's end).

The actions (:data:`ACTIONS`):

- ``discrete``: one integer ``mode * K + k``, candidate ``k`` of ``mode`` in the split table;
- ``continuous``: two numbers in [0, 1]: the first picks one of the modes that can drive the interval
  (in mode order, ``floor(a0 n)``, the last at 1), the second one of that mode's accepted candidates
  ordered from the most charging to the most discharging (``round(a1 (n - 1))``);
- ``costate``: an index into a list of costates; the candidate with the least H dt at that costate
  (:meth:`emsbench.gym.episode.Episode.ecms_choice`).
"""

from __future__ import annotations

import numpy as np

from emsbench.problem import Problem

#: the action interfaces
ACTIONS = ("discrete", "continuous", "costate")

#: the route's part of the observation, per interval
ROUTE_FEATURES = ("speed_mps", "accel_mps2", "grade", "soc", "soc_error", "time_to_go_s", "distance_to_go_m")


def observation_names(problem: Problem, preview_s: float = 0.0, preview_step_s: float = 1.0) -> list[str]:
    """The observation's entries, in order (``mode_<name>`` one per mode, ``preview_speed_<t>s_mps``)."""
    modes = [f"mode_{k}" for k in range(problem.n_modes)]
    return [*ROUTE_FEATURES, *modes, *(f"preview_speed_{t:g}s_mps" for t in _preview_times(preview_s, preview_step_s))]


#: the bounds of the route's entries (physical bounds no route reaches; the SoC's are its own)
_ROUTE_BOUNDS = ((0.0, 100.0), (-50.0, 50.0), (-1.0, 1.0), (0.0, 1.0), (-1.0, 1.0), (0.0, 1e7), (0.0, 1e9))


def observation_bounds(problem: Problem, preview_s: float = 0.0, preview_step_s: float = 1.0):
    """(low, high) of the observation's entries (float32): the route's physical bounds, 0 and 1 for the
    mode, the speed's for the preview."""
    n_prev = _preview_times(preview_s, preview_step_s).size
    rows = [*_ROUTE_BOUNDS, *((0.0, 1.0),) * problem.n_modes, *((0.0, 100.0),) * n_prev]
    low, high = (np.array(col, dtype=np.float32) for col in zip(*rows, strict=True))
    return low, high


def _preview_times(preview_s: float, step_s: float) -> np.ndarray:
    n = int(np.floor(preview_s / step_s + 1e-9)) if preview_s > 0 else 0
    return step_s * np.arange(1, n + 1)


def route_features(problem: Problem, preview_s: float = 0.0, preview_step_s: float = 1.0) -> np.ndarray:
    """(N, F) the observation's route entries per interval; the SoC's two and the time and distance to go are
    left 0 (:func:`observation` sets them: they depend on the drive's SoC and its end)."""
    g = problem.grid
    n = problem.n_intervals
    zeros = np.zeros(n)
    base = np.column_stack([g.speed_mps, g.accel_mps2, np.tan(g.grade_rad), zeros, zeros, zeros, zeros])
    times = _preview_times(preview_s, preview_step_s)
    if not times.size:
        return np.ascontiguousarray(base)
    ahead = np.clip(np.arange(n)[:, None] + np.rint(times / problem.dt_s).astype(int)[None, :], 0, n - 1)
    return np.ascontiguousarray(np.hstack([base, g.speed_mps[ahead]]))


def observation(episode, features: np.ndarray) -> np.ndarray:
    """The observation (float32) at the episode's current interval (its last one's route once it is done):
    the time and the distance to go are to the drive's end (:attr:`Episode.stop`)."""
    p = episode.problem
    i = min(episode.interval, episode.stop - 1)
    n_route = len(ROUTE_FEATURES)
    out = np.zeros(features.shape[1] + p.n_modes, dtype=np.float32)
    out[:n_route] = features[i, :n_route]
    out[3] = episode.soc
    out[4] = episode.soc - p.scenario.soc_final
    out[5] = (episode.stop - episode.interval) * p.dt_s
    out[6] = episode.distance_m[episode.stop] - episode.distance_m[min(episode.interval, episode.stop)]
    out[n_route + episode.prev_mode] = 1.0
    out[n_route + p.n_modes:] = features[i, n_route:]
    return out


def continuous_choice(episode, action) -> tuple[int, int]:
    """The (mode, candidate) of a ``continuous`` action (two numbers in [0, 1], the module's rule)."""
    modes = np.flatnonzero(episode.accepted.any(axis=1))
    if not modes.size:
        raise episode.dead_end()
    m = int(modes[min(int(np.floor(float(action[0]) * modes.size)), modes.size - 1)])
    ks = np.flatnonzero(episode.accepted[m])
    order = ks[np.argsort(episode.charge_as[m, ks], kind="stable")]
    return m, int(order[int(np.rint(float(action[1]) * (order.size - 1)))])


def repaired_choice(episode, mode: int, k: int) -> tuple[int, int]:
    """The accepted candidate nearest to (mode, k): the same mode's nearest candidate by index, or, where the mode
    has none, the accepted candidate with the least fuel (the ``repair`` mode of invalid actions)."""
    acc = episode.accepted
    if 0 <= mode < acc.shape[0] and acc[mode].any():
        ks = np.flatnonzero(acc[mode])
        return mode, int(ks[np.argmin(np.abs(ks - k))])
    if not acc.any():
        raise episode.dead_end()
    flat = int(np.argmin(np.where(acc, episode.fuel_g, np.inf)))
    return divmod(flat, acc.shape[1])


def choice(episode, kind: str, action, costates=None, invalid_action: str = "raise") -> tuple[int, int, bool]:
    """The (mode, candidate) an action of interface ``kind`` means now, and whether it was repaired.

    ``action`` must lie in the interface's space (ValueError otherwise): an integer in [0, M K) for
    ``discrete``, two numbers in [0, 1] for ``continuous``, an index into ``costates`` for ``costate``.  A
    discrete action the judge would refuse raises ValueError with ``invalid_action="raise"``, and is
    replaced by :func:`repaired_choice` with ``"repair"``.
    """
    ep = episode
    n_m, n_k = ep.accepted.shape
    if kind == "continuous":
        a = np.asarray(action, dtype=float)
        if a.shape != (2,) or not np.all((a >= 0.0) & (a <= 1.0)):
            raise ValueError(f"action {action!r} is outside the continuous action space: two numbers in [0, 1]")
        return (*continuous_choice(ep, a), False)
    index = _integer(action)
    limit = n_m * n_k if kind == "discrete" else len(costates)
    if index is None or not 0 <= index < limit:
        raise ValueError(f"action {action!r} is outside the {kind} action space: an integer in [0, {limit})")
    if kind == "costate":
        return (*ep.ecms_choice(float(costates[index])), False)
    mode, k = divmod(index, n_k)
    if ep.accepted[mode, k]:
        return mode, k, False
    if invalid_action == "raise":
        raise ValueError(f"action {index} (mode {mode}, candidate {k}) is masked in interval {ep.interval}: the "
                         "judge would refuse it (info['action_mask']; invalid_action='repair' repairs it)")
    return (*repaired_choice(ep, mode, k), True)


def _integer(action) -> int | None:
    """An action's integer (a Python or numpy integer, or a 0-d or one-element integer array), else None."""
    a = np.asarray(action)
    if a.size != 1 or a.dtype.kind not in "iu":
        return None
    return int(a.reshape(()))
