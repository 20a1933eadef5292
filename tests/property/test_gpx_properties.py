"""Property tests of the GPX reader: any drivable cycle laid as a track gives back its distance; the
cycle does not depend on the clock's origin or zone, nor on points written twice."""

from __future__ import annotations

import datetime as dt

import numpy as np
from gpx_synth import distance_at, gpx_text, lay_road, speed_along
from hypothesis import assume, example, given, settings

from emsbench.cycles import Cycle
from emsbench.cycles.gpx import track_to_cycle
from emsbench.cycles.track import STANDSTILL_SPEED_MPS
from emsbench.testing import cycles


def _laid(cyc):
    t, v = cyc.time_s - cyc.time_s[0], cyc.speed_mps
    road = lay_road(cyc.distance_m + 10, speed_at=speed_along(t, v))
    lat, lon, ele = road.at(distance_at(t, v, t))
    return t, lat, lon, ele


#: a cycle that creeps at the standstill speed for 11 s (5.5 m): the reader takes it for standing (seen once in
#: CI, 4.54 m short, when the tolerance counted creeping only at stops and starts)
_CREEP = np.array([0.0] * 22 + [1.0] + [1.5] * 22 + [0.5] * 12 + [1.5, 2.5] + [5.0] * 12 + [6.0] * 32
                  + [3.5, 1.0, 0.0, 0.0])


@settings(max_examples=25)
@given(cycles(max_samples=150, allow_grade=False))
@example(Cycle("creep", np.arange(_CREEP.size, dtype=float), _CREEP, source="test"))
def test_any_drivable_cycle_gives_back_its_distance(cyc):
    assume(cyc.n_samples >= 20 and cyc.distance_m > 300)
    t, lat, lon, ele = _laid(cyc)
    out = track_to_cycle(t, lat, lon, ele, name="x", source="x.gpx").cycle
    # within 0.5 %, plus 1 m at each end of the track (the smoothing window's edge; these cycles jump
    # by up to 2.5 m/s within a second) and 0.5 m for each stop or start (creeping below the standstill speed),
    # and the whole distance covered at up to twice the standstill speed, which the reader may take for
    # standing (a filtered speed below it is GPS drift)
    v = cyc.speed_mps
    stops = np.sum((v[1:] > 0) != (v[:-1] > 0))
    slow = (v > 0) & (v <= 2 * STANDSTILL_SPEED_MPS)
    creep_m = float(np.sum(np.where(slow, v, 0.0)[:-1] * np.diff(cyc.time_s)))
    assert abs(out.distance_m - cyc.distance_m) <= 0.005 * cyc.distance_m + 2.0 + 0.5 * stops + creep_m
    assert np.all(out.speed_mps >= 0) and out.duration_s == cyc.duration_s


@settings(max_examples=10)
@given(cyc=cycles(max_samples=80, allow_grade=False))
def test_clock_origin_and_repeated_points_change_nothing(cyc, tmp_path_factory):
    assume(cyc.n_samples >= 12)
    from emsbench.cycles import import_gpx
    t, lat, lon, ele = _laid(cyc)
    tmp = tmp_path_factory.mktemp("gpxprop")
    a = tmp / "a.gpx"
    a.write_text(gpx_text(t, lat, lon, ele))
    # the same track an hour and a half later (its first time written in another zone), every third point twice
    shifted = gpx_text(t + 5400.0, lat, lon, ele)
    stamp = (dt.datetime(2026, 5, 4, 7, 30, tzinfo=dt.UTC) + dt.timedelta(seconds=5400.0))
    zoned = stamp.astimezone(dt.timezone(dt.timedelta(hours=2))).isoformat(timespec="milliseconds")
    shifted = shifted.replace(stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z"), zoned, 1)
    lines = shifted.split("\n")
    points = [i for i, ln in enumerate(lines) if "<trkpt" in ln]
    for i in reversed(points[::3]):
        lines.insert(i, lines[i])
    b = tmp / "b.gpx"
    b.write_text("\n".join(lines))
    ca, cb = import_gpx(a).cycle, import_gpx(b).cycle
    np.testing.assert_array_equal(ca.time_s, cb.time_s)
    np.testing.assert_allclose(cb.speed_mps, ca.speed_mps, atol=1e-9)
    np.testing.assert_allclose(cb.grade_rad, ca.grade_rad, atol=1e-12)
