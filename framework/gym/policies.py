"""Trained policies as the ``policy`` strategy runs them: emsbench's own policy files, Stable-Baselines3 models
and Python callables.

- **A policy file** (``.npz``, :func:`save_policy`): a multilayer perceptron's weights, the observation's
  normalisation and a JSON header (format, action interface, costates, preview, split resolution, the
  observation's names, what it was trained on).  :class:`MlpPolicy` runs it in numpy: no learning library
  needed.  A shipped policy is named by its file's stem (``reference_spa_t8``, in ``emsbench/gym/data``).
- **A Stable-Baselines3 model** (``.zip``), with the extra ``emsbench[rl]``: ``model.predict`` (deterministic;
  sb3-contrib's masked PPO gets the action mask).
- **A callable** ``"package.module:function"``: ``function(observation, info) -> action``, ``info`` holding
  ``action_mask``, ``interval`` and ``soc``.

Anything else is refused with one line (:class:`~emsbench.errors.InputError` naming the file).
"""

from __future__ import annotations

import importlib
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from emsbench.errors import InputError

#: the policy file's format
POLICY_FORMAT = "emsbench-policy-1"
#: the shipped policies' folder
SHIPPED = Path(__file__).resolve().parent / "data"
_ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}


@dataclass
class MlpPolicy:
    """A multilayer perceptron: ``x = (obs - mean) / scale``, hidden layers with ``activation``, a linear output.

    The output is the action's logits (``discrete``, masked by the judge's mask, and ``costate``: the
    largest wins, the first of equals) or the action itself (``continuous``: clipped to [0, 1]).
    """

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    obs_mean: np.ndarray
    obs_scale: np.ndarray
    header: dict[str, Any] = field(default_factory=dict)

    @property
    def interface(self) -> str:
        return self.header["action"]

    def output(self, observation) -> np.ndarray:
        """The network's output for one observation."""
        act = _ACTIVATIONS[self.header.get("activation", "tanh")]
        x = (np.asarray(observation, dtype=float) - self.obs_mean) / self.obs_scale
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            x = act(x @ w + b)
        return x @ self.weights[-1] + self.biases[-1]

    def __call__(self, observation, info) -> Any:
        out = self.output(observation)
        if self.interface == "continuous":
            return np.clip(out, 0.0, 1.0)
        if self.interface == "discrete":
            out = np.where(np.asarray(info["action_mask"], dtype=bool), out, -np.inf)
        return int(np.argmax(out))


def save_policy(path, weights, biases, obs_mean, obs_scale, header: dict[str, Any]) -> Path:
    """Write a policy file (``.npz``): the layers' weights (in, out) and biases, the normalisation, the header."""
    head = {"format": POLICY_FORMAT, "activation": "tanh", **header}
    arrays = {f"w{k}": np.asarray(w, dtype=float) for k, w in enumerate(weights)}
    arrays.update({f"b{k}": np.asarray(b, dtype=float) for k, b in enumerate(biases)})
    out = Path(path)
    np.savez_compressed(out, header=np.array(json.dumps(head, sort_keys=True)), obs_mean=np.asarray(obs_mean, float),
                        obs_scale=np.asarray(obs_scale, float), **arrays)
    return out


def load_policy_file(path) -> MlpPolicy:
    """A policy file (:func:`save_policy`); InputError naming it, in one line, if it is not one."""
    p = Path(path)
    if not p.is_file():
        raise InputError("policy file not found", source=str(p))
    if not zipfile.is_zipfile(p):
        raise InputError("not an emsbench policy file (not an .npz archive)", source=str(p))
    try:
        with np.load(p, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            n = sum(1 for key in data.files if key.startswith("w"))
            weights = [np.asarray(data[f"w{k}"], dtype=float) for k in range(n)]
            biases = [np.asarray(data[f"b{k}"], dtype=float) for k in range(n)]
            mean, scale = np.asarray(data["obs_mean"], dtype=float), np.asarray(data["obs_scale"], dtype=float)
    except Exception as exc:  # noqa: BLE001 - any unreadable content is the same one-line refusal
        why = f"no {str(exc.args[0]).split()[0]} in it" if isinstance(exc, KeyError) else type(exc).__name__
        raise InputError(f"not an emsbench policy file ({why})", source=str(p)) from None
    problems = _header_problems(header, weights, biases, mean, scale)
    if problems:
        raise InputError(f"not an emsbench policy file ({problems})", source=str(p))
    return MlpPolicy(weights, biases, mean, scale, header)


def _header_problems(header, weights, biases, mean, scale) -> str:
    if not isinstance(header, dict) or header.get("format") != POLICY_FORMAT:
        return f"its format is not {POLICY_FORMAT}"
    if header.get("action") not in ("discrete", "continuous", "costate"):
        return "its action interface is not discrete, continuous or costate"
    if header.get("activation", "tanh") not in _ACTIVATIONS:
        return f"unknown activation {header.get('activation')!r}"
    if not weights or mean.ndim != 1 or scale.shape != mean.shape or not np.all(scale > 0):
        return "no layers, or a bad normalisation"
    width = mean.size
    for w, b in zip(weights, biases, strict=True):
        if w.ndim != 2 or w.shape[0] != width or b.shape != (w.shape[1],):
            return "its layers do not chain"
        width = w.shape[1]
    if header.get("observation_names") is not None and len(header["observation_names"]) != mean.size:
        return "its observation names do not match its input"
    return ""


def load_policy(spec: str, interface: str | None = None):
    """The policy ``spec`` names, as ``(callable(observation, info) -> action, interface, header)``.

    ``spec``: a shipped policy's name, a policy file (``.npz``), a Stable-Baselines3 model (``.zip``) or
    ``"module:function"``; ``interface`` is the action interface of a model or a callable (a policy file
    carries its own).
    """
    text = str(spec).strip()
    shipped = SHIPPED / f"{text}.npz"
    if "/" not in text and "\\" not in text and ":" not in text and shipped.is_file():
        text = str(shipped)
    if text.lower().endswith(".npz"):
        pol = load_policy_file(text)
        return pol, pol.interface, pol.header
    if text.lower().endswith(".zip") or ":" in text:
        if interface is None:
            raise InputError("a Stable-Baselines3 model or a callable needs its action interface: set the option "
                             "'interface' (discrete, continuous or costate)", field="interface")
        return (_sb3_policy(text) if text.lower().endswith(".zip") else _callable(text)), interface, {}
    raise InputError(f"expected a shipped policy ({', '.join(shipped_policies()) or 'none'}), a .npz policy file, "
                     "a Stable-Baselines3 .zip or 'module:function'", source=text, field="policy")


def shipped_policies() -> list[str]:
    """The names of the shipped policy files."""
    return sorted(p.stem for p in SHIPPED.glob("*.npz"))


def _callable(text: str):
    module_name, _, attr = text.partition(":")
    try:
        obj = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise InputError(f"cannot import the policy ({type(exc).__name__}: {exc})", source=text,
                         field="policy") from None
    if not callable(obj):
        raise InputError(f"not a policy: {type(obj).__name__} is not callable", source=text, field="policy")
    return obj


def _sb3_policy(path: str):
    p = Path(path)
    if not p.is_file():
        raise InputError("policy file not found", source=str(p))
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise InputError("a Stable-Baselines3 model needs the extra: pip install 'emsbench[rl]'",
                         source=str(p)) from None
    classes = [sb3.PPO, sb3.DQN, sb3.A2C, sb3.SAC, sb3.TD3]
    try:
        from sb3_contrib import MaskablePPO

        classes.insert(0, MaskablePPO)
    except ImportError:
        pass
    for cls in classes:
        try:
            model = cls.load(str(p), device="cpu")
        except Exception:  # noqa: BLE001,S112 - not this algorithm's file: try the next
            continue
        masked = cls.__name__ == "MaskablePPO"

        def act(observation, info, model=model, masked=masked):
            kwargs = {"action_masks": info["action_mask"]} if masked else {}
            action, _ = model.predict(observation, deterministic=True, **kwargs)
            return action

        return act
    raise InputError("not a Stable-Baselines3 model (no algorithm loads it)", source=str(p))
