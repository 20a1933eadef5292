"""``emsbench bench --env [N]``: how fast the learning environment ``emsbench/PHEV-v0`` steps.

On ``spa_t8`` (20 modes x 42 candidates) and WLTC class 3b (1800 intervals), charge sustaining at 0.5:

- ``setup_s``: making the environment and its first reset, which build the route's problem and judge its
  split table's candidates (once per route and environment; later resets reuse them);
- per action interface, one environment driving whole episodes (``discrete``: a uniformly random action
  from the mask; ``continuous``: uniform random numbers; ``costate``: a random costate): ``episode_s``,
  the median over ``repeat`` episodes, and ``steps_per_s``;
- the vectorised environment (Gymnasium's ``SyncVectorEnv`` and ``AsyncVectorEnv``, N copies, costate
  actions) stepping N x 1800 steps: ``steps_per_s`` over all copies.

The aim (issue tracker): a WLTC episode in well under a second.  A benchmark reports; it fails nothing.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from emsbench.text import format_table

VEHICLE, CYCLE = "spa_t8", "wltc_class3b"


def _episode(env, rng, kind: str) -> int:
    _, info = env.reset(seed=int(rng.integers(2**31)))
    done, steps = False, 0
    while not done:
        if kind == "discrete":
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
        elif kind == "continuous":
            action = rng.random(2).astype(np.float32)
        else:
            action = int(rng.integers(env.action_space.n))
        _, _, done, _, info = env.step(action)
        steps += 1
    return steps


def run_env_bench(num_envs: int = 2, repeat: int = 5, progress=None, cycle: Any = CYCLE) -> list[dict[str, Any]]:
    """The records: one per action interface (one environment), then one per vectorisation mode (``cycle``: a
    name or a :class:`~emsbench.cycles.Cycle`, for the tests' short route)."""
    import gymnasium

    import emsbench.gym

    records: list[dict[str, Any]] = []
    rng = np.random.default_rng(0)
    for kind in ("discrete", "continuous", "costate"):
        if progress is not None:
            progress(f"bench: environment, {kind} actions x{repeat} ...")
        t0 = time.perf_counter()
        env = gymnasium.make(emsbench.gym.ENV_ID, vehicle=VEHICLE, cycles=cycle, action=kind).unwrapped
        env.reset(seed=0)
        setup = time.perf_counter() - t0
        _episode(env, rng, kind)  # the kernels compiled (or loaded from the cache) outside the figures
        times, steps = [], 0
        for _ in range(repeat):
            t0 = time.perf_counter()
            steps = _episode(env, rng, kind)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        records.append({"kind": "env", "action": kind, "envs": 1, "vehicle": VEHICLE, "cycle": env.drive.name,
                        "steps": steps, "setup_s": setup, "episode_s": med, "steps_per_s": steps / med})
    for mode in ("sync", "async"):
        if progress is not None:
            progress(f"bench: environment, {num_envs} copies ({mode}) ...")
        envs = gymnasium.make_vec(emsbench.gym.ENV_ID, num_envs=num_envs, vectorization_mode=mode,
                                  vehicle=VEHICLE, cycles=cycle, action="costate")
        envs.reset(seed=0)
        n_steps = records[0]["steps"]
        t0 = time.perf_counter()
        for _ in range(n_steps):
            envs.step(rng.integers(envs.single_action_space.n, size=num_envs))
        elapsed = time.perf_counter() - t0
        envs.close()
        records.append({"kind": "env", "action": "costate", "envs": num_envs, "vectorisation": mode,
                        "vehicle": VEHICLE, "cycle": records[0]["cycle"], "steps": n_steps * num_envs,
                        "episode_s": None,
                        "setup_s": None, "steps_per_s": n_steps * num_envs / elapsed})
    return records


def format_env_bench(records: list[dict[str, Any]]) -> str:
    """Plain-text table of the environment's records."""
    head = ["environment", "copies", "steps", "make + reset [s]", "episode [s]", "steps/s"]
    rows = []
    for r in records:
        name = f"{r['action']} actions" + (f", {r['vectorisation']} vector" if r.get("vectorisation") else "")
        rows.append([name, str(r["envs"]), str(r["steps"]), "-" if r["setup_s"] is None else f"{r['setup_s']:.2f}",
                     "-" if r["episode_s"] is None else f"{r['episode_s']:.3f}", f"{r['steps_per_s']:.0f}"])
    where = f"{records[0]['vehicle']}, {records[0]['cycle']}" if records else VEHICLE
    return (f"emsbench/PHEV-v0 on {where}, charge sustaining at 0.5 (aim: a WLTC episode well under 1 s)\n"
            + format_table(head, rows))
