"""Validation of a vehicle model against published figures of the real car.

``python -m emsbench.bench.real_car [VEHICLE]`` runs ``baseline_cdcs`` on the
validation cycles and prints the model's figures next to the published
targets (the table of docs/validation/real-car.md).

* charge-sustaining fuel economy on FTP-75 and HWFET, SoC-corrected with the
  vehicle's default equivalence factor, against the EPA unadjusted
  laboratory figures (``validation_EPA_FTP_CS_unadjusted``,
  ``validation_EPA_HWFE_CS_unadjusted``, source EPA22);
* all-electric range on repeated NEDC from the top of the SoC window: the
  distance driven before the engine first starts, against the published
  NEDC electric range (``validation_NEDC_electric_range``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from emsbench.cycles import load_builtin_cycle, parse_route
from emsbench.model.evaluator import evaluate
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_vehicle
from emsbench.single import build_problem

MILE_KM = 1.609344
GALLON_L = 3.785411784

#: Published figures of the 2016-2022 Volvo XC90 T8 (see vehicle PROVENANCE.md).
TARGETS = {
    "ftp75_cs_mpg": (33.7, "EPA22: MY2022 XC90 T8 AWD, FTP charge sustaining, unadjusted lab value"),
    "hwfet_cs_mpg": (39.8, "EPA22: MY2022 XC90 T8 AWD, HWFE charge sustaining, unadjusted lab value"),
    "nedc_aer_km": (43.0, "AUTOFAHRER; RNEWS2016: NEDC electric range of the 9.2 kWh car"),
}


@dataclass
class ValidationRow:
    key: str
    model: float
    target: float
    source: str

    @property
    def deviation_pct(self) -> float:
        return 100.0 * (self.model / self.target - 1.0)


def _cs_mpg(vehicle, cycle_name: str, soc: float) -> float:
    problem = build_problem(load_builtin_cycle(cycle_name), vehicle, Scenario(soc, soc))
    ev = evaluate(problem, make_strategy("baseline_cdcs").solve(problem))
    litres = ev.metrics["equivalent_fuel_g"] / 1000.0 / vehicle.engine.fuel_density_kgpl
    return (ev.metrics["distance_km"] / MILE_KM) / (litres / GALLON_L)


def _aer_km(vehicle, repeats: int = 6) -> float:
    route = parse_route(f"nedc*{repeats}", load_builtin_cycle)
    bat = vehicle.battery
    problem = build_problem(route, vehicle, Scenario(bat.soc_max, bat.soc_min))
    ev = evaluate(problem, make_strategy("baseline_cdcs").solve(problem))
    ice = ev.timeseries["ice_on"].values > 0
    first = int(np.argmax(ice)) if ice.any() else ice.size
    return float(np.sum(ev.timeseries["speed_mps"].values[:first]) * problem.dt_s / 1000.0)


def validate_vehicle(vehicle_name: str = "spa_t8", cs_soc: float = 0.25) -> list[ValidationRow]:
    """Model figures next to the published ones (charge sustaining at ``cs_soc``)."""
    vehicle = resolve_vehicle(vehicle_name)
    model = {"ftp75_cs_mpg": _cs_mpg(vehicle, "ftp75", cs_soc),
             "hwfet_cs_mpg": _cs_mpg(vehicle, "hwfet", cs_soc),
             "nedc_aer_km": _aer_km(vehicle)}
    return [ValidationRow(k, model[k], *TARGETS[k]) for k in TARGETS]


def format_rows(rows: list[ValidationRow]) -> str:
    lines = ["| figure | model | published | deviation | source |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.key} | {r.model:.1f} | {r.target:.1f} | {r.deviation_pct:+.1f} % | {r.source} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    print(format_rows(validate_vehicle(args[0] if args else "spa_t8")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
