"""emsbench.toolkit against the judge: what it admits, the minimum it picks, the SoC it steps to."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers import make_problem
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from emsbench import toolkit
from emsbench.errors import InfeasibleError
from emsbench.model.evaluator import evaluate
from emsbench.problem import Problem, Scenario
from emsbench.strategy import Decisions
from emsbench.testing import cycles
from emsbench.vehicle import components as comp
from emsbench.vehicle import load_builtin_vehicle

VEHICLES = ("spa_t8", "parallel_p1", "p2_phev", "dpm_hev")


@functools.cache
def _vehicle(name: str):
    return load_builtin_vehicle(name)


@functools.cache
def _nedc(name: str):
    """NEDC's second ECE and the start of the EUDC (launches, shifts, braking, ERAD starts)."""
    p = make_problem(_vehicle(name), "nedc", 0.5)
    seg = p.segment(190, 900, 0.5, 0.5)
    return seg, toolkit.split_candidates(seg)


def _one_interval(problem: Problem, i: int, soc: float, prev: int) -> Problem:
    """Interval ``i`` alone, starting at ``soc`` in mode ``prev``: what the judge sees of one step."""
    return problem.segment(i, i + 1, soc, soc, initial_mode=prev)


@pytest.mark.parametrize("name", ["spa_t8", "p2_phev"])
@pytest.mark.parametrize("where", ["middle", "floor", "ceiling"])
def test_admissible_is_what_the_evaluator_accepts_and_the_step_is_its_own(name, where):
    """Every feasible candidate of an interval, judged alone from the same SoC and previous mode:
    the evaluator accepts it exactly when the toolkit admits it, and ends at the toolkit's SoC with
    the toolkit's fuel.  Near the SoC window's edges the window decides for part of them."""
    problem, cands = _nedc(name)
    veh = problem.vehicle
    lhv_jpg = veh.engine.fuel_lhv_jpkg / 1000.0
    rng = np.random.default_rng(3)
    soc = {"middle": 0.5, "floor": problem.soc_min + 2e-6, "ceiling": problem.soc_max - 2e-6}[where]
    # a launch, a cruise, a braking interval, and from key-off (engine and ERAD starts)
    cases = [int(np.argmax(problem.accel_mps2 > 0.5)), int(np.argmax(problem.speed_mps > 15)),
             int(np.argmax(problem.accel_mps2 < -0.5))]
    decided = {True: 0, False: 0}
    for i in cases:
        allowed = np.flatnonzero(problem.allowed[i])
        for prev in {problem.initial_mode, int(rng.choice(allowed))}:
            splits = toolkit.admissible_splits(cands, i, soc, prev_mode=prev)
            admitted = set(zip(splits.mode.tolist(), splits.candidate.tolist()))
            m_all, k_all = np.nonzero(cands.feasible[i] & problem.allowed[i][:, None])
            pick = rng.choice(m_all.size, size=min(m_all.size, 15), replace=False)
            one = _one_interval(problem, i, soc, prev)
            for m, k in zip(m_all[pick], k_all[pick]):
                dec = Decisions([m], [cands.t_ice_nm[i, m, k]], [cands.t_isg_nm[i, m, k]], [cands.t_erad_nm[i, m, k]])
                ev = evaluate(one, dec)
                accepted = ev.status == "ok"
                assert accepted == ((int(m), int(k)) in admitted), (i, prev, m, k, ev.message)
                decided[accepted] += 1
                if accepted:
                    j = int(np.flatnonzero((splits.mode == m) & (splits.candidate == k))[0])
                    assert splits.soc_end[j] == pytest.approx(ev.metrics["soc_final"], abs=1e-14)
                    fuel_g = splits.p_fuel_w[j] * problem.dt_s / lhv_jpg + splits.transition_fuel_g[j]
                    assert fuel_g == pytest.approx(ev.metrics["fuel_g"], rel=1e-12, abs=1e-12)
    assert decided[True] > 0
    if where != "middle":
        assert decided[False] > 0  # the window must have refused some


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(VEHICLES), i=st.integers(0, 709), lam=st.floats(-1.0, 8.0),
       soc=st.floats(0.2, 0.9), prev_pick=st.integers(0, 10_000), restrict=st.booleans())
def test_best_split_is_the_minimum_over_the_admissible_candidates(name, i, lam, soc, prev_pick, restrict):
    """best_split's cost, H dt plus the transition fuel, against a brute force over every admissible
    candidate with P_ech recomputed from the battery model; ties go to the lowest mode, then candidate."""
    problem, cands = _nedc(name)
    assume(problem.soc_min <= soc <= problem.soc_max)
    veh, bat, dt = problem.vehicle, problem.vehicle.battery, problem.dt_s
    allowed = np.flatnonzero(problem.allowed[i])
    prev = int(allowed[prev_pick % allowed.size]) if prev_pick % 3 else problem.initial_mode
    modes = allowed[: max(1, allowed.size // 2)] if restrict else None
    splits = toolkit.admissible_splits(cands, i, soc, modes=modes, prev_mode=prev)
    if not len(splits):
        with pytest.raises(InfeasibleError, match=f"interval {i}"):
            toolkit.best_split(cands, i, lam, soc, modes=modes, prev_mode=prev)
        return
    e_tr_j = problem.transition_battery_energy_j(i)[prev, splits.mode]
    e_tr_j = np.where(problem.erad_sync_time_s[i] > 0, e_tr_j,
                      np.where(problem.ice_start[prev, splits.mode], veh.transitions.ice_start_energy_j, 0.0))
    cur = comp.battery_current_a(bat, splits.p_batt_w + e_tr_j / dt, soc)
    p_ech = comp.battery_chemical_power_w(bat, cur, soc)
    cost = (splits.p_fuel_w + lam * p_ech) * dt + splits.transition_fuel_g * veh.engine.fuel_lhv_jpkg / 1000.0
    best = toolkit.best_split(cands, i, lam, soc, modes=modes, prev_mode=prev)
    j = int(np.flatnonzero((splits.mode == best.mode) & (splits.candidate == best.candidate))[0])
    tol = 1e-9 * abs(cost[j]) + 1e-9
    assert cost[j] <= cost.min() + tol
    assert np.all(cost[:j] >= cost[j] - tol)  # nothing cheaper before it (ties: the first)
    if modes is not None:
        assert set(splits.mode) <= set(modes)
        assert best.mode in modes


@settings(max_examples=25, deadline=None)
@given(name=st.sampled_from(VEHICLES), cycle=cycles(max_samples=40, max_speed_mps=28.0, max_accel_mps2=2.0),
       soc0=st.floats(0.3, 0.8), lam=st.floats(0.0, 6.0), seed=st.integers(0, 2**31 - 1),
       policy=st.sampled_from(["best", "random", "restricted"]))
def test_any_sequence_of_toolkit_choices_is_accepted_by_the_evaluator(name, cycle, soc0, lam, seed, policy):
    """Forward, interval by interval on the SoC reached: the ECMS minimum, a random admissible split, or
    the minimum over a random subset of modes (falling back to all).  The evaluator accepts every such
    sequence (demand met, limits kept, SoC in its window) and finds the SoC and fuel the toolkit planned."""
    from emsbench.cycles import resample

    veh = _vehicle(name)
    lo, hi = veh.battery.soc_min, veh.battery.soc_max
    assume(lo < soc0 < hi)
    problem = Problem(resample(cycle, 1.0), veh, Scenario(soc0, soc0))
    try:
        problem.check_drivable()
    except InfeasibleError:
        assume(False)
    cands = toolkit.split_candidates(problem, n_ice_torque=11, n_isg_torque=11, n_regen_torque=5)
    rng = np.random.default_rng(seed)
    soc, prev, choices = soc0, problem.initial_mode, []
    for i in range(problem.n_intervals):
        if policy == "random":
            splits = toolkit.admissible_splits(cands, i, soc, prev_mode=prev)
            choice = splits.choice(rng.integers(len(splits)))
        elif policy == "restricted":
            some = rng.choice(problem.n_modes, size=rng.integers(1, problem.n_modes + 1), replace=False)
            try:
                choice = toolkit.best_split(cands, i, lam, soc, modes=some, prev_mode=prev)
            except InfeasibleError:
                choice = toolkit.best_split(cands, i, lam, soc, prev_mode=prev)
        else:
            choice = toolkit.best_split(cands, i, lam, soc, prev_mode=prev)
        soc_next = toolkit.battery_step(problem, soc, choice.p_batt_w, i, prev_mode=prev, mode=choice.mode)
        assert soc_next == choice.soc_end
        soc, prev = soc_next, choice.mode
        choices.append(choice)
    dec = toolkit.to_decisions(problem, choices, costate=lam)
    ev = evaluate(problem, dec)
    assert ev.status == "ok" and ev.ok, ev.message
    np.testing.assert_allclose(ev.timeseries["soc"].values, dec.planned_soc[:-1], rtol=0, atol=1e-12)
    assert ev.metrics["soc_final"] == pytest.approx(dec.planned_soc[-1], abs=1e-12)
    lhv_jpg = veh.engine.fuel_lhv_jpkg / 1000.0
    planned_fuel_g = sum(c.p_fuel_w * problem.dt_s / lhv_jpg + c.transition_fuel_g for c in choices)
    assert ev.metrics["fuel_g"] == pytest.approx(planned_fuel_g, rel=1e-9, abs=1e-9)


def test_battery_step_is_the_evaluators_through_erad_synchronisations():
    """A forward run on spa_t8 over NEDC's second ECE: ERAD starts and stops, engine starts; the
    toolkit's SoC is the evaluator's at every interval."""
    problem, _ = _nedc("spa_t8")
    seg = problem.segment(0, 300, 0.5, 0.5)
    cands = toolkit.split_candidates(seg)
    soc, prev, choices = 0.5, seg.initial_mode, []
    for i in range(seg.n_intervals):
        c = toolkit.best_split(cands, i, 4.0, soc, prev_mode=prev)
        soc = toolkit.battery_step(seg, soc, c.p_batt_w, i, prev_mode=prev, mode=c.mode)
        prev = c.mode
        choices.append(c)
    dec = toolkit.to_decisions(seg, choices)
    ev = evaluate(seg, dec)
    assert ev.status == "ok"
    assert ev.metrics["erad_starts"] >= 2 and ev.metrics["ice_starts"] >= 1
    np.testing.assert_allclose(ev.timeseries["soc"].values, dec.planned_soc[:-1], rtol=0, atol=1e-13)
    # the transitions matter: without them the step ends elsewhere where the ERAD starts
    prevs = np.r_[seg.initial_mode, dec.mode[:-1]]
    k = int(np.flatnonzero(seg.erad_start[prevs, dec.mode] & (seg.erad_sync_time_s > 0))[0])
    prev_k = int(prevs[k])
    with_tr = toolkit.battery_step(seg, dec.planned_soc[k], choices[k].p_batt_w, k, prev_mode=prev_k,
                                   mode=choices[k].mode)
    without = toolkit.battery_step(seg, dec.planned_soc[k], choices[k].p_batt_w, k)
    assert with_tr == dec.planned_soc[k + 1] and with_tr < without


def test_modes_where_and_to_decisions():
    problem, cands = _nedc("spa_t8")
    off = toolkit.modes_where(problem, ice_on=False)
    assert not problem.ice_on[off].any() and off.size == np.sum(~problem.ice_on)
    third = toolkit.modes_where(problem, ice_on=True, erad_on=True, gear=3)
    assert third.tolist() == [problem.mode_index(True, True, 3)]
    choice = toolkit.best_split(cands, 5, 2.5, 0.5, prev_mode=problem.initial_mode)
    with pytest.raises(ValueError, match="one choice per interval"):
        toolkit.to_decisions(problem, [choice])
    with pytest.raises(InfeasibleError, match="no admissible power split at interval 5"):
        toolkit.admissible_splits(cands, 5, 0.5, modes=[], prev_mode=problem.initial_mode).choice(0)
