"""global_dp's results are those of the numpy backward pass it had before it was compiled, bit for bit.

The reference (tests/data/global_dp_reference.json) was made by tests/data/make_global_dp_reference.py with
the numpy code (commit 5409bc2): the cost-to-go on the whole grid, the boundary line, the decisions, the
DP's value and fuel and the evaluated metrics on NEDC, UDDS, JP 10-15 and WLTC 3b at 201 SoC points for
three vehicles, charge sustaining and depleting, with two transition neighbours and with every candidate
(and WLTC 3b at 1001 points, the bench's case).
"""

import importlib.util
import json

import pytest
from helpers import REPO_ROOT

_spec = importlib.util.spec_from_file_location("make_global_dp_reference",
                                               REPO_ROOT / "tests" / "data" / "make_global_dp_reference.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

CASES = json.loads((REPO_ROOT / "tests" / "data" / "global_dp_reference.json").read_text())
_KEYS = ("values", "boundary", "decisions", "value_g", "fuel_g", "recoveries", "status", "metrics")


def _case_id(c):
    nb = "all" if c["transition_neighbours"] is None else f"nb{c['transition_neighbours']}"
    return f"{c['vehicle']}-{c['route']}-{c['soc_initial']}to{c['soc_final']}-{c['soc_points']}-{nb}"


def test_the_reference_covers_every_case_of_its_script():
    assert [{k: c[k] for k in reference.CASES[0]} for c in CASES] == reference.CASES


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_results_are_those_of_the_numpy_backward_pass(case):
    got = reference.run(case)
    # the cost-to-go first: a difference there names the backward pass, one only in the decisions the read-out
    for key in _KEYS:
        assert got[key] == case[key], key
