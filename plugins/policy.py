"""``policy``: a trained policy (a learned agent) driving the route, interval by interval, on the judge.

The policy sees what the environment ``emsbench/PHEV-v0`` shows it (:mod:`emsbench.gym.observe`) and acts
through the same interface; each interval's control is the candidate of the split table it picks
(:class:`emsbench.gym.episode.Episode`).  So a learned agent gets the same table, figures, report and
``gap_to_optimum_pct`` as every other strategy.  The policy is a shipped policy's name, a policy file, a
Stable-Baselines3 model or a Python callable (:mod:`emsbench.gym.policies`).  Warm scenarios only: a soak
is refused.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from emsbench import hookimpl
from emsbench.errors import InfeasibleError, InputError
from emsbench.problem import Problem
from emsbench.strategy import Decisions, Strategy, StrategyOptions


class PolicyOptions(StrategyOptions):
    """Options of ``policy``."""

    policy: str = Field("reference", description="'reference' (the shipped reference agent of the problem's "
                        "vehicle), a shipped policy's name (reference_spa_t8), a policy file (.npz), a "
                        "Stable-Baselines3 model (.zip) or 'module:function'")
    interface: Literal["discrete", "continuous", "costate"] | None = Field(
        None, description="the action interface of a model or a callable (a policy file carries its own)")
    costates: list[float] | None = Field(None, description="the costates of a costate model or callable "
                                         "(default 21 from 1.5 to 4.5)")
    preview_s: float = Field(0.0, ge=0, description="the route preview of a model or a callable [s]")
    preview_step_s: float = Field(1.0, gt=0, description="the preview's spacing [s]")
    invalid_action: Literal["raise", "repair"] = Field(
        "raise", description="a discrete action the judge would refuse: fail the run, or repair it (counted "
        "in repaired_actions)")

    @model_validator(mode="after")
    def _loads(self):
        """The policy named loads (a shipped name, a policy file, a model, a callable), so that a study or a
        command with a bad one is refused before any run; ``reference`` is the run's vehicle's, found then."""
        from emsbench.gym.drives import costate_grid
        from emsbench.gym.policies import load_policy

        try:
            if self.costates is not None:
                costate_grid(self.costates)
            if self.policy.strip() != "reference":
                load_policy(self.policy, self.interface)
        except InputError as exc:
            raise ValueError(str(exc)) from None
        return self


class PolicyStrategy(Strategy):
    """A trained policy on the judge's interval-by-interval drive."""

    name = "policy"
    summary = "a trained policy (learned agent) acting interval by interval through the emsbench/PHEV-v0 interface"
    Options = PolicyOptions
    vehicle_families = ("parallel", "power_split", "series")

    def solve(self, problem: Problem) -> Decisions:
        from emsbench.gym.drives import costate_grid, drive_of
        from emsbench.gym.observe import choice, observation
        from emsbench.gym.policies import load_policy

        o = self.options
        if problem.scenario.soak is not None:
            raise InputError("the policy strategy runs warm scenarios: remove the soak", field="soak")
        act, interface, header = load_policy(reference_name(o.policy, problem.vehicle.name), o.interface)
        split = tuple(header.get("split", (41, 41, 41)))
        preview = (float(header.get("preview_s", o.preview_s)), float(header.get("preview_step_s", o.preview_step_s)))
        costates = header.get("costates", o.costates)
        if interface == "costate":
            costates = costate_grid(costates)
        drive = drive_of(problem, problem.grid.name, split, preview)
        names = header.get("observation_names")
        if names is not None and list(names) != drive.names:
            raise InputError(f"the policy observes {len(names)} entries ({header.get('vehicle', '?')}'s), the "
                             f"problem's vehicle {problem.vehicle.name!r} gives {len(drive.names)}", field="policy")
        ep = drive.episode
        repaired = 0
        while not ep.done:
            if not ep.accepted.any():
                raise ep.dead_end()
            info = {"action_mask": ep.accepted.ravel().copy(), "interval": ep.interval, "soc": ep.soc}
            action = act(observation(ep, drive.features), info)
            try:
                mode, k, fixed = choice(ep, interface, action, costates, o.invalid_action)
            except ValueError as exc:
                raise InfeasibleError(f"the policy's action at interval {ep.interval}: {exc}") from None
            repaired += fixed
            ep.step(mode, k)
        dec = ep.decisions()
        dec.info.update({"repaired_actions": int(repaired), "policy": str(o.policy), "interface": interface})
        return dec


def reference_name(spec: str, vehicle: str) -> str:
    """``spec``, with ``"reference"`` the shipped reference agent of ``vehicle`` (InputError if there is none)."""
    from emsbench.gym.policies import shipped_policies

    if spec.strip() != "reference":
        return spec
    name = f"reference_{vehicle}"
    if name not in shipped_policies():
        raise InputError(f"no reference agent is shipped for vehicle {vehicle!r} (shipped: "
                         f"{', '.join(shipped_policies()) or 'none'}); train one with "
                         f"scripts/train_reference_agent.py --vehicle {vehicle}", field="policy")
    return name


@hookimpl
def register_strategies(register):
    register(PolicyStrategy)
