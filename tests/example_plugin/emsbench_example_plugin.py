"""An example third-party emsbench plugin.

Provides the strategy ``late_sustain`` and the cycle ``example_hill``.  The
strategy shows composition through the registry: it asks emsbench for the
built-in ``baseline_cdcs`` strategy by name instead of importing another
plugin's module.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from emsbench import hookimpl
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
        from emsbench.registry import make_strategy

        baseline = make_strategy("baseline_cdcs", {"sustain_soc": self.options.sustain_soc})
        return baseline.solve(problem)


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


@hookimpl
def register_cycles(register):
    register("example_hill", example_hill, "300 s at 50 km/h with a 4 % climb (example plugin)")
