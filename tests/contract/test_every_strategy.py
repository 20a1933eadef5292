"""One contract suite for every registered strategy: built-in and third-party alike.

The list comes from the registry, never by hand: a new built-in strategy is
checked the moment it registers.  Each one must pass the static contract
(:func:`emsbench.testing.check_strategy_class`) and solve a short charge-
sustaining route with decisions the evaluator accepts as ``ok``
(:func:`emsbench.testing.check_strategy`) on every shipped vehicle (P1+P4, P1, and two P2 cars with K0).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from emsbench.cycles import load_builtin_cycle, resample
from emsbench.errors import InputError
from emsbench.gym.policies import shipped_policies
from emsbench.problem import Problem, Scenario
from emsbench.registry import registries
from emsbench.testing import check_strategy, check_strategy_class

STRATEGIES = registries().strategies.names()


def _short_problem(vehicle_name: str) -> Problem:
    """NEDC's extra-urban part (400 s, from standstill to standstill), charge sustaining at 0.5.

    Extra-urban, so that every strategy can sustain the charge (on the urban
    part an engine-start logic cannot).
    """
    from emsbench.vehicle import load_builtin_vehicle

    grid = resample(load_builtin_cycle("nedc"), 1.0)
    full = Problem(grid, load_builtin_vehicle(vehicle_name), Scenario(0.5, 0.5))
    return full.segment(780, 1180, 0.5, 0.5)


@pytest.fixture(scope="module", params=["spa_t8", "parallel_p1", "p2_phev", "dpm_hev"])
def short_problem(request):
    return _short_problem(request.param)


@pytest.mark.parametrize("name", STRATEGIES)
def test_static_contract(name):
    check_strategy_class(registries().strategies.get(name))


@pytest.mark.parametrize("name", STRATEGIES)
def test_solves_a_short_route_the_evaluator_accepts(name, short_problem):
    cls = registries().strategies.get(name)
    if short_problem.vehicle.rear is None and name in ("erad_start_logic", "erad_start_torque_logic"):
        with pytest.raises(InputError, match="has no ERAD"):  # an ERAD logic on a car without one says why
            check_strategy(cls, short_problem)
        return
    if name == "policy" and f"reference_{short_problem.vehicle.name}" not in shipped_policies():
        with pytest.raises(InputError, match="no reference agent is shipped for vehicle"):  # and says so
            check_strategy(cls, short_problem)
        return
    result = check_strategy(cls, short_problem)
    # charge sustained within about 0.5 Ah (2 % SoC of spa_t8's 26.8 Ah pack; 9 % of DPM's 6 Ah one)
    charge_off_ah = abs(result.metrics["soc_final"] - 0.5) * short_problem.vehicle.battery.capacity_ah
    assert charge_off_ah <= 0.55 or cls.global_optimum


def test_third_party_strategies_pass_the_same_contract(plugin_site, tmp_path):
    """The example distribution's strategies, discovered through their entry points."""
    code = ("import sys\n"
            f"sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
            "from test_every_strategy import _short_problem\n"
            "from emsbench.registry import registries\n"
            "from emsbench.testing import check_strategy\n"
            "regs = registries().strategies\n"
            "third = [n for n in regs.names() if regs.entry(n).origin.distribution != 'emsbench']\n"
            "assert third, regs.names()\n"
            "for n in third:\n"
            "    check_strategy(regs.get(n), _short_problem('spa_t8'))\n"
            "print(' '.join(third))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("EMSBENCH_PLUGINS", "EMSBENCH_DISABLE_PLUGINS")}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(plugin_site), env.get("PYTHONPATH")]))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert {"late_sustain", "thermostat", "feedback_ecms"} <= set(proc.stdout.split())
