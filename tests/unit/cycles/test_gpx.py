"""GPX tracks read into drive cycles (emsbench.cycles.gpx): accuracy on tracks laid from known cycles, errors."""

from __future__ import annotations

import numpy as np
import pytest
from gpx_synth import add_position_noise, ar1, distance_at, gpx_text, grade_profile, lay_road, speed_along
from scipy.integrate import quad

from emsbench.cycles import GpxFilter, import_gpx, load_builtin_cycle, load_cycle_csv, write_cycle_csv
from emsbench.cycles.track import longest_increasing, path_length_m
from emsbench.errors import InputError
from emsbench.resolve import resolve_cycle

#: accuracy asked of a track laid from a known cycle (docs/user/cycles.md, "Recorded routes (GPX)")
DISTANCE_TOL = 0.005           # relative
SPEED_RMS_TOL_MPS = 0.5        # rms speed error (clean tracks: 0.25)
GRADE_RMS_TOL = 0.002          # rms error of dh/dx where the car moves, clean track (measured 0.08-0.2 %-points)
GRADE_RMS_NOISY_TOL = 0.006    # the same with barometric-like elevation noise (measured 0.33-0.46 %-points)
ACCEL_MARGIN_MPS2 = 1.5        # no speed spike: |dv/dt| at most the cycle's largest plus this


def _track(cycle_name, *, irregular=False, noisy=False, seed=0):
    """(cycle, times, lat, lon, ele) of a track laid along a winding, hilly road from a built-in cycle."""
    cyc = load_builtin_cycle(cycle_name)
    t, v = cyc.time_s - cyc.time_s[0], cyc.speed_mps
    road = lay_road(cyc.distance_m + 10, speed_at=speed_along(t, v))
    rng = np.random.default_rng(seed)
    tq = t.copy()
    if irregular:  # 0.5-3 s between fixes, 5 % of them lost, and a 15 s gap
        tq = np.concatenate(([0.0], np.cumsum(rng.choice([0.5, 1.0, 1.0, 2.0, 3.0], size=t.size))))
        tq = np.append(tq[tq < t[-1]], t[-1])
        keep = rng.random(tq.size) > 0.05
        keep[[0, -1]] = True
        g0 = tq[tq.size // 3]
        keep[(tq > g0) & (tq < g0 + 15)] = False
        tq = tq[keep]
    lat, lon, ele = road.at(distance_at(t, v, tq))
    if noisy:
        # position: a fix wandering by 3 m (60 s correlation, so also drifting while the car stands) plus
        # 0.3 m jitter; elevation: barometric-like, 2 m drift over 10 min plus 0.5 m jitter
        east = ar1(rng, tq, 3.0, 60.0) + rng.normal(0, 0.3, tq.size)
        north = ar1(rng, tq, 3.0, 60.0) + rng.normal(0, 0.3, tq.size)
        lat, lon = add_position_noise(lat, lon, east, north)
        ele = ele + ar1(rng, tq, 2.0, 600.0) + rng.normal(0, 0.5, tq.size)
        k = tq.size // 2
        lat[k] += 80.0 / 111_000          # an 80 m position spike
        ele[k + 5] += 40.0                 # an elevation spike
        tq = tq.copy()
        tq[k + 20] = tq[k + 19]            # a repeated timestamp (at another position)
        tq[k + 40] = tq[k + 38] - 0.5      # a timestamp that goes back
    return cyc, tq, lat, lon, ele


def _write(tmp_path, tq, lat, lon, ele, name="track.gpx", **kw):
    path = tmp_path / name
    path.write_text(gpx_text(tq, lat, lon, ele, **kw), encoding="utf-8")
    return path


def _check(cyc, result, grade_tol):
    c = result.cycle
    t, v = cyc.time_s - cyc.time_s[0], cyc.speed_mps
    assert c.distance_m == pytest.approx(cyc.distance_m, rel=DISTANCE_TOL)
    v_true = np.interp(c.time_s, t, v)
    assert np.sqrt(np.mean((c.speed_mps - v_true) ** 2)) < SPEED_RMS_TOL_MPS
    assert np.max(np.abs(np.diff(c.speed_mps))) <= np.max(np.abs(np.diff(v))) + ACCEL_MARGIN_MPS2
    moving = v_true > 1.0
    slope_true = grade_profile(distance_at(t, v, c.time_s))
    err = np.tan(c.grade_rad) - slope_true
    assert np.sqrt(np.mean(err[moving] ** 2)) < grade_tol
    # a wrong grade would fail: the profile itself is far from zero
    assert np.sqrt(np.mean(slope_true[moving] ** 2)) > 5 * grade_tol


@pytest.mark.parametrize("cycle_name", ["udds", "wltc_class3b"])
@pytest.mark.parametrize("irregular", [False, True], ids=["1s", "irregular"])
def test_clean_track_gives_back_the_cycle(tmp_path, cycle_name, irregular):
    cyc, tq, lat, lon, ele = _track(cycle_name, irregular=irregular)
    result = import_gpx(_write(tmp_path, tq, lat, lon, ele))
    assert result.dropped_spikes == result.dropped_time_order == 0
    _check(cyc, result, GRADE_RMS_TOL)


@pytest.mark.parametrize("cycle_name", ["udds", "wltc_class3b"])
@pytest.mark.parametrize("irregular", [False, True], ids=["1s", "irregular"])
def test_noisy_track_gives_back_the_cycle(tmp_path, cycle_name, irregular):
    cyc, tq, lat, lon, ele = _track(cycle_name, irregular=irregular, noisy=True, seed=3)
    result = import_gpx(_write(tmp_path, tq, lat, lon, ele))
    assert result.dropped_spikes >= 1
    assert result.dropped_time_order == 3      # both points of the repeated time, the one that went back
    _check(cyc, result, GRADE_RMS_NOISY_TOL)


def test_standing_drift_is_no_motion(tmp_path):
    """A car parked for 10 minutes while its fix wanders by metres (as in the noisy tracks) stands still."""
    rng = np.random.default_rng(5)
    t = np.arange(600.0)
    east = ar1(rng, t, 3.0, 60.0) + rng.normal(0, 0.3, t.size)
    north = ar1(rng, t, 3.0, 60.0) + rng.normal(0, 0.3, t.size)
    lat, lon = add_position_noise(np.full(t.size, 48.1), np.full(t.size, 11.5), east, north)
    result = import_gpx(_write(tmp_path, t, lat, lon, 500 + rng.normal(0, 1.0, t.size)))
    assert path_length_m(lat, lon) > 250          # the raw fixes wander far
    assert result.cycle.distance_m < 15.0         # measured 11 m of the 280 m the raw fixes wander


def test_ellipsoid_distances_match_known_arcs():
    """The meridian arc 0-1 deg (the integral of WGS84's meridian radius) and 1 deg of the equator (a pi / 180)."""
    a, e2 = 6378137.0, 0.0066943799901413165
    arc, _ = quad(lambda phi: a * (1 - e2) / (1 - e2 * np.sin(phi) ** 2) ** 1.5, 0.0, np.radians(1.0))
    lat = np.linspace(0.0, 1.0, 2001)
    assert path_length_m(lat, np.zeros_like(lat)) == pytest.approx(arc, abs=0.01)
    assert path_length_m(np.zeros_like(lat), lat) == pytest.approx(a * np.pi / 180, abs=0.01)
    assert arc == pytest.approx(110_574.4, abs=0.1)   # the published length of a degree near the equator


def test_longest_increasing_keeps_all_but_the_points_out_of_line():
    t = np.array([0, 1, 2, 3, 1.5, 4, 5, 900, 6, 7], dtype=float)
    assert longest_increasing(t).tolist() == [True] * 4 + [False, True, True, False, True, True]


def test_import_writes_a_csv_that_reads_back(tmp_path):
    _, tq, lat, lon, ele = _track("nedc")
    result = import_gpx(_write(tmp_path, tq, lat, lon, ele))
    out = write_cycle_csv(result.cycle, tmp_path / "route.csv", ["source: test"])
    back = load_cycle_csv(out)
    assert back.distance_m == pytest.approx(result.cycle.distance_m, rel=1e-5)
    np.testing.assert_allclose(np.tan(back.grade_rad), np.tan(result.cycle.grade_rad), atol=1e-5)
    assert out.read_text().startswith("# source: test\ntime_s,speed_kmh,grade_pct\n")


def test_gpx_part_of_a_route(tmp_path):
    cyc, tq, lat, lon, ele = _track("nedc")
    path = _write(tmp_path, tq, lat, lon, ele)
    route = resolve_cycle(f"{path}+nedc")
    assert route.distance_m == pytest.approx(2 * cyc.distance_m, rel=DISTANCE_TOL)
    assert resolve_cycle(str(path)).name == "track"


# --- errors -------------------------------------------------------------------------------------------------

def _short(n=30):
    t = np.arange(float(n))
    s = 10.0 * t
    return t, 57.7 + s / 111_000, np.full(n, 11.9), np.full(n, 20.0)


def test_no_time_is_an_error(tmp_path):
    t, lat, lon, ele = _short()
    with pytest.raises(InputError, match="no timestamps") as exc:
        import_gpx(_write(tmp_path, t, lat, lon, ele, with_time=False))
    assert "track.gpx" in str(exc.value)


def test_no_elevation_is_an_error_unless_flat(tmp_path):
    t, lat, lon, _ = _short()
    path = _write(tmp_path, t, lat, lon, None)
    with pytest.raises(InputError, match="no elevation.*--flat"):
        import_gpx(path)
    flat = import_gpx(path, settings=GpxFilter(flat=True)).cycle
    assert np.all(flat.grade_rad == 0.0)
    assert flat.distance_m == pytest.approx(290.0, rel=0.01)
    one = np.full(t.size, np.nan)
    one[3] = 12.0
    with pytest.raises(InputError, match="only 1 of the 30 usable points have an elevation"):
        import_gpx(_write(tmp_path, t, lat, lon, one, name="one.gpx"))


def test_too_few_points(tmp_path):
    t, lat, lon, ele = _short(6)
    with pytest.raises(InputError, match="too few usable points: 6 of 6"):
        import_gpx(_write(tmp_path, t, lat, lon, ele))


def test_unreadable_xml_names_file_and_line(tmp_path):
    path = tmp_path / "bad.gpx"
    path.write_text('<?xml version="1.0"?>\n<gpx>\n <trk><trkseg>\n  <trkpt lat="1" lon="2">\n</gpx>\n')
    with pytest.raises(InputError, match="not readable as XML") as exc:
        import_gpx(path)
    assert str(exc.value).startswith(f"{path}, line ")


def test_bad_position_and_long_gap_name_the_line(tmp_path):
    t, lat, lon, ele = _short()
    lat[7] = 95.0
    with pytest.raises(InputError, match="point 8: latitude 95") as exc:
        import_gpx(_write(tmp_path, t, lat, lon, ele))
    assert exc.value.line == 11      # 3 header lines, one point per line
    t, lat, lon, ele = _short()
    t[15:] += 300
    with pytest.raises(InputError, match="300 s without a point|more than max_gap_s") as exc:
        import_gpx(_write(tmp_path, t, lat, lon, ele))
    assert exc.value.line == 18


def test_no_track_points_and_bad_settings(tmp_path):
    path = tmp_path / "route_only.gpx"
    path.write_text('<gpx version="1.1"><rte><rtept lat="1" lon="2"/></rte></gpx>')
    with pytest.raises(InputError, match="no track points.*route points"):
        import_gpx(path)
    with pytest.raises(InputError, match="unknown filter setting"):
        GpxFilter.from_mapping({"window": 3})
    with pytest.raises(InputError, match="must be > 0"):
        GpxFilter(position_window_s=0)


def test_study_reads_gpx_entries_and_reports_their_problems(tmp_path):
    from emsbench.study import StudyError, load_study
    _, tq, lat, lon, ele = _track("nedc")
    _write(tmp_path, tq, lat, lon, ele, name="commute.gpx")
    t, la, lo, _ = _short()
    _write(tmp_path, t, la, lo, None, name="flat.gpx")
    study = tmp_path / "s.yaml"
    study.write_text("strategies: [baseline_cdcs]\ncycles:\n  - {path: commute.gpx}\n  - commute.gpx+nedc\n")
    s = load_study(study)
    assert [c.label for c in s.cycles] == ["commute", "commute+nedc"]
    assert str(tmp_path / "commute.gpx") in s.file_hashes          # resume sees a changed track
    study.write_text("strategies: [baseline_cdcs]\ncycles:\n  - {path: flat.gpx}\n  - nope.gpx+nedc\n")
    with pytest.raises(StudyError) as exc:
        load_study(study)
    text = "\n".join(str(e) for e in exc.value.errors)
    assert "'cycles[0]'" in text and "no elevation" in text
    assert "'cycles[1]'" in text and "cycle file not found" in text


def test_a_logger_file_with_extensions_segments_and_zones(tmp_path):
    """GPX 1.0 namespace, a Garmin-style extension per point, two segments, times with a zone offset."""
    t, lat, lon, ele = _short(40)
    rows = []
    for k in range(t.size):
        stamp = f"2026-05-04T09:{30 + int(t[k]) // 60:02d}:{int(t[k]) % 60:02d}+02:00"
        rows.append(f'<trkpt lat="{lat[k]:.9f}" lon="{lon[k]:.9f}"><ele>{ele[k]:.1f}</ele><time>{stamp}</time>'
                    "<extensions><gpxtpx:TrackPointExtension><gpxtpx:hr>92</gpxtpx:hr>"
                    "</gpxtpx:TrackPointExtension></extensions></trkpt>")
    text = ('<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.0" creator="logger" '
            'xmlns="http://www.topografix.com/GPX/1/0" '
            'xmlns:gpxtpx="http://www.garmin.com/xmlschemas/TrackPointExtension/v1">\n<trk><trkseg>\n'
            + "\n".join(rows[:20]) + "\n</trkseg><trkseg>\n" + "\n".join(rows[20:]) + "\n</trkseg></trk></gpx>\n")
    path = tmp_path / "logger.gpx"
    path.write_text(text)
    cyc = import_gpx(path).cycle
    assert cyc.duration_s == 39.0
    assert cyc.distance_m == pytest.approx(390.0, rel=0.01)
    np.testing.assert_allclose(cyc.speed_mps[5:-5], 10.0, atol=0.05)
