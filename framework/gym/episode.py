"""One drive of a route, interval by interval, charged as the judge charges it: the core of the environment.

numpy only (no Gymnasium): :class:`emsbench.gym.env.EmsEnv` wraps it for learning, and the ``policy``
strategy (:mod:`emsbench.plugins.policy`) drives it with a trained policy inside studies.

- :func:`judged_candidates` takes the split table of the problem (:func:`emsbench.optimal.split.build_split_table`)
  and gives every candidate the judge's operating point (:func:`emsbench.model.powertrain.operating_point`:
  its fuel rate, the machines' electrical power, its checks) and every mode change the judge's transition
  energies (:func:`emsbench.model.powertrain.transition_battery`), once per problem.
- :class:`Episode` steps through the intervals: at the SoC reached, every candidate's fate in this interval
  (:func:`emsbench.gym.kernels.interval_choices`); a chosen candidate advances the SoC and the gears as the
  judge does and books the fuel.  Its :meth:`Episode.decisions` are a strategy's
  :class:`~emsbench.strategy.Decisions`: :func:`~emsbench.model.evaluator.evaluate` of them charges the
  episode's fuel and SoC (``tests/unit/gym``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.compiled import argmin_first
from emsbench.errors import InfeasibleError
from emsbench.gym import kernels
from emsbench.model import rules
from emsbench.model.evaluator import equivalent_fuel_g
from emsbench.model.powertrain import operating_point, transition_battery
from emsbench.model.transitions import gear_walk
from emsbench.optimal.ddp_kernels import hamiltonian_min
from emsbench.problem import Problem

#: the judge's default SoC tolerance (:func:`emsbench.model.evaluator.evaluate`)
SOC_TOLERANCE = 1e-9


@dataclass(frozen=True)
class JudgedCandidates:
    """The split table's candidates with the judge's figures, (N, M, K) each, and the transitions' energies."""

    table: object  #: the :class:`~emsbench.optimal.split.SplitTable` (the candidates' torques)
    ok: np.ndarray  #: the table's feasible candidates whose operating point passes the judge's checks
    p_elec_w: np.ndarray  #: the machines' electrical power (the judge's p_isg_el + p_erad_el), 0 where not ok
    fuel_rate_gps: np.ndarray  #: the engine's fuel rate, 0 where not ok
    e_ice_j: np.ndarray  #: (M, M) the engine start's battery energy of a change prev -> mode
    e_sync_j: np.ndarray  #: (N, M, M) the ERAD synchronisation's energy ...
    t_sync_s: np.ndarray  #: (N, M, M) ... and time

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.ok.shape


def judged_candidates(problem: Problem, n_ice: int = 41, n_isg: int = 41, n_regen: int = 41) -> JudgedCandidates:
    """The candidates of ``problem``'s split table at this resolution (the ``SplitGridOptions``), judged."""
    from emsbench.optimal.split import build_split_table

    p = problem
    table = build_split_table(p, n_ice=n_ice, n_isg=n_isg, n_regen=n_regen)
    shape = table.feasible.shape
    i, m, k = np.nonzero(table.feasible)
    op = operating_point(p, i, m, table.t_ice_nm[i, m, k], table.t_isg_nm[i, m, k], table.t_erad_nm[i, m, k])
    good = op.feasible()
    ok = np.zeros(shape, dtype=bool)
    ok[i[good], m[good], k[good]] = True
    p_elec, fuel = np.zeros(shape), np.zeros(shape)
    p_elec[i[good], m[good], k[good]] = (op.p_isg_el_w + op.p_erad_el_w)[good]
    fuel[i[good], m[good], k[good]] = op.fuel_rate_gps[good]
    n, n_m = p.n_intervals, p.n_modes
    prev, mode = np.arange(n_m)[None, :, None], np.arange(n_m)[None, None, :]
    e_ice, e_sync, t_sync = transition_battery(p, prev, mode, np.arange(n)[:, None, None])  # e_ice: (1, M, M)
    return JudgedCandidates(table, ok, p_elec, fuel, np.ascontiguousarray(np.broadcast_to(e_ice[0], (n_m, n_m)), float),
                            np.ascontiguousarray(np.broadcast_to(e_sync, (n, n_m, n_m)), float),
                            np.ascontiguousarray(np.broadcast_to(t_sync, (n, n_m, n_m)), float))


class Episode:
    """A drive of ``problem`` from its scenario's start, one interval per :meth:`step`.

    At each interval :attr:`accepted` (M, K) marks the candidates the judge accepts at the SoC reached,
    :attr:`fuel_g` their fuel and :attr:`charge_as` the charge they draw; :meth:`step` takes one of them.
    """

    def __init__(self, problem: Problem, candidates: JudgedCandidates) -> None:
        if problem.scenario.soak is not None:
            raise ValueError("an episode runs warm: a scenario with a soak is not supported")
        p, veh = problem, problem.vehicle
        self.problem, self.candidates = p, candidates
        self.bat = rules.battery_model(veh.battery)
        self._standing = standing = np.asarray(p.grid.speed_start_mps, dtype=float) <= 0.0
        fixed = np.array([veh.transitions.ice_start_fuel_g, veh.transitions.downshift_fuel_g_per_gear], dtype=float)
        window = (float(p.soc_min), float(p.soc_max), SOC_TOLERANCE)
        self._route = (np.ascontiguousarray(p.allowed), np.ascontiguousarray(p.gear, dtype=np.int64), standing,
                       np.ascontiguousarray(p.ice_start), candidates.e_ice_j, candidates.e_sync_j, candidates.t_sync_s,
                       np.ascontiguousarray(p.shaft_fuel_g, dtype=float), fixed, float(veh.aux_power_w),
                       float(p.dt_s), window)
        self._cands = (candidates.ok, candidates.p_elec_w, candidates.fuel_rate_gps)
        #: the distance [m] driven from the route's start to each interval boundary (N+1,)
        self.distance_m = np.concatenate(([0.0], np.cumsum(p.grid.speed_mps * p.dt_s)))
        _, n_m, n_k = candidates.shape
        self.accepted = np.zeros((n_m, n_k), dtype=bool)
        self.fuel_g = np.zeros((n_m, n_k))
        self.charge_as = np.zeros((n_m, n_k))
        self._prices = _prices(p)
        self.last_cost = 0.0
        self.reset()

    @property
    def done(self) -> bool:
        """Whether every interval has been driven, or the drive was halted at a dead end (:meth:`halt`)."""
        return self.stopped or self.interval >= self.stop

    def halt(self) -> None:
        """End the drive here (a dead end: no control can drive the interval from the SoC reached)."""
        self.stopped = True
        self.accepted[:] = False

    def reset(self, start: int = 0, stop: int | None = None) -> None:
        """Back to the scenario's initial SoC, key off, at interval ``start``; the drive ends before ``stop``
        (default: the route's end).  A part of the route is the judge's :meth:`Problem.segment` of it."""
        p = self.problem
        stop = p.n_intervals if stop is None else int(stop)
        if not 0 <= start < stop <= p.n_intervals:
            raise ValueError(f"a drive of intervals [{start}, {stop}) outside the route's [0, {p.n_intervals})")
        self.start, self.stop = int(start), stop
        self.interval = self.start
        self.stopped = False
        self.soc = float(p.scenario.soc_initial)
        self.prev_mode = int(p.initial_mode)
        g0 = int(p.gear[p.initial_mode])
        self.last_gear, self.prev_gear = g0, g0
        self.fuel_total_g = 0.0
        self.cost_total = 0.0
        self.modes = np.zeros(stop - start, dtype=np.int64)
        self.ks = np.zeros(stop - start, dtype=np.int64)
        self.soc_path = np.full(stop - start + 1, np.nan)
        self.soc_path[0] = self.soc
        self._choices()

    def _choices(self) -> None:
        """The candidates' fate in the current interval (nothing accepted after the last one)."""
        if self.done:
            self.accepted[:] = False
            return
        self._state = rules.battery_at(self.bat, self.soc)
        kernels.interval_choices(self.interval, (self.prev_mode, self.last_gear, self.prev_gear),
                                 (self.soc, self._state), self._route, self._cands, self.bat,
                                 (self.accepted, self.fuel_g, self.charge_as))

    def step(self, mode: int, k: int) -> float:
        """Drive the current interval with candidate ``k`` of ``mode``; returns its fuel [g].

        Raises ValueError if the judge would not accept it (:attr:`accepted`).
        """
        if self.done:
            raise ValueError("the episode is over: reset it")
        if not self.accepted[mode, k]:
            raise ValueError(f"mode {mode}, candidate {k} is not accepted in interval {self.interval}")
        i, p = self.interval, self.problem
        fuel = float(self.fuel_g[mode, k])
        charge = float(self.charge_as[mode, k])
        self.last_cost = self._cost(fuel, charge) if self._prices is not None else 0.0
        self.cost_total += self.last_cost
        self.soc = self.soc - charge / self.bat.capacity_as
        g = int(p.gear[mode])
        _, _, self.last_gear = gear_walk(g, bool(self._standing[i]), self.last_gear, self.prev_gear)
        self.prev_gear, self.prev_mode = g, int(mode)
        self.modes[i - self.start], self.ks[i - self.start] = mode, k
        self.fuel_total_g += fuel
        self.interval = i + 1
        self.soc_path[i + 1 - self.start] = self.soc
        self._choices()
        return fuel

    def _cost(self, fuel_g: float, charge_as: float) -> float:
        """The interval's cost under the scenario's objective (:func:`emsbench.model.evaluator.run_cost`'s
        terms): its fuel times the price, the chemical energy it draws (U_oc at the SoC reached times the
        charge) times the electricity price, its capacity loss
        (:func:`~emsbench.model.rules.interval_wear_of_charge_pct`) times the price of a percent."""
        fuel_per_g, elec_per_j, wear_per_pct, wear = self._prices
        cost = fuel_g * fuel_per_g + self._state[0] * charge_as * elec_per_j
        if wear is not None:
            dt, bat = self.problem.dt_s, self.problem.vehicle.battery
            cost += wear_per_pct * rules.interval_wear_of_charge_pct(charge_as / dt, dt, bat.coulombic_efficiency,
                                                                     bat.wear.cells_in_parallel, wear)
        return float(cost)

    def soc_term_g(self, equivalence_factor: float | None = None) -> float:
        """The judge's price of ending off the SoC target [g]: ``equivalent_fuel_g`` less the fuel."""
        p = self.problem
        lam = p.vehicle.equivalence_factor if equivalence_factor is None else float(equivalence_factor)
        return equivalent_fuel_g(0.0, self.soc, p.scenario.soc_final, p.vehicle, lam)

    def ecms_choice(self, costate: float) -> tuple[int, int]:
        """The accepted candidate with the least ``fuel energy + costate U_oc charge`` in this interval (the
        ECMS's H dt with the transition fuel, eq. 5.16-5.18: the DP's minimisation,
        :func:`~emsbench.optimal.ddp_kernels.hamiltonian_min`, over the accepted candidates, then the first
        mode of the least); :class:`~emsbench.errors.InfeasibleError` if none."""
        if not self.accepted.any():
            raise self.dead_end()
        lhv_jpg = self.problem.vehicle.engine.fuel_lhv_jpkg / 1000.0
        # P_ech dt = U_oc charge, priced as charge x (costate U_oc)
        h, best = hamiltonian_min((self.fuel_g * lhv_jpg)[None], self.charge_as[None], self.accepted[None], True,
                                  float(costate) * self._state[0])
        mode = int(argmin_first(h[0]))
        return mode, int(best[0, mode])

    def dead_end(self) -> InfeasibleError:
        """The error of an interval that no candidate can drive from the SoC reached."""
        i = self.interval
        return InfeasibleError(f"no control the judge accepts at interval {i} (t = {self.problem.grid.time_s[i]:g} s, "
                               f"SoC {self.soc:.4f})")

    def decisions(self):
        """The :class:`~emsbench.strategy.Decisions` of the intervals driven so far, from the drive's start (all
        of them once done): of the problem, or of its segment where the drive is a part of the route."""
        from emsbench.strategy import Decisions

        n = self.interval - self.start
        idx, m, k = np.arange(self.start, self.interval), self.modes[:n], self.ks[:n]
        t = self.candidates.table
        dec = Decisions(m, t.t_ice_nm[idx, m, k], t.t_isg_nm[idx, m, k], t.t_erad_nm[idx, m, k],
                        planned_soc=self.soc_path[:n + 1].copy())
        return dec


def _prices(problem: Problem):
    """The objective's prices per unit of an interval (None without an objective): per gram of fuel, per joule of
    chemical energy, per percent of capacity loss, and the wear rule's parameters (None without a wear price)."""
    obj, veh = problem.scenario.objective, problem.vehicle
    if obj is None:
        return None
    per_pct = problem.scenario.wear_price_per_pct(veh)
    wear = veh.battery.wear.rule_parameters(veh.battery.capacity_ah) if per_pct > 0 else None
    return (obj.fuel_price_per_l / (1000.0 * veh.engine.fuel_density_kgpl), obj.electricity_price_per_kwh / 3.6e6,
            per_pct, wear)
