"""The engine's warm-up in the judge (``engine.thermal`` in the vehicle file, ``soak`` in the scenario).

The block and its coolant are one lumped heat capacity (FASTSim 3.1's
``FuelConverterThermal``): a share of the fuel power that is not brake work
heats it, it loses heat to ambient through a conductance that the thermostat
and the radiator raise, and its temperature scales the fuel of the warm
fuel map by :func:`~emsbench.model.heat_rules.cold_fuel_factor`.  Each interval
is solved exactly for its heat and the conductance at its start
(:func:`~emsbench.model.heat_rules.lumped_step`); the fuel, hence the heat, of an
interval is that of its start temperature.  A test procedure with a key-off
soak (FTP-75's ten minutes before its hot bag) cools the engine with no heat
in the soak's seconds.

The optimisers plan with the warm map; the judge charges every strategy's
decisions the cold engine's fuel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emsbench.compiled import _jit
from emsbench.model.heat_rules import (battery_cells_step, catalyst_interval, engine_interval, engine_key_off,
                                       resistance_temperature_factor)

#: Key-off soaks of the test procedures, by route name: (the time [s] the engine is switched off, its length [s]).
#: FTP-75 (40 CFR 86.135-12(a)): the hot-start bag follows the cold-start test by 10 minutes.
KEY_OFF_SOAKS: dict[str, tuple[tuple[float, float], ...]] = {"ftp75": ((1369.0, 600.0),)}

#: The bags of a test procedure, by route name: (start, end) [s] of each; FTP-75's cold transient, stabilised and
#: hot transient phases (40 CFR 86.135-12(a)).
BAGS: dict[str, tuple[tuple[float, float], ...]] = {"ftp75": ((0.0, 505.0), (505.0, 1369.0), (1369.0, 1874.0))}

#: The weights of FTP-75's bags in the city figure: (0.43 g1 + g2 + 0.57 g3) / (0.43 d1 + d2 + 0.57 d3) (40 CFR
#: 86.144-94(a); ADVISOR's TEST_FTP form, equal to the regulation's where bags 1 and 3 are the same trace).
FTP_WEIGHTS = (0.43, 1.0, 0.57)


@dataclass
class WarmUp:
    """The engine's temperature over a run and what it does to the fuel."""

    temp_c: np.ndarray  #: (N+1,) block temperature at the intervals' boundaries [degC] (after a soak)
    factor: np.ndarray  #: (N,) the fuel over the warm map's (>= 1)
    heat_j: np.ndarray  #: (N,) heat into the block [J]
    lost_j: np.ndarray  #: (N,) heat to ambient [J], a soak after the interval included
    capacity_jpk: float

    @property
    def stored_j(self) -> float:
        """Heat stored in the block over the run [J]."""
        return float(self.capacity_jpk * (self.temp_c[-1] - self.temp_c[0]))


@_jit
def _warm_up(fuel_warm_gps, p_brake_w, soak_s, start, thermal, out):
    """The engine's temperature forward over the intervals (:class:`WarmUp`): ``start`` = (block temperature,
    ambient [degC], dt [s], LHV [J/g], heat capacity [J/K]); ``soak_s`` the key-off seconds after each interval;
    ``out`` = (temp_c, factor, heat_j, lost_j).  Each interval is
    :func:`~emsbench.model.heat_rules.engine_interval`, then :func:`~emsbench.model.heat_rules.engine_key_off`."""
    temp_c, factor, heat_j, lost_j = out
    t, ambient_c, dt, lhv_jpg, capacity = start
    warm_up = (ambient_c, dt, lhv_jpg, capacity)
    temp_c[0] = t
    for k in range(fuel_warm_gps.size):
        t, factor[k], q_w, lost = engine_interval(t, fuel_warm_gps[k], p_brake_w[k], warm_up, thermal)
        heat_j[k] = q_w * dt
        t, lost_j[k] = engine_key_off(t, soak_s[k], lost, warm_up, thermal)
        temp_c[k + 1] = t


def key_off_soaks_s(problem) -> np.ndarray:
    """(N,) the key-off seconds after each interval of the problem's route (its test procedure's)."""
    out = np.zeros(problem.n_intervals)
    t_end = np.asarray(problem.grid.time_s, dtype=float) + problem.dt_s
    for at_s, length_s in KEY_OFF_SOAKS.get(problem.grid.name, ()):
        hit = np.flatnonzero(np.isclose(t_end, at_s))
        if hit.size:
            out[hit[0]] += length_s
    return out


def engine_warm_up(problem, fuel_warm_gps: np.ndarray, p_brake_w: np.ndarray) -> WarmUp | None:
    """The engine's warm-up of a run (None without a ``soak`` in the scenario): its temperature and fuel factor
    from the intervals' warm fuel [g/s] and brake power [W] (0 where the engine is off)."""
    veh, scen = problem.vehicle, problem.scenario
    start_c = scen.engine_start_c(veh)
    if start_c is None:
        return None
    th = veh.engine.thermal
    n = problem.n_intervals
    out = (np.empty(n + 1), np.empty(n), np.empty(n), np.empty(n))
    _warm_up(np.ascontiguousarray(fuel_warm_gps, dtype=float), np.ascontiguousarray(p_brake_w, dtype=float),
             key_off_soaks_s(problem), (float(start_c), float(scen.ambient_c), float(problem.dt_s),
                                        float(veh.engine.fuel_lhv_jpkg / 1000.0), float(th.heat_capacity_jpk)),
             th.rule_parameters(), out)
    return WarmUp(*out, capacity_jpk=float(th.heat_capacity_jpk))


def bag_metrics(problem, fuel_rate_gps: np.ndarray, tailpipe_gps: dict | None = None) -> dict[str, float]:
    """A test procedure's bags (FTP-75's three, by route name; none for another route): each bag's fuel [g] and
    distance [km] and FTP-75's weighted city fuel consumption [L/100 km]; with ``tailpipe_gps`` (species -> (N,)
    [g/s]) each bag's tailpipe mass [g] of each species and its weighted city figure [g/km]."""
    bags = BAGS.get(problem.grid.name)
    if bags is None:
        return {}
    t0 = np.asarray(problem.grid.time_s, dtype=float)
    dist_km = np.asarray(problem.speed_mps, dtype=float) * problem.dt_s / 1000.0  # as the run's distance_km
    inside = [(t0 >= lo - 1e-9) & (t0 < hi - 1e-9) for lo, hi in bags]
    km = [float(np.sum(dist_km[m])) for m in inside]
    series = {"fuel": fuel_rate_gps, **{f"{sp}_tailpipe": v for sp, v in (tailpipe_gps or {}).items()}}
    out: dict[str, float] = {f"bag{b}_distance_km": d for b, d in enumerate(km, start=1)}
    w = FTP_WEIGHTS
    km_weighted = sum(wi * d for wi, d in zip(w, km, strict=True))
    for name, rate_gps in series.items():
        grams = [float(np.sum(np.asarray(rate_gps)[m]) * problem.dt_s) for m in inside]
        out.update({f"bag{b}_{name}_g": g for b, g in enumerate(grams, start=1)})
        weighted_g = sum(wi * g for wi, g in zip(w, grams, strict=True))
        if name == "fuel":
            out["ftp_weighted_l_per_100km"] = 100.0 * weighted_g / 1000.0 / problem.vehicle.engine.fuel_density_kgpl \
                / km_weighted
        else:
            out[f"ftp_weighted_{name}_gpkm"] = weighted_g / km_weighted
    return out


@dataclass
class Emissions:
    """The engine-out and tailpipe emissions of a run and its catalyst's temperature."""

    catalyst_c: np.ndarray  #: (N+1,) the catalyst's temperature at the intervals' boundaries [degC]
    engine_out_gps: dict  #: species -> (N,) [g/s]
    tailpipe_gps: dict  #: species -> (N,) [g/s]: engine-out x (1 - the conversion at the interval's start)


@_jit
def _catalyst(exhaust, soak_s, start, out):
    """The catalyst's temperature forward over the intervals into ``out`` (N+1,): ``exhaust`` = (fuel power, brake
    power [W], the exhaust's heat share, its heat flow per kelvin [W/K]) per interval, each interval
    :func:`~emsbench.model.heat_rules.catalyst_interval`; ``start`` = (temperature, ambient [degC], dt [s],
    conductance [W/K], heat capacity [J/K]); ``soak_s`` the key-off seconds after each interval."""
    p_fuel_w, p_brake_w, share, exhaust_wpk = exhaust
    t, ambient_c, dt, g_wpk, capacity = start
    cat = (ambient_c, dt, g_wpk, capacity)
    out[0] = t
    for k in range(p_fuel_w.size):
        t = catalyst_interval(t, (p_fuel_w[k], p_brake_w[k], share[k], exhaust_wpk[k]), soak_s[k], cat)
        out[k + 1] = t


def exhaust_of(engine, burning, fuel_gps, p_ice_w, omega_radps) -> tuple:
    """The exhaust that heats the catalyst (:func:`~emsbench.model.heat_rules.catalyst_interval`'s ``exhaust``)
    where the engine burns ``fuel_gps`` [g/s] at ``p_ice_w`` [W] and ``omega_radps``: the fuel power, the brake
    power, the exhaust's share of the heat (``exhaust_heat_share``, linear in speed from idle to full speed) and
    the gas's heat flow per kelvin, fuel x (1 + air-fuel ratio) x c_p; zeros where it does not burn.  Arrays of
    the arguments' broadcast shape."""
    em = engine.emissions
    share = np.where(burning, np.interp(omega_radps, [engine.idle_speed_radps, engine.max_speed_radps],
                                        em.exhaust_heat_share), 0.0)
    return (np.asarray(fuel_gps) * (engine.fuel_lhv_jpkg / 1000.0), np.where(burning, p_ice_w, 0.0), share,
            np.where(burning, np.asarray(fuel_gps) * (1.0 + em.air_fuel_ratio) * em.exhaust_cp_jpgk, 0.0))


def tailpipe_emissions(problem, op, fuel_gps: np.ndarray) -> Emissions | None:
    """The run's emissions (None without ``engine.emissions`` or without a ``soak``): the warm engine's engine-out
    maps where the engine burns fuel, the exhaust heating the catalyst (``exhaust_heat_share`` of the fuel power
    not turned into work, linear in speed from idle to full speed: :func:`~emsbench.model.heat_rules.engine_heat_w`;
    the gas, fuel x (1 + air-fuel ratio), leaves at the catalyst's temperature), and the tailpipe's."""
    veh, scen = problem.vehicle, problem.scenario
    em = veh.engine.emissions if veh.engine is not None else None
    if em is None or scen.soak is None:
        return None
    burning = np.asarray(op.ice_on, dtype=bool) & (np.asarray(fuel_gps) > 0)
    w, t = np.asarray(op.omega_crank_radps, dtype=float), np.asarray(op.t_ice_nm, dtype=float)
    engine_out = {sp: em.engine_out(sp, w, t, burning) for sp in em.engine_out_gps}
    exhaust = tuple(np.ascontiguousarray(x, dtype=float) for x in exhaust_of(veh.engine, burning, fuel_gps, op.p_ice_w,
                                                                            w))
    start_c = scen.catalyst_start_c(veh)
    temp = np.empty(problem.n_intervals + 1)
    _catalyst(exhaust, key_off_soaks_s(problem), (float(start_c), float(scen.ambient_c), float(problem.dt_s),
                                                  em.catalyst_conductance_wpk, em.catalyst_heat_capacity_jpk), temp)
    tailpipe = {sp: engine_out[sp] * (1.0 - em.conversion[sp](temp[:-1])) for sp in engine_out}
    return Emissions(temp, engine_out, tailpipe)


class CellsAlong:
    """The cells' temperature along a forward pass (``battery.thermal`` with a soak), stepped as the judge steps it
    (:func:`~emsbench.model.heat_rules.battery_cells_step`): ``global_dp``'s read-out charges each interval the
    resistance of the cells' temperature then (:meth:`factor`, over the problem's battery's), so that its plan's
    SoC and limits are the judge's."""

    def __init__(self, problem, start_c: float) -> None:
        self.temp_c = float(start_c)
        self.cell = problem.vehicle.battery.thermal.rule_parameters()
        self.soak_s = key_off_soaks_s(problem)
        self.warm_up = (float(problem.scenario.ambient_c), float(problem.dt_s))

    @classmethod
    def of(cls, problem) -> CellsAlong | None:
        start_c = problem.scenario.battery_start_c(problem.vehicle)
        return None if start_c is None else cls(problem, start_c)

    def factor(self) -> float:
        """The resistances over the problem's battery's at the cells' temperature now."""
        return float(resistance_temperature_factor(self.temp_c, self.cell[4], self.cell[5]))

    def advance(self, i: int, u_v: float, charge_as: float, terminal_j: float) -> None:
        """Past interval ``i``, which drew ``charge_as`` at ``u_v`` and ``terminal_j``."""
        self.temp_c = float(battery_cells_step(self.temp_c, u_v, charge_as, terminal_j, float(self.soak_s[i]),
                                               self.warm_up, self.cell)[0])
