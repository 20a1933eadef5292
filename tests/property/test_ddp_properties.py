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
