"""DDP and power split against brute force (thesis 5.3-5.5)."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from emsbench.optimal.ddp import path_cost, solve_modes


@st.composite
def small_dp(draw):
    n = draw(st.integers(1, 5))
    m = draw(st.integers(1, 4))
    h = np.array(draw(st.lists(st.floats(0, 100, allow_nan=False), min_size=n * m, max_size=n * m))).reshape(n, m)
    inf_mask = np.array(draw(st.lists(st.booleans(), min_size=n * m, max_size=n * m))).reshape(n, m)
    inf_mask[:, 0] &= False  # keep at least one feasible mode per interval
    h = np.where(inf_mask, np.inf, h)
    fuel = np.array(draw(st.lists(st.floats(0, 50, allow_nan=False), min_size=m * m, max_size=m * m))).reshape(m, m)
    np.fill_diagonal(fuel, 0.0)
    batt = np.array(draw(st.lists(st.floats(-20, 20, allow_nan=False), min_size=n * m * m,
                                  max_size=n * m * m))).reshape(n, m, m)
    lam = draw(st.floats(0.5, 5))
    dt = draw(st.sampled_from([0.5, 1.0, 2.0]))
    init = draw(st.integers(0, m - 1))
    return h, fuel, batt, lam, dt, init


@given(small_dp())
@settings(max_examples=300)
def test_ddp_equals_brute_force(case):
    h, fuel, batt, lam, dt, init = case
    n, m = h.shape
    path = solve_modes(h, dt, fuel, batt, lam, init)
    costs = {seq: path_cost(h, dt, fuel, batt, lam, init, np.array(seq))
             for seq in itertools.product(range(m), repeat=n)}
    best = min(costs.values())
    assert np.isclose(path.cost_j, best, rtol=1e-12, atol=1e-9)
    assert np.isclose(path_cost(h, dt, fuel, batt, lam, init, path.modes), path.cost_j, rtol=1e-12, atol=1e-9)
    ranked = sorted(costs.values())
    if len(ranked) == 1 or ranked[1] - ranked[0] > 1e-6:  # unique optimum: the same sequence
        assert tuple(path.modes) == min(costs, key=costs.get)


@given(small_dp(), st.data())
@settings(max_examples=200)
def test_ddp_never_worse_than_a_random_sequence(case, data):
    h, fuel, batt, lam, dt, init = case
    n, m = h.shape
    path = solve_modes(h, dt, fuel, batt, lam, init)
    seq = np.array(data.draw(st.lists(st.integers(0, m - 1), min_size=n, max_size=n)))
    assert path.cost_j <= path_cost(h, dt, fuel, batt, lam, init, seq) + 1e-9


def test_ddp_ties_are_deterministic():
    h = np.zeros((4, 3))
    fuel = np.zeros((3, 3))
    batt = np.zeros((4, 3, 3))
    a = solve_modes(h, 1.0, fuel, batt, 1.0, 0)
    b = solve_modes(h, 1.0, fuel, batt, 1.0, 0)
    assert list(a.modes) == list(b.modes) == [0, 0, 0, 0]


@given(small_dp(), st.data())
@settings(max_examples=200)
def test_dwell_ddp_equals_brute_force_over_admissible_sequences(case, data):
    from emsbench.optimal.ddp import dwell_ok, solve_modes_dwell
    h, fuel, batt, lam, dt, init = case
    n, m = h.shape
    ice_on = np.array(data.draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    gear = np.array(data.draw(st.lists(st.integers(0, 2), min_size=m, max_size=m)))
    gear = np.where(ice_on, gear, 0)
    a_min = data.draw(st.integers(0, 3))
    g_min = data.draw(st.integers(0, 3))
    path = solve_modes_dwell(h, dt, fuel, batt, lam, init, ice_on, gear, a_min, g_min)
    ok = [seq for seq in itertools.product(range(m), repeat=n)
          if dwell_ok(ice_on, gear, np.array(seq), a_min, g_min, init)]
    best = min(path_cost(h, dt, fuel, batt, lam, init, np.array(seq)) for seq in ok)
    assert np.isclose(path.cost_j, best, rtol=1e-12, atol=1e-9) or (np.isinf(best) and np.isinf(path.cost_j))
    if np.isfinite(best):
        assert dwell_ok(ice_on, gear, path.modes, a_min, g_min, init)
    # with no minimum it is the plain DDP
    plain = solve_modes(h, dt, fuel, batt, lam, init)
    free = solve_modes_dwell(h, dt, fuel, batt, lam, init, ice_on, gear, 0, 0)
    assert np.isclose(free.cost_j, plain.cost_j, rtol=1e-12, atol=1e-9)
