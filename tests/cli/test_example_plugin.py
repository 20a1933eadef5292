"""A third-party plugin end to end: build and install ``tests/example_plugin``, then use it.

The distribution is installed into a temporary folder (not the test
environment) and the command line runs in subprocesses with that folder on
``PYTHONPATH``, so discovery goes through real entry-point metadata.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from helpers import EXAMPLE_PLUGIN, make_problem

EXAMPLE = EXAMPLE_PLUGIN
PROJECT = tomllib.loads((EXAMPLE / "pyproject.toml").read_text("utf-8"))["project"]


def emsbench(plugin_site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("EMSBENCH_PLUGINS", "EMSBENCH_DISABLE_PLUGINS")}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(plugin_site), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "emsbench", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=600)


def test_list_shows_the_plugin_with_its_distribution_and_version(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "list", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    listing = json.loads(proc.stdout)
    strategies = {s["name"]: s for s in listing["strategies"]}
    for name in ("late_sustain", "thermostat", "feedback_ecms"):
        strategy = strategies[name]
        assert (strategy["plugin"], strategy["distribution"], strategy["version"]) == (
            "example", PROJECT["name"], PROJECT["version"])
    cycle = {c["name"]: c for c in listing["cycles"]}["example_hill"]
    assert (cycle["distribution"], cycle["version"]) == (PROJECT["name"], PROJECT["version"])
    assert "nedc" in {c["name"] for c in listing["cycles"]}  # the built-ins are still there


def test_plugin_cycle_is_usable_by_name_and_in_routes(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "cycles", "example_hill", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    row = proc.stdout.splitlines()[-1].split()
    assert row[0] == "example_hill" and float(row[1]) == 300.0
    proc = emsbench(plugin_site, "cycles", "example_hill*2+nedc", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (stats,) = json.loads(proc.stdout)
    assert stats["has_grade"] and stats["duration_s"] == pytest.approx(300 + 1 + 300 + 1 + 1180)


def test_plugin_strategy_passes_the_static_contract(plugin_site, tmp_path):
    code = ("from emsbench.testing import check_strategy_class\n"
            "import emsbench_example_plugin as m\n"
            "for cls in (m.LateSustain, m.Thermostat, m.FeedbackEcms):\n"
            "    check_strategy_class(cls)\n")
    env = dict(os.environ, PYTHONPATH=str(plugin_site))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_plugin_strategy_solves_through_the_registry(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "solve", "--strategy", "late_sustain", "--cycle", "nedc",
                    cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "fuel" in proc.stdout


def test_plugin_option_errors_are_reported_as_input_errors(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "solve", "--strategy", "late_sustain", "--cycle", "nedc",
                    "--option", "sustain_soc=1.5", cwd=tmp_path)
    assert proc.returncode == 2
    assert "late_sustain" in proc.stderr and "sustain_soc" in proc.stderr


def test_a_toolkit_strategy_solves_through_the_command_line_with_an_option(plugin_site, tmp_path):
    """(The contract suite runs both toolkit strategies through the registry in a subprocess.)"""
    proc = emsbench(plugin_site, "solve", "--strategy", "feedback_ecms", "--cycle", "example_hill",
                    "--option", "gain=30", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "fuel" in proc.stdout


# ---------------------------------------------------------------- the tutorial's strategies, imported directly

@pytest.fixture(scope="module")
def example():
    """The example plugin's module, imported from its file (its behaviour, not its installation)."""
    spec = importlib.util.spec_from_file_location("emsbench_example_plugin_src",
                                                  EXAMPLE_PLUGIN / "emsbench_example_plugin.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("vehicle", ["spa_t8", "p2_phev"])
def test_thermostat_switches_the_engine_at_its_band(example, vehicle):
    """UDDS's first 600 s from SoC 0.52 to 0.50: the engine starts below the band (0.49) and stops above it
    (0.51), wherever the wanted modes admit a split; the evaluator accepts the run."""
    from emsbench import toolkit
    from emsbench.model.evaluator import evaluate
    from emsbench.resolve import resolve_vehicle

    problem = make_problem(resolve_vehicle(vehicle), "udds").segment(0, 600, 0.52, 0.50)
    strategy = example.Thermostat(band=0.02)
    dec = strategy.solve(problem)
    ev = evaluate(problem, dec)
    assert ev.status == "ok", ev.message
    soc = dec.planned_soc
    np.testing.assert_allclose(ev.timeseries["soc"].values, soc[:-1], rtol=0, atol=1e-12)
    cands = toolkit.split_candidates(problem)
    engine, electric = toolkit.modes_where(problem, ice_on=True), toolkit.modes_where(problem, ice_on=False)
    prevs = np.r_[problem.initial_mode, dec.mode[:-1]]
    wanted_on = np.zeros(problem.n_intervals, dtype=bool)  # the hysteresis, from the SoC reached
    for i in range(problem.n_intervals):
        wanted_on[i] = soc[i] < 0.49 or (i > 0 and wanted_on[i - 1] and soc[i] < 0.51)
    assert np.sum(np.diff(wanted_on.astype(int)) == 1) >= 1 and np.sum(np.diff(wanted_on.astype(int)) == -1) >= 1
    ran = problem.ice_on[dec.mode]
    checked = 0
    for i in range(problem.n_intervals):
        wanted = engine if wanted_on[i] else electric
        if len(toolkit.admissible_splits(cands, i, soc[i], modes=wanted, prev_mode=int(prevs[i]))):
            assert ran[i] == wanted_on[i], (i, soc[i])
            checked += 1
    assert checked > 0.8 * problem.n_intervals


def test_feedback_ecms_holds_its_reference_at_the_cost_of_an_ecms(example):
    """NEDC's last ECE and the EUDC (600 s), charge sustaining on spa_t8: the feedback brings the final SoC
    closer to the target than a constant costate does, and the SoC-corrected fuel is that of a good
    ECMS: not below ddp_ecms's (the optimum's neighbour) by more than its grid, at most 10 % above."""
    from emsbench.model.evaluator import evaluate
    from emsbench.resolve import make_strategy, resolve_vehicle

    problem = make_problem(resolve_vehicle("spa_t8"), "nedc").segment(580, 1180, 0.5, 0.5)
    fb = evaluate(problem, example.FeedbackEcms().solve(problem))
    const_dec = example.FeedbackEcms(gain=0.0).solve(problem)
    const = evaluate(problem, const_dec)
    ddp = evaluate(problem, make_strategy("ddp_ecms", {}).solve(problem))
    assert fb.status == const.status == ddp.status == "ok"
    assert np.all(const_dec.costate == problem.vehicle.equivalence_factor)
    assert abs(fb.metrics["soc_final"] - 0.5) < 0.5 * abs(const.metrics["soc_final"] - 0.5)
    ratio = fb.metrics["equivalent_fuel_g"] / ddp.metrics["equivalent_fuel_g"]
    assert 0.995 <= ratio <= 1.10, ratio
