"""The comparison strategies of thesis chapter 6 against ddp_ecms (Tables 6.1-6.3, 7.1-7.6)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_problem

from emsbench.model.evaluator import evaluate
from emsbench.optimal.logic import erad_logic_mask, gear_logic_gears, gear_logic_mask, ice_logic_mask
from emsbench.resolve import make_strategy

RESTRICTED = ["erad_start_logic", "erad_start_torque_logic", "ice_start_logic", "gear_logic"]
ALL = ["ecms", "ddp_ecms_extended", "ddp_ecms_replay", *RESTRICTED]
CYCLES = ["nedc", "wltc_class3b"]


@pytest.fixture(scope="module")
def reference(spa_t8):
    out = {}
    for cyc in CYCLES:
        p = make_problem(spa_t8, cyc, 0.5)
        d = make_strategy("ddp_ecms").solve(p)
        out[cyc] = (p, evaluate(p, d))
    return out


@pytest.fixture(scope="module")
def runs(reference):
    out = {}
    for cyc, (p, ev_ref) in reference.items():
        lam = ev_ref.metrics["costate"]
        for name in ["ecms", *RESTRICTED]:
            d = make_strategy(name).solve(p)
            out[name, cyc] = (d, evaluate(p, d, equivalence_factor=lam))
    return out


@pytest.mark.parametrize("cycle", CYCLES)
@pytest.mark.parametrize("name", RESTRICTED)
def test_restricted_variants_are_never_better(reference, runs, name, cycle):
    """They optimise over a subset of the same modes (and splits): SoC-corrected fuel no lower."""
    p, ev_ref = reference[cycle]
    d, ev = runs[name, cycle]
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) <= 1e-3
    assert ev.metrics["equivalent_fuel_g"] >= ev_ref.metrics["equivalent_fuel_g"] * (1 - 1e-3)


@pytest.mark.parametrize("cycle", CYCLES)
def test_ecms_changes_mode_more_often(reference, runs, cycle):
    """Thesis Table 7.5: without transition costs in the decision, far more engine starts."""
    _, ev_ref = reference[cycle]
    _, ev = runs["ecms", cycle]
    assert ev.status == "ok"
    assert ev.metrics["ice_starts"] >= 2 * ev_ref.metrics["ice_starts"]


@pytest.mark.parametrize("cycle", CYCLES)
def test_extended_hamiltonian_within_one_percent(reference, cycle):
    """Thesis Table 7.6."""
    p, ev_ref = reference[cycle]
    d = make_strategy("ddp_ecms_extended").solve(p)
    ev = evaluate(p, d, equivalence_factor=ev_ref.metrics["costate"])
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) <= 1e-3
    assert abs(ev.metrics["fuel_g"] / ev_ref.metrics["fuel_g"] - 1) <= 0.01


def test_replay_meets_target_forward(reference):
    p, ev_ref = reference["wltc_class3b"]
    d = make_strategy("ddp_ecms_replay").solve(p)
    ev = evaluate(p, d, equivalence_factor=ev_ref.metrics["costate"])
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.5) <= 1e-3
    assert abs(ev.metrics["equivalent_fuel_g"] / ev_ref.metrics["equivalent_fuel_g"] - 1) <= 0.02
    # its mode sequence is one of the look-up table's ddp_ecms solutions (no overrides needed here)
    assert d.info["mode_overrides"] == 0


def _distinct(problem, mask):
    combos = set()
    for i in range(problem.n_intervals):
        for m in np.flatnonzero(mask[i]):
            md = problem.modes[m]
            combos.add((md.ice_on, md.gear))
    return combos


def test_mode_sets_equal_tables_6_1_to_6_3(reference):
    p, _ = reference["wltc_class3b"]
    n_gears = p.vehicle.gearbox.n_gears
    # Table 6.1: ERAD by logic -> 10 modes (ICE on in gears 0..8 with the ERAD state set, ICE off)
    mask = erad_logic_mask(p, 20e3, 10.0)
    assert np.all(mask.sum(axis=1) <= n_gears + 2)
    assert len(_distinct(p, mask)) == n_gears + 2 == 10
    assert not mask[:, p.mode_index(False, False, 0)].any()  # ERAD always engaged with the engine off
    # Table 6.2: ICE by logic -> 18 modes (ERAD 0/1 x gears 0..8), per interval either all ICE-on or all ICE-off
    on = p.speed_mps > 10
    mask = ice_logic_mask(p, on)
    assert int(np.sum(p.ice_on)) == 2 * (n_gears + 1) == 18
    assert np.all(mask[on][:, ~p.ice_on] == False)  # noqa: E712
    assert np.all(mask[~on][:, p.ice_on] == False)  # noqa: E712
    # Table 6.3: gear by logic -> 4 modes per interval
    gears = gear_logic_gears(p, np.full(p.n_intervals + 1, 0.5), [0.15, 0.95], [1700, 1300], 0.8)
    mask = gear_logic_mask(p, gears)
    assert np.all(mask.sum(axis=1) == 4)


def test_ice_logic_min_on_time(spa_t8):
    from emsbench.optimal.logic import ice_logic_states
    p = make_problem(spa_t8, "nedc", 0.5)
    soc = np.full(p.n_intervals + 1, 0.5)
    free = ice_logic_states(p, soc, [0, 200], [0.0, 1.0], [[10, 10], [10, 10]], 0.0)
    held = ice_logic_states(p, soc, [0, 200], [0.0, 1.0], [[10, 10], [10, 10]], 20.0)
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate(([0], held.astype(int), [0]))) != 0))[::2]
    assert held.sum() > free.sum()
    assert np.all(runs >= 20) or held[-1]  # every run lasts at least 20 s (the last may end with the route)
