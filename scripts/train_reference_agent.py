"""Train the reference agent and write its policy file: ``framework/gym/data/reference_<vehicle>.npz``.

Not run by the test suite (it takes minutes and needs the extra): ``pip install -e ".[rl]"``, then

    python scripts/train_reference_agent.py            # --steps 1600000 --seed 2: the shipped agent

The agent: Stable-Baselines3's PPO (an actor and a critic of two hidden layers of 64, tanh) on
``emsbench/PHEV-v0`` with the ``costate`` action (21 costates from 1.5 to 4.5): in each interval it picks a
costate and the environment takes the candidate with the least H dt at that costate.  It learns on the
training cycles only, charge sustaining at SoC 0.5, on parts of them from 200 s to the whole cycle
(``window_s``), so that it learns to sustain the charge over any length of route.  It learns from a shaped reward (:class:`SocShaping`):
minus the fuel of each interval as the judge charges it, plus the change of a potential of the SoC,
``-(lambda (target - soc) Q U_oc(target) / LHV + w (100 (soc - target))^2)`` [g] (``--equivalence-factor``
lambda, ``--soc-weight`` w per %^2).  Summed over an episode (undiscounted) the potential's changes are the
potential at its end: the judge's linear price of ending off the target, spread over the intervals where the
SoC moves, plus a quadratic term that makes ending off the target costlier than the judge's linear price
alone (with that alone, any lambda below the route's own costate pays the agent to run the battery down).  The observation is
normalised by fixed scales written into the policy file, so the ``policy`` strategy runs it in numpy
(:class:`emsbench.gym.policies.MlpPolicy`).  The file's header records the training budget, the cycles and
the seed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

#: the cycles the agent learns on; the study studies/learned_agent.yaml scores it on others
TRAINING_CYCLES = ("udds", "hwfet", "nedc", "jc08", "artemis_urban", "artemis_rural", "sc03")
#: the observation's fixed normalisation per route entry (mean, scale); the modes' one-hot entries are kept
ROUTE_SCALES = {"speed_mps": (15.0, 15.0), "accel_mps2": (0.0, 1.0), "grade": (0.0, 0.05), "soc": (0.5, 0.05),
                "soc_error": (0.0, 0.05), "time_to_go_s": (900.0, 900.0), "distance_to_go_m": (10000.0, 10000.0)}
#: the episodes' lengths [s]: parts of the training cycles from 200 s to the whole (environment's window_s)
WINDOW_S = (200.0, 2000.0)
OUT = Path(__file__).resolve().parents[1] / "framework" / "gym" / "data"


def normalisation(names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The policy file's (mean, scale) per observation entry."""
    mean = np.array([ROUTE_SCALES.get(n, (0.0, 1.0))[0] for n in names])
    scale = np.array([ROUTE_SCALES.get(n, (0.0, 1.0))[1] for n in names])
    return mean, scale


def soc_potential_g(soc: float, target: float, vehicle, lam: float, weight: float) -> float:
    """The shaping potential of the SoC [g] (the module's formula)."""
    bat = vehicle.battery
    linear = lam * (target - soc) * bat.capacity_as * float(bat.ocv_v(target)) / (vehicle.engine.fuel_lhv_jpkg / 1e3)
    return -(linear + weight * (100.0 * (soc - target)) ** 2)


def make_env(vehicle: str, lam: float, weight: float, mean: np.ndarray, scale: np.ndarray):
    import gymnasium
    from gymnasium.wrappers import TransformObservation

    class SocShaping(gymnasium.Wrapper):
        """The training reward: minus the interval's fuel (and a dead end's penalty) plus the potential's change."""

        def reset(self, **kwargs):
            obs, info = self.env.reset(**kwargs)
            self._phi = self._potential(info["soc"])
            return obs, info

        def step(self, action):
            obs, _, terminated, truncated, info = self.env.step(action)
            phi = self._potential(info["soc"])
            reward = -info["fuel_g"] - (self.env.unwrapped.dead_end_g if "dead_end" in info else 0.0)
            reward, self._phi = reward + phi - self._phi, phi
            return obs, float(reward), terminated, truncated, info

        def _potential(self, soc):
            ep = self.env.unwrapped.episode
            return soc_potential_g(soc, ep.problem.scenario.soc_final, ep.problem.vehicle, lam, weight)

    env = SocShaping(gymnasium.make("emsbench.gym:emsbench/PHEV-v0", vehicle=vehicle, cycles=list(TRAINING_CYCLES),
                                    action="costate", equivalence_factor=lam, window_s=WINDOW_S))
    space = gymnasium.spaces.Box(-np.inf, np.inf, shape=env.observation_space.shape, dtype=np.float32)
    return TransformObservation(env, lambda o: ((o - mean) / scale).astype(np.float32), space)


def export(model, names, mean, scale, header: dict, path: Path) -> Path:
    """The PPO actor's layers as a policy file (torch's Linear weights are (out, in): transposed)."""
    from emsbench.gym.policies import save_policy

    net = model.policy
    linears = [m for m in net.mlp_extractor.policy_net if hasattr(m, "weight")] + [net.action_net]
    weights = [m.weight.detach().cpu().numpy().T for m in linears]
    biases = [m.bias.detach().cpu().numpy() for m in linears]
    return save_policy(path, weights, biases, mean, scale, {**header, "observation_names": names})


def check_export(model, path: Path, env) -> None:
    """The policy file picks the model's actions (deterministic) on a drive of UDDS: refuse to ship it otherwise."""
    from emsbench.gym.policies import load_policy_file

    pol = load_policy_file(path)
    obs, info = env.reset(seed=0)
    done, n = False, 0
    while not done:
        ours = pol(obs, info)
        theirs, _ = model.predict((obs - pol.obs_mean) / pol.obs_scale, deterministic=True)
        if ours != int(theirs):
            raise SystemExit(f"the exported policy differs from the model at interval {n}: {ours} vs {theirs}")
        obs, _, done, _, info = env.step(ours)
        n += 1
    print(f"the policy file picks the model's action in all {n} intervals of UDDS")


def main() -> None:
    import gymnasium
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    import emsbench
    import emsbench.gym  # registers the environment

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="spa_t8")
    ap.add_argument("--steps", type=int, default=1_600_000)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--envs", type=int, default=4)
    ap.add_argument("--equivalence-factor", type=float, default=3.0)
    ap.add_argument("--soc-weight", type=float, default=10.0, help="the quadratic SoC term's weight [g per %%^2]")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    probe = gymnasium.make("emsbench.gym:emsbench/PHEV-v0", vehicle=args.vehicle, cycles="udds", action="costate")
    names = probe.unwrapped.observation_names
    costates = probe.unwrapped.costates.tolist()
    mean, scale = normalisation(names)
    venv = DummyVecEnv([lambda: make_env(args.vehicle, args.equivalence_factor, args.soc_weight, mean, scale)]
                       * args.envs)
    venv.seed(args.seed)
    model = PPO("MlpPolicy", venv, n_steps=2048, batch_size=256, gamma=0.999, gae_lambda=0.95, ent_coef=0.0,
                learning_rate=3e-4, seed=args.seed, device="cpu", verbose=1)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - t0
    header = {"action": "costate", "costates": costates, "preview_s": 0.0, "preview_step_s": 1.0,
              "split": [41, 41, 41], "vehicle": args.vehicle, "algorithm": "stable-baselines3 PPO",
              "training_cycles": list(TRAINING_CYCLES), "window_s": list(WINDOW_S), "training_steps": args.steps,
              "training_time_s": train_s, "seed": args.seed, "equivalence_factor": args.equivalence_factor,
              "soc_weight_g_per_pct2": args.soc_weight, "scenario": "charge sustaining, 0.5",
              "emsbench_version": emsbench.__version__}
    path = export(model, names, mean, scale, header, args.out or OUT / f"reference_{args.vehicle}.npz")
    check_export(model, path, probe)
    print(f"trained {args.steps} steps in {train_s:.0f} s; wrote {path}")


if __name__ == "__main__":
    main()
