"""Reference figures of the power-split table and of the strategies built on it, from before its compilation
for speed (issue 14): the compiled code must reproduce them bit for bit.

Run from the repository root: python tests/data/make_split_reference.py tests/data/split_reference.json
(regenerate only on a deliberate change of the model or of a strategy's rules, and say why in the commit).

Each entry holds its case (what, vehicle, route, scenario, options) so the test rebuilds exactly this
problem, and a SHA-256 digest (its first 96 bits) of every array it checks (dtype, shape and bytes: -0.0 and
0.0 differ here):

``table``
    every field of ``build_split_table(problem, **options)``, a segment of it (``SplitTable.segment``) and
    its chemical power and admissible candidates at one SoC;
``strategy``
    the decisions (mode, torques, costate, planned SoC, the arrays of ``info``), the evaluator's metrics,
    ledger and every variable of its time series.

``vehicle`` is a shipped vehicle or ``upstream/downstream``: spa_t8's machines in another topology
(``helpers.topology_vehicle``), for the branches of the split that the shipped vehicles do not take.
"""
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from helpers import topology_vehicle  # noqa: E402

from emsbench.model.evaluator import evaluate  # noqa: E402
from emsbench.optimal.split import build_split_table  # noqa: E402
from emsbench.problem import Scenario  # noqa: E402
from emsbench.resolve import make_strategy, resolve_cycle, resolve_vehicle  # noqa: E402
from emsbench.single import build_problem  # noqa: E402

TABLE_FIELDS = ("p_batt_w", "p_fuel_w", "t_ice_nm", "t_isg_nm", "t_erad_nm", "feasible")


def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:24]


def case(what, vehicle, route, soc0=0.5, socf=0.5, soc_min=None, soc_max=None, **options):
    return {"what": what, "vehicle": vehicle, "route": route, "soc_initial": soc0, "soc_final": socf,
            "soc_min": soc_min, "soc_max": soc_max, "options": options}


_VEHICLES = ("spa_t8", "p2_phev", "dpm_hev")
_ROUTES = ("nedc", "udds", "wltc_class3b", "jp1015_dpm")
_DPM = {"soc0": 0.55, "socf": 0.55, "soc_min": 0.4, "soc_max": 0.7}

CASES = (
    # every split table of the shipped vehicles on four cycles, other grids, the exact losses, the torque logic,
    # a narrow window (the envelope's charge limit), other topologies
    [case("table", v, r, **(_DPM if v == "dpm_hev" else {})) for v in _VEHICLES for r in _ROUTES]
    + [case("table", "spa_t8", "wltc_class3b", n_ice=21, n_isg=61, n_regen=11),
       case("table", "spa_t8", "udds", n_ice=57, n_isg=9, n_regen=5),
       case("table", "p2_phev", "udds", n_ice=61, n_isg=17),
       case("table", "spa_t8", "nedc", exact_machine_losses=True),
       case("table", "spa_t8", "udds", erad_torque_logic=True),
       case("table", "spa_t8", "udds", 0.3, 0.3, 0.25, 0.35),
       case("table", "spa_t8", "udds", p_batt_min_w=-20000.0)]
    + [case("table", t, r) for t in ("p0/p4", "p2+k0/p3+clutch", "none/p4 fixed", "p1/p3", "p2/none")
       for r in ("nedc", "udds")]
    # ddp_ecms charge sustaining on every vehicle and cycle, and depleting
    + [case("ddp_ecms", v, r, **(_DPM if v == "dpm_hev" else {})) for v in _VEHICLES for r in _ROUTES]
    + [case("ddp_ecms", "spa_t8", "wltc_class3b", 0.9, 0.3),
       case("ddp_ecms", "spa_t8", "nedc", 0.5, 0.5, 0.47, 0.95),
       case("ddp_ecms", "p2_phev", "udds", 0.8, 0.4),
       case("ddp_ecms", "dpm_hev", "jp1015_dpm", 0.65, 0.45, 0.4, 0.7),
       case("ddp_ecms", "spa_t8", "udds", min_ice_on_s=5.0, min_gear_dwell_s=3.0),
       case("ddp_ecms", "p0/p4", "udds")]
    # the forward strategies on the table, and the other strategies of the family
    + [case(s, v, r, *args) for s in ("aecms", "ddp_ecms_replay") for v, r, args in (
        ("spa_t8", "udds", ()), ("spa_t8", "hwfet", ()), ("spa_t8", "wltc_class3b", (0.8, 0.3)),
        ("p2_phev", "nedc", ()), ("dpm_hev", "jp1015_dpm", (0.55, 0.55, 0.4, 0.7)))]
    + [case("ecms", "spa_t8", "udds"), case("ddp_ecms_extended", "spa_t8", "nedc"),
       case("erad_start_torque_logic", "spa_t8", "udds"), case("ddp_ecms_mpc", "spa_t8", "nedc")]
    # the extended Hamiltonian's compiled stage: depleting on the P2 car, the DPM car in its window
    + [case("ddp_ecms_extended", "p2_phev", "nedc", 0.8, 0.4),
       case("ddp_ecms_extended", "dpm_hev", "jp1015_dpm", 0.55, 0.55, 0.4, 0.7)]
)


def vehicle(name):
    if "/" in name:
        up, down = (None if s == "none" else s for s in name.split("/"))
        return topology_vehicle(up, down)
    return resolve_vehicle(name)


def build(c):
    """The problem of one case."""
    scenario = Scenario(c["soc_initial"], c["soc_final"], c["soc_min"], c["soc_max"])
    return build_problem(resolve_cycle(c["route"]), vehicle(c["vehicle"]), scenario, 1.0)


def table_arrays(p, options):
    """The arrays checked of one split table, by name."""
    t = build_split_table(p, **options)
    out = {f: getattr(t, f) for f in TABLE_FIELDS}
    n = p.n_intervals
    seg = t.segment(n // 3, n // 3 + 50)
    out.update({f"segment.{f}": getattr(seg, f) for f in TABLE_FIELDS})
    soc = 0.5 * (p.scenario.soc_initial + p.scenario.soc_final)
    out["chemical_power_w"] = t.chemical_power_w(p, soc)
    lo, hi = (np.asarray(x) for x in (-30e3 * np.ones(n), 40e3 * np.ones(n)))
    out["admissible"] = t.admissible(lo, hi)
    return out


def strategy_arrays(p, name, options):
    """The arrays checked of one strategy's solve and its evaluation, by name."""
    dec = make_strategy(name, options).solve(p)
    ev = evaluate(p, dec)
    out = {f"decisions.{f}": np.asarray(getattr(dec, f)) for f in ("mode", "t_ice_nm", "t_isg_nm", "t_erad_nm",
                                                                       "costate")}
    if dec.planned_soc is not None:
        out["decisions.planned_soc"] = np.asarray(dec.planned_soc)
    for k, v in sorted(dec.info.items()):
        timing = k in ("build_time_s", "step_median_s") or k.startswith("replan_time")  # clock readings
        if isinstance(v, (int, float, np.ndarray, np.number)) and not timing:
            out[f"info.{k}"] = np.asarray(v)
    out["status"] = np.frombuffer(f"{ev.status}|{dec.status}".encode(), dtype=np.uint8)
    out["metrics"] = np.array([float(ev.metrics[k]) for k in sorted(ev.metrics)])
    out["ledger"] = np.array([float(ev.ledger[k]) for k in sorted(ev.ledger)])
    for k in sorted(ev.timeseries.data_vars):
        out[f"timeseries.{k}"] = ev.timeseries[k].values
    return out


def arrays(c):
    """Every array checked of one case, by name."""
    p = build(c)
    if c["what"] == "table":
        return table_arrays(p, c["options"])
    return strategy_arrays(p, c["what"], c["options"])


def run(c):
    """The entry stored in the reference file: a digest per array."""
    return {k: digest(v) for k, v in arrays(c).items()}


def case_id(c):
    window = "" if c["soc_min"] is None else f"[{c['soc_min']},{c['soc_max']}]"
    opts = "".join(f"+{k}={v}" for k, v in c["options"].items())
    return f"{c['what']}-{c['vehicle']}-{c['route']}-{c['soc_initial']}to{c['soc_final']}{window}{opts}"


if __name__ == "__main__":
    out = []
    for c in CASES:
        entry = dict(c, digests=run(c))
        print(case_id(c), len(entry["digests"]), flush=True)
        out.append(entry)
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
