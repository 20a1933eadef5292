"""``global_dp``: the global optimum by full dynamic programming (beyond the thesis, its future work 9.2).

Dynamic programming over the SoC (a grid over the scenario's window) and the
operating mode, with the ``ddp_ecms`` power-split candidates, the transition
costs and the evaluator's SoC-dependent battery; the final SoC at or above
the target through an exact boundary line.  The method is described in
:mod:`emsbench.optimal.global_dp`.  It is the yardstick of the studies'
``gap_to_optimum_pct``.

Band refinement (``refine``): the grid's resolution limits the figure (the
DP's cost-to-go converges from above as the grid is refined, see ``emsbench
bench``).  After the solve over the whole window, each refinement pass puts
the same number of grid points over the SoC band the solution used, widened
by ``band_margin`` on both sides, and solves again.  The narrower window is a
restriction of the problem, so the refined solution is feasible; it is kept
only when its SoC stays clear of the band's artificial edges (else the band
is widened and tried again) and its fuel is not higher.

The engine's warm-up (a scenario's ``soak``): the block's temperature is a
second state on ``temperature_points`` grid points, the SoC grid
``thermal_soc_points`` (:mod:`emsbench.optimal.global_dp_thermal`).  The warm
plan on ``soc_points`` is solved too, and of the two plans the one the judge
charges less (its fuel, with a study's prices plus its wear and NOx in fuel) is returned: the finer SoC
grid of the warm plan can be worth more than the temperature on a car whose
warm-up planning saves little.  Both costs are in the run's internals
(``temperature_plan_cost``, ``warm_plan_cost``, ``plans_with_temperature``).

``temperature_state: catalyst`` (with a study's NOx price): the catalyst's
temperature is the second state instead, each candidate's NOx priced through
the conversion at the catalyst's temperature: when to run the engine to light
the catalyst (:class:`emsbench.optimal.global_dp_thermal.CatalystState`).
"""

from __future__ import annotations

import copy
import multiprocessing
import sys
from contextlib import contextmanager

import numpy as np
from typing import Literal

from pydantic import Field

from emsbench import hookimpl
# the optimisers are imported where used, so that loading the plugin (emsbench list) does not import them
from emsbench.optimal.options import SplitGridOptions, TemperaturePoints, build_table
from emsbench.problem import Problem
from emsbench.strategy import Decisions, Strategy


class GlobalDpOptions(SplitGridOptions):
    """Options of ``global_dp``."""

    soc_points: int = Field(1001, ge=11, le=20001, description="SoC grid points over the scenario's SoC window "
                            "(uniform, both ends included)")
    refine: int = Field(1, ge=0, le=5, description="band-refinement passes: the same number of points over "
                        "the SoC band the solution used (0 = the window's grid only)")
    band_margin: float = Field(0.02, gt=0, le=0.5, description="SoC added below and above the used band in a "
                               "refinement pass (doubled when the solution touches the band's edge)")
    temperature_points: TemperaturePoints = Field(
        31, ge=0, le=401, description="engine temperature grid points where the scenario has a soak: the engine's "
        "warm-up as a second state (0: plan with the warm engine, the judge charging the cold engine's fuel; else at "
        "least 3)")
    thermal_soc_points: int = Field(201, ge=11, le=20001, description="SoC grid points with the engine's "
                                    "temperature as a state (in place of soc_points)")
    temperature_state: Literal["engine", "catalyst"] = Field(
        "engine", description="the temperature that is the second state with a soak: the engine block's, or the "
        "catalyst's (with a NOx price: each candidate's NOx through the conversion at the catalyst's temperature, "
        "when to run the engine to light it)")

    def grid_points(self, problem: Problem) -> tuple[int, int]:
        """The SoC and temperature grid points of a problem: (``thermal_soc_points``, ``temperature_points``) with a
        soak and a temperature grid, else (``soc_points``, 0)."""
        if self.temperature_points and problem.scenario.engine_start_c(problem.vehicle) is not None:
            return self.thermal_soc_points, self.temperature_points
        return self.soc_points, 0


def _with_window(problem: Problem, lo: float, hi: float) -> Problem:
    sub = copy.copy(problem)
    sub.soc_min, sub.soc_max = float(lo), float(hi)
    return sub


@contextmanager
def _progress(total_intervals: int, passes: int):
    """A progress bar on stderr for an interactive ``emsbench solve`` over ``passes`` backward passes of every
    interval (main process and a terminal only: study workers and tests stay quiet, the study runner shows its
    own bar)."""
    if not (sys.stderr.isatty() and multiprocessing.current_process().name == "MainProcess"):
        yield None
        return
    from tqdm import tqdm
    bar = tqdm(total=total_intervals * passes, desc="global_dp backward pass", unit="interval",
               file=sys.stderr, leave=False)
    try:
        yield lambda done, n: bar.update(1)
    finally:
        bar.close()


class GlobalDp(Strategy):
    """Global optimum of fuel by DP over (SoC grid, previous mode)."""

    name = "global_dp"
    vehicle_families = ("parallel", "power_split", "series")
    summary = "global optimum: dynamic programming over SoC grid and mode with the ddp_ecms candidates"
    Options = GlobalDpOptions
    global_optimum = True

    @classmethod
    def memory_estimate_bytes(cls, options, n_intervals: int, n_modes: int) -> int:
        from emsbench.optimal.global_dp import memory_estimate_bytes

        return memory_estimate_bytes(n_intervals, n_modes, options.soc_points)

    def solve(self, problem: Problem) -> Decisions:
        o = self.options
        p = problem
        if o.temperature_state == "catalyst" and o.grid_points(p)[1] and not p.scenario.nox_weight_g_per_g(p.vehicle):
            from emsbench.errors import InputError

            raise InputError("temperature_state: catalyst plans the catalyst's light-off for the tailpipe NOx's "
                             "price: the scenario needs a soak and an objective with nox_price_per_g above 0",
                             field="temperature_state")
        table, build = build_table(p, o)
        passes = (1 + o.refine) * (2 if o.grid_points(p)[1] else 1)
        with _progress(p.n_intervals, passes) as progress:
            return self._solve(p, table, build, progress)

    def _solve(self, p: Problem, table, build: float, progress) -> Decisions:
        o = self.options
        soc_points, temp_points = o.grid_points(p)
        sol, passes, backward = self._refined(p, table, (soc_points, temp_points), progress)
        info: dict = {}
        message = ""
        if temp_points:  # with the temperature: the better, judged cold, of that plan and the warm one's
            warm, warm_passes, warm_backward = self._refined(p, table, (o.soc_points, 0), progress)
            backward += warm_backward
            costs = [_judged_cost(p, s.decisions) for s in (sol, warm)]
            info = {"temperature_points": temp_points, "catalyst_state": int(o.temperature_state == "catalyst"),
                    "temperature_grid_min_c": float(sol.grid_c[0]),
                    "temperature_grid_max_c": float(sol.grid_c[-1]), "temperature_plan_cost": costs[0],
                    "warm_plan_cost": costs[1], "plans_with_temperature": int(costs[0] <= costs[1])}
            if costs[1] < costs[0]:
                sol, passes, soc_points = warm, warm_passes, o.soc_points
            plans = [f"the plan with the {o.temperature_state}'s temperature", "the warm plan"]
            a, b = (0, 1) if costs[0] <= costs[1] else (1, 0)
            message = f"kept {plans[a]}: {costs[a]:.3f} g judged cold, {plans[b]} {costs[b]:.3f} g"
        dec = sol.decisions
        dec.message = message or dec.message
        dec.info.update(info)
        dec.info.update({
            "soc_points": soc_points,
            "soc_grid_step": float(sol.grid[1] - sol.grid[0]),
            "soc_grid_min": float(sol.grid[0]),
            "soc_grid_max": float(sol.grid[-1]),
            "dp_value_g": sol.value_g,
            "readout_fuel_g": sol.fuel_g,
            "refine_band_min": np.array([q[0] for q in passes]),
            "refine_band_max": np.array([q[1] for q in passes]),
            "refine_fuel_g": np.array([q[2] for q in passes]),
            "build_time_s": build,
            "backward_time_s": backward,
            "forward_time_s": sol.forward_time_s,
            "readout_recoveries": sol.recoveries,
        })
        return dec

    def _refined(self, p: Problem, table, points: tuple[int, int], progress):
        """The solve over the window and its band-refinement passes (module docstring) on ``points`` = (SoC,
        temperature) grid points: (the solution kept, the passes (band, fuel, kept), the backward time [s])."""
        from emsbench.optimal.global_dp import solve_global

        o = self.options
        soc_points, temp_points = points
        sol = solve_global(p, table, soc_points, progress=progress, temp_points=temp_points,
                           temp_state=o.temperature_state)
        passes = [(p.soc_min, p.soc_max, sol.fuel_g, True)]
        backward = sol.backward_time_s
        margin = o.band_margin
        done = 0
        while done < o.refine:
            soc = sol.decisions.planned_soc
            lo = max(p.soc_min, float(soc.min()) - margin)
            hi = min(p.soc_max, float(soc.max()) + margin)
            if lo <= p.soc_min and hi >= p.soc_max:
                break  # the band is the window
            cand = solve_global(_with_window(p, lo, hi), table, soc_points, progress=progress,
                                temp_points=temp_points, temp_state=o.temperature_state)
            backward += cand.backward_time_s
            s = cand.decisions.planned_soc
            step = (hi - lo) / (soc_points - 1)
            touches = (lo > p.soc_min and s.min() < lo + step) or (hi < p.soc_max and s.max() > hi - step)
            better = cand.fuel_g <= sol.fuel_g + 1e-9
            passes.append((lo, hi, cand.fuel_g, bool(better and not touches)))
            if touches:
                margin *= 2.0  # the band's edge was binding: not the window's optimum, widen
                continue
            done += 1
            if better:
                sol = cand
            else:
                break
        return sol, passes, backward


def _judged_cost(problem: Problem, decisions: Decisions) -> float:
    """A plan's cost as the judge charges it, in the DP's terms [g]: its fuel (the cold engine's) plus, where a
    study prices them, its capacity loss and its tailpipe NOx at the scenario's fuel per percent and per gram (at
    prices of 0, its fuel alone, as without an objective)."""
    from emsbench.model.evaluator import evaluate

    metrics = evaluate(problem, decisions).metrics
    scen, veh = problem.scenario, problem.vehicle
    cost = metrics["fuel_g"]
    wear_g, nox_g = scen.wear_weight_g_per_pct(veh), scen.nox_weight_g_per_g(veh)
    if wear_g != 0.0:
        cost += wear_g * metrics["capacity_loss_pct"]
    if nox_g != 0.0:
        cost += nox_g * metrics["nox_tailpipe_g"]
    return float(cost)


@hookimpl
def register_strategies(register):
    register(GlobalDp)
