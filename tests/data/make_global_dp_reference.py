"""Reference results of ``global_dp`` from before its backward pass was compiled (issue 14): the compiled
backward pass must reproduce them bit for bit.

Run from the repository root: python tests/data/make_global_dp_reference.py tests/data/global_dp_reference.json
(regenerate only on a deliberate change of the model or of the DP, and say why in the commit).
Each entry holds its case (vehicle, route, scenario, SoC points, transition neighbours; ``None``: every
candidate everywhere) so the test rebuilds exactly this problem.  The digests are SHA-256 of the arrays
(-0.0 counted as 0.0, as ``numpy.array_equal`` does): ``values`` of the cost-to-go (N+1, S, M),
``boundary`` of the boundary SoC and its value, ``decisions`` of mode, torques and planned SoC; ``value_g``
and ``fuel_g`` are the DP's figures, ``metrics`` the evaluator's, all as ``repr`` of the float.
"""
import hashlib
import json
import sys

import numpy as np

from emsbench.model.evaluator import evaluate
from emsbench.optimal.global_dp import solve_global
from emsbench.optimal.split import build_split_table
from emsbench.problem import Scenario
from emsbench.resolve import resolve_cycle, resolve_vehicle
from emsbench.single import build_problem

ROUTES = ("nedc", "udds", "jp1015_dpm", "wltc_class3b")
# (vehicle, SoC window or None: the vehicle's, charge sustaining SoC, depletion from, to)
VEHICLES = (("spa_t8", None, 0.5, 0.6, 0.4), ("p2_phev", None, 0.5, 0.6, 0.4),
            ("dpm_hev", (0.4, 0.7), 0.55, 0.6, 0.45))


def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        if a.dtype.kind == "f":
            a = a + 0.0  # -0.0 and 0.0 are equal to numpy.array_equal
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def case(vehicle, route, soc0, socf, window, soc_points=201, transition_neighbours=2):
    lo, hi = window if window else (None, None)
    return {"vehicle": vehicle, "route": route, "soc_initial": soc0, "soc_final": socf, "soc_min": lo,
            "soc_max": hi, "soc_points": soc_points, "transition_neighbours": transition_neighbours}


CASES = [case(v, r, s0, sf, w, transition_neighbours=nb)
         for v, w, cs, d0, d1 in VEHICLES for r in ROUTES for s0, sf in ((cs, cs), (d0, d1)) for nb in (2, None)]
CASES.append(case("spa_t8", "wltc_class3b", 0.5, 0.5, None, soc_points=1001))  # the bench's case


def build(c):
    """The problem of one case (the strategy's default split resolution)."""
    scenario = Scenario(c["soc_initial"], c["soc_final"], c["soc_min"], c["soc_max"])
    p = build_problem(resolve_cycle(c["route"]), resolve_vehicle(c["vehicle"]), scenario, 1.0)
    return p, build_split_table(p, n_ice=41, n_isg=41, n_regen=41)


def solve(c):
    """The problem and global_dp's solution of one case."""
    p, table = build(c)
    return p, solve_global(p, table, c["soc_points"], transition_neighbours=c["transition_neighbours"])


def entry(p, sol):
    """The digests stored in the reference file."""
    dec = sol.decisions
    ev = evaluate(p, dec)
    return {"values": digest(sol.values_g), "boundary": digest(sol.boundary_soc, sol.boundary_value_g),
            "decisions": digest(dec.mode, dec.t_ice_nm, dec.t_isg_nm, dec.t_erad_nm, dec.planned_soc),
            "value_g": repr(float(sol.value_g)), "fuel_g": repr(float(sol.fuel_g)), "recoveries": sol.recoveries,
            "status": str(ev.status), "metrics": {k: repr(float(v)) for k, v in sorted(ev.metrics.items())
                                                  if np.ndim(v) == 0 and isinstance(v, (int, float, np.number))}}


def run(c):
    return entry(*solve(c))


if __name__ == "__main__":
    out = []
    for c in CASES:
        e = dict(c, **run(c))
        print(c["vehicle"], c["route"], c["soc_initial"], c["soc_final"], c["soc_points"],
              c["transition_neighbours"], e["fuel_g"], e["status"], flush=True)
        out.append(e)
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
