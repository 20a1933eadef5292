"""Helpers shared by the tests (imported as a module, not from conftest)."""

from __future__ import annotations

from pathlib import Path


def make_problem(vehicle, cycle_name="nedc", soc0=0.5, socf=None, dt=1.0, **window):
    from emsbench.cycles import load_builtin_cycle, resample
    from emsbench.problem import Problem, Scenario
    cyc = load_builtin_cycle(cycle_name)
    return Problem(resample(cyc, dt), vehicle, Scenario(soc0, soc0 if socf is None else socf, **window))


#: The repository's root (README.md, studies/) and the example third-party distribution.
REPO_ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_PLUGIN = Path(__file__).resolve().parent / "example_plugin"
