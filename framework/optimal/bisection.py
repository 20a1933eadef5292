"""Costate search by bracketing and bisection (thesis 5.6).

``error(lambda)`` is the SoC surplus the solution at ``lambda`` leaves
against its target (matched SoC minus target): a higher costate makes
electric energy dearer, so the surplus grows with lambda.  The search first
widens a bracket until the error changes sign, then bisects it until one of
the three exit conditions of the thesis holds: the SoC tolerance is met, the
iteration limit is reached, or the costate step falls below its minimum.
Where the relation jumps across the target (thesis 8.1, a change of the
discrete mode sequence) the search ends with ``target_missed`` and keeps the
nearest reachable solutions on both sides.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass
class Trial:
    lam: float
    error: float
    solution: Any


@dataclass
class BisectionResult:
    """Outcome of :func:`bisect_costate`."""

    status: str  # "ok" or "target_missed"
    best: Trial
    below: Trial | None  # nearest trial with error < 0
    above: Trial | None  # nearest trial with error > 0
    history: list[Trial] = field(default_factory=list)
    message: str = ""

    @property
    def lam(self) -> float:
        return self.best.lam

    @property
    def steps(self) -> int:
        return len(self.history)


def bisect_costate(error_at: Callable[[float], tuple[float, Any]], *, lam0: float, tol: float = 1e-3,
                   max_iter: int = 40, min_step: float = 1e-7, widen: float = 1.5,
                   lam_min: float = -50.0, lam_max: float = 100.0) -> BisectionResult:
    """Find lambda with |error(lambda)| <= tol.

    Parameters
    ----------
    error_at
        Returns (error, solution) for a costate; error is the matched SoC minus
        its target and must grow with lambda.
    lam0
        First costate tried (the bracket is widened from it by ``widen``).
    tol, max_iter, min_step
        The three exit conditions: SoC tolerance, iteration limit (bracket
        search included), smallest costate step.
    lam_min, lam_max
        Bounds of the bracket search.  The costate may become negative: a
        target that can only be met by wasting energy (for instance a final
        SoC at the window's floor on a route that ends with regenerative
        braking) has a negative costate, at which the brakes take what
        regeneration would have stored.
    """
    history: list[Trial] = []

    def trial(lam: float) -> Trial:
        err, sol = error_at(lam)
        t = Trial(float(lam), float(err), sol)
        history.append(t)
        return t

    def finish(status: str, message: str = "") -> BisectionResult:
        below = [t for t in history if t.error < 0]
        above = [t for t in history if t.error > 0]
        # the bracket's ends: the largest costate below the target, the smallest above
        lo = max(below, key=lambda t: (t.lam, t.error)) if below else None
        hi = min(above, key=lambda t: (t.lam, t.error)) if above else None
        best = min(history, key=lambda t: (abs(t.error), t.lam))
        return BisectionResult(status, best, lo, hi, history, message)

    t = trial(lam0)
    if abs(t.error) <= tol:
        return finish("ok")
    # bracket search: widen until the error changes sign
    lo = t if t.error < 0 else None
    hi = t if t.error > 0 else None
    lam = lam0
    down = abs(lam0) * (1.0 - 1.0 / widen)  # downward steps grow geometrically and may cross zero
    while lo is None or hi is None:
        if len(history) >= max_iter:
            return finish("target_missed", f"no costate bracket found in {max_iter} solves")
        if lo is not None:
            lam = lam * widen if lam > 0 else lam + down
        else:
            lam, down = lam - down, down * widen
        if not lam_min <= lam <= lam_max:
            side = "reached even with the lowest" if lo is None else "reached even with the highest"
            return finish("target_missed", f"SoC target not {side} costate searched "
                                           f"([{lam_min:g}, {lam_max:g}])")
        t = trial(lam)
        if abs(t.error) <= tol:
            return finish("ok")
        if t.error < 0:
            lo = t
        else:
            hi = t
    # bisection
    while True:
        if len(history) >= max_iter:
            return finish("target_missed", f"SoC tolerance {tol:g} not met in {max_iter} solves")
        if abs(hi.lam - lo.lam) < min_step:
            return finish("target_missed",
                          f"the SoC jumps across the target between costates {lo.lam:.9g} and {hi.lam:.9g} "
                          f"(errors {lo.error:+.5f} and {hi.error:+.5f}); the closer solution is kept")
        t = trial(0.5 * (lo.lam + hi.lam))
        if abs(t.error) <= tol:
            return finish("ok")
        if t.error < 0:
            lo = t
        else:
            hi = t
