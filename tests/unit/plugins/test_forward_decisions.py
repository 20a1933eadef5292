"""The forward strategies decide as they did before their restructuring for speed, bit for bit.

The reference (tests/data/forward_reference.json) was made by tests/data/make_forward_reference.py with the
code before issue 14's restructuring of ``baseline_cdcs``, ``aecms`` (its forward ECMS loop) and
``ddp_ecms_replay``: mode and torques of every interval, on several cycles, scenarios (charge sustaining,
depletion, charge build-up, a narrow window) and vehicles.
"""

import importlib.util
import json

import pytest
from helpers import REPO_ROOT

_spec = importlib.util.spec_from_file_location("make_forward_reference",
                                               REPO_ROOT / "tests" / "data" / "make_forward_reference.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

CASES = json.loads((REPO_ROOT / "tests" / "data" / "forward_reference.json").read_text())


def _case_id(c):
    window = "" if c["soc_min"] is None else f"[{c['soc_min']},{c['soc_max']}]"
    opts = "+opts" if c["options"] else ""
    return f"{c['strategy']}-{c['vehicle']}-{c['route']}-{c['soc_initial']}to{c['soc_final']}{window}{opts}"


def test_the_reference_covers_every_case_of_its_script():
    assert [{k: c[k] for k in reference.CASES[0]} for c in CASES] == reference.CASES


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_decisions_are_those_of_the_code_before_the_restructuring(case):
    got = reference.run(case)
    first = next((k for k, (a, b) in enumerate(zip(got["mode"], case["mode"])) if a != b), None)
    assert got["mode"] == case["mode"], f"modes differ first at interval {first}"
    assert got["decisions"] == case["decisions"], "same modes, different torques"
    assert got["fuel_g"] == case["fuel_g"] and got["soc_final_evaluated"] == case["soc_final_evaluated"]
    assert got["status"] == case["status"]
