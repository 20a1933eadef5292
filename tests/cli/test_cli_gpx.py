"""The command line on recorded GPX tracks: `cycles import` and `solve --cycle x.gpx`."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest
from gpx_synth import distance_at, gpx_text, lay_road, speed_along

from emsbench.cli import main
from emsbench.cycles import load_builtin_cycle, load_cycle_csv


@pytest.fixture(scope="module")
def track(tmp_path_factory):
    """NEDC's extra-urban part laid along a winding, hilly road, one fix per second."""
    cyc = load_builtin_cycle("nedc")
    t, v = cyc.time_s - cyc.time_s[0], cyc.speed_mps
    part = t >= 780
    t, v = t[part] - 780, v[part]
    road = lay_road(float(np.trapezoid(v, t)) + 10, speed_at=speed_along(t, v))
    lat, lon, ele = road.at(distance_at(t, v, t))
    path = tmp_path_factory.mktemp("gpx") / "eudc_hill.gpx"
    path.write_text(gpx_text(t, lat, lon, ele), encoding="utf-8")
    return path, float(np.trapezoid(v, t))


def _emsbench(*args, cwd):
    """The command line in a subprocess (as a user runs it)."""
    return subprocess.run([sys.executable, "-m", "emsbench", *args], check=False, capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_cycles_import_writes_csv_with_provenance(track, tmp_path, capsys):
    path, distance_m = track
    proc = _emsbench("cycles", "import", str(path), "-o", "route.csv", "--filter", "elevation_smoothing_m=300",
                     cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "route.csv").read_text()
    assert f"# source sha256: {hashlib.sha256(path.read_bytes()).hexdigest()}" in text
    assert "elevation_smoothing_m=300" in text and "# cycle imported by emsbench " in text
    cyc = load_cycle_csv(tmp_path / "route.csv")
    assert cyc.distance_m == pytest.approx(distance_m, rel=0.005)
    assert np.max(np.abs(np.tan(cyc.grade_rad))) > 0.03
    # the statistics command still takes names, and the GPX file itself
    assert main(["cycles", "nedc", str(path), "--json"]) == 0
    assert '"name": "eudc_hill"' in capsys.readouterr().out


def test_cycles_import_errors_are_one_line_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.gpx").write_text("<gpx><trk>")
    assert main(["cycles", "import", "bad.gpx", "-o", "x.csv"]) == 2
    assert capsys.readouterr().err.startswith("emsbench: error: bad.gpx, line 1: not readable as XML")
    assert main(["cycles", "nedc", "-o", "x.csv"]) == 2
    assert "goes with `emsbench cycles import" in capsys.readouterr().err


def test_solve_on_a_gpx_track(track, capsys):
    path, _ = track
    assert main(["solve", "--strategy", "baseline_cdcs", "--cycle", str(path)]) == 0
    out = capsys.readouterr().out
    assert "eudc_hill" in out and "fuel" in out
