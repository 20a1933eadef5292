"""The vehicle file's sections of the slow states: the battery's ageing (``battery.wear``) and its cells'
temperature (``battery.thermal``), the engine's warm-up (``engine.thermal``) and its emissions with the catalyst
(``engine.emissions``), checked beyond their schema."""

from __future__ import annotations

import numpy as np

from emsbench.vehicle.map_files import MapFile
from emsbench.vehicle.params import (
    SPECIES,
    WANG_C_RATES,
    WANG_FACTORS,
    BatteryThermal,
    BatteryWear,
    EngineEmissions,
    EngineThermal,
)
from emsbench.vehicle.schema import Context


def battery_wear(ctx: Context, w: dict | None) -> BatteryWear | None:
    """``battery.wear``: None for an absent section or ``model: none``; the model's own keys checked."""
    if w is None or w["model"] == "none":
        return None
    if w["model"] == "ah_throughput":
        if w["life_ah"] is None:
            ctx.error("battery.wear.life_ah", "missing required key 'life_ah' (the cell's Ah throughput to its end "
                                              "of life, needed with model: ah_throughput)")
        extra = {"life_ah": w["life_ah"]}
    else:
        if w["life_ah"] is not None:
            ctx.error("battery.wear.life_ah", "is only used with model: ah_throughput")
        xs = w["factor_c_rates"] if w["factor_c_rates"] is not None else WANG_C_RATES
        ys = w["factors"] if w["factors"] is not None else WANG_FACTORS
        if len(xs) != len(ys):
            ctx.error("battery.wear.factors", f"needs one factor per C-rate of factor_c_rates ({len(xs)}); got "
                                              f"{len(ys)}")
        for i in range(1, len(xs)):
            if xs[i] <= xs[i - 1]:
                ctx.error(f"battery.wear.factor_c_rates[{i}]", f"C-rates must increase strictly; {xs[i]:g} follows "
                                                               f"{xs[i - 1]:g}")
        extra = {k: w[k] for k in ("activation_energy_jpmol", "c_rate_energy_jpmol", "exponent",
                                   "reference_cell_ah")}
        extra.update(factor_c_rates=tuple(xs), factors=tuple(ys))
    return BatteryWear(model=w["model"], cells_in_parallel=w["cells_in_parallel"],
                       temperature_k=w["temperature_c"] + 273.15, end_of_life_loss_pct=w["end_of_life_loss_pct"],
                       **extra)


def battery_thermal(ctx: Context, t: dict | None) -> BatteryThermal | None:
    """``battery.thermal``: None without the section; the resistance factor's temperatures strictly increasing and
    its factors never rising as the cells warm (one per temperature, at least two), the fan's conductance at least
    the still air's, a valid range that holds the fan's temperature."""
    if t is None:
        return None
    key = "battery.thermal"
    temps, factors = t["resistance_factor"]["temperature_c"], t["resistance_factor"]["factor"]
    if len(temps) < 2:
        ctx.error(f"{key}.resistance_factor.temperature_c", f"needs at least two temperatures; got {len(temps)}")
    if len(factors) != len(temps):
        ctx.error(f"{key}.resistance_factor.factor", f"needs one factor per temperature ({len(temps)}); got "
                                                     f"{len(factors)}")
    for i in range(1, len(temps)):
        if temps[i] <= temps[i - 1]:
            ctx.error(f"{key}.resistance_factor.temperature_c[{i}]",
                      f"temperatures must increase strictly; {temps[i]:g} follows {temps[i - 1]:g}")
        if factors[i] > factors[i - 1]:
            ctx.error(f"{key}.resistance_factor.factor[{i}]",
                      f"the resistance must not rise as the cells warm: {factors[i]:g} follows {factors[i - 1]:g}")
    if t["fan_conductance_wpk"] < t["conductance_wpk"]:
        ctx.error(f"{key}.fan_conductance_wpk", "the fan cannot cool less than still air: "
                                                f"{t['fan_conductance_wpk']:g} is below conductance_wpk "
                                                f"{t['conductance_wpk']:g}")
    lo, hi = t["min_temperature_c"], t["max_temperature_c"]
    if not lo < t["fan_on_c"] < hi:
        ctx.error(f"{key}.max_temperature_c" if t["fan_on_c"] >= hi else f"{key}.min_temperature_c",
                  f"the valid range [{lo:g}, {hi:g}] degC must hold the fan's temperature fan_on_c = "
                  f"{t['fan_on_c']:g} degC")
    return BatteryThermal(t["heat_capacity_jpk"], t["conductance_wpk"], t["fan_conductance_wpk"], t["fan_on_c"],
                          tuple(float(x) for x in temps), tuple(float(x) for x in factors), float(lo), float(hi))


def engine_thermal(ctx: Context, t: dict | None) -> EngineThermal | None:
    """``engine.thermal``: None without the section; the valid range above the warm engine's temperature."""
    if t is None:
        return None
    thermal = EngineThermal(**t)
    if not thermal.max_temperature_c > thermal.warm_c:
        ctx.error("engine.thermal.max_temperature_c",
                  f"must be above the warm engine's temperature (thermostat_opens_c + thermostat_span_c = "
                  f"{thermal.warm_c:g} degC); got {thermal.max_temperature_c:g}")
    return thermal


def engine_emissions(ctx: Context, e: dict | None, rpm_to_radps: float) -> EngineEmissions | None:
    """``engine.emissions``: the engine-out maps (no negative cell), the catalyst's conversion curves (0 to 1, never
    falling as it warms), the exhaust's heat share at idle and at full speed."""
    if e is None:
        return None
    if len(e["exhaust_heat_share"]) != 2:
        ctx.error("engine.emissions.exhaust_heat_share", "needs two shares: at idle and at the maximum speed; got "
                                                         f"{len(e['exhaust_heat_share'])}")
    out = MapFile(ctx, "engine.emissions.engine_out", e["engine_out"])
    maps = {}
    for sp in SPECIES:
        maps[sp], _ = out.grid("speed_rpm", "torque_nm", f"{sp}_gps", f"engine-out {sp}", rpm_to_radps)
        out.check_sign(f"{sp}_gps", 1, f"the engine-out {sp}")
    cat = e["catalyst"]
    conv_file = MapFile(ctx, "engine.emissions.catalyst.conversion", cat["conversion"])
    conversion = {}
    for sp in SPECIES:
        curve = conv_file.curve("temperature_c", sp, f"catalyst conversion of {sp}")
        bad = np.flatnonzero((curve.y < 0) | (curve.y > 1))
        if bad.size:
            raise conv_file.error(f"a conversion efficiency must be in [0, 1], got {curve.y[bad[0]]:g}", bad[0], sp)
        falls = np.flatnonzero(np.diff(curve.y) < 0)
        if falls.size:
            i = falls[0] + 1
            raise conv_file.error(f"the light-off curve must not fall as the catalyst warms: {curve.y[i]:g} follows "
                                  f"{curve.y[i - 1]:g}", i, sp)
        conversion[sp] = curve
    return EngineEmissions(maps, conversion, tuple(float(x) for x in e["exhaust_heat_share"]),
                           float(e["air_fuel_ratio"]), float(e["exhaust_cp_jpgk"]), float(cat["heat_capacity_jpk"]),
                           float(cat["conductance_wpk"]), float(cat["warm_c"]))
