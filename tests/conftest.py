"""Shared fixtures and the hypothesis profiles (``ci`` is used when CI is set)."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", deadline=None, suppress_health_check=[HealthCheck.too_slow],
                          derandomize=True)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture(scope="session")
def spa_t8():
    from emsbench.vehicle import load_builtin_vehicle
    return load_builtin_vehicle("spa_t8")


@pytest.fixture(scope="session")
def p1_vehicle():
    from emsbench.vehicle import load_builtin_vehicle
    return load_builtin_vehicle("parallel_p1")


def make_problem(vehicle, cycle_name="nedc", soc0=0.5, socf=None, dt=1.0, **window):
    from emsbench.cycles import load_builtin_cycle, resample
    from emsbench.problem import Problem, Scenario
    cyc = load_builtin_cycle(cycle_name)
    return Problem(resample(cyc, dt), vehicle, Scenario(soc0, soc0 if socf is None else socf, **window))


@pytest.fixture(scope="session")
def nedc_problem(spa_t8):
    return make_problem(spa_t8, "nedc")


@pytest.fixture(scope="session")
def nedc_baseline(nedc_problem):
    from emsbench.registry import make_strategy
    return make_strategy("baseline_cdcs", {}).solve(nedc_problem)
