"""Reference decisions of the forward strategies (baseline_cdcs, aecms, ddp_ecms_replay), from before their
restructuring for speed (issue 14): the restructured code must reproduce them bit for bit.

Run from the repository root: python tests/data/make_forward_reference.py tests/data/forward_reference.json
(regenerate only on a deliberate change of the model or of a strategy's rules, and say why in the commit).
Each entry holds its case (strategy, options, vehicle, route, scenario) so the test rebuilds exactly this
problem; ``mode`` is the mode sequence, one base-36 digit per interval, so that a failing test can name the
first interval that differs; ``decisions`` is a SHA-256 digest of mode and the three torque arrays (-0.0 counted as 0.0)."""
import hashlib
import json
import sys

import numpy as np

from emsbench.model.evaluator import evaluate
from emsbench.problem import Scenario
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle
from emsbench.single import build_problem

DIGITS = "0123456789abcdefghijklmnopqrstuvwxyz"


def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        if a.dtype.kind == "f":
            a = a + 0.0  # -0.0 and 0.0 are the same torque
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def case(strategy, vehicle, route, soc0, socf, soc_min=None, soc_max=None, **options):
    return {"strategy": strategy, "options": options, "vehicle": vehicle, "route": route, "soc_initial": soc0,
            "soc_final": socf, "soc_min": soc_min, "soc_max": soc_max}


CASES = [
    # baseline_cdcs: charge sustaining, the CD -> CS latch of a depletion, a charge build-up (SoC below the
    # sustain level forces the engine on), a narrow window (the SoC guard), other thresholds, every topology
    case("baseline_cdcs", "spa_t8", "udds", 0.5, 0.5),
    case("baseline_cdcs", "spa_t8", "hwfet", 0.5, 0.5),
    case("baseline_cdcs", "spa_t8", "wltc_class3b*2", 0.9, 0.2, 0.15, 0.95),
    case("baseline_cdcs", "spa_t8", "nedc", 0.3, 0.5),
    case("baseline_cdcs", "spa_t8", "udds", 0.51, 0.51, 0.44, 0.515),
    case("baseline_cdcs", "spa_t8", "wltc_class3b", 0.5, 0.5, ice_on_power_kw=15.0, soc_band=0.01,
         shift_min_rpm=1600.0, assist_power_max_kw=0.0),
    case("baseline_cdcs", "parallel_p1", "hwfet", 0.5, 0.5),
    case("baseline_cdcs", "p2_phev", "udds", 0.5, 0.5),
    case("baseline_cdcs", "p2_phev", "wltc_class3b", 0.8, 0.3),
    case("baseline_cdcs", "dpm_hev", "jp1015_dpm", 0.55, 0.55, 0.4, 0.7),
    case("baseline_cdcs", "dpm_hev", "nedc_manual_qss", 0.6, 0.5, 0.4, 0.7),
    # aecms: charge sustaining and a blended depletion on two topologies
    case("aecms", "spa_t8", "hwfet", 0.5, 0.5),
    case("aecms", "spa_t8", "wltc_class3b", 0.7, 0.3),
    case("aecms", "p2_phev", "wltc_class3b", 0.6, 0.35),
    case("aecms", "dpm_hev", "jp1015_dpm", 0.55, 0.55, 0.4, 0.7),
    # ddp_ecms_replay: charge sustaining, depletion with the solution split, two topologies
    case("ddp_ecms_replay", "spa_t8", "hwfet", 0.5, 0.5),
    case("ddp_ecms_replay", "spa_t8", "nedc", 0.5, 0.5, 0.47, 0.95),
    case("ddp_ecms_replay", "p2_phev", "jp1015_dpm", 0.7, 0.5),
    case("ddp_ecms_replay", "dpm_hev", "jp1015_dpm", 0.55, 0.55, 0.4, 0.7),
]


def build(c):
    """The problem of one case."""
    scenario = Scenario(c["soc_initial"], c["soc_final"], c["soc_min"], c["soc_max"])
    return build_problem(resolve_cycle(c["route"]), resolve_vehicle(c["vehicle"]), scenario, 1.0)


def run(c):
    """Decisions and evaluation of one case: the entry stored in the reference file."""
    p = build(c)
    dec = make_strategy(c["strategy"], c["options"]).solve(p)
    ev = evaluate(p, dec)
    return {"decisions": digest(dec.mode, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm),
            "mode": "".join(DIGITS[m] for m in np.asarray(dec.mode)),
            "fuel_g": repr(float(ev.metrics["fuel_g"])), "soc_final_evaluated": repr(float(ev.metrics["soc_final"])),
            "status": str(ev.status)}


if __name__ == "__main__":
    out = []
    for c in CASES:
        entry = dict(c, **run(c))
        print(c["strategy"], c["vehicle"], c["route"], entry["fuel_g"], entry["status"], flush=True)
        out.append(entry)
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
