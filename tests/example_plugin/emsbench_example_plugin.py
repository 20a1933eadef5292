"""An example third-party emsbench plugin.

Provides the strategies ``late_sustain``, ``thermostat`` and
``feedback_ecms``, and the cycle ``example_hill``.  ``late_sustain`` shows
composition through the registry: it asks emsbench for the built-in
``baseline_cdcs`` strategy by name instead of importing another plugin's
module.  ``thermostat`` and ``feedback_ecms`` are strategies of one's own,
written from scratch with :mod:`emsbench.toolkit` (the documentation's tutorial
shows their code).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from emsbench import hookimpl, toolkit
from emsbench.strategy import Decisions, Strategy, StrategyOptions

HILL_GRADE = 0.04  # rise over run of the climb [-]


class LateSustainOptions(StrategyOptions):
    """Options of :class:`LateSustain`."""

    sustain_soc: float = Field(0.25, gt=0.0, lt=1.0,
                               description="SoC [-] below which the baseline sustains charge")


class LateSustain(Strategy):
    """Charge-depleting, then charge-sustaining at a configurable SoC, via the built-in baseline."""

    name = "late_sustain"
    summary = "CD/CS baseline sustaining charge at a chosen SoC (example plugin)"
    Options = LateSustainOptions

    def solve(self, problem) -> Decisions:
        """Solve with the registered ``baseline_cdcs`` at ``options.sustain_soc``."""
        from emsbench.resolve import make_strategy

        baseline = make_strategy("baseline_cdcs", {"sustain_soc": self.options.sustain_soc})
        return baseline.solve(problem)


class ThermostatOptions(StrategyOptions):
    """Options of :class:`Thermostat`."""

    band: float = Field(0.02, gt=0.0, lt=0.5, description="width [-] of the SoC band around the target")
    charge_kw: float = Field(10.0, ge=0.0, description="battery charging power [kW] while the engine runs")


class Thermostat(Strategy):
    """Engine on below a SoC band around the target, off above it."""

    name = "thermostat"
    summary = "engine on below a SoC band, off above it, charging at a set power (toolkit tutorial)"
    Options = ThermostatOptions

    def solve(self, problem) -> Decisions:
        o, target = self.options, problem.scenario.soc_final
        cands = toolkit.split_candidates(problem)
        engine, electric = toolkit.modes_where(problem, ice_on=True), toolkit.modes_where(problem, ice_on=False)
        soc, prev, engine_on, choices = problem.scenario.soc_initial, problem.initial_mode, False, []
        for i in range(problem.n_intervals):
            # hysteresis: start below the band, stop above it
            engine_on = soc < target - o.band / 2 or (engine_on and soc < target + o.band / 2)
            wanted = engine if engine_on else electric
            splits = (toolkit.admissible_splits(cands, i, soc, modes=wanted, prev_mode=prev)
                      or toolkit.admissible_splits(cands, i, soc, prev_mode=prev))  # whatever the car can do
            # the least fuel among splits charging at charge_kw or more (0 kW while the engine should be
            # off); on a tie, or where none charges that much, the most charging split
            charging = splits.p_batt_w <= (-o.charge_kw * 1e3 if engine_on else 0.0)
            j = np.lexsort((splits.p_batt_w, np.where(charging, splits.p_fuel_w, np.inf)))[0]
            choice = splits.choice(j)
            choices.append(choice)
            soc, prev = choice.soc_end, choice.mode  # choice.soc_end is toolkit.battery_step's
        return toolkit.to_decisions(problem, choices)


class FeedbackEcmsOptions(StrategyOptions):
    """Options of :class:`FeedbackEcms`."""

    costate: float | None = Field(None, gt=0.0, description="costate lambda_0 [-] on the SoC reference; "
                                  "default: the vehicle's equivalence factor")
    gain: float = Field(40.0, ge=0.0, description="costate added per unit of SoC below the reference [-]; "
                        "0 keeps the costate constant")


class FeedbackEcms(Strategy):
    """ECMS whose costate rises as the SoC falls below a reference that is linear in distance."""

    name = "feedback_ecms"
    summary = "ECMS with a SoC-feedback costate on a distance-based reference (toolkit tutorial)"
    Options = FeedbackEcmsOptions

    def solve(self, problem) -> Decisions:
        o, s0, sf = self.options, problem.scenario.soc_initial, problem.scenario.soc_final
        lam0 = problem.vehicle.equivalence_factor if o.costate is None else o.costate
        v = problem.speed_mps
        done = (np.cumsum(v) - v) / max(float(v.sum()), 1e-9)  # share of the distance at each interval start
        cands = toolkit.split_candidates(problem)
        soc, prev, choices, costates = s0, problem.initial_mode, [], []
        for i in range(problem.n_intervals):
            lam = max(lam0 + o.gain * (s0 + (sf - s0) * done[i] - soc), 0.0)
            choice = toolkit.best_split(cands, i, lam, soc, prev_mode=prev)  # min H dt + transition fuel
            soc = toolkit.battery_step(problem, soc, choice.p_batt_w, i, prev_mode=prev, mode=choice.mode)
            choices.append(choice)
            costates.append(lam)
            prev = choice.mode
        return toolkit.to_decisions(problem, choices, costate=np.array(costates))


def example_hill():
    """A 300 s, 1 Hz cycle: launch to 50 km/h, a 4 % climb from 100 s to 200 s, stop.

    Returns
    -------
    emsbench.cycles.Cycle
    """
    from emsbench.cycles import Cycle

    t = np.arange(301.0)
    v_kmh = np.interp(t, [0, 10, 30, 270, 290, 300], [0, 0, 50, 50, 0, 0])
    grade = np.where((t >= 100) & (t < 200), np.arctan(HILL_GRADE), 0.0)
    return Cycle(name="example_hill", time_s=t, speed_mps=v_kmh / 3.6, grade_rad=grade,
                 source="plugin:emsbench-example-plugin")


@hookimpl
def register_strategies(register):
    register(LateSustain)
    register(Thermostat)
    register(FeedbackEcms)


@hookimpl
def register_cycles(register):
    register("example_hill", example_hill, "300 s at 50 km/h with a 4 % climb (example plugin)")
