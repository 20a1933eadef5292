"""Reference figures of the shipped P1 and P1+P4 vehicles, from before the topology generalisation.

Run from the repository root: python tests/data/make_topology_reference.py tests/data/topology_reference.json
(regenerate only on a deliberate change of the model, and say why in the commit)."""
import hashlib
import json
import sys

import numpy as np

from emsbench.cycles import Cycle, load_builtin_cycle, resample
from emsbench.model.evaluator import evaluate
from emsbench.problem import Problem, Scenario
from emsbench.resolve import make_strategy, resolve_vehicle

ARRAYS = ("p_req_w", "omega_crank_radps", "omega_gbin_radps", "omega_isg_radps", "tau_inertia_crank_nm",
          "p_inertia_crank_w", "p_inertia_gbin_w", "p_inertia_erad_w", "allowed", "transition_fuel_g",
          "erad_start_energy_j", "erad_sync_time_s")

def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode()); h.update(str(a.shape).encode()); h.update(a.tobytes())
    return h.hexdigest()

def segment():
    c = load_builtin_cycle("nedc")
    k = (c.time_s >= 780) & (c.time_s <= 1180)
    return Cycle(name="nedc_eud", time_s=c.time_s[k] - c.time_s[k][0], speed_mps=c.speed_mps[k])

out = {}
for veh_name in ("spa_t8", "parallel_p1"):
    veh = resolve_vehicle(veh_name)
    p = Problem(resample(segment(), 1.0), veh, Scenario(0.5, 0.5))
    entry = {"problem": digest(*(getattr(p, a) for a in ARRAYS)), "n_modes": p.n_modes}
    for strat in ("ddp_ecms", "baseline_cdcs", "ecms", "global_dp"):
        opts = {"soc_points": 201} if strat == "global_dp" else {}
        dec = make_strategy(strat, opts).solve(p)
        ev = evaluate(p, dec)
        entry[strat] = {"decisions": digest(dec.mode, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm),
                        "fuel_g": repr(float(ev.metrics["fuel_g"])), "soc_final": repr(float(ev.metrics["soc_final"])),
                        "status": str(ev.status)}
    out[veh_name] = entry
json.dump(out, open(sys.argv[1], "w"), indent=1)
print(json.dumps(out, indent=1))
