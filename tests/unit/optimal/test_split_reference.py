"""The power-split table and the strategies built on it give what they gave before its compilation, bit for bit.

The reference (tests/data/split_reference.json) was made by tests/data/make_split_reference.py with the numpy
code of ``build_split_table`` and of the battery trajectory, before issue 14's compiled kernels replaced it:
every field of the table (shipped vehicles and other topologies, four cycles, other grids, the exact losses,
the ERAD torque logic, a narrow window), and the decisions, metrics, ledger and time series of ``ddp_ecms``
(charge sustaining and depleting), ``aecms``, ``ddp_ecms_replay`` and the rest of the family.
"""

import importlib.util
import json

import pytest
from helpers import REPO_ROOT

_spec = importlib.util.spec_from_file_location("make_split_reference",
                                               REPO_ROOT / "tests" / "data" / "make_split_reference.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

CASES = json.loads((REPO_ROOT / "tests" / "data" / "split_reference.json").read_text())


def test_the_reference_covers_every_case_of_its_script():
    assert [{k: c[k] for k in reference.CASES[0]} for c in CASES] == reference.CASES


@pytest.mark.parametrize("case", CASES, ids=reference.case_id)
def test_arrays_are_those_of_the_numpy_code(case):
    got = reference.run(case)
    assert sorted(got) == sorted(case["digests"]), "a different set of arrays"
    differ = [k for k in case["digests"] if got[k] != case["digests"][k]]
    assert not differ, f"{len(differ)} of {len(got)} arrays differ: {', '.join(differ[:8])}"
