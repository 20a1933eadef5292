"""A toolkit for plugin authors: write a forward strategy that picks its own modes and torques.

A forward strategy works interval by interval on the SoC it actually has.
This module gives it the three things it needs, on the same physics the
evaluator judges with, so every choice it makes is one the judge accepts:

- :func:`split_candidates`: the feasible power-split candidates of every
  (interval, mode), with their actuator torques, battery power and fuel power
  (the ECMS split of thesis 5.5, the table the DDP/ECMS family uses);
- :func:`admissible_splits` and :func:`best_split`: the candidates one
  interval admits at the current SoC (battery limits, SoC window), and the
  one that minimises H = P_f + lambda P_ech (thesis eq. 5.16-5.18);
- :func:`battery_step`: the battery's step over one interval from the actual
  SoC, the evaluator's own interval model (thesis eq. 4.27-4.30, 5.6);

and :func:`to_decisions` turns the choices into :class:`~emsbench.strategy.Decisions`.
A strategy looks like this::

    cands = toolkit.split_candidates(problem)
    soc, prev, choices = problem.scenario.soc_initial, problem.initial_mode, []
    for i in range(problem.n_intervals):
        choice = toolkit.best_split(cands, i, lam, soc, prev_mode=prev)
        soc = toolkit.battery_step(problem, soc, choice.p_batt_w, i, prev_mode=prev, mode=choice.mode)
        prev = choice.mode
        choices.append(choice)
    return toolkit.to_decisions(problem, choices)

Powers in [W] (battery power > 0 discharges), torques in [Nm], SoC a
fraction.  The names here are stable; the solvers in :mod:`emsbench.optimal`
behind them may change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.errors import InfeasibleError
from emsbench.model import rule_arrays
from emsbench.model.powertrain import transition_battery
from emsbench.optimal.split import SplitTable, build_split_table, minimise, table_operating_point
from emsbench.problem import Problem
from emsbench.strategy import Decisions
from emsbench.vehicle import components as comp

__all__ = ["IntervalSplits", "SplitCandidates", "SplitChoice", "admissible_splits", "battery_step", "best_split",
           "modes_where", "split_candidates", "to_decisions"]


@dataclass(frozen=True)
class SplitCandidates:
    """The power-split candidates of one problem, per (interval, mode, candidate): arrays (N, M, K).

    Attributes
    ----------
    problem
        The problem they belong to.
    table
        The candidate table of :func:`emsbench.optimal.split.build_split_table`.  Its fields
        ``p_batt_w`` (battery terminal power of the machines and the auxiliaries [W], no transitions),
        ``p_fuel_w`` (fuel power [W], eq. 5.17), ``t_ice_nm``, ``t_isg_nm``, ``t_erad_nm`` (actuator
        torques [Nm]) and ``feasible`` (every limit but the battery's kept, the wheel demand met) are
        also properties of this object.
    """

    problem: Problem
    table: SplitTable

    @property
    def p_batt_w(self) -> np.ndarray:
        return self.table.p_batt_w

    @property
    def p_fuel_w(self) -> np.ndarray:
        return self.table.p_fuel_w

    @property
    def t_ice_nm(self) -> np.ndarray:
        return self.table.t_ice_nm

    @property
    def t_isg_nm(self) -> np.ndarray:
        return self.table.t_isg_nm

    @property
    def t_erad_nm(self) -> np.ndarray:
        return self.table.t_erad_nm

    @property
    def feasible(self) -> np.ndarray:
        return self.table.feasible


@dataclass(frozen=True)
class SplitChoice:
    """One interval's control: its mode, its actuator torques and what they draw.

    Attributes
    ----------
    interval, mode, candidate
        Interval index, mode index (into ``problem.modes``) and candidate index in the table.
    t_ice_nm, t_isg_nm, t_erad_nm
        Actuator torques [Nm].
    p_batt_w
        Battery terminal power of the machines and the auxiliaries [W], without transitions: what
        :func:`battery_step` takes.
    p_fuel_w
        Fuel power [W] (eq. 5.17), without transition fuel.
    p_ech_w
        Electrochemical power [W] at the SoC it was chosen at (eq. 5.18), the transition's battery
        energy from ``prev_mode`` spread over the interval included.
    transition_fuel_g
        Fuel [g] of the change from ``prev_mode`` into ``mode`` (engine start, downshift, shaft
        kinetic energy; 0 without ``prev_mode``).
    soc_end
        SoC at the end of the interval (:func:`battery_step`).
    prev_mode
        The mode of the interval before, as given when choosing, or None.
    """

    interval: int
    mode: int
    candidate: int
    t_ice_nm: float
    t_isg_nm: float
    t_erad_nm: float
    p_batt_w: float
    p_fuel_w: float
    p_ech_w: float
    transition_fuel_g: float
    soc_end: float
    prev_mode: int | None


@dataclass(frozen=True)
class IntervalSplits:
    """The admissible candidates of one interval at one SoC, flat arrays of shape (C,).

    In mode order, then candidate order.  Fields as in :class:`SplitChoice`; ``len()`` is C,
    and :meth:`choice` picks one.
    """

    interval: int
    soc: float
    prev_mode: int | None
    mode: np.ndarray
    candidate: np.ndarray
    t_ice_nm: np.ndarray
    t_isg_nm: np.ndarray
    t_erad_nm: np.ndarray
    p_batt_w: np.ndarray
    p_fuel_w: np.ndarray
    p_ech_w: np.ndarray
    transition_fuel_g: np.ndarray
    soc_end: np.ndarray

    def __len__(self) -> int:
        return int(self.mode.size)

    def choice(self, j: int) -> SplitChoice:
        """The ``j``-th candidate as a :class:`SplitChoice` (InfeasibleError if there is none)."""
        if not len(self):
            raise InfeasibleError(f"no admissible power split at interval {self.interval} (SoC {self.soc:.4f})")
        j = int(j)
        return SplitChoice(self.interval, int(self.mode[j]), int(self.candidate[j]), float(self.t_ice_nm[j]),
                           float(self.t_isg_nm[j]), float(self.t_erad_nm[j]), float(self.p_batt_w[j]),
                           float(self.p_fuel_w[j]), float(self.p_ech_w[j]), float(self.transition_fuel_g[j]),
                           float(self.soc_end[j]), self.prev_mode)


def split_candidates(problem: Problem, *, n_ice_torque: int = 41, n_isg_torque: int = 41,
                     n_regen_torque: int = 41) -> SplitCandidates:
    """Enumerate the power-split candidates of every (interval, mode) once (thesis 5.5).

    Parameters
    ----------
    problem
        The problem to solve.
    n_ice_torque, n_isg_torque, n_regen_torque
        Grid points over engine torque, over ISG torque (three-actuator modes) and over ERAD
        regenerative torque (ERAD-only braking); the defaults are the DDP/ECMS family's.
    """
    table = build_split_table(problem, n_ice=n_ice_torque, n_isg=n_isg_torque, n_regen=n_regen_torque)
    return SplitCandidates(problem, _with_exact_powers(problem, table))


#: candidates per chunk of :func:`_with_exact_powers` (bounds its temporary memory to some 100 MB)
_CHUNK_CANDIDATES = 200_000


def _with_exact_powers(problem: Problem, table: SplitTable) -> SplitTable:
    """The table with every feasible candidate's battery and fuel power recomputed by the evaluator's physics.

    The table's machine losses come from per-interval torque curves; the
    judge's :func:`emsbench.model.powertrain.operating_point` evaluates the maps
    exactly.  With its figures a strategy's planned SoC and fuel are the
    evaluator's, and a candidate it rejects is dropped.
    """
    veh = problem.vehicle
    lhv_jpg = veh.engine.fuel_lhv_jpkg / 1000.0
    p_batt, p_fuel, feasible = table.p_batt_w.copy(), table.p_fuel_w.copy(), table.feasible.copy()
    counts = np.cumsum(feasible.sum(axis=(1, 2)))
    start = 0
    while start < feasible.shape[0]:
        stop = max(start + 1, int(np.searchsorted(counts, counts[start] + _CHUNK_CANDIDATES)))
        rows = np.zeros(feasible.shape, dtype=bool)
        rows[start:stop] = feasible[start:stop]
        start = stop
        i, m, k, op = table_operating_point(problem, table, rows)
        p_batt[i, m, k] = veh.aux_power_w + op.p_elec_w
        # a study's battery and NOx prices: the candidate's wear and tailpipe NOx in fuel power, as the split table
        # prices them
        p_fuel[i, m, k] = (op.fuel_rate_gps * lhv_jpg + problem.wear_fuel_w(p_batt[i, m, k])
                           + problem.nox_fuel_gps(i, m, table.t_ice_nm[i, m, k], op.fuel_rate_gps) * lhv_jpg)
        feasible[i, m, k] = op.feasible()
    return SplitTable(p_batt_w=p_batt, p_fuel_w=p_fuel, t_ice_nm=table.t_ice_nm, t_isg_nm=table.t_isg_nm,
                      t_erad_nm=table.t_erad_nm, feasible=feasible)


def modes_where(problem: Problem, *, ice_on: bool | None = None, erad_on: bool | None = None,
                gear: int | None = None) -> np.ndarray:
    """Indices of the modes with these discrete controls (None: either), e.g. every engine-off mode."""
    keep = np.ones(problem.n_modes, dtype=bool)
    if ice_on is not None:
        keep &= problem.ice_on == ice_on
    if erad_on is not None:
        keep &= problem.erad_on == erad_on
    if gear is not None:
        keep &= problem.gear == gear
    return np.flatnonzero(keep)


def _transition_battery(problem: Problem, i: int, prev_mode, mode):
    """Engine-start energy [J], ERAD synchronisation energy [J] and time [s] of a change into interval ``i``.

    As the evaluator charges them (:func:`emsbench.model.powertrain.transition_battery`): no
    synchronisation where the ERAD has no speed to synchronise.
    """
    mode = np.asarray(mode, dtype=np.int64)
    if prev_mode is None:
        zero = np.zeros(mode.shape)
        return zero, zero, zero
    return transition_battery(problem, int(prev_mode), mode, i)


def battery_step(problem: Problem, soc: float, p_batt_w, i: int, *, prev_mode: int | None = None,
                 mode=None):
    """SoC at the end of interval ``i`` from ``soc`` at its start (thesis eq. 4.27-4.30, 5.6).

    The evaluator's interval model: current, OCV and resistance at the
    interval-start SoC (explicit Euler), coulombic efficiency on charge.
    With ``prev_mode`` and ``mode`` the transition's battery energy is
    charged as the evaluator charges it: an engine start's energy spread
    over the interval, an ERAD start or shutdown as its synchronisation
    power during the synchronisation time (stretched where the battery's
    power limit needs it).

    Parameters
    ----------
    problem
        The problem.
    soc
        SoC at the start of interval ``i`` [-].
    p_batt_w
        Battery terminal power of the machines and the auxiliaries [W], without transitions
        (:attr:`SplitChoice.p_batt_w`); a scalar or an array.
    i
        Interval index.
    prev_mode, mode
        The mode of the interval before and of interval ``i`` (``mode`` broadcasts with ``p_batt_w``);
        without them no transition is charged.

    Returns
    -------
    float or numpy.ndarray
        The SoC at the end of the interval [-], of the shape of ``p_batt_w``; NaN where the cells
        cannot deliver the power.
    """
    pb = np.asarray(p_batt_w, dtype=float)
    m = np.broadcast_to(np.asarray(problem.initial_mode if mode is None else mode, dtype=np.int64), pb.shape)
    out = _step(problem, soc, pb, *_transition_battery(problem, i, None if mode is None else prev_mode, m))
    return float(out) if out.ndim == 0 else out


def _step(problem: Problem, soc: float, pb: np.ndarray, e_ice_j, e_sync_j, t_sync_s) -> np.ndarray:
    """:func:`battery_step` with the transition's engine-start energy, synchronisation energy and time given."""
    bat = problem.vehicle.battery
    s = np.asarray(soc, dtype=float)
    state = (bat.ocv_v(s), bat.r_discharge_ohm(s), bat.r_charge_ohm(s), *comp.battery_power_limits_w(bat, s))
    charge = rule_arrays.interval_charge_array(pb + e_ice_j / problem.dt_s, e_sync_j, t_sync_s, problem.dt_s, state,
                                         bat.coulombic_efficiency)
    return soc - charge / bat.capacity_as


@dataclass(frozen=True)
class _Interval:
    """One interval's candidates at one SoC, per (mode row, candidate): (M', K) arrays."""

    modes: np.ndarray  # (M',) the modes considered, ascending
    admissible: np.ndarray
    p_ech_w: np.ndarray
    soc_end: np.ndarray
    transition_fuel_g: np.ndarray  # (M',)


def _interval(candidates: SplitCandidates, i: int, soc: float, modes, prev_mode: int | None) -> _Interval:
    """Admissibility, P_ech and the SoC step of every candidate of interval ``i`` (see :func:`admissible_splits`)."""
    p, t = candidates.problem, candidates.table
    dt = p.dt_s
    ms = np.arange(p.n_modes) if modes is None else np.unique(np.asarray(modes, dtype=np.int64))
    ms = ms[p.allowed[i, ms]]
    e_ice, e_sync, t_sync = _transition_battery(p, i, prev_mode, ms)
    # one row per mode: (M', 1, K) views whose battery power is the interval-mean terminal power
    mean_extra_w = ((e_ice + e_sync) / dt)[:, None, None]
    view = SplitTable(p_batt_w=t.p_batt_w[i, ms][:, None] + mean_extra_w, p_fuel_w=t.p_fuel_w[i, ms][:, None],
                      t_ice_nm=t.t_ice_nm[i, ms][:, None], t_isg_nm=t.t_isg_nm[i, ms][:, None],
                      t_erad_nm=t.t_erad_nm[i, ms][:, None], feasible=t.feasible[i, ms][:, None])
    p_lo, p_hi = (float(x) for x in comp.battery_power_limits_w(p.vehicle.battery, soc))
    # the evaluator checks the steady power (the engine start's included, the synchronisation's not)
    adm = view.admissible(p_lo + e_sync / dt, p_hi + e_sync / dt)[:, 0]
    p_ech = view.chemical_power_w(p, soc)[:, 0]
    pb = t.p_batt_w[i, ms]
    shape = pb.shape
    soc_end = _step(p, soc, np.where(adm, pb, 0.0), e_ice[:, None], np.broadcast_to(e_sync[:, None], shape),
                    np.broadcast_to(t_sync[:, None], shape))
    adm &= np.isfinite(p_ech) & (soc_end >= p.soc_min) & (soc_end <= p.soc_max)
    fuel_tr = p.transition_fuel_g[i, prev_mode, ms] if prev_mode is not None else np.zeros(ms.size)
    return _Interval(ms, adm, p_ech, soc_end, fuel_tr)


def admissible_splits(candidates: SplitCandidates, i: int, soc: float, *, modes=None,
                      prev_mode: int | None = None) -> IntervalSplits:
    """The candidates of interval ``i`` that the evaluator accepts from ``soc``.

    A candidate is admissible when its mode is possible in the interval, it
    keeps every limit and meets the demand (``feasible``), its battery power
    (the engine start's energy from ``prev_mode`` included) lies within the
    battery's power limits at ``soc``, and the SoC after the interval
    (:func:`battery_step`) stays inside the scenario's window.

    Parameters
    ----------
    candidates
        From :func:`split_candidates`.
    i
        Interval index.
    soc
        SoC at the interval start [-].
    modes
        Mode indices to consider (default: every mode); see :func:`modes_where`.
    prev_mode
        Mode of the interval before (``problem.initial_mode`` before the first); gives the
        transitions' fuel and battery energy.  None: no transitions.
    """
    t = candidates.table
    iv = _interval(candidates, i, soc, modes, prev_mode)
    r, k = np.nonzero(iv.admissible)
    m = iv.modes[r]
    return IntervalSplits(int(i), float(soc), prev_mode, m, k, t.t_ice_nm[i, m, k], t.t_isg_nm[i, m, k],
                          t.t_erad_nm[i, m, k], t.p_batt_w[i, m, k], t.p_fuel_w[i, m, k], iv.p_ech_w[r, k],
                          iv.transition_fuel_g[r], iv.soc_end[r, k])


def best_split(candidates: SplitCandidates, i: int, lam: float, soc: float, *, modes=None,
               prev_mode: int | None = None) -> SplitChoice:
    """The admissible candidate of interval ``i`` with the least cost at costate ``lam`` (ECMS, thesis 5.5).

    The cost of a candidate is H dt plus the fuel energy of the transition
    from ``prev_mode`` (thesis 5.4), with the Hamiltonian H = P_f + lambda P_ech
    (eq. 5.16): P_f the fuel power (eq. 5.17), P_ech the electrochemical power
    at ``soc`` (eq. 5.18, the transition's battery energy included).  Without
    ``prev_mode`` it is H dt alone.  Within a mode the minimum is
    :func:`emsbench.optimal.split.minimise`'s; ties go to the lowest mode, then
    the lowest candidate.  Parameters as in :func:`admissible_splits`;
    ``lam`` is dimensionless.

    Raises
    ------
    InfeasibleError
        When no candidate of ``modes`` is admissible.
    """
    p, t = candidates.problem, candidates.table
    iv = _interval(candidates, i, soc, modes, prev_mode)
    rows = np.flatnonzero(iv.admissible.any(axis=1))
    if not rows.size:
        raise InfeasibleError(f"no admissible power split at interval {i} (t = {p.grid.time_s[i]:g} s, "
                              f"SoC {soc:.4f})" + ("" if modes is None else f" in modes {list(np.atleast_1d(modes))}"))
    ms = iv.modes[rows]
    adm = iv.admissible[rows][:, None]
    h = minimise(np.where(adm, t.p_fuel_w[i, ms][:, None], np.inf), np.where(adm, iv.p_ech_w[rows][:, None], 0.0),
                 adm, float(lam))
    cost_j = h.h_w[:, 0] * p.dt_s + iv.transition_fuel_g[rows] * (p.vehicle.engine.fuel_lhv_jpkg / 1000.0)
    r = int(np.argmin(cost_j))
    m, k = int(ms[r]), int(h.best[r, 0])
    return SplitChoice(int(i), m, k, float(t.t_ice_nm[i, m, k]), float(t.t_isg_nm[i, m, k]),
                       float(t.t_erad_nm[i, m, k]), float(t.p_batt_w[i, m, k]), float(t.p_fuel_w[i, m, k]),
                       float(iv.p_ech_w[rows[r], k]), float(iv.transition_fuel_g[rows[r]]),
                       float(iv.soc_end[rows[r], k]), prev_mode)


def to_decisions(problem: Problem, choices, *, costate=None, planned_soc=None, info: dict | None = None) -> Decisions:
    """:class:`~emsbench.strategy.Decisions` from one :class:`SplitChoice` per interval, in interval order.

    Parameters
    ----------
    problem
        The problem.
    choices
        One choice per interval.
    costate
        The costate(s) used (a float or one per interval), or None.
    planned_soc
        SoC trajectory the strategy planned with, (N+1,); default: the choices' own (the initial SoC,
        then each ``soc_end``).
    info
        Further internals for the results (scalars, strings, 1-D arrays).
    """
    choices = list(choices)
    n = problem.n_intervals
    if len(choices) != n or any(c.interval != k for k, c in enumerate(choices)):
        raise ValueError(f"need one choice per interval in order, 0..{n - 1}; got {len(choices)}")
    if planned_soc is None:
        planned_soc = np.array([problem.scenario.soc_initial] + [c.soc_end for c in choices])
    dec = Decisions(np.array([c.mode for c in choices], dtype=np.int64), np.array([c.t_ice_nm for c in choices]),
                    np.array([c.t_isg_nm for c in choices]), np.array([c.t_erad_nm for c in choices]),
                    costate=costate, planned_soc=planned_soc)
    dec.info.update(info or {})
    return dec
