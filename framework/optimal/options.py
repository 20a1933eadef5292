"""Options and bookkeeping shared by the strategies of the DDP/ECMS family.

Every strategy that tunes a costate with the bisection of thesis 5.6 (and
may split its solution, 5.7) takes these options and records its search the
same way, so their results read alike.

Light at the top (pydantic and :mod:`emsbench.strategy` only): a strategy module declares its options with
these classes without importing the optimisers, which :func:`search_settings` and :func:`build_table`
import when a strategy solves.
"""

from __future__ import annotations

import dataclasses
import time
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field

from emsbench.strategy import Decisions, StrategyOptions

if TYPE_CHECKING:  # pragma: no cover
    from emsbench.optimal.search import SearchSettings
    from emsbench.optimal.split import SplitTable


def _temperature_points(v: int) -> int:
    """A temperature grid's points: 0 (plan warm) or at least 3."""
    if v in (1, 2):
        raise ValueError("temperature_points must be 0 (plan warm) or at least 3")
    return v


#: the points of an optimiser's engine-temperature grid (a scenario's soak): 0 plans warm, else at least 3
TemperaturePoints = Annotated[int, AfterValidator(_temperature_points)]


class SplitGridOptions(StrategyOptions):
    """Resolution of the ECMS power split (thesis 5.5)."""

    n_ice_torque: int = Field(41, ge=3, le=401, description="engine torque grid points of the power split")
    n_isg_torque: int = Field(41, ge=3, le=401, description="ISG torque grid points of the three-actuator modes")
    n_regen_torque: int = Field(41, ge=2, le=401, description="ERAD regenerative torque grid points (ERAD-only braking)")


class CostateSearchOptions(SplitGridOptions):
    """Options of the costate search and solution split (shared by the DDP/ECMS family)."""

    match: Literal["evaluated", "planned"] = Field(
        "evaluated", description="what the bisection matches: the evaluator's forward final SoC, or the "
        "thesis's planned initial SoC of the backward integration")
    soc_tolerance: float = Field(1e-3, gt=0, lt=0.1, description="SoC tolerance of the bisection (eq. 5.29)")
    max_iterations: int = Field(40, ge=2, le=500, description="largest number of solves of the costate search")
    min_costate_step: float = Field(1e-5, gt=0, description="smallest costate step of the bisection")
    costate_initial: float | None = Field(None, gt=0, description="first costate tried; default: the "
                                          "vehicle's equivalence factor")
    costate_widen: float = Field(1.5, gt=1, description="factor by which the bracket search widens")
    solution_split: bool = Field(True, description="split the solution where SoC leaves its window (5.7)")
    max_splits: int = Field(10, ge=0, description="largest number of solution splits")
    split_margin: float = Field(2e-3, ge=0, lt=0.05, description="distance inside the SoC window at which a "
                                "split pins the SoC")
    mix_at_jump: bool = Field(True, description="where the SoC jumps across the target between two costates "
                              "closer than min_costate_step, join the two optimal solutions either side at the "
                              "interval that meets the target (False: end with target_missed, as the thesis)")


def search_settings(options: CostateSearchOptions) -> SearchSettings:
    """The search settings carried by a strategy's options: every option named like a setting."""
    from emsbench.optimal.search import SearchSettings

    names = {f.name for f in dataclasses.fields(SearchSettings)}
    return SearchSettings(**{k: v for k, v in options.model_dump().items() if k in names})


def record_search(dec: Decisions, outcome, build_time_s: float) -> Decisions:
    """Store the bisection history and timing figures in ``dec.info``."""
    hist = outcome.first_search.history
    dec.info.update({
        "bisection_costate": np.array([t.lam for t in hist]),
        "bisection_soc_error": np.array([t.error for t in hist]),
        "bisection_planned_soc0": np.array([t.solution[0].planned_soc0 for t in hist]),
        "bisection_evaluated_soc_final": np.array([t.solution[1].soc[-1] for t in hist]),
        "bisection_steps": outcome.steps,
        "step_median_s": float(np.median(outcome.step_times_s)) if outcome.step_times_s else float("nan"),
        "build_time_s": build_time_s,
    })
    return dec


def build_table(problem, options: SplitGridOptions, **kwargs) -> tuple[SplitTable, float]:
    """The power-split candidates at the options' resolution, and the time it took [s]."""
    from emsbench.optimal.split import build_split_table

    t0 = time.perf_counter()
    table = build_split_table(problem, n_ice=options.n_ice_torque, n_isg=options.n_isg_torque,
                              n_regen=options.n_regen_torque, **kwargs)
    return table, time.perf_counter() - t0
