"""Shared fixtures and the hypothesis profiles; helpers live in helpers.py.

The property tests draw the same examples in every run (profile ``ci``, derandomised), so that a run of the
test command passes or fails the same way on every machine; ``EMSBENCH_HYPOTHESIS_PROFILE=dev`` draws new
examples in each run, to look for new counterexamples (make any that is found an ``@example``).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import EXAMPLE_PLUGIN
from hypothesis import HealthCheck, settings

settings.register_profile("ci", deadline=None, suppress_health_check=[HealthCheck.too_slow],
                          derandomize=True)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("EMSBENCH_HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def spa_t8():
    from emsbench.vehicle import load_builtin_vehicle
    return load_builtin_vehicle("spa_t8")


@pytest.fixture(scope="session")
def p1_vehicle():
    from emsbench.vehicle import load_builtin_vehicle
    return load_builtin_vehicle("parallel_p1")


@pytest.fixture(scope="session")
def nedc_problem(spa_t8):
    from helpers import make_problem
    return make_problem(spa_t8, "nedc")


@pytest.fixture(scope="session")
def nedc_baseline(nedc_problem):
    from emsbench.resolve import make_strategy
    return make_strategy("baseline_cdcs", {}).solve(nedc_problem)


def _can_build_without_isolation() -> bool:
    """setuptools builds wheels by itself from 70.1 on; before that it needs ``wheel``."""
    import setuptools

    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


@pytest.fixture(scope="session")
def plugin_site(tmp_path_factory) -> Path:
    """Folder holding the installed example plugin (built from a copy: the source tree stays clean)."""
    work = tmp_path_factory.mktemp("example_plugin")
    source, target = work / "src", work / "site"
    shutil.copytree(EXAMPLE_PLUGIN, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    isolation = ["--no-build-isolation"] if _can_build_without_isolation() else []
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", *isolation,
                           "--target", str(target), str(source)],
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.fail(f"installing the example plugin failed:\n{proc.stdout}\n{proc.stderr}")
    return target


