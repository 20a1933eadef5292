"""The problem's parts: every field declares its axis, and a segment cuts exactly the declared ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from emsbench.model.parts import BOUNDARY, FIXED, INTERVAL, Part, per_interval


def _parts_of(problem):
    return {type(p).__name__: p for p in problem.parts}


def test_every_field_of_every_part_declares_its_axis_and_is_the_problems_attribute(nedc_problem):
    parts = _parts_of(nedc_problem)
    assert set(parts) == {"ModeSet", "Kinematics", "WheelDemand", "Transitions"}
    for part in parts.values():
        for name, axis in part.axes().items():
            assert axis in (INTERVAL, BOUNDARY, FIXED)
            assert getattr(nedc_problem, name) is getattr(part, name)


def test_a_part_with_an_undeclared_field_is_refused():
    @dataclasses.dataclass(frozen=True, eq=False)
    class Loose(Part):
        p_w: np.ndarray = per_interval()
        q_w: np.ndarray = None

    with pytest.raises(TypeError, match="Loose.q_w declares no axis"):
        Loose(np.zeros(3), np.zeros(3)).segment(0, 1)


def test_a_field_declared_per_interval_with_another_length_is_refused():
    @dataclasses.dataclass(frozen=True, eq=False)
    class Wrong(Part):
        p_w: np.ndarray = per_interval()

    with pytest.raises(ValueError, match=r"Wrong.p_w is declared per interval but has shape \(4,\)"):
        Wrong(np.zeros(4)).check(3)


@pytest.mark.parametrize("start, stop", [(0, 20), (3, 11), (19, 20)])
def test_a_segment_cuts_the_declared_fields_only_even_when_n_equals_the_mode_count(spa_t8, start, stop):
    """20 intervals for a car with 20 modes: a mode array has N entries too and must stay whole."""
    from helpers import make_problem

    full = make_problem(spa_t8, "nedc")
    n_modes = full.n_modes
    problem = full.segment(100, 100 + n_modes, 0.5, 0.5)
    assert problem.n_intervals == problem.n_modes == n_modes
    sub = problem.segment(start, stop, 0.4, 0.45, initial_mode=2)
    assert sub.n_intervals == stop - start and sub.initial_mode == 2 and problem.initial_mode != 2
    for (name, axis), part in [(item, p) for p in problem.parts for item in p.axes().items()]:
        value, cut = getattr(problem, name), getattr(sub, name)
        if name == "initial_mode":
            continue
        if axis == FIXED or value is None:
            assert cut is value, name
        else:
            end = stop if axis == INTERVAL else stop + 1
            np.testing.assert_array_equal(cut, value[start:end], err_msg=name)
    assert sub.scenario.soc_initial == 0.4 and sub.scenario.soc_final == 0.45
    np.testing.assert_array_equal(sub.grid.speed_mps, problem.grid.speed_mps[start:stop])


def test_a_segment_is_the_problem_of_its_intervals(spa_t8):
    """The sub-problem's physics equals that of the whole route's intervals: the parts are cut, not rebuilt."""
    from helpers import make_problem

    full = make_problem(spa_t8, "udds")
    sub = full.segment(200, 400, 0.5, 0.5)
    np.testing.assert_array_equal(sub.p_req_w, full.p_req_w[200:400])
    np.testing.assert_array_equal(sub.transition_fuel_g, full.transition_fuel_g[200:400])
    np.testing.assert_array_equal(sub.omega_crank_boundary_radps, full.omega_crank_boundary_radps[200:401])
    np.testing.assert_array_equal(sub.max_wheel_power_w(), full.max_wheel_power_w()[200:400])
    k = np.arange(sub.n_intervals)
    np.testing.assert_array_equal(sub.shaft_energy_charged_j(k), full.shaft_energy_charged_j(k + 200))
