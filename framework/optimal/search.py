"""Costate search and solution split around any costate planner (thesis 5.6-5.8).

:func:`solve_with_costate` is the complete algorithm of thesis Figure 5.10
for every strategy of the DDP/ECMS family: bisection on the costate until
the SoC target is met (5.6), then, while the SoC trajectory leaves its
window, the solution split (5.7): cut at the largest violation, pin the SoC
there just inside the limit, and solve the parts with their own costates.

What the bisection matches is a choice (``match``):

``"evaluated"`` (default)
    the final SoC that the shared evaluator's battery integrator computes
    forward from the initial SoC with the SoC-dependent battery, so that
    every strategy in a table meets the same target on the same model;
``"planned"``
    the thesis's own procedure: xi_0 of the backward integration from the
    final SoC with the battery at the planning SoC.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from typing import Callable, Literal, Protocol

import numpy as np

from emsbench.model.powertrain import battery_trajectory
from emsbench.optimal.bisection import BisectionResult, Trial, bisect_costate
from emsbench.optimal.planner import Plan, battery_bounds, planned_fuel_g
from emsbench.problem import Problem
from emsbench.strategy import Decisions, Status


class Planner(Protocol):
    problem: Problem

    def __call__(self, lam: float) -> Plan: ...

    def set_battery_bounds(self, p_lo_w, p_hi_w) -> None: ...


@dataclass(frozen=True)
class SearchSettings:
    """Settings of the costate search and the solution split."""

    match: Literal["evaluated", "planned"] = "evaluated"
    soc_tolerance: float = 1e-3
    max_iterations: int = 40
    min_costate_step: float = 1e-5
    costate_initial: float | None = None
    costate_widen: float = 1.5
    solution_split: bool = True
    max_splits: int = 10
    split_margin: float = 2e-3
    battery_margin: float = 0.02
    mix_at_jump: bool = True


@dataclass
class Segment:
    start: int
    stop: int
    soc_initial: float
    soc_final: float
    initial_mode: int
    result: BisectionResult | None = None
    plan: Plan | None = None
    trajectory: np.ndarray | None = None  # evaluated SoC (n+1,)


@dataclass
class SearchOutcome:
    decisions: Decisions
    segments: list[Segment]
    first_search: BisectionResult
    steps: int
    step_times_s: list[float] = field(default_factory=list)


def _solve_segment(problem: Problem, seg: Segment, make_planner: Callable[[Problem, int, int], Planner],
                   settings: SearchSettings, lam0: float, step_times: list[float]) -> None:
    sub = problem.segment(seg.start, seg.stop, seg.soc_initial, seg.soc_final, seg.initial_mode)
    planner = make_planner(sub, seg.start, seg.stop)

    # a target at (or within the tolerance of) a window limit is aimed at from inside the window,
    # with half the tolerance, so that meeting it never leaves the window
    lo, hi = problem.soc_min, problem.soc_max
    tol = settings.soc_tolerance
    aim = seg.soc_final
    if settings.match == "evaluated" and (aim - lo < tol or hi - aim < tol):
        aim = min(max(aim, lo + tol / 2), hi - tol / 2)
        tol = tol / 2

    def error_at(lam: float, planner=planner):
        t0 = time.perf_counter()
        plan = planner(lam)
        guess = plan.planned_soc - plan.planned_soc[0] + seg.soc_initial
        bt = battery_trajectory(sub, plan.decisions.mode, plan.p_elec_w, soc_guess=guess)
        if settings.match == "evaluated":
            err = bt.soc[-1] - aim
        else:
            err = seg.soc_initial - plan.planned_soc0
        step_times.append(time.perf_counter() - t0)
        return err, (plan, bt)

    lam = lam0
    for _ in range(3):  # re-plan with battery bounds at the SoC actually reached, if needed
        res = bisect_costate(error_at, lam0=lam, tol=tol, max_iter=settings.max_iterations,
                             min_step=settings.min_costate_step, widen=settings.costate_widen)
        plan, bt = res.best.solution
        over = (bt.p_base_w > bt.p_hi_w + 1e-3) | (bt.p_base_w < bt.p_lo_w - 1e-3)
        if not over.any():
            break
        planner.set_battery_bounds(*battery_bounds(sub, bt.soc[:-1], settings.battery_margin))
        lam = res.lam
    if (res.status == Status.TARGET_MISSED and settings.mix_at_jump and res.below is not None
            and res.above is not None and abs(res.above.lam - res.below.lam) < settings.min_costate_step):
        closest: list = []
        mixed = _mix_at_jump(sub, seg, res, settings, aim, tol, getattr(planner, "accepts", None), closest)
        if mixed is not None:
            plan, bt = mixed
        elif hasattr(planner, "fixed_modes"):
            plan, bt = _split_at_jump(sub, seg, res, settings, planner, error_at, tol, closest)
    seg.result, seg.plan, seg.trajectory = res, plan, bt.soc


def _mix_at_jump(sub: Problem, seg: Segment, res: BisectionResult, settings: SearchSettings,
                 aim: float, tol: float, accepts=None, closest: list | None = None):
    """Join the two solutions either side of a jump of the SoC-costate relation (thesis 8.1).

    At the jump costate both mode sequences are optimal (their costs agree
    to the costate step); intervals [0, t) from one and [t, N) from the other
    give every SoC in between, so the interval t is searched (bisection over
    t) for the join that meets the target.  Both orders are tried and the one
    whose SoC stays inside the window is kept.  Only the join's own
    transition is new, and the evaluator charges it.  Where no join meets the
    target, the closest one found is appended to ``closest`` as ``(error, (plan, trajectory))``.
    """
    below, above = res.below.solution[0], res.above.solution[0]
    lam_mid = 0.5 * (res.below.lam + res.above.lam)
    lo_soc, hi_soc = sub.soc_min, sub.soc_max
    join = functools.partial(_join, sub, seg, settings, aim, lam_mid)

    # both orders of the join meet the target somewhere; keep the one that stays inside the window
    found = []
    for first, second, sign in ((below, above, 1.0), (above, below, -1.0)):
        best = _search_join(sub.n_intervals, functools.partial(join, first, second), sign, tol, accepts)
        if best is not None and closest is not None and (accepts is None or accepts(best[1][0].decisions.mode)):
            closest.append((best[0], best[1]))
        if best is not None and abs(best[0]) <= tol:
            soc = best[1][1].soc
            excess = float(np.max(np.maximum(lo_soc - soc, 0.0) + np.maximum(soc - hi_soc, 0.0)))
            found.append((excess, abs(best[0]), best))
    if not found:
        return None
    err, (plan, bt), t = min(found, key=lambda f: (f[0], f[1]))[2]
    res.status = Status.OK
    res.message = (f"the SoC jumps across the target at costate {plan.lam:.7g}; the two optimal solutions "
                   f"either side are joined at interval {t}")
    plan.decisions.info["joined_at_interval"] = t
    res.best = Trial(plan.lam, err, (plan, bt))
    return plan, bt


def _join(sub: Problem, seg: Segment, settings: SearchSettings, aim: float, lam_mid: float, first: Plan,
          second: Plan, t: int) -> tuple[float, tuple]:
    """Intervals [0, t) of ``first`` and [t, N) of ``second`` at costate `lam_mid`: (SoC error, (plan, trajectory))."""
    da, db = first.decisions, second.decisions
    cat = lambda a, b: np.concatenate((a[:t], b[t:]))  # noqa: E731
    dec = Decisions(cat(da.mode, db.mode), cat(da.t_ice_nm, db.t_ice_nm), cat(da.t_isg_nm, db.t_isg_nm),
                    cat(da.t_erad_nm, db.t_erad_nm), costate=lam_mid)
    dsoc = cat(np.diff(first.planned_soc), np.diff(second.planned_soc))
    planned = np.empty(dsoc.size + 1)
    planned[-1] = seg.soc_final
    planned[:-1] = seg.soc_final - np.cumsum(dsoc[::-1])[::-1]
    dec.planned_soc = planned
    fuel_map = cat(first.fuel_map_gps, second.fuel_map_gps)
    plan = Plan(lam_mid, dec, cat(first.p_elec_w, second.p_elec_w), planned,
                planned_fuel_g(sub, dec.mode, fuel_map), 0.5 * (first.cost_j + second.cost_j), fuel_map)
    bt = battery_trajectory(sub, dec.mode, plan.p_elec_w)
    err = bt.soc[-1] - aim if settings.match == "evaluated" else seg.soc_initial - planned[0]
    return err, (plan, bt)


def _search_join(n: int, join, sign: float, tol: float, accepts):
    """Bisection over the join interval of `join(t)`; ``sign`` is the sign of the error with t = 0.

    With ``accepts`` (a planner's own constraints on mode sequences, e.g.
    minimum dwell times) the join must also pass it: the intervals next to
    the bisection's answer are scanned for the nearest one that does.
    """
    lo, hi = 0, n
    best = None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        err, sol = join(mid)
        if best is None or abs(err) < abs(best[0]):
            best = (err, sol, mid)
        if abs(err) <= tol:
            break
        if err * sign > 0:
            lo = mid
        else:
            hi = mid
    if best is None or accepts is None or accepts(best[1][0].decisions.mode):
        return best
    t0 = best[2]
    for d in range(1, 400):
        for t in (t0 - d, t0 + d):
            if 0 < t < n:
                err, sol = join(t)
                if abs(err) <= tol and accepts(sol[0].decisions.mode):
                    return err, sol, t
    return None


def _split_at_jump(sub: Problem, seg: Segment, res: BisectionResult, settings: SearchSettings, planner,
                   error_at, tol: float, joins: list):
    """Where no join of the two solutions at a jump meets the target: a nearby mode sequence, re-split.

    A join moves the final SoC by whole intervals, and where one interval of
    the two solutions differs by more than the tolerance (a small battery, a
    strong machine: 0.3 % SoC per second with DPM's 6 Ah pack) no join may
    land within it.  A mode sequence near the target (either solution, or the
    closest joins in ``joins``, closest first, at most three) is then kept and
    the costate searched again for the power split alone
    (``planner.fixed_modes``): with the modes fixed the SoC moves with the
    costate by single split candidates, far finer than the tolerance.
    """
    starts = sorted([(abs(res.best.error), res.best.solution)] + [(abs(e), sol) for e, sol in joins],
                    key=lambda c: c[0])
    best = None
    for _, (start, _bt) in starts[:3]:
        fixed = planner.fixed_modes(start.decisions.mode)
        res2 = bisect_costate(lambda lam, f=fixed: error_at(lam, f), lam0=res.best.lam, tol=tol,
                              max_iter=settings.max_iterations, min_step=settings.min_costate_step,
                              widen=settings.costate_widen)
        if best is None or abs(res2.best.error) < abs(best.best.error):
            best = res2
        if res2.status == Status.OK:
            break
    if best is not None and best.status == Status.OK:
        plan, bt = best.best.solution
        res.status = Status.OK
        res.message = (f"the SoC jumps across the target at costate {res.best.lam:.7g} and no join of the two "
                       f"solutions either side meets it; the modes of one of them (or of a join) are kept and "
                       f"their power split re-optimised at costate {best.best.lam:.7g}")
        plan.decisions.info["split_refit_costate"] = best.best.lam
        res.best = best.best
        return plan, bt
    return res.best.solution


def solve_with_costate(problem: Problem, make_planner: Callable[[Problem, int, int], Planner],
                       settings: SearchSettings) -> SearchOutcome:
    """Bisection (5.6) plus solution split (5.7) for the planner family ``make_planner``.

    ``make_planner(sub_problem, start, stop)`` returns a planner for the
    intervals ``start:stop`` of ``problem``.
    """
    n = problem.n_intervals
    lam0 = settings.costate_initial if settings.costate_initial is not None else problem.vehicle.equivalence_factor
    step_times: list[float] = []
    segments = [Segment(0, n, problem.scenario.soc_initial, problem.scenario.soc_final, problem.initial_mode)]
    _solve_segment(problem, segments[0], make_planner, settings, lam0, step_times)
    first = segments[0].result
    before_split = _trajectory(problem, segments, settings)
    lo, hi = problem.soc_min, problem.soc_max
    splits = 0
    while settings.solution_split:
        soc = _trajectory(problem, segments, settings)
        interior = soc[1:n]
        excess = np.maximum(lo - interior, 0.0) + np.maximum(interior - hi, 0.0)
        if excess.size == 0 or excess.max() <= 1e-9 or splits >= settings.max_splits:
            break
        # a violation at an existing split point means that segment missed its pinned SoC by more
        # than the margin; only points inside a segment can be split further
        for s in segments[1:]:
            excess[s.start - 1] = 0.0
        if excess.max() <= 1e-9:
            break
        tau = int(np.argmax(excess)) + 1
        limit = lo + settings.split_margin if interior[tau - 1] < lo else hi - settings.split_margin
        k = next(j for j, s in enumerate(segments) if s.start < tau < s.stop)
        old = segments[k]
        left = Segment(old.start, tau, old.soc_initial, limit, old.initial_mode)
        right = Segment(tau, old.stop, limit, old.soc_final, old.initial_mode)
        lam_seed = old.result.lam if old.result is not None else lam0
        _solve_segment(problem, left, make_planner, settings, lam_seed, step_times)
        right.initial_mode = int(left.plan.decisions.mode[-1])
        if settings.match == "evaluated":  # continue from where the left part really ends
            right.soc_initial = float(left.trajectory[-1])
        _solve_segment(problem, right, make_planner, settings, lam_seed, step_times)
        segments[k:k + 1] = [left, right]
        splits += 1
    decisions = _assemble(problem, segments, settings)
    if len(segments) > 1:  # thesis Figure 7.6: the trajectory before the split
        decisions.info["soc_before_split"] = before_split
    return SearchOutcome(decisions, segments, first, len(step_times), step_times)


def _trajectory(problem: Problem, segments: list[Segment], settings: SearchSettings) -> np.ndarray:
    """The SoC trajectory the split checks: evaluated forward, or as planned."""
    if settings.match == "planned":
        return np.concatenate([s.plan.planned_soc[:-1] for s in segments] + [[segments[-1].plan.planned_soc[-1]]])
    modes = np.concatenate([s.plan.decisions.mode for s in segments])
    p_elec = np.concatenate([s.plan.p_elec_w for s in segments])
    return battery_trajectory(problem, modes, p_elec).soc


def _assemble(problem: Problem, segments: list[Segment], settings: SearchSettings) -> Decisions:
    cat = lambda name: np.concatenate([getattr(s.plan.decisions, name) for s in segments])  # noqa: E731
    costate = np.concatenate([np.full(s.stop - s.start, s.result.lam) for s in segments])
    planned = np.concatenate([s.plan.planned_soc[:-1] for s in segments] + [[segments[-1].plan.planned_soc[-1]]])
    dec = Decisions(cat("mode"), cat("t_ice_nm"), cat("t_isg_nm"), cat("t_erad_nm"),
                    costate=costate if len(segments) > 1 else float(segments[0].result.lam),
                    planned_soc=planned)
    # the verdict is the whole route's: its final SoC against the scenario target (segments
    # created by the split pin interior SoC values, which need not be met exactly)
    soc = _trajectory(problem, segments, settings)
    final_error = (soc[-1] - problem.scenario.soc_final if settings.match == "evaluated"
                   else problem.scenario.soc_initial - soc[0])
    missed = [s for s in segments if s.result.status != Status.OK]
    if abs(final_error) > settings.soc_tolerance:
        dec.status = Status.TARGET_MISSED
        dec.message = "; ".join(s.result.message for s in missed) or (
            f"final SoC misses the target by {final_error:+.5f}")
        missed = missed or segments
    first = segments[0].result if len(segments) == 1 else None
    dt = problem.dt_s
    joined = [s.plan.decisions.info.get("joined_at_interval") for s in segments]
    notes = [s.result.message for s in segments if s.result.status == Status.OK and s.result.message]
    if notes and dec.status == Status.OK:
        dec.message = "; ".join(notes)
    dec.info = {
        "joined_at_interval": np.array([-1 if j is None else j + s.start for j, s in zip(joined, segments)]),
        "match": settings.match,
        "planned_soc0": float(segments[0].plan.planned_soc0),
        "segment_costates": np.array([s.result.lam for s in segments]),
        "segment_start_s": np.array([problem.grid.time_s[s.start] for s in segments]),
        "split_times_s": np.array([problem.grid.time_s[s.start] for s in segments[1:]]),
        "planned_fuel_g": float(sum(s.plan.planned_fuel_g for s in segments)),
    }
    if first is not None and first.below is not None:
        dec.info["nearest_below_soc_error"] = first.below.error
        dec.info["nearest_below_costate"] = first.below.lam
    if first is not None and first.above is not None:
        dec.info["nearest_above_soc_error"] = first.above.error
        dec.info["nearest_above_costate"] = first.above.lam
    del dt
    return dec
