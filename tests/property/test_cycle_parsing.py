"""Property test: the cycle CSV reader accepts valid files and rejects anything else with InputError."""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emsbench.cycles import load_cycle_csv
from emsbench.errors import InputError

COLUMNS = ["time_s", "speed_kmh", "speed_mps", "speed_kph", "grade_pct", "altitude_m", "gear"]
SPEED = ["speed_kmh", "speed_mps", "speed_kph"]
number = st.one_of(
    st.integers(-5, 200).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["-3", "-0.5", "2.5", "nan", "NaN", "-inf", "", " ", "1e400", "-0", "abc",
                     "0x10", "1_0", '"3"']),
)


def chance(p: float):
    """True with probability about p (hypothesis draws list indices near-uniformly)."""
    k = round(1 / p)
    return st.sampled_from([True] + [False] * (k - 1))


@st.composite
def csv_like(draw) -> bytes:
    """Near-valid cycle files with random damage, or plain random text/bytes."""
    kind = draw(st.sampled_from(["bytes", "text"] + ["csv"] * 8))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "text":
        return draw(st.text(max_size=300)).encode("utf-8", "surrogatepass")
    cols = ["time_s", draw(st.sampled_from(SPEED))]
    if draw(chance(0.3)):
        cols.append(draw(st.sampled_from(COLUMNS)))
    if draw(chance(0.1)):
        cols = draw(st.lists(st.one_of(st.sampled_from(COLUMNS), st.text(max_size=8)), max_size=5))
    n = draw(st.integers(0, 12))
    monotonic = not draw(chance(0.15))
    step = st.floats(0.01, 5) if monotonic else st.floats(-1, 5, allow_nan=False)
    t = np.cumsum(draw(st.lists(step, min_size=n, max_size=n)))
    damaged = draw(chance(0.3))
    rows = []
    for i in range(n):
        cells = []
        for c in cols:
            if damaged and draw(chance(0.1)):
                cells.append(draw(number))
            elif c == "time_s":
                cells.append(repr(float(t[i])))
            elif c == "gear":
                cells.append(str(draw(st.integers(0, 6))))
            elif c == "altitude_m":
                cells.append(repr(draw(st.floats(-0.1, 0.1))))
            else:
                cells.append(repr(draw(st.floats(0, 50))))
        if damaged and draw(chance(0.05)):
            cells.append("9")  # extra cell
        rows.append(",".join(cells))
    lines = [",".join(cols)] + rows
    if draw(chance(0.1)):
        lines = draw(st.permutations(lines))
    if draw(chance(0.3)):
        lines.insert(draw(st.integers(0, len(lines))), "# comment")
    sep = draw(st.sampled_from(["\n", "\r\n"]))
    return sep.join(lines).encode("utf-8", "surrogatepass")


@pytest.fixture(scope="module")
def case_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cycle_csv_cases")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=csv_like())
def test_load_cycle_csv_valid_or_input_error(case_dir, data):
    fd, path = tempfile.mkstemp(suffix=".csv", dir=case_dir)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    try:
        c = load_cycle_csv(path)
    except InputError as exc:
        assert path in str(exc)
        return
    finally:
        os.unlink(path)
    assert c.time_s.dtype == np.float64 and c.time_s.size >= 2
    assert np.all(np.diff(c.time_s) > 0) and np.all(np.isfinite(c.time_s))
    assert c.speed_mps.shape == c.time_s.shape
    assert np.all(np.isfinite(c.speed_mps)) and np.all(c.speed_mps >= 0)
    if c.grade_rad is not None:
        assert np.all(np.isfinite(c.grade_rad)) and np.all(np.abs(c.grade_rad) < np.pi / 2)
    if c.gear is not None:
        assert c.gear.dtype.kind == "i" and np.all(c.gear >= 0)
