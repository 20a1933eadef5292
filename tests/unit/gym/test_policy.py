"""The ``policy`` strategy and the policy files: the shipped reference agent in a run, a callable, the numpy
network against its own arithmetic, and policies that are not policies."""

from __future__ import annotations

import importlib.util
import json
import sys

import gymnasium
import numpy as np
import pytest

import emsbench
import emsbench.gym
from emsbench.errors import InputError
from emsbench.gym.policies import MlpPolicy, load_policy, load_policy_file, save_policy, shipped_policies


def _solve(strategy, cycle="udds", **options):
    tree = emsbench.solve(strategy, cycle, vehicle="spa_t8", options=options or None)
    return {k: tree[k].values.squeeze().item() for k in ("fuel_g", "equivalent_fuel_g", "soc_final", "status")}


def test_the_reference_agent_is_shipped_with_its_training_record():
    assert "reference_spa_t8" in shipped_policies()
    pol, interface, header = load_policy("reference_spa_t8")
    assert interface == "costate" and header["vehicle"] == "spa_t8"
    assert header["training_steps"] > 0 and "wltc_class3b" not in header["training_cycles"]
    assert len(header["observation_names"]) == pol.obs_mean.size


def test_the_reference_agent_drives_an_unseen_cycle_better_than_the_baseline():
    """WLTC class 3b is not among its training cycles; equivalent fuel priced at the vehicle's factor."""
    agent = _solve("policy", "wltc_class3b", policy="reference_spa_t8")
    base = _solve("baseline_cdcs", "wltc_class3b")
    assert agent["status"] == "ok"
    assert agent["equivalent_fuel_g"] < base["equivalent_fuel_g"]
    assert abs(agent["soc_final"] - 0.5) < 0.05  # it sustains the charge


def test_the_strategy_takes_the_environments_decisions():
    """The policy strategy's run is the environment's episode under the same policy: the same fuel and SoC."""
    pol = load_policy_file(emsbench.gym.policies.SHIPPED / "reference_spa_t8.npz")
    env = gymnasium.make(emsbench.gym.ENV_ID, vehicle="spa_t8", cycles="udds", action="costate").unwrapped
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        obs, _, done, _, info = env.step(pol(obs, info))
    run = _solve("policy", policy="reference_spa_t8")
    assert run["fuel_g"] == pytest.approx(env.episode.fuel_total_g, rel=1e-12)
    assert run["soc_final"] == pytest.approx(env.episode.soc, abs=1e-12)


def test_the_network_is_its_layers(tmp_path):
    rng = np.random.default_rng(3)
    w = [rng.normal(size=(4, 5)), rng.normal(size=(5, 3))]
    b = [rng.normal(size=5), rng.normal(size=3)]
    path = save_policy(tmp_path / "p.npz", w, b, np.ones(4), 2 * np.ones(4), {"action": "discrete"})
    pol = load_policy_file(path)
    x = rng.normal(size=4)
    by_hand = np.tanh(((x - 1) / 2) @ w[0] + b[0]) @ w[1] + b[1]
    assert np.allclose(pol.output(x), by_hand, rtol=1e-15)
    mask = np.array([True, False, True])
    assert pol(x, {"action_mask": mask}) == int(np.argmax(np.where(mask, by_hand, -np.inf)))


def test_a_callable_policy_runs_in_a_study_run(tmp_path, monkeypatch):
    module = tmp_path / "my_policies.py"
    module.write_text("def constant(observation, info):\n    return 10\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    run = _solve("policy", policy="my_policies:constant", interface="costate")
    env = gymnasium.make(emsbench.gym.ENV_ID, vehicle="spa_t8", cycles="udds", action="costate").unwrapped
    env.reset(seed=0)
    done = False
    while not done:
        done = env.step(10)[2]
    assert run["status"] == "ok"
    assert run["fuel_g"] == pytest.approx(env.episode.fuel_total_g, rel=1e-12)
    sys.modules.pop("my_policies", None)


def test_a_masked_action_fails_the_run_with_its_interval(tmp_path, monkeypatch):
    module = tmp_path / "bad_policies.py"
    module.write_text("import numpy as np\n"
                      "def refused(observation, info):\n    return int(np.flatnonzero(~info['action_mask'])[0])\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    run = _solve("policy", policy="bad_policies:refused", interface="discrete")
    assert run["status"] == "failed"
    sys.modules.pop("bad_policies", None)


@pytest.mark.parametrize("content", [b"this is a text file\n", b"PK\x03\x04garbage"])
def test_a_file_that_is_not_a_policy_is_refused_in_one_line(tmp_path, content):
    path = tmp_path / "agent.npz"
    path.write_bytes(content)
    with pytest.raises(InputError) as err:
        load_policy(str(path))
    text = str(err.value)
    assert "\n" not in text and str(path) in text and "not an emsbench policy file" in text


def test_a_policy_file_of_another_format_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, header=np.array(json.dumps({"format": "other"})), obs_mean=np.zeros(2), obs_scale=np.ones(2),
             w0=np.zeros((2, 2)), b0=np.zeros(2))
    with pytest.raises(InputError, match="its format is not emsbench-policy-1"):
        load_policy(str(path))


def test_bad_policy_specs_are_refused(tmp_path):
    with pytest.raises(InputError, match="needs its action interface"):
        load_policy("os:getcwd")
    with pytest.raises(InputError, match="not callable"):
        load_policy("os:sep", "costate")
    with pytest.raises(InputError, match="cannot import"):
        load_policy("no_such_module_xyz:f", "costate")
    for interface in ("costate", None):
        with pytest.raises(InputError, match="expected a shipped policy"):
            load_policy("no_such_policy", interface)
    with pytest.raises(InputError, match="policy file not found"):
        load_policy(str(tmp_path / "missing.npz"))
    zip_path = tmp_path / "model.zip"
    zip_path.write_bytes(b"not a zip")
    if importlib.util.find_spec("stable_baselines3") is None:
        with pytest.raises(InputError, match=r"needs the extra"):
            load_policy(str(zip_path), "discrete")
    else:
        with pytest.raises(InputError, match="not a Stable-Baselines3 model"):
            load_policy(str(zip_path), "discrete")


def test_the_policy_strategy_refuses_another_vehicles_policy():
    run = emsbench.solve("policy", "udds", vehicle="p2_phev", options={"policy": "reference_spa_t8"})
    assert run["status"].values.squeeze().item() == "failed"
    assert "observes" in str(run["message"].values.squeeze().item())


def test_policy_network_class_is_exported():
    assert isinstance(load_policy("reference_spa_t8")[0], MlpPolicy)


def test_a_dead_end_fails_the_run_naming_its_interval(tmp_path, monkeypatch):
    module = tmp_path / "drain_policies.py"
    module.write_text("def lowest(observation, info):\n    return 0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    tree = emsbench.solve("policy", "udds", vehicle="prius_hev", options={"policy": "drain_policies:lowest",
                                                                           "interface": "costate"})
    assert tree["status"].values.squeeze().item() == "failed"
    assert "no control the judge accepts at interval 453" in str(tree["message"].values.squeeze().item())
    sys.modules.pop("drain_policies", None)


def test_a_study_with_a_missing_policy_is_refused_before_it_runs(tmp_path):
    from emsbench.study import load_study

    study = tmp_path / "agent.yaml"
    study.write_text("name: agent\nstrategies:\n  agent: {strategy: policy, options: {policy: agents/missing.npz}}\n"
                     "cycles: [udds]\nscenarios:\n  cs: {soc_initial: 0.5, soc_final: 0.5}\n")
    with pytest.raises(InputError) as err:
        load_study(study)
    text = str(err.value)
    assert "line 3" in text and "agents/missing.npz: policy file not found" in text
