"""``ddp_ecms``: the developed EMS of the thesis (chapter 5, Figure 5.10).

Deterministic dynamic programming over the operating modes (5.3) whose stage
cost is the ECMS power split's minimised Hamiltonian H = P_f + lambda P_ech
(5.5) plus the transition costs of engine starts, downshifts and ERAD
synchronisation (5.4); bisection on the costate lambda to meet the SoC
target (5.6); solution split while the SoC leaves its window (5.7).  The
battery is evaluated at the mean of each segment's initial and final SoC, as
in the thesis.  By default the bisection matches the final SoC that the
shared evaluator computes forward; ``match: planned`` reproduces the thesis's
matching of the planned xi_0.
"""

from __future__ import annotations

from pydantic import Field

from emsbench import hookimpl
from emsbench.errors import InputError
# the optimisers are imported in solve, so that loading the plugin (emsbench list) does not import them
from emsbench.optimal.options import (
    CostateSearchOptions,
    TemperaturePoints,
    build_table,
    record_search,
    search_settings,
)
from emsbench.problem import Problem
from emsbench.strategy import Decisions, Strategy


class DdpEcmsOptions(CostateSearchOptions):
    """Options of ``ddp_ecms``: power-split resolution, costate search, solution split, driveability."""

    min_ice_on_s: float = Field(0.0, ge=0, le=600, description="driveability: shortest engine run [s], "
                                "enforced exactly by a dwell counter in the DP state (0 = off, as in the thesis)")
    min_gear_dwell_s: float = Field(0.0, ge=0, le=600, description="driveability: shortest time an engaged gear "
                                    "is held [s], enforced exactly (0 = off, as in the thesis)")
    temperature_points: TemperaturePoints = Field(
        0, ge=0, le=401, description="with a scenario's soak: the engine block's temperature as a state of the mode "
        "DP on this many grid points, the split warm (0: plan warm, as in the thesis; else at least 3; not with dwell "
        "times)")


class DdpEcms(Strategy):
    """The thesis's DDP/ECMS strategy with costate bisection and solution split."""

    name = "ddp_ecms"
    vehicle_families = ("parallel", "power_split", "series")
    summary = "DDP over operating modes with ECMS power split, costate bisection and solution split (thesis ch. 5)"
    Options = DdpEcmsOptions

    def solve(self, problem: Problem) -> Decisions:
        from emsbench.optimal.planner import DdpPlanner
        from emsbench.optimal.search import solve_with_costate

        o = self.options
        table, build = build_table(problem, o)

        warm_up = o.temperature_points and problem.scenario.engine_start_c(problem.vehicle) is not None
        if warm_up and (o.min_ice_on_s or o.min_gear_dwell_s):
            raise InputError("ddp_ecms: temperature_points and the dwell times (min_ice_on_s, min_gear_dwell_s) "
                             "cannot be combined; set one of them to 0", field="temperature_points")

        def make_planner(sub: Problem, start: int, stop: int) -> DdpPlanner:
            soc_ref = 0.5 * (sub.scenario.soc_initial + sub.scenario.soc_final)
            if warm_up and start == 0 and stop == problem.n_intervals:  # the whole route: its start temperature
                from emsbench.optimal.planner_thermal import TemperatureDdpPlanner

                return TemperatureDdpPlanner(sub, table.segment(start, stop), soc_ref, o.temperature_points)
            return DdpPlanner(sub, table.segment(start, stop), soc_ref, min_ice_on_s=o.min_ice_on_s,
                              min_gear_dwell_s=o.min_gear_dwell_s)

        outcome = solve_with_costate(problem, make_planner, search_settings(o))
        return record_search(outcome.decisions, outcome, build)


@hookimpl
def register_strategies(register):
    register(DdpEcms)
