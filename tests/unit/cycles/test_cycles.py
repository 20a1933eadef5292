"""Tests of emsbench.cycles: built-in data, CSV reader, routes and the quasi-static grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emsbench.cycles import (
    Cycle,
    builtin_cycle_names,
    builtin_cycle_path,
    concatenate,
    cycle_stats,
    load_builtin_cycle,
    load_cycle_csv,
    parse_route,
    resample,
)
from emsbench.errors import InputError

# Figures from the "Verified statistics" table (and the gear-cycle table) of
# framework/cycles/data/PROVENANCE.md: (duration s, distance km, max km/h).
PROVENANCE_STATS = {
    "nedc": (1180, 11.0132, 120.00),
    "wltc_class3b": (1800, 23.2663, 131.30),
    "wltc_class3a": (1800, 23.1936, 131.30),
    "ftp75": (1874, 17.7694, 91.25),
    "udds": (1369, 11.9902, 91.25),
    "hwfet": (765, 16.5065, 96.40),
    "us06": (600, 12.8876, 129.23),
    "sc03": (600, 5.7606, 88.19),
    "artemis_urban": (993, 4.8698, 57.70),
    "artemis_rural": (1081, 17.2725, 111.50),
    "artemis_motorway_130": (1067, 28.7357, 131.80),
    "jc08": (1204, 8.1594, 81.60),
    "cltc_p": (1800, 14.4797, 114.00),
}
# Gear-cycle table: rows - 1 = duration, distance to 3 decimals, max to 0.1 km/h.
GEAR_STATS = {
    "jp1015_dpm": (661, 4.164, 70.0),
    "nedc_manual_qss": (1219, 11.005, 120.0),
}


def write(tmp_path, text, name="c.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------------------
# Built-in cycles
# ---------------------------------------------------------------------------

def test_builtin_names():
    assert builtin_cycle_names() == sorted([*PROVENANCE_STATS, *GEAR_STATS])


@pytest.mark.parametrize("name", sorted(PROVENANCE_STATS))
def test_builtin_statistics(name):
    duration_s, distance_km, max_kmh = PROVENANCE_STATS[name]
    c = load_builtin_cycle(name)
    s = cycle_stats(c)
    assert s["duration_s"] == duration_s
    assert s["samples"] == duration_s + 1
    assert s["distance_km"] == pytest.approx(distance_km, rel=1e-3)
    assert abs(s["distance_km"] - distance_km) < 1e-4  # table has 4 decimals
    assert abs(s["max_speed_kmh"] - max_kmh) <= 0.01
    assert s["mean_speed_kmh"] == pytest.approx(distance_km / duration_s * 3600, rel=1e-3)
    assert c.time_s[0] == 0 and np.all(np.diff(c.time_s) == 1.0)
    assert c.source == f"builtin:{name}" and c.name == name
    assert not s["has_gear"] and not s["has_grade"]


@pytest.mark.parametrize("name", sorted(GEAR_STATS))
def test_builtin_gear_cycles(name):
    duration_s, distance_km, max_kmh = GEAR_STATS[name]
    c = load_builtin_cycle(name)
    assert c.duration_s == duration_s
    assert c.distance_m / 1000 == pytest.approx(distance_km, rel=1e-3)
    assert abs(c.max_speed_mps * 3.6 - max_kmh) < 0.05
    assert c.gear is not None and c.gear.dtype.kind == "i"
    assert c.gear.shape == c.time_s.shape and c.gear.min() >= 0 and c.gear.max() == 5
    assert cycle_stats(c)["has_gear"]


def test_builtin_unknown_name_lists_known():
    with pytest.raises(InputError) as ei:
        builtin_cycle_path("nedc2")
    assert "nedc2" in str(ei.value) and "wltc_class3b" in str(ei.value)


def test_builtin_path_is_packaged_file():
    p = builtin_cycle_path("udds")
    assert p.is_file() and p.name == "udds.csv"
    assert (p.parent / "PROVENANCE.md").is_file()


def test_cycle_is_immutable():
    c = load_builtin_cycle("nedc")
    with pytest.raises(ValueError):
        c.speed_mps[0] = 1.0


# ---------------------------------------------------------------------------
# CSV reader
# ---------------------------------------------------------------------------

def test_kmh_and_mps_columns_give_same_cycle(tmp_path):
    a = load_cycle_csv(write(tmp_path, "time_s,speed_kmh\n0,0\n1,36\n2,18\n3,0\n", "a.csv"), name="x")
    b = load_cycle_csv(write(tmp_path, "time_s,speed_mps\n0,0\n1,10\n2,5\n3,0\n", "b.csv"), name="x")
    k = load_cycle_csv(write(tmp_path, "time_s,speed_kph\n0,0\n1,36\n2,18\n3,0\n", "k.csv"), name="x")
    for c in (a, k):
        np.testing.assert_allclose(c.speed_mps, b.speed_mps, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(c.time_s, b.time_s)
    assert b.speed_mps.tolist() == [0, 10, 5, 0]
    assert a.distance_m == pytest.approx(15.0, rel=1e-14)
    assert a.name == "x" and a.grade_rad is None and a.gear is None


def test_default_name_and_source(tmp_path):
    p = write(tmp_path, "time_s,speed_mps\n5,0\n6,1\n", "my_trip.csv")
    c = load_cycle_csv(p)
    assert c.name == "my_trip" and c.source == str(p)
    assert c.time_s.tolist() == [5.0, 6.0] and c.duration_s == 1.0


def test_comments_blank_lines_whitespace_crlf(tmp_path):
    text = "# a comment\r\n time_s , speed_mps \r\n0,0\r\n\r\n# mid comment\r\n1, 2.5\r\n2,0\r\n"
    c = load_cycle_csv(write(tmp_path, text))
    assert c.speed_mps.tolist() == [0, 2.5, 0]


def test_grade_pct(tmp_path):
    c = load_cycle_csv(write(tmp_path, "time_s,speed_mps,grade_pct\n0,0,0\n1,1,5\n2,0,-100\n"))
    np.testing.assert_allclose(c.grade_rad, [0.0, math.atan(0.05), -math.pi / 4], rtol=1e-15)


def test_altitude_constant_slope(tmp_path):
    # 10 m/s with stops at both ends; altitude rises 0.06 m per metre travelled.
    t = np.arange(12.0)
    v = np.array([0, 0, 10, 10, 10, 10, 10, 10, 10, 10, 0, 0], float)
    s = np.concatenate(([0], np.cumsum((v[1:] + v[:-1]) / 2)))
    h = 100 + 0.06 * s
    rows = "".join(f"{a:g},{b:g},{c:.12g}\n" for a, b, c in zip(t, v, h))
    text = "time_s,speed_mps,altitude_m\n" + rows
    c = load_cycle_csv(write(tmp_path, text))
    np.testing.assert_allclose(c.grade_rad, np.full(12, math.asin(0.06)), rtol=1e-9)


def test_altitude_standstill_carries_nearest_moving_grade(tmp_path):
    # climb at 10 %, stand still for 5 s, then descend at 5 %
    text = ("time_s,speed_mps,altitude_m\n0,0,0\n1,0,0\n2,10,0.5\n3,10,1.5\n4,0,2.0\n"
            "5,0,2.0\n6,0,2.0\n7,0,2.0\n8,0,2.0\n9,10,1.75\n10,10,1.25\n11,0,1.0\n12,0,1.0\n")
    c = load_cycle_csv(write(tmp_path, text))
    up, down = math.asin(0.1), math.asin(-0.05)
    np.testing.assert_allclose(c.grade_rad[:5], up, rtol=1e-12)
    np.testing.assert_allclose(c.grade_rad[8:], down, rtol=1e-12)
    assert c.grade_rad[5] == pytest.approx(up) and c.grade_rad[7] == pytest.approx(down)


def test_gear_column(tmp_path):
    c = load_cycle_csv(write(tmp_path, "time_s,speed_mps,gear\n0,0,0\n1,1,1\n2,2,2.0\n3,0,0\n"))
    assert c.gear.tolist() == [0, 1, 2, 0] and c.gear.dtype == np.int64


BAD_FILES = [
    # (file text, expected fragments of the message)
    ("", ["empty"]),
    ("# only a comment\n\n", ["empty"]),
    ("time_s,speed_kmh\n", ["at least two"]),
    ("time_s,speed_kmh\n0,0\n", ["at least two"]),
    ("time_s,speed_kmh,foo\n0,0,1\n1,0,1\n", ["line 1", "'foo'", "time_s", "speed_mps", "gear"]),
    ("time_s,speed_kmh,time_s\n0,0,0\n1,0,1\n", ["line 1", "duplicate", "'time_s'"]),
    ("speed_kmh\n0\n1\n", ["time_s"]),
    ("time_s\n0\n1\n", ["speed"]),
    ("time_s,speed_kmh,speed_mps\n0,0,0\n1,0,0\n", ["exactly one speed"]),
    ("time_s,speed_kmh,grade_pct,altitude_m\n0,0,0,0\n1,0,0,0\n", ["grade_pct", "altitude_m"]),
    ("# c\ntime_s,speed_kmh\n0,0\n1,5\n1,6\n", ["line 5", "'time_s'", "increasing"]),
    ("time_s,speed_kmh\n0,0\n2,5\n1,6\n", ["line 4", "'time_s'"]),
    ("time_s,speed_kmh\n0,0\n1,-5\n2,0\n", ["line 3", "'speed_kmh'", "non-negative"]),
    ("time_s,speed_mps\n0,0\n1,nan\n2,0\n", ["line 3", "'speed_mps'", "finite"]),
    ("time_s,speed_mps\n0,0\n1,inf\n", ["line 3", "'speed_mps'"]),
    ("time_s,speed_mps\n0,0\n1,abc\n", ["line 3", "'speed_mps'", "abc"]),
    ("time_s,speed_mps\n0,0\n\n# x\nt1,3\n", ["line 5", "'time_s'"]),
    ("time_s,speed_mps\n0,0\n1,\n", ["line 3", "'speed_mps'", "empty"]),
    ("time_s,speed_mps\n0,0\n1,2,3\n", ["line 3", "cells"]),
    ("time_s,speed_mps,gear\n0,0,1\n1,1,1.5\n", ["line 3", "'gear'", "integer"]),
    ("time_s,speed_mps,gear\n0,0,1\n1,1,-1\n", ["line 3", "'gear'"]),
    ("time_s,speed_mps,grade_pct\n0,0,1\n1,1,x\n", ["line 3", "'grade_pct'"]),
    ("time_s,speed_mps,altitude_m\n0,0,0\n1,2,0\n2,2,100\n", ["'altitude_m'"]),
]


@pytest.mark.parametrize("text,fragments", BAD_FILES)
def test_validation_errors(tmp_path, text, fragments):
    p = write(tmp_path, text, "bad_cycle.csv")
    with pytest.raises(InputError) as ei:
        load_cycle_csv(p)
    msg = str(ei.value)
    assert "bad_cycle.csv" in msg
    for frag in fragments:
        assert frag in msg, msg


def test_missing_file(tmp_path):
    p = tmp_path / "nope" / "missing.csv"
    with pytest.raises(InputError) as ei:
        load_cycle_csv(p)
    assert str(p) in str(ei.value) and "not found" in str(ei.value)


def test_non_utf8_file(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(b"time_s,speed_mps\n0,\xff\n")
    with pytest.raises(InputError, match="bin.csv"):
        load_cycle_csv(p)


def test_error_fields(tmp_path):
    p = write(tmp_path, "time_s,speed_kmh\n0,0\n1,-1\n")
    with pytest.raises(InputError) as ei:
        load_cycle_csv(p)
    assert (ei.value.source, ei.value.line, ei.value.field) == (str(p), 3, "speed_kmh")


def test_cycle_constructor_validates():
    with pytest.raises(InputError):
        Cycle("x", np.array([0.0, 0.0]), np.array([0.0, 0.0]))
    with pytest.raises(InputError):
        Cycle("x", np.array([0.0, 1.0]), np.array([0.0, -1.0]))
    with pytest.raises(InputError):
        Cycle("x", np.array([0.0, 1.0]), np.array([0.0]))
    with pytest.raises(InputError):
        Cycle("x", np.array([0.0]), np.array([0.0]))
    with pytest.raises(InputError):
        Cycle("x", np.array([0.0, 1.0]), np.array([0.0, 1.0]), gear=np.array([0.5, 1.0]))


# ---------------------------------------------------------------------------
# Quasi-static grid
# ---------------------------------------------------------------------------

def piecewise_linear_cycle(grade=False, gear=False):
    """Corners every 2 s, samples at 1 Hz: linear within every 2-s interval from t = 0."""
    corners_t = np.arange(0.0, 21.0, 2.0)
    corners_v = np.array([0, 2, 5, 5, 9, 12, 12, 7, 4, 1, 0], float)
    t = np.arange(0.0, 21.0)
    v = np.interp(t, corners_t, corners_v)
    g = np.linspace(-0.05, 0.05, t.size) if grade else None
    gr = np.array([0, 1, 1, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 3, 3, 2, 2, 1, 1, 0]) if gear else None
    return Cycle("pwl", t, v, grade_rad=g, gear=gr, source="test")


def test_resample_dt1_reproduces_nedc_exactly():
    c = load_builtin_cycle("nedc")
    q = resample(c, 1.0)
    assert q.n_intervals == 1180 and q.dt_s == 1.0
    np.testing.assert_array_equal(q.time_s, c.time_s[:-1])
    np.testing.assert_array_equal(q.speed_start_mps, c.speed_mps[:-1])
    np.testing.assert_array_equal(q.speed_end_mps, c.speed_mps[1:])
    np.testing.assert_array_equal(q.speed_mps, (c.speed_mps[:-1] + c.speed_mps[1:]) / 2)
    np.testing.assert_array_equal(q.accel_mps2, np.diff(c.speed_mps))
    assert q.distance_m == pytest.approx(c.distance_m, rel=1e-13)
    np.testing.assert_array_equal(q.grade_rad, np.zeros(1180))
    assert q.gear is None


def test_resample_half_second_preserves_distance():
    c = piecewise_linear_cycle()
    q = resample(c, 0.5)
    assert q.n_intervals == 40
    np.testing.assert_allclose(q.time_s, np.arange(40) * 0.5, rtol=0, atol=0)
    assert q.distance_m == pytest.approx(c.distance_m, rel=1e-14)
    np.testing.assert_array_equal(q.speed_start_mps[::2], c.speed_mps[:-1])


def test_resample_two_seconds_on_linear_segments():
    c = piecewise_linear_cycle()
    q = resample(c, 2.0)
    assert q.n_intervals == 10
    assert q.distance_m == pytest.approx(c.distance_m, rel=1e-14)
    np.testing.assert_array_equal(q.speed_start_mps, c.speed_mps[:-1:2])
    # a non-linear trace loses distance at dt = 2 (check the test can tell)
    bumpy = Cycle("b", np.arange(5.0), np.array([0, 4, 0, 4, 0.0]))
    assert resample(bumpy, 2.0).distance_m == 0.0 != bumpy.distance_m


@pytest.mark.parametrize("dt", [0.1, 0.5, 1.0, 2.0, 3.0, 7.0])
def test_resample_accel_integrates_to_speed_change(dt):
    c = load_builtin_cycle("wltc_class3b")
    q = resample(c, dt)
    assert q.n_intervals == math.ceil(1800 / dt - 1e-9)
    dv = np.cumsum(q.accel_mps2 * dt)
    np.testing.assert_allclose(dv, q.speed_end_mps - q.speed_start_mps[0], atol=1e-9)
    np.testing.assert_allclose(q.speed_end_mps[:-1], q.speed_start_mps[1:], rtol=0, atol=0)
    assert q.speed_end_mps[-1] == 0.0
    # distance matches within the resolution of the grid
    assert q.distance_m == pytest.approx(c.distance_m, rel=1e-2 * dt)


def test_resample_non_divisible_duration_holds_last_speed():
    c = Cycle("x", np.array([10.0, 11.0, 12.0, 13.0]), np.array([0.0, 3.0, 3.0, 0.0]))
    q = resample(c, 2.0)
    assert q.n_intervals == 2
    assert q.time_s.tolist() == [10.0, 12.0]
    assert q.speed_start_mps.tolist() == [0.0, 3.0] and q.speed_end_mps.tolist() == [3.0, 0.0]


def test_resample_grade_at_midpoints():
    c = piecewise_linear_cycle(grade=True)
    q = resample(c, 2.0)
    np.testing.assert_allclose(q.grade_rad, np.interp(q.time_s + 1.0, c.time_s, c.grade_rad), rtol=1e-15)
    q1 = resample(c, 1.0)
    np.testing.assert_allclose(q1.grade_rad, (c.grade_rad[:-1] + c.grade_rad[1:]) / 2, rtol=1e-12)


def test_resample_gear_hold():
    c = piecewise_linear_cycle(gear=True)
    q1 = resample(c, 1.0)
    np.testing.assert_array_equal(q1.gear, c.gear[:-1])
    q2 = resample(c, 0.5)
    np.testing.assert_array_equal(q2.gear, np.repeat(c.gear[:-1], 2))
    q3 = resample(c, 3.0)
    np.testing.assert_array_equal(q3.gear, c.gear[0:-1:3])
    # 0.1 s steps: float round-off in k*dt must not drop back to the previous sample
    q4 = resample(c, 0.1)
    np.testing.assert_array_equal(q4.gear, np.repeat(c.gear[:-1], 10))


def test_resample_floating_point_round_off():
    # In floating point 21 / 0.7 = 30.000000000000004 and 90 * 0.7 = 62.99999999999999.
    short = Cycle("s", np.arange(22.0), np.zeros(22))
    assert resample(short, 0.7).n_intervals == 30
    t = np.arange(71.0)
    c = Cycle("g", t, np.zeros(71), gear=np.arange(71) % 6)
    q = resample(c, 0.7)
    k = np.arange(q.n_intervals)
    np.testing.assert_array_equal(q.gear, c.gear[(7 * k) // 10])
    assert q.gear[90] == c.gear[63]


@pytest.mark.parametrize("dt", [0.0, -1.0, float("nan"), float("inf"), "a", None])
def test_resample_bad_dt(dt):
    with pytest.raises(InputError, match="dt_s"):
        resample(piecewise_linear_cycle(), dt)


# ---------------------------------------------------------------------------
# Routes
# ---------------------------------------------------------------------------

def test_route_repeat():
    nedc = load_builtin_cycle("nedc")
    r = parse_route(" nedc * 3 ", load_builtin_cycle)
    assert r.name == "nedc*3" and r.source == "nedc*3"
    assert r.duration_s == 3 * 1180 + 2 * 1.0
    assert r.n_samples == 3 * 1181
    assert r.distance_m == pytest.approx(3 * nedc.distance_m, rel=1e-13)
    assert np.all(np.diff(r.time_s) == 1.0)
    np.testing.assert_array_equal(r.speed_mps[1181:2362], nedc.speed_mps)


def test_route_sum_of_parts():
    udds, hwfet = load_builtin_cycle("udds"), load_builtin_cycle("hwfet")
    r = parse_route("udds+hwfet", load_builtin_cycle)
    assert r.distance_m == pytest.approx(udds.distance_m + hwfet.distance_m, rel=1e-13)
    assert r.duration_s == 1369 + 1 + 765
    assert r.time_s[1370] == 1370.0


def test_a_route_of_files_and_names_from_the_one_resolver_and_a_base_folder(tmp_path, monkeypatch):
    from emsbench.resolve import cycle_file, resolve_cycle

    p = write(tmp_path, "time_s,speed_mps\n0,0\n1,2\n2,0\n", "leg.csv")
    r = resolve_cycle(f"{p}*2+udds")
    assert r.duration_s == 2 + 1 + 2 + 1 + 1369
    assert r.distance_m == pytest.approx(4.0 + load_builtin_cycle("udds").distance_m, rel=1e-13)
    # relative parts are taken from the base folder, not from the current one
    monkeypatch.chdir(tmp_path.parent)
    assert resolve_cycle("leg.csv+udds", base_dir=tmp_path).duration_s == r.duration_s - 3
    with pytest.raises(InputError, match="leg.csv"):
        resolve_cycle("leg.csv")
    (tmp_path / "udds").write_text("time_s,speed_mps\n0,0\n1,1\n")  # a file shadows a name in its folder
    assert cycle_file("udds", tmp_path) == tmp_path / "udds" and cycle_file("udds") is None
    assert cycle_file("nosuch.gpx", tmp_path) == tmp_path / "nosuch.gpx"  # a file by its suffix, even missing


def test_route_resolves_each_name_once():
    calls = []

    def resolve(n):
        calls.append(n)
        return load_builtin_cycle(n)

    parse_route("udds*2+udds", resolve)
    assert calls == ["udds"]


@pytest.mark.parametrize("spec", ["", "  ", "udds+", "+udds", "udds++hwfet", "udds*0", "udds*-1",
                                  "udds*x", "udds*", "udds*2*3", "*3", "udds*1.5"])
def test_route_bad_spec(spec):
    with pytest.raises(InputError) as ei:
        parse_route(spec, load_builtin_cycle)
    assert spec.replace(" ", "") in str(ei.value)


def test_route_unknown_cycle():
    with pytest.raises(InputError, match="nosuch"):
        parse_route("udds+nosuch", load_builtin_cycle)


def test_concatenate_grade_and_gear():
    flat = Cycle("f", np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0, 0.0]))
    hilly = Cycle("h", np.array([3.0, 4.0]), np.array([0.0, 0.0]), grade_rad=np.array([0.1, 0.2]))
    c = concatenate([flat, hilly], "fh")
    assert c.time_s.tolist() == [0.0, 0.5, 1.0, 1.5, 2.5]  # join uses the last step (0.5 s)
    assert c.grade_rad.tolist() == [0.0, 0.0, 0.0, 0.1, 0.2]
    geared = load_builtin_cycle("jp1015_dpm")
    with pytest.raises(InputError, match="gear"):
        concatenate([geared, flat], "mixed")
    both = concatenate([geared, geared], "gg")
    assert both.gear.tolist() == geared.gear.tolist() * 2
    with pytest.raises(InputError):
        concatenate([], "empty")
