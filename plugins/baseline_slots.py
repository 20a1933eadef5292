"""baseline_cdcs's candidates: every interval's controls in the rules' order, judged by the shared physics.

:class:`Slots` holds the candidates of one kind (engine on, electric) for all intervals; the first ones of
each interval are judged at once, the rest when the rule's loop reaches them.  :class:`ChargeRule` moves the
engine's load point by the charge power the SoC error asks for (the one SoC-dependent candidate).
"""

from __future__ import annotations


import numpy as np

from emsbench.model.powertrain import operating_point
from emsbench.model.rules import crank_side_violated, gearbox_output_w
from emsbench.problem import Problem

#: candidates per interval and group judged up front; the loop rarely needs more (the rest are judged on demand)
EAGER = 3


class ChargeRule:
    """The load-point shift of an engine mode: ISG torque from the charge power, on the actual SoC.

    Holds, per slot, what the rule needs that does not depend on the SoC: the
    net crank torque the demand asks for, the ISG's speed and limits and the
    engine's.  :meth:`torques` is the rule vectorised (used with 0 W to build
    the tables); a bound single slot (:meth:`bind`) evaluates one candidate in
    the loop with the shared physics.
    """

    def __init__(self, t_crank, w_isg, isg_lo, isg_hi, t_drag, t_max, ratio, has_isg, standing=False):
        self.t_crank, self.w_isg, self.isg_lo, self.isg_hi = t_crank, w_isg, isg_lo, isg_hi
        self.t_drag, self.t_max, self.ratio, self.has_isg, self.standing = t_drag, t_max, ratio, has_isg, standing

    def take(self, rows, cols) -> ChargeRule:
        """The rule of one candidate column: entry ``[rows[k], cols[k]]`` for interval k."""
        f = (self.t_crank, self.w_isg, self.isg_lo, self.isg_hi, self.t_drag, self.t_max)
        return ChargeRule(*(np.broadcast_to(a, self.t_crank.shape)[rows, cols] for a in f), self.ratio, self.has_isg,
                           self.standing)

    def torques(self, p_charge_w):
        """(engine, ISG) torque [Nm] for the charge power ``p_charge_w`` [W] (> 0 charging)."""
        ratio, w_isg = self.ratio, self.w_isg
        if self.standing:  # charging at standstill in neutral: the engine holds the ISG's torque
            t_isg = np.maximum(-p_charge_w / np.where(w_isg > 0, w_isg, 1.0), self.isg_lo) if p_charge_w > 0 else \
                np.zeros_like(w_isg)
            t_isg = np.where(w_isg > 0, t_isg, 0.0)
            return -ratio * t_isg, t_isg
        if self.has_isg:
            t_isg = np.where(w_isg > 0, np.clip(-p_charge_w / np.where(w_isg > 0, w_isg, 1.0), self.isg_lo,
                                                self.isg_hi), 0.0)
        else:
            t_isg = np.zeros_like(self.t_crank)
        t_ice = self.t_crank - ratio * t_isg
        if self.has_isg:
            over, under = t_ice > self.t_max, t_ice < self.t_drag
            t_isg = np.where(over, np.clip((self.t_crank - self.t_max) / ratio, self.isg_lo, self.isg_hi),
                             np.where(under, np.clip((self.t_crank - self.t_drag) / ratio, self.isg_lo,
                                                     self.isg_hi), t_isg))
            t_ice = np.where(over, self.t_max, np.where(under, self.t_drag, t_ice))
        return t_ice, t_isg


class Slots:
    """Candidate controls of every interval in one group (engine on, or electric), in order of preference.

    Columns are added in the rules' order, each a candidate kind over all
    intervals with a ``present`` mask.  :meth:`done` judges every present
    candidate at once with the shared physics (:func:`operating_point`) and
    keeps, per interval, those it accepts (the load-point-shift candidates
    whose mode is possible stay in any case: their torques follow the SoC).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self._cols: list[tuple] = []

    def add(self, present, mode, t_ice, t_isg, t_erad, rule: ChargeRule | None = None, charges=None) -> None:
        self._cols.append((present, mode, t_ice, t_isg, t_erad, rule, False if rule is None else charges))

    def done(self, problem: Problem) -> Slots:
        """Judge the first :data:`EAGER` candidates of every interval now, the rest when the loop reaches them."""
        veh = problem.vehicle
        n = self.n
        if not self._cols:
            self.add(False, 0, 0.0, 0.0, 0.0)
        self._problem = problem
        k = len(self._cols)
        present, charges = np.empty((n, k), dtype=bool), np.empty((n, k), dtype=bool)
        mode = np.empty((n, k), dtype=np.int64)
        t_ice, t_isg, t_erad = np.empty((n, k)), np.empty((n, k)), np.empty((n, k))
        for j, c in enumerate(self._cols):  # each column broadcast over the intervals
            present[:, j], mode[:, j], t_ice[:, j], t_isg[:, j], t_erad[:, j], charges[:, j] = (c[0], c[1], c[2],
                                                                                                c[3], c[4], c[6])
        self._arrays = (present, mode, t_ice, t_isg, t_erad)
        self._charges = charges
        self._isg_power = point_function(veh.isg.electrical_power_w) if veh.isg is not None else None
        self._ratio, self._gb = veh.isg_ratio, veh.gearbox
        # row-major: interval by interval, in the order of preference; a mode that is not possible in the
        # interval is never accepted
        row, col = np.nonzero(present & problem.allowed[np.arange(n)[:, None], mode])
        first = np.searchsorted(row, np.arange(n + 1))
        eager = np.arange(row.size) - first[row] < EAGER
        self._later = (row[~eager], col[~eager], np.searchsorted(row[~eager], np.arange(n + 1)).tolist())
        #: per kept candidate, in order: mode, torques, electrical power, accepted, load-point-shift id (-1: none)
        self.mode, self.t_ice, self.t_isg, self.t_erad, self.p_elec, self.accepted, self.shift = ([] for _ in range(7))
        self._dep: list[list[float]] = []
        kept_row = self._judge(row[eager], col[eager])
        self.start = np.searchsorted(kept_row, np.arange(n + 1)).tolist()
        return self

    def ranges(self, i: int):
        """Index ranges of interval ``i``'s kept candidates in the lists: the first ones, then (judged on the
        first request) the rest."""
        yield self.start[i], self.start[i + 1]
        row, col, start = self._later
        if start[i] < start[i + 1]:
            a = len(self.mode)
            self._judge(row[start[i]:start[i + 1]], col[start[i]:start[i + 1]])
            yield a, len(self.mode)

    def _judge(self, row, col):
        """Judge candidates ``[row, col]`` with the shared physics, append the kept ones; returns their rows."""
        problem = self._problem
        _, mode, t_ice, t_isg, t_erad = self._arrays
        m = mode[row, col]
        ti, ts, te = t_ice[row, col], t_isg[row, col], t_erad[row, col]
        op = operating_point(problem, row, m, ti, ts, te, fuel=False)
        feasible = op.feasible()
        dep = self._charges[row, col]
        keep = feasible | dep
        # what the load-point shift needs besides its rule: the mode's speeds, inertia and demand, the
        # parts its ISG torque does not change (the ERAD's), and its engine and ISG limits
        d = np.flatnonzero(dep)
        rd, cd, md = row[d], col[d], m[d]
        fields = ("t_crank", "w_isg", "isg_lo", "isg_hi", "t_drag", "t_max")
        rule_data = {f: np.zeros(d.size) for f in fields}
        standing = np.zeros(d.size, dtype=bool)
        for j, c in enumerate(self._cols):
            if c[5] is not None:
                here = cd == j
                for f in fields:
                    rule_data[f][here] = getattr(c[5], f)[rd[here]]
                standing[here] = c[5].standing
        dep_cols = [rule_data[f] for f in fields] + [
            standing, op.gear[d], op.slip[d], problem.tau_inertia_crank_nm[rd, md], op.omega_gbin_radps[d],
            problem.p_inertia_gbin_w[rd, md], op.p_req_w[d], op.p_rear_w[d], op.p_erad_el_w[d],
            op.p_shaft_inertia_w[d], feasible[d], ti[d], ts[d], op.p_elec_w[d]]
        shift = np.full(row.size, -1)
        shift[d] = len(self._dep) + np.arange(d.size)
        self._dep += np.stack([np.asarray(a, dtype=float) for a in dep_cols], axis=1).tolist()
        for lst, a in ((self.mode, m), (self.t_ice, ti), (self.t_isg, ts), (self.t_erad, te),
                       (self.p_elec, op.p_elec_w), (self.accepted, feasible), (self.shift, shift)):
            lst += a[keep].tolist()
        return row[keep]

    def charge(self, d: int, p_charge_w: float):
        """Load-point-shift candidate ``d`` at the charge power ``p_charge_w`` [W]: (t_ice, t_isg, p_elec) or None.

        The rule of :class:`ChargeRule` and the checks of
        :func:`operating_point` for this one engine mode (engine on, ERAD torque
        0): the same compiled rules (:func:`emsbench.model.rules.crank_side_violated`),
        on the front power computed in the same floating-point order.
        """
        (t_crank, w_isg, lo, hi, t_drag, t_max, standing, gear, slip, tau, w_gbin, p_j_gbin, p_req, p_rear,
         p_erad_el, p_si, accepted_at_zero, t_ice_zero, t_isg_zero, p_elec_zero) = self._dep[d]
        standing, slip, accepted_at_zero = standing > 0, slip > 0, accepted_at_zero > 0
        ratio = self._ratio
        if standing:
            if not p_charge_w > 0:
                return (t_ice_zero, t_isg_zero, p_elec_zero) if accepted_at_zero else None
            t_isg = max(-p_charge_w / w_isg, lo)
            t_ice = -ratio * t_isg
        else:
            t_isg = min(max(-p_charge_w / w_isg, lo), hi)
            t_ice = t_crank - ratio * t_isg
            if t_ice > t_max:
                t_ice = t_max
                t_isg = min(max((t_crank - t_max) / ratio, lo), hi)
            elif t_ice < t_drag:
                t_ice = t_drag
                t_isg = min(max((t_crank - t_drag) / ratio, lo), hi)
        t_clutch = t_ice + ratio * t_isg - tau
        if gear > 0:
            gb = self._gb
            p_front = gearbox_output_w(gb.efficiency, t_clutch * w_gbin - p_j_gbin, gb.spin_loss_nm * w_gbin)
        else:
            p_front = 0.0
        if crank_side_violated((t_ice, t_drag, t_max), (t_isg, lo, hi), (t_clutch, gear == 0, slip),
                               (p_req, p_req - p_front - p_rear, p_si)):
            return None
        return t_ice, t_isg, self._isg_power(w_isg, t_isg) + p_erad_el


def point_function(table):
    """A map's value at one point as a float: its scalar form where it has one (``at``), else a call."""
    at = getattr(table, "at", None)
    return at if at is not None else (lambda x, y: float(table(x, y)))
