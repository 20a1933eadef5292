"""The learning environment ``emsbench/PHEV-v0``: Gymnasium's checker on every shipped vehicle, the judge's
cost of an episode's decisions, the mask, seeding, vectorised stepping and bad input."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import cycle_piece
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import emsbench.gym
from emsbench.errors import InputError
from emsbench.model.evaluator import evaluate
from emsbench.registry import registries

VEHICLES = sorted(registries().vehicles.names())


SHORT = cycle_piece("udds", 300)


def _env(vehicle="spa_t8", cycles=SHORT, **kw):
    return gymnasium.make(emsbench.gym.ENV_ID, vehicle=vehicle, cycles=cycles, **kw).unwrapped


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_check_env_passes_on_every_shipped_vehicle(vehicle):
    for action, invalid in (("discrete", "repair"), ("continuous", "raise"), ("costate", "raise")):
        env = _env(vehicle, action=action, invalid_action=invalid)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the checker's warnings too
            check_env(env, skip_render_check=True)


def _drive(env, pick, seed=0):
    obs, info = env.reset(seed=seed)
    total, done, steps = 0.0, False, 0
    while not done:
        assert env.observation_space.contains(obs)
        obs, reward, done, truncated, info = env.step(pick(env, info, steps))
        assert not truncated
        total += reward
        steps += 1
    return total, info


@pytest.mark.parametrize("vehicle", VEHICLES)
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1))
def test_summed_reward_is_the_judges_equivalent_fuel_of_the_same_decisions(vehicle, seed):
    """Random costates interval by interval: the episode's reward is minus what evaluate charges."""
    env = _env(vehicle, action="costate", equivalence_factor=2.5)
    rng = np.random.default_rng(seed)
    total, info = _drive(env, lambda e, i, n: int(rng.integers(len(e.costates))))
    if "dead_end" in info:
        return  # the SoC ran into a corner no control leaves: nothing for the judge to compare
    ep = env.episode
    ev = evaluate(ep.problem, ep.decisions(), equivalence_factor=2.5)
    assert ev.status == "ok", ev.message
    assert ev.metrics["fuel_g"] == pytest.approx(ep.fuel_total_g, rel=1e-12, abs=1e-9)
    assert ev.metrics["soc_final"] == pytest.approx(ep.soc, abs=1e-12)
    assert -total == pytest.approx(ev.metrics["equivalent_fuel_g"], rel=1e-10, abs=1e-9)


@pytest.mark.parametrize("vehicle", ["spa_t8", "prius_hev", "shev_rex"])
def test_random_masked_actions_are_what_the_judge_accepts(vehicle):
    """Uniform random actions from the mask, 150 intervals: the judge accepts every one; one masked action put
    in their place is one the judge flags at that interval."""
    env = _env(vehicle, cycles=cycle_piece("udds", 150))
    rng = np.random.default_rng(7)
    masks = []

    def pick(e, info, n):
        masks.append(info["action_mask"].copy())
        return int(rng.choice(np.flatnonzero(info["action_mask"])))

    total, info = _drive(env, pick)
    ep = env.episode
    if "dead_end" in info:
        pytest.skip("the random drive reached a dead end")
    ev = evaluate(ep.problem, ep.decisions())
    assert ev.status == "ok", ev.message
    assert -total == pytest.approx(ev.metrics["equivalent_fuel_g"], rel=1e-10)
    # a refused action: the judge flags its interval
    i = next(i for i, m in enumerate(masks) if (~m & env.episode.candidates.ok[i].ravel()).any())
    bad = int(np.flatnonzero(~masks[i] & ep.candidates.ok[i].ravel())[0])
    dec = ep.decisions()
    m, k = divmod(bad, env.n_candidates)
    t = ep.candidates.table
    dec.mode[i], dec.t_ice_nm[i], dec.t_isg_nm[i], dec.t_erad_nm[i] = m, t.t_ice_nm[i, m, k], t.t_isg_nm[i, m, k], \
        t.t_erad_nm[i, m, k]
    flagged = evaluate(ep.problem, dec)
    assert flagged.status == "infeasible" and flagged.violations[0].interval <= i + 1


def test_masked_action_raises_and_repair_is_reported():
    env = _env()
    _, info = env.reset(seed=0)
    bad = int(np.flatnonzero(~info["action_mask"])[0])
    with pytest.raises(ValueError, match="masked in interval 0"):
        env.step(bad)
    with pytest.raises(ValueError, match="outside the discrete action space"):
        env.step(env.action_space.n)
    fixed = _env(invalid_action="repair")
    fixed.reset(seed=0)
    _, _, _, _, info = fixed.step(bad)
    assert info["repaired"] is True
    cont = _env(action="continuous")
    cont.reset(seed=0)
    with pytest.raises(ValueError, match="outside the continuous action space"):
        cont.step(np.array([1.5, 0.0], dtype=np.float32))


def test_seeding_makes_episodes_reproducible():
    cycles = [cycle_piece("udds", 60), cycle_piece("hwfet", 60), cycle_piece("nedc", 60)]
    env = _env(cycles=cycles, action="costate")
    drawn = [env.reset(seed=s)[1]["cycle"] for s in (3, 3, 4, 5, 6, 7)]
    assert drawn[0] == drawn[1] and len(set(drawn)) > 1
    first = _drive(env, lambda e, i, n: n % len(e.costates), seed=11)
    again = _drive(env, lambda e, i, n: n % len(e.costates), seed=11)
    assert first[0] == again[0]
    assert env.reset(options={"cycle": "hwfet_60s"})[1]["cycle"] == "hwfet_60s"


def test_the_vectorised_environment_steps_every_copy():
    envs = gymnasium.make_vec(emsbench.gym.ENV_ID, num_envs=2, vectorization_mode="sync", vehicle="p2_phev",
                              cycles=cycle_piece("udds", 60), action="costate")
    obs, _ = envs.reset(seed=1)
    assert obs.shape == (2, envs.single_observation_space.shape[0])
    rewards = []
    for _ in range(61):
        obs, reward, _, _, _ = envs.step(np.array([10, 10]))
        rewards.append(reward)
    assert np.all(np.asarray(rewards)[:, 0] == np.asarray(rewards)[:, 1])
    envs.close()


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"vehicle": "no_such_car"}, "vehicle"),
    ({"cycles": "no_such_cycle"}, "cycles"),
    ({"cycles": []}, "cycles"),
    ({"scenario": {"soc_start": 0.5}}, "scenario.soc_start"),
    ({"scenario": "cs"}, "scenario"),
    ({"scenario": {"soc_initial": 1.5}}, "scenario.soc_initial"),
    ({"action": "mixed"}, "action"),
    ({"invalid_action": "ignore"}, "invalid_action"),
    ({"costates": [2.0, -1.0], "action": "costate"}, "costates"),
    ({"split": (41, 41)}, "split"),
    ({"preview_s": -1}, "preview_s"),
    ({"equivalence_factor": 0}, "equivalence_factor"),
    ({"window_s": (300, 100)}, "window_s"),
])
def test_bad_input_names_the_argument(kwargs, field):
    args = {"vehicle": "spa_t8", "cycles": SHORT, **kwargs}
    with pytest.raises(InputError) as err:
        gymnasium.make(emsbench.gym.ENV_ID, **args)
    assert err.value.field == field, str(err.value)


def test_preview_observes_the_speeds_ahead():
    env = _env(preview_s=5, preview_step_s=1, action="costate")
    obs, _ = env.reset(seed=0)
    names = env.observation_names
    assert names[-5:] == [f"preview_speed_{t}s_mps" for t in range(1, 6)]
    speeds = env.episode.problem.grid.speed_mps
    for _ in range(30):
        obs, *_ = env.step(10)
    i = env.episode.interval
    assert np.allclose(obs[-5:], speeds[i + 1:i + 6])
    assert obs[names.index("speed_mps")] == pytest.approx(speeds[i])


def test_a_window_is_the_judges_segment_of_the_route():
    """Episodes on parts of a route: their reward is minus the judge's equivalent fuel of the segment."""
    env = _env("p2_phev", cycles="udds", action="costate", window_s=(100, 400))
    rng = np.random.default_rng(5)
    for seed in (1, 2, 3):
        total, info = _drive(env, lambda e, i, n: int(rng.integers(8, 14)), seed=seed)
        ep = env.episode
        assert 100 <= ep.stop - ep.start <= 400 and (info["start"], info["stop"]) == (ep.start, ep.stop)
        seg = ep.problem.segment(ep.start, ep.stop, 0.5, 0.5)
        ev = evaluate(seg, ep.decisions())
        assert ev.status == "ok", ev.message
        assert -total == pytest.approx(ev.metrics["equivalent_fuel_g"], rel=1e-10)
    obs, _ = env.reset(seed=9)
    names = env.observation_names
    ep = env.episode
    assert obs[names.index("time_to_go_s")] == pytest.approx((ep.stop - ep.start) * 1.0)


def test_a_dead_end_ends_the_episode_with_its_penalty():
    """prius_hev at the lowest costate drains its pack: at 453 s of UDDS no control can drive on."""
    env = _env("prius_hev", cycles="udds", action="costate", dead_end_g=500.0)
    env.reset(seed=0)
    rewards, done, info = [], False, {}
    while not done:
        _, reward, done, _, info = env.step(0)
        rewards.append(reward)
    assert "no control the judge accepts at interval 453" in info["dead_end"]
    assert len(rewards) == 453 and rewards[-1] <= -500.0 < rewards[-2]
    assert env.episode.done and not info["action_mask"].any()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)


def test_a_cost_reward_sums_to_the_judges_total_cost():
    """The series car with a wear model, fuel, electricity and the pack priced: the episode's reward is minus
    the judge's total_cost of the same decisions."""
    objective = {"fuel_price_per_l": 1.8, "electricity_price_per_kwh": 0.3, "battery_price_per_kwh": 1500.0}
    env = _env("shev_rex", action="costate", reward="cost", scenario={"soc_initial": 0.6, "objective": objective})
    rng = np.random.default_rng(2)
    total, info = _drive(env, lambda e, i, n: int(rng.integers(len(e.costates))))
    assert "dead_end" not in info
    ep = env.episode
    ev = evaluate(ep.problem, ep.decisions())
    assert ev.status == "ok", ev.message
    assert ev.metrics["wear_cost"] > 0 and ev.metrics["electricity_cost"] != 0
    assert -total == pytest.approx(ev.metrics["total_cost"], rel=1e-10)
    with pytest.raises(InputError) as err:
        _env("shev_rex", reward="cost")
    assert err.value.field == "reward"
    with pytest.raises(InputError) as err:
        _env("shev_rex", reward="cost", scenario={"objective": {"fuel_price_per_l": -1}})
    assert err.value.field == "scenario.objective.fuel_price_per_l"
