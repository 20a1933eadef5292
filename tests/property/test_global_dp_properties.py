"""``global_dp`` against exhaustive search on short segments (exact battery model, same candidates).

The exhaustive search expands every (mode, candidate) sequence with the
evaluator's interval battery model (transition power inside the current),
keeps those inside the battery limits and the SoC window, and takes the
cheapest with the final SoC at or above the target.  The DP may not beat it
(same candidates, same model) and must come within its grid's resolution;
it must find a solution exactly when one exists (the boundary line: no
erosion of the feasible set on a coarse grid, no leak of infeasible states).
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import exhaustive, make_problem
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.errors import InfeasibleError
from emsbench.model.evaluator import evaluate
from emsbench.optimal.global_dp import solve_global
from emsbench.optimal.split import build_split_table
from emsbench.strategy import Decisions

N_STEPS = 3


def _segment(spa_t8, start, soc0, window=None):
    full = make_problem(spa_t8, "wltc_class3b", soc0, soc0, **(window or {}))
    return full.segment(start, start + N_STEPS, soc0, soc0)


def _with_target(problem, target):
    """The same intervals, initial SoC and initial mode, with another final-SoC target."""
    return problem.segment(0, problem.n_intervals, problem.scenario.soc_initial, target,
                           initial_mode=problem.initial_mode)


@settings(max_examples=30)
@given(start=st.integers(0, 1790), soc0=st.floats(0.3, 0.7), u=st.floats(0.0, 1.0))
def test_global_dp_matches_exhaustive_search(spa_t8, start, soc0, u):
    # the window's top above every reachable SoC: the feasible set is [boundary, top] (no holes)
    window = {"soc_min": soc0 - 0.004, "soc_max": soc0 + 0.008}
    base = _segment(spa_t8, start, soc0, window)
    table = build_split_table(base, n_ice=5, n_isg=3, n_regen=3)
    s_end, fuel, hist_m, hist_k = exhaustive(base, table)
    assert s_end.size
    target = float(s_end.min() + u * (s_end.max() - s_end.min()))
    prob = _with_target(base, target)
    ok = s_end >= target
    j = np.flatnonzero(ok)[np.argmin(fuel[ok])]
    best = float(fuel[j])
    idx = np.arange(N_STEPS)
    m_j, k_j = hist_m[j], hist_k[j]
    ev_best = evaluate(base, Decisions(m_j, table.t_ice_nm[idx, m_j, k_j], table.t_isg_nm[idx, m_j, k_j],
                                       table.t_erad_nm[idx, m_j, k_j]))
    assert ev_best.ok and ev_best.metrics["fuel_g"] == pytest.approx(best, rel=1e-12)
    assert ev_best.metrics["soc_final"] == pytest.approx(s_end[j], abs=1e-12)
    # 3e-7 SoC per grid step, every candidate evaluated with a mode change.  A few steps before the end
    # the cost-to-go is a staircase over the candidates (one step per candidate that still reaches the
    # target; the steps smooth out over a long horizon), which linear interpolation on any grid blurs
    # where a query falls next to a step: the tolerance below is about one candidate's fuel step,
    # 0.05 g or 1 %.
    sol = solve_global(prob, table, soc_points=40001, transition_neighbours=None)
    ev = evaluate(prob, sol.decisions)
    assert ev.ok, ev.message
    assert sol.recoveries == 0
    assert ev.metrics["soc_final"] >= target - 1e-12
    # the read-out integrates the SoC with the evaluator's model
    np.testing.assert_allclose(sol.decisions.planned_soc[:-1], np.asarray(ev.timeseries["soc"]), rtol=0, atol=1e-12)
    dp_fuel = ev.metrics["fuel_g"]
    # same candidates and model: never better than exhaustive search, and within the grid's resolution
    assert dp_fuel >= best - 1e-9
    assert dp_fuel <= best + 0.05 + 0.01 * best


@settings(max_examples=20)
@given(start=st.integers(0, 1790), soc0=st.floats(0.3, 0.7), points=st.sampled_from([11, 51, 201]))
def test_boundary_line_finds_every_reachable_target(spa_t8, start, soc0, points):
    """On any grid, the highest reachable final SoC is feasible and a little above it is not."""
    base = _segment(spa_t8, start, soc0)
    table = build_split_table(base, n_ice=5, n_isg=3, n_regen=3)
    s_end, *_ = exhaustive(base, table)
    reach = float(s_end.max())
    sol = solve_global(_with_target(base, reach - 1e-9), table, soc_points=points)
    assert sol.decisions.planned_soc[-1] >= reach - 1e-9 - 1e-12
    with pytest.raises(InfeasibleError):
        solve_global(_with_target(base, reach + 2e-5), table, soc_points=points)
