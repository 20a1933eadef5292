"""Learning on the judge: a Gymnasium environment, and what a learned policy needs to run in studies.

- :class:`emsbench.gym.env.EmsEnv`, registered as ``emsbench/PHEV-v0`` when this package is imported
  (Gymnasium, the optional extra ``emsbench[rl]``)::

      import gymnasium
      env = gymnasium.make("emsbench.gym:emsbench/PHEV-v0", vehicle="spa_t8", cycles=["udds", "hwfet"])

- :mod:`emsbench.gym.episode`, :mod:`~emsbench.gym.observe` and :mod:`~emsbench.gym.policies`: the drive
  interval by interval, the observation and the actions, the policy files; numpy only, so the ``policy``
  strategy runs a trained policy without Gymnasium or a learning library.
"""

from __future__ import annotations

#: the environment's id
ENV_ID = "emsbench/PHEV-v0"


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the core install: the environment needs the extra, the rest does not
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="emsbench.gym.env:EmsEnv")


def __getattr__(name: str):
    if name == "EmsEnv":
        try:
            from emsbench.gym.env import EmsEnv
        except ModuleNotFoundError as exc:
            if exc.name != "gymnasium":
                raise
            raise ImportError("emsbench.gym.EmsEnv needs Gymnasium: pip install 'emsbench[rl]'") from None
        return EmsEnv
    raise AttributeError(f"module 'emsbench.gym' has no attribute {name!r}")


_register()
