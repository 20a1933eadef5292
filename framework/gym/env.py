"""The Gymnasium environment on the judge: ``emsbench/PHEV-v0``.

Registered when :mod:`emsbench.gym` is imported (``gymnasium.make("emsbench.gym:emsbench/PHEV-v0")`` imports
it).  Each episode drives one route of the vehicle, interval by interval
(:class:`~emsbench.gym.episode.Episode`); the observation and the action interfaces are
:mod:`emsbench.gym.observe`'s.  The reward of an interval is minus its fuel [g] as the judge charges it
(the transition fuel included); the last interval's adds minus the judge's price of ending off the SoC
target, so an episode's summed reward is minus the judge's ``equivalent_fuel_g`` of the same decisions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from emsbench.errors import InputError
from emsbench.gym import observe
from emsbench.gym.drives import Drives, check_choice, costate_grid


class EmsEnv(gymnasium.Env):
    """Energy management of a hybrid on known routes, charged by the judge.

    Parameters
    ----------
    vehicle
        A vehicle name, YAML path or :class:`~emsbench.vehicle.Vehicle`.
    cycles
        A cycle (name, path or :class:`~emsbench.cycles.Cycle`) or a list of them: each :meth:`reset` drives
        one, drawn uniformly with the environment's seed (``reset(options={"cycle": name})`` picks one).
    scenario
        The SoC of the runs: a mapping of ``soc_initial`` (default 0.5), ``soc_final`` (default: the
        initial, charge sustaining), ``soc_min``, ``soc_max`` (default: the battery's window) and an
        ``objective`` of prices (``fuel_price_per_l``, ``electricity_price_per_kwh``,
        ``battery_price_per_kwh``, as a study's) for ``reward="cost"``.
    reward
        ``"fuel"``: minus each interval's fuel [g], and at the end minus the judge's price of ending off the
        SoC target; ``"cost"``: minus each interval's cost under the objective (its fuel, the chemical energy
        it draws and its capacity loss, priced; the judge's ``total_cost`` summed), no end term.
    action
        ``"discrete"`` (mode x split candidate), ``"continuous"`` (two numbers in [0, 1]) or ``"costate"``
        (an index into ``costates``): :mod:`emsbench.gym.observe`.
    invalid_action
        ``"raise"``: a discrete action the judge would refuse (``info["action_mask"]`` False) raises
        ValueError; ``"repair"``: it is replaced by :func:`~emsbench.gym.observe.repaired_choice` and
        ``info["repaired"]`` says so.  An action outside the action space always raises.
    costates
        The costates of the ``costate`` action (default 21 from 1.5 to 4.5).
    window_s
        ``(shortest, longest)`` [s]: each episode drives a part of its route, its length drawn uniformly
        between the two (at most the route) and its start uniformly along the route, from the scenario's SoC
        with the key off (the judge's :meth:`~emsbench.problem.Problem.segment` of the route); None (default):
        the whole route.
    preview_s, preview_step_s
        The route preview in the observation: the speeds every ``preview_step_s`` over the next ``preview_s``.
    dt_s
        The interval [s].
    split
        The split table's resolution: (engine, ISG, regenerative) torque points (``SplitGridOptions``).
    equivalence_factor
        The costate that prices ending off the SoC target in the last reward (default: the vehicle's, as
        :func:`~emsbench.model.evaluator.evaluate`).
    dead_end_g
        The penalty of an interval no control can drive from the SoC reached, in the reward's unit ([g], or
        the currency of the prices with ``reward="cost"``): the episode ends there.
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, vehicle: Any = "spa_t8", cycles: Any = "udds", *, scenario: Mapping | None = None,
                 action: str = "discrete", invalid_action: str = "raise", reward: str = "fuel",
                 costates: Sequence[float] | None = None, window_s: Sequence[float] | None = None,
                 preview_s: float = 0.0, preview_step_s: float = 1.0, dt_s: float = 1.0,
                 split: Sequence[int] = (41, 41, 41), equivalence_factor: float | None = None,
                 dead_end_g: float = 1000.0, render_mode: str | None = None):
        if render_mode is not None:
            raise InputError(f"no render modes; got {render_mode!r}", field="render_mode")
        self.action_kind = check_choice(action, observe.ACTIONS, "action")
        self.invalid_action = check_choice(invalid_action, ("raise", "repair"), "invalid_action")
        self.reward_kind = check_choice(reward, ("fuel", "cost"), "reward")
        self.drives = Drives(vehicle, cycles, scenario=scenario, dt_s=dt_s, split=split, preview=(preview_s,
                                                                                                   preview_step_s))
        self.costates = costate_grid(costates) if self.action_kind == "costate" else None
        self.dead_end_g = _positive(dead_end_g, "dead_end_g", zero=True)
        self.window_s = _window(window_s)
        self.equivalence_factor = None if equivalence_factor is None else _positive(equivalence_factor,
                                                                                    "equivalence_factor")
        if self.reward_kind == "cost" and self.drives.scenario.objective is None:
            raise InputError("a cost reward needs prices: give the scenario an objective", field="reward")
        first = self.drives.get(0)
        self.observation_names = first.names
        low, high = observe.observation_bounds(first.problem, *self.drives.preview)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.n_modes, self.n_candidates = first.episode.accepted.shape
        if self.action_kind == "discrete":
            self.action_space = spaces.Discrete(self.n_modes * self.n_candidates)
        elif self.action_kind == "continuous":
            self.action_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Discrete(len(self.costates))
        self.drive = first
        self._started = False

    # ------------------------------------------------------------ the episode
    @property
    def episode(self):
        """The current :class:`~emsbench.gym.episode.Episode`."""
        return self.drive.episode

    def reset(self, *, seed: int | None = None, options: Mapping | None = None):
        """Start an episode: a route drawn with the seed (``options={"cycle": name}`` names one), its window
        where ``window_s`` is set; returns the first observation and the info (``action_mask``, ``cycle``,
        ``start``, ``stop``, ``soc``)."""
        super().reset(seed=seed)
        unknown = set(options or {}) - {"cycle"}
        if unknown:
            raise InputError(f"unknown reset option(s) {sorted(unknown)}; known: cycle", field="options")
        if options and "cycle" in options:
            index = self.drives.index(options["cycle"])
        else:
            index = int(self.np_random.integers(len(self.drives)))
        self.drive = self.drives.get(index)
        self.drive.episode.reset(*self._part(self.drive.problem))
        self._started = True
        return self._observation(), self._info(repaired=False, fuel_g=0.0)

    def step(self, action):
        """Drive the interval with ``action``: returns the observation, the reward (minus the interval's fuel
        [g], the SoC's price at the end), whether the episode ended (the route's end or a dead end), False
        (never truncated) and the info (``fuel_g``, ``repaired``, the next interval's ``action_mask``)."""
        if not self._started or self.episode.done:
            raise RuntimeError("call reset() before step(): the episode is over or has not begun")
        ep = self.episode
        if not ep.accepted.any():  # only a dead end reached before the first interval
            return self._dead_end()
        mode, k, repaired = self._choice(action)
        fuel = ep.step(mode, k)
        reward = -ep.last_cost if self.reward_kind == "cost" else -fuel
        terminated = ep.done
        if terminated:
            reward -= ep.soc_term_g(self.equivalence_factor) if self.reward_kind == "fuel" else 0.0
        elif not ep.accepted.any():
            obs, penalty, _, _, info = self._dead_end()
            info.update(fuel_g=fuel, repaired=repaired)
            return obs, reward + penalty, True, False, info
        return self._observation(), float(reward), terminated, False, self._info(repaired=repaired, fuel_g=fuel)

    def action_masks(self) -> np.ndarray:
        """The discrete actions the judge accepts now (``info["action_mask"]``; sb3-contrib's masking API)."""
        return self.episode.accepted.ravel().copy()

    # ------------------------------------------------------------ helpers
    def _part(self, problem) -> tuple[int, int]:
        """The intervals [start, stop) of this episode: the whole route, or a window drawn with the seed."""
        n = problem.n_intervals
        if self.window_s is None:
            return 0, n
        length = max(1, round(self.np_random.uniform(*self.window_s) / problem.dt_s))
        if length >= n:
            return 0, n
        start = int(self.np_random.integers(0, n - length + 1))
        return start, start + length

    def _choice(self, action) -> tuple[int, int, bool]:
        return observe.choice(self.episode, self.action_kind, action, self.costates, self.invalid_action)

    def _dead_end(self):
        ep = self.episode
        reward = -self.dead_end_g - (ep.soc_term_g(self.equivalence_factor) if self.reward_kind == "fuel" else 0.0)
        info = self._info(repaired=False, fuel_g=0.0)
        info["dead_end"] = str(ep.dead_end())
        ep.halt()
        return self._observation(), float(reward), True, False, info

    def _observation(self) -> np.ndarray:
        return observe.observation(self.episode, self.drive.features)

    def _info(self, *, repaired: bool, fuel_g: float) -> dict:
        ep = self.episode
        return {"action_mask": ep.accepted.ravel().copy(), "interval": ep.interval, "soc": ep.soc, "fuel_g": fuel_g,
                "repaired": repaired, "cycle": self.drive.name, "start": ep.start, "stop": ep.stop}


def _positive(value, field: str, zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``zero``), else InputError naming ``field``."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value < 0 or (value == 0 and not zero):
        raise InputError(f"expected a number {'>=' if zero else '>'} 0; got {value!r}", field=field)
    return float(value)


def _window(window_s) -> tuple[float, float] | None:
    """``window_s`` checked: None, or two numbers of seconds 0 < shortest <= longest."""
    if window_s is None:
        return None
    ok = (isinstance(window_s, Sequence) and not isinstance(window_s, str) and len(window_s) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in window_s))
    if not ok or not 0 < window_s[0] <= window_s[1]:
        raise InputError(f"expected (shortest, longest) seconds with 0 < shortest <= longest; got {window_s!r}",
                         field="window_s")
    return float(window_s[0]), float(window_s[1])
