"""Helpers for plugin authors: the strategy contract as assertions.

Two checks, meant to be called from a plugin's own test suite::

    from emsbench.testing import check_strategy, check_strategy_class

    def test_contract():
        check_strategy_class(MyStrategy)

    def test_solves(small_problem):
        check_strategy(MyStrategy, small_problem)

:func:`check_strategy_class` is the static contract (what the registry and
the command line rely on); :func:`check_strategy` is the dynamic one: the
strategy, built with its default options, solves a small problem and the
shared evaluator accepts its decisions.  Both raise ``AssertionError`` with
a message saying what is wrong, so they read well in pytest output.
"""

from __future__ import annotations

import inspect
import re
from typing import TYPE_CHECKING, Any

from emsbench.errors import EmsbenchError
from emsbench.strategy import Decisions, Strategy, StrategyOptions

if TYPE_CHECKING:  # pragma: no cover
    from emsbench.problem import Problem

_NAME = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")


def check_strategy_class(cls: Any) -> None:
    """Assert that `cls` meets the static strategy contract.

    The class must subclass :class:`~emsbench.strategy.Strategy`; have a
    lower_snake_case ``name`` and a non-empty one-line ``summary``; have an
    ``Options`` subclass of :class:`~emsbench.strategy.StrategyOptions` that
    rejects unknown keys, documents every field with a description and can
    be built from defaults alone; and override ``solve(problem)``.

    Raises
    ------
    AssertionError
        Naming the class and the first rule it breaks.
    """
    assert inspect.isclass(cls) and issubclass(cls, Strategy), (
        f"{cls!r} is not a subclass of emsbench.Strategy")
    who = cls.__qualname__
    assert isinstance(cls.name, str) and _NAME.match(cls.name), (
        f"{who}.name = {cls.name!r}: need a non-empty lower_snake_case name")
    assert isinstance(cls.summary, str) and cls.summary.strip() and "\n" not in cls.summary.strip(), (
        f"{who}.summary = {cls.summary!r}: need a non-empty one-line summary")
    opts = cls.Options
    assert inspect.isclass(opts) and issubclass(opts, StrategyOptions), (
        f"{who}.Options is not a subclass of emsbench.strategy.StrategyOptions")
    assert opts.model_config.get("extra") == "forbid", (
        f"{who}.Options accepts unknown options (model_config extra={opts.model_config.get('extra')!r}); "
        "keep StrategyOptions' extra='forbid'")
    undocumented = [f for f, info in opts.model_fields.items() if not (info.description or "").strip()]
    assert not undocumented, f"{who}.Options fields without a description: {', '.join(undocumented)}"
    try:
        cls()
    except Exception as exc:  # noqa: BLE001 - report whatever construction raises
        raise AssertionError(f"{who}() with default options fails: {type(exc).__name__}: {exc}") from exc
    assert cls.solve is not Strategy.solve, f"{who} does not implement solve(problem)"
    params = [p for p in inspect.signature(cls.solve).parameters.values()
              if p.default is inspect.Parameter.empty
              and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    assert len(params) == 2, (
        f"{who}.solve must take exactly one required argument besides self (the problem), "
        f"takes {[p.name for p in params]}")


def check_strategy(cls: type[Strategy], problem: Problem) -> Any:
    """Assert that `cls`, with default options, solves `problem` acceptably.

    Runs :func:`check_strategy_class`, instantiates `cls` with its default
    options, solves `problem` and judges the decisions with the shared
    evaluator :func:`emsbench.model.evaluator.evaluate`.

    Parameters
    ----------
    cls
        The strategy class.
    problem
        A small problem (a short cycle keeps the check fast).

    Returns
    -------
    The evaluator's result, for further assertions.

    Raises
    ------
    AssertionError
        If the static contract fails, ``solve`` does not return
        :class:`~emsbench.strategy.Decisions`, the evaluator rejects them
        (e.g. wrong length), or its status is not ``"ok"`` (the message lists
        its violations).
    """
    from emsbench.model.evaluator import evaluate

    check_strategy_class(cls)
    decisions = cls().solve(problem)
    assert isinstance(decisions, Decisions), (
        f"{cls.__qualname__}.solve returned {type(decisions).__name__}, expected emsbench.strategy.Decisions")
    try:
        result = evaluate(problem, decisions)
    except (ValueError, EmsbenchError) as exc:
        raise AssertionError(f"strategy {cls.name!r}: the evaluator rejects its decisions: {exc}") from exc
    violations = getattr(result, "violations", None) or []
    listed = "\n  ".join(str(v) for v in violations) or "(none listed)"
    assert result.status == "ok", (
        f"strategy {cls.name!r}: evaluator status '{result.status}'; violations:\n  {listed}")
    return result


# ---------------------------------------------------------------------------
# Hypothesis strategies (for property tests of plugins and of emsbench itself)
# ---------------------------------------------------------------------------

def cycles(max_samples: int = 60, max_speed_mps: float = 33.0, max_accel_mps2: float = 2.5,
           max_grade_pct: float = 4.0, allow_grade: bool = True):
    """Hypothesis strategy of short, drivable-looking 1 Hz cycles.

    Speeds start and end at standstill, accelerations stay within
    ``max_accel_mps2`` and speeds within ``max_speed_mps``; with
    ``allow_grade`` a constant or ramped grade up to ``max_grade_pct``.
    Needs hypothesis (a test dependency).
    """
    import numpy as np
    from hypothesis import strategies as st

    from emsbench.cycles import Cycle

    @st.composite
    def _cycles(draw):
        n = draw(st.integers(3, max_samples))
        acc = draw(st.lists(st.floats(-max_accel_mps2, max_accel_mps2, allow_nan=False),
                            min_size=n, max_size=n))
        v = np.zeros(n + 2)
        for k, a in enumerate(acc, start=1):
            v[k] = min(max(v[k - 1] + a, 0.0), max_speed_mps)
        # brake to standstill at the end without exceeding the deceleration limit
        tail = int(np.ceil(v[n] / max_accel_mps2))
        v = np.concatenate((v[: n + 1], np.maximum(v[n] - max_accel_mps2 * np.arange(1, tail + 2), 0.0)))
        t = np.arange(v.size, dtype=float)
        grade = None
        if allow_grade and draw(st.booleans()):
            g0 = draw(st.floats(-max_grade_pct, max_grade_pct))
            g1 = draw(st.floats(-max_grade_pct, max_grade_pct))
            grade = np.arctan(np.linspace(g0, g1, v.size) / 100.0)
        return Cycle("hypothesis", t, v, grade_rad=grade, source="hypothesis")

    return _cycles()
