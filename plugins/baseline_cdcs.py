"""``baseline_cdcs``: a production-like rule-based controller (the thesis's Vsim reference).

Charge depleting, then charge sustaining, forward in time on the actual SoC:

* **CD phase** (SoC above the sustain level): drive electrically on the ERAD;
  the engine starts only when the ERAD or the battery cannot meet the demand
  or above ``ev_max_speed_kmh``; it stops again as soon as electric driving
  is possible and it has run ``ice_min_on_s``.
* **CS phase** (latched once SoC reaches the sustain level): the engine
  starts when the wheel power exceeds ``ice_on_power_kw``, the speed exceeds
  ``ice_on_speed_kmh`` or the SoC falls ``soc_band`` below the sustain level;
  it stops when power and speed are below the lower thresholds
  ``ice_off_power_kw`` / ``ice_off_speed_kmh`` (hysteresis) and the SoC is
  not low.  While it runs, the ISG shifts the engine's load point to pull
  the SoC back to the sustain level: charge power
  ``soc_gain_kw_per_pct`` per percent of SoC error, limited to
  ``charge_power_max_kw`` (and ``assist_power_max_kw`` when above).
* **Gears**: the highest gear that keeps the engine at or above
  ``shift_min_rpm`` with the engine torque at most ``shift_max_load`` of
  full load; otherwise the gear with the most power.  1st gear launches
  (the launch element slips below idle).
* **ERAD**: engaged for electric driving, for regenerative braking and when
  the front axle cannot meet the demand; disconnected while the engine
  drives alone.
* **Braking**: the engaged machines regenerate as far as their torque and the
  battery's charge limit allow; the friction brakes take the rest.

Every interval takes the first candidate control, in the rules' order of
preference, that the shared physics accepts (limits, demand, battery at the
current SoC), so the controller never hands the evaluator an infeasible
control.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from emsbench import hookimpl
from emsbench.errors import InfeasibleError
from emsbench.powertrain import operating_point
from emsbench.problem import Problem
from emsbench.strategy import Decisions, Strategy, StrategyOptions
from emsbench.vehicle import components as comp

RPM = np.pi / 30.0


class BaselineOptions(StrategyOptions):
    """Rules and thresholds of the rule-based CDCS controller."""

    sustain_soc: float | None = Field(
        None, gt=0, lt=1, description="SoC held in the CS phase; default: the scenario's final-SoC "
        "target, raised to at least soc_min + sustain_margin")
    sustain_margin: float = Field(0.03, ge=0, lt=0.5, description="lowest sustain level above the SoC window's minimum")
    soc_band: float = Field(0.02, gt=0, lt=0.5, description="SoC below the sustain level that forces the engine on "
                            "(never closer than 0.01 to the window's minimum)")
    ev_max_speed_kmh: float = Field(125.0, gt=0, description="top speed of electric driving (VERIFIED RNEWS2016)")
    ice_on_power_kw: float = Field(25.0, ge=0, description="CS: wheel power that starts the engine")
    ice_off_power_kw: float = Field(12.0, ge=0, description="CS: wheel power below which the engine may stop")
    ice_on_speed_kmh: float = Field(70.0, ge=0, description="CS: speed that starts the engine")
    ice_off_speed_kmh: float = Field(55.0, ge=0, description="CS: speed below which the engine may stop")
    ice_min_on_s: float = Field(4.0, ge=0, description="minimum engine run time before it may stop")
    soc_gain_kw_per_pct: float = Field(3.0, ge=0, description="load-point shift per percent of SoC error")
    charge_power_max_kw: float = Field(12.0, ge=0, description="largest ISG charging power of load-point shifting")
    assist_power_max_kw: float = Field(5.0, ge=0, description="largest ISG assist power when SoC is above the sustain level")
    shift_min_rpm: float = Field(1300.0, gt=0, description="lowest engine speed the gear schedule aims for")
    shift_max_load: float = Field(0.8, gt=0, le=1, description="highest engine torque share of full load before a lower gear is taken")


class BaselineCDCS(Strategy):
    """Production-like charge-depleting / charge-sustaining rule-based controller."""

    name = "baseline_cdcs"
    summary = "rule-based CD then CS controller as shipped in production cars (thesis Vsim reference)"
    Options = BaselineOptions

    # ------------------------------------------------------------ helpers
    def _sustain(self, problem: Problem) -> float:
        o = self.options
        target = o.sustain_soc if o.sustain_soc is not None else problem.scenario.soc_final
        return float(max(target, problem.soc_min + o.sustain_margin))

    @staticmethod
    def _front_split(problem: Problem, i: int, m: int, p_front_w: float, p_charge_w: float,
                     braking: bool) -> tuple[float, float]:
        """Engine and ISG torque that put ``p_front_w`` on the front wheels.

        The ISG takes ``p_charge_w`` (charging > 0) where the engine's limits
        allow; while braking the engine takes the braking torque down to its drag
        torque (fuel cut-off) and the ISG regenerates the rest it can.
        """
        veh = problem.vehicle
        w_gb = problem.omega_gbin_radps[i, m]
        w_c = problem.omega_crank_radps[i, m]
        ratio = veh.isg_ratio
        t_drag, t_max = (float(x) for x in comp.engine_torque_limits_nm(veh.engine, w_c))
        if veh.isg is not None:
            w_isg = problem.omega_isg_radps[i, m]
            isg_lo, isg_hi = (float(x) for x in comp.machine_torque_limits_nm(veh.isg, w_isg))
        else:
            w_isg, isg_lo, isg_hi = 0.0, 0.0, 0.0
        tau = float(problem.tau_inertia_crank_nm[i, m])
        if problem.gear[m] == 0 or w_gb <= 0.0:
            t_crank = 0.0
        else:
            t_crank = float(comp.crank_torque_for_front_power_nm(veh.gearbox, p_front_w, w_gb, tau,
                                                                 problem.p_inertia_gbin_w[i, m]))
        if problem.slip[i, m] and (braking or t_crank < tau):
            # the launch element passes nothing (a slipping element passes no negative torque): the crank
            # holds its own inertia and the brakes take what the gearbox input's deceleration pushes on
            return (0.0, tau / ratio) if veh.isg is not None else (tau, 0.0)
        if braking:
            # engine drag first (down to fuel cut-off), the ISG regenerates the rest (or, where the
            # crankshaft speeds up while the car brakes, drives it)
            t_ice = min(max(t_crank, t_drag), 0.0)
            top = 0.0 if t_crank <= t_ice else isg_hi
            t_isg = float(np.clip((t_crank - t_ice) / ratio, isg_lo, top)) if veh.isg is not None else 0.0
            return t_ice, t_isg
        t_isg = float(np.clip(-p_charge_w / w_isg, isg_lo, isg_hi)) if (veh.isg is not None and w_isg > 0) else 0.0
        t_ice = t_crank - ratio * t_isg
        if t_ice > t_max and veh.isg is not None:
            t_ice = t_max
            t_isg = float(np.clip((t_crank - t_max) / ratio, isg_lo, isg_hi))
        elif t_ice < t_drag and veh.isg is not None:
            t_ice = t_drag
            t_isg = float(np.clip((t_crank - t_drag) / ratio, isg_lo, isg_hi))
        return t_ice, t_isg

    def _gear_order(self, problem: Problem, i: int, erad: bool) -> list[int]:
        """Gears in the schedule's order of preference for interval ``i``."""
        veh = problem.vehicle
        o = self.options
        cands = []
        for g in range(1, veh.gearbox.n_gears + 1):
            m = problem.mode_index(True, erad, g)
            if not problem.allowed[i, m]:
                continue
            w_c = problem.omega_crank_radps[i, m]
            w_gb = problem.omega_gbin_radps[i, m]
            t_max = float(veh.engine.max_torque_nm(w_c))
            p_req = max(problem.p_req_w[i, m], 0.0)
            t_need = float(comp.crank_torque_for_front_power_nm(veh.gearbox, p_req, w_gb,
                                                                problem.tau_inertia_crank_nm[i, m],
                                                                problem.p_inertia_gbin_w[i, m]))
            cands.append((g, w_c, t_need <= o.shift_max_load * t_max, t_max * w_c - t_need * w_c))
        good = [c for c in cands if c[2] and c[1] >= o.shift_min_rpm * RPM]
        first = max(good, key=lambda c: c[0])[0] if good else (
            max(cands, key=lambda c: c[3])[0] if cands else 1)
        rest = sorted((c[0] for c in cands if c[0] != first), key=lambda g: abs(g - first))
        return [first] + rest

    def _candidates(self, problem: Problem, i: int, want_ice: bool, p_charge_w: float) -> list[tuple]:
        """Candidate controls (mode, t_ice, t_isg, t_erad) in the order of preference."""
        veh = problem.vehicle
        has_erad = veh.rear is not None
        ev: list[tuple] = []
        if has_erad:
            m = problem.mode_index(False, True, 0)
            p_req = problem.p_req_w[i, m]
            w = problem.omega_erad_radps[i]
            pj_e = float(problem.p_inertia_erad_w[i])
            if w > 0:
                t = float(comp.erad_torque_for_rear_power_nm(veh.rear, p_req, w, pj_e))
                lo, _ = comp.machine_torque_limits_nm(veh.rear.machine, w)
                if p_req < 0:
                    t = max(t, float(lo))
                    # from the full regeneration to none (the rotor's own inertia torque at most)
                    t_zero = min(float(comp.erad_torque_for_rear_power_nm(veh.rear, 0.0, w, pj_e)), 0.0)
                    ev += [(m, 0.0, 0.0, t_zero + (t - t_zero) * f) for f in (1.0, 0.6, 0.3, 0.0)]
                else:
                    ev.append((m, 0.0, 0.0, t))
            else:
                ev.append((m, 0.0, 0.0, 0.0))
        if veh.electric_in_gear:
            ev += self._p2_electric(problem, i)
        m_off = problem.initial_mode  # all off (key off)
        if problem.p_req_w[i, m_off] <= 0:
            ev.append((m_off, 0.0, 0.0, 0.0))

        ice: list[tuple] = []
        moving = problem.speed_mps[i] > 0
        erad_states = (False, True) if veh.erad_decouplable else ((True,) if has_erad else (False,))
        for erad in erad_states:
            if not moving:
                break
            for g in self._gear_order(problem, i, erad):
                m = problem.mode_index(True, erad, g)
                p_req = problem.p_req_w[i, m]
                braking = p_req < 0
                if not erad:
                    for pc in (p_charge_w, 0.0):
                        t_ice, t_isg = self._front_split(problem, i, m, p_req, pc, braking)
                        ice.append((m, t_ice, t_isg, 0.0))
                    continue
                w = problem.omega_erad_radps[i]
                if w <= 0:
                    continue
                pj_e = float(problem.p_inertia_erad_w[i])
                lo, hi = (float(x) for x in comp.machine_torque_limits_nm(veh.rear.machine, w))
                if braking:
                    t_e = max(float(comp.erad_torque_for_rear_power_nm(veh.rear, p_req, w, pj_e)), lo)
                    p_r = float(comp.rear_wheel_power_w(veh.rear, t_e, w, pj_e))
                    t_ice, t_isg = self._front_split(problem, i, m, p_req - p_r, 0.0, True)
                    ice.append((m, t_ice, t_isg, t_e))
                    continue
                # ERAD boosts what the front axle (engine at full load + ISG) cannot deliver
                for share in (1.0, 0.5, 0.0):
                    p_r_max = float(comp.rear_wheel_power_w(veh.rear, hi, w, pj_e))
                    p_r = min(p_req, p_r_max) * (1.0 - share)
                    t_ice, t_isg = self._front_split(problem, i, m, p_req - p_r, 0.0, False)
                    w_gb = problem.omega_gbin_radps[i, m]
                    p_front = float(comp.front_wheel_power_w(veh.gearbox, t_ice + veh.isg_ratio * t_isg, w_gb,
                                                             problem.tau_inertia_crank_nm[i, m],
                                                             problem.p_inertia_gbin_w[i, m]))
                    t_e = float(comp.erad_torque_for_rear_power_nm(veh.rear, p_req - p_front, w, pj_e))
                    ice.append((m, t_ice, t_isg, t_e))
        if not moving and problem.ice_on.any():
            m_n = problem.mode_index(True, has_erad and not veh.erad_decouplable, 0)
            w_isg = problem.omega_isg_radps[i, m_n]
            t_isg = 0.0
            if veh.isg is not None and w_isg > 0 and p_charge_w > 0:
                lo, _ = comp.machine_torque_limits_nm(veh.isg, w_isg)
                t_isg = max(-p_charge_w / w_isg, float(lo))
            ice += [(m_n, -veh.isg_ratio * t_isg, t_isg, 0.0), (m_n, 0.0, 0.0, 0.0)]
        return ice + ev if want_ice else ev + ice

    def _p2_electric(self, problem: Problem, i: int) -> list[tuple]:
        """Electric driving through the gearbox with a P2 machine (K0 open), gears in the schedule's order.

        The machine meets the demand, or regenerates while braking as far as its
        torque allows (the brakes take the rest); a coupled P3/P4 machine idles.
        """
        veh = problem.vehicle
        out = []
        rear_on = veh.rear is not None and not veh.rear.decouplable
        order = self._gear_order(problem, i, rear_on)
        order += [g for g in range(1, veh.gearbox.n_gears + 1) if g not in order]
        for g in order:
            m = problem.mode_index(False, rear_on, g)
            if not problem.allowed[i, m] or problem.omega_gbin_radps[i, m] <= 0:
                continue
            w_gb = problem.omega_gbin_radps[i, m]
            tau = float(problem.tau_inertia_crank_nm[i, m])
            pj = problem.p_inertia_gbin_w[i, m]
            p_req = problem.p_req_w[i, m]
            t_crank = float(comp.crank_torque_for_front_power_nm(veh.gearbox, p_req, w_gb, tau, pj))
            lo, hi = (float(x) for x in comp.machine_torque_limits_nm(veh.isg, problem.omega_isg_radps[i, m]))
            t_isg = t_crank / veh.isg_ratio
            if p_req < 0:
                t_zero = float(comp.crank_torque_for_front_power_nm(veh.gearbox, 0.0, w_gb, tau, pj))
                t_isg = float(np.clip(t_isg, lo, max(min(t_zero / veh.isg_ratio, hi), lo)))
            out.append((m, 0.0, t_isg, 0.0))
        return out

    @staticmethod
    def _pick(problem: Problem, i: int, cands: list[tuple], soc: float, prev: int) -> int:
        """Index of the first candidate the shared physics accepts at this SoC (-1 if none)."""
        veh = problem.vehicle
        arr = np.array(cands, dtype=float)
        modes = arr[:, 0].astype(np.int64)
        op = operating_point(problem, np.full(len(cands), i), modes, arr[:, 1], arr[:, 2], arr[:, 3])
        start_e = problem.ice_start[prev, modes] * veh.transitions.ice_start_energy_j / problem.dt_s
        p_batt = veh.aux_power_w + op.p_elec_w + start_e
        p_lo, p_hi = comp.battery_power_limits_w(veh.battery, soc)
        cur = comp.battery_current_a(veh.battery, p_batt, soc)
        ok = op.feasible() & (p_batt <= p_hi) & (p_batt >= p_lo) & np.isfinite(cur)
        # the SoC should stay inside its window at the end of the interval; if no
        # candidate manages, take the one that ends closest to it (the evaluator
        # then reports the excursion)
        soc_next = soc + comp.soc_step(veh.battery, np.nan_to_num(cur), problem.dt_s)
        in_window = ok & (soc_next >= problem.soc_min) & (soc_next <= problem.soc_max)
        hits = np.flatnonzero(in_window)
        if hits.size:
            return int(hits[0])
        if not ok.any():
            return -1
        excess = np.maximum(problem.soc_min - soc_next, 0) + np.maximum(soc_next - problem.soc_max, 0)
        return int(np.flatnonzero(ok)[np.argmin(excess[ok])])

    # ------------------------------------------------------------ solve
    def solve(self, problem: Problem) -> Decisions:
        o = self.options
        veh = problem.vehicle
        n, dt = problem.n_intervals, problem.dt_s
        sustain = self._sustain(problem)
        # the engine is forced on below this SoC, never closer than 1 % to the window
        low = max(sustain - o.soc_band, problem.soc_min + 0.01)
        dec = Decisions.zeros(n, problem.initial_mode)
        soc = problem.scenario.soc_initial
        planned = np.empty(n + 1)
        planned[0] = soc
        prev = problem.initial_mode
        ice_on_time = 0.0
        cs = soc <= sustain
        m_ev = problem.mode_index(False, True, 0) if veh.rear is not None else problem.initial_mode
        for i in range(n):
            v_kmh = problem.speed_mps[i] * 3.6
            p_wheel_kw = problem.p_req_w[i, m_ev] / 1e3
            cs = cs or soc <= sustain
            ice_now = bool(problem.ice_on[prev])
            if cs:
                want = (p_wheel_kw > o.ice_on_power_kw or v_kmh > o.ice_on_speed_kmh
                        or soc < low)
                may_stop = (p_wheel_kw < o.ice_off_power_kw and v_kmh < o.ice_off_speed_kmh
                            and soc > 0.5 * (low + sustain) and ice_on_time >= o.ice_min_on_s)
                want_ice = want or (ice_now and not may_stop)
                err_pct = (sustain - soc) * 100.0
                p_charge = float(np.clip(o.soc_gain_kw_per_pct * err_pct, -o.assist_power_max_kw,
                                         o.charge_power_max_kw)) * 1e3
            else:
                want_ice = v_kmh > o.ev_max_speed_kmh or (ice_now and ice_on_time < o.ice_min_on_s)
                p_charge = 0.0
            if not problem.has_electric_drive and problem.speed_mps[i] > 0:
                want_ice = True
            cands = self._candidates(problem, i, want_ice, p_charge)
            k = self._pick(problem, i, cands, soc, prev) if cands else -1
            if k < 0:
                raise InfeasibleError(
                    f"baseline_cdcs found no feasible control at interval {i} "
                    f"(t = {problem.grid.time_s[i]:g} s, v = {v_kmh:.1f} km/h, SoC = {soc:.4f})")
            m, t_ice, t_isg, t_erad = cands[k]
            m = int(m)
            dec.mode[i], dec.t_ice_nm[i], dec.t_isg_nm[i], dec.t_erad_nm[i] = m, t_ice, t_isg, t_erad
            # advance the SoC with the shared battery model (transition energy included)
            op = operating_point(problem, [i], [m], [t_ice], [t_isg], [t_erad])
            e_tr = float(problem.transition_battery_energy_j(i)[prev, m])
            p_batt = veh.aux_power_w + float(op.p_elec_w[0]) + e_tr / dt
            cur = float(comp.battery_current_a(veh.battery, p_batt, soc))
            soc = soc + float(comp.soc_step(veh.battery, cur if np.isfinite(cur) else 0.0, dt))
            planned[i + 1] = soc
            ice_on_time = ice_on_time + dt if problem.ice_on[m] else 0.0
            prev = m
        dec.planned_soc = planned
        dec.info = {"sustain_soc": sustain}
        return dec


@hookimpl
def register_strategies(register):
    register(BaselineCDCS)
