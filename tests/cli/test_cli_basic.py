"""The command line in-process (``emsbench.cli.main``) and once as ``python -m emsbench``."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from emsbench import registry
from emsbench.cli import main
from emsbench.cli.parser import _key_value
from emsbench.registry import ENV_ALLOW, ENV_DISABLE, PluginWarning

pytestmark = pytest.mark.filterwarnings(f"ignore::{PluginWarning.__module__}.{PluginWarning.__name__}")

NEDC_DISTANCE_KM = 11.0132  # UN ECE R83 / R101 theoretical distance


@pytest.fixture(autouse=True)
def _fresh_registries(monkeypatch):
    monkeypatch.delenv(ENV_ALLOW, raising=False)
    monkeypatch.delenv(ENV_DISABLE, raising=False)
    registry.registries.cache_clear()
    yield
    registry.registries.cache_clear()


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str) -> str:
    """The single error line (plugin warnings may precede it)."""
    lines = [ln for ln in err.splitlines() if ln.startswith("emsbench: error:")]
    assert len(lines) == 1, err
    return lines[0]


def test_list_shows_all_kinds_with_their_plugins(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0
    for heading in ("Strategies", "Cycles", "Vehicles"):
        assert heading in out
    assert "distribution" in out and "version" in out
    nedc_row = next(ln for ln in out.splitlines() if ln.startswith("nedc "))
    assert "builtin_data" in nedc_row and "emsbench" in nedc_row


def test_list_strategies_json(capsys):
    code, out, _ = run(capsys, "list", "strategies", "--json")
    assert code == 0
    data = json.loads(out)
    assert list(data) == ["strategies"]
    for item in data["strategies"]:
        assert set(item) == {"name", "summary", "plugin", "distribution", "version"}
    baseline = {item["name"]: item for item in data["strategies"]}["baseline_cdcs"]
    assert (baseline["plugin"], baseline["distribution"]) == ("baseline_cdcs", "emsbench")
    assert baseline["summary"]


def test_cycles_nedc_json(capsys):
    code, out, _ = run(capsys, "cycles", "nedc", "--json")
    assert code == 0
    (stats,) = json.loads(out)
    assert stats["name"] == "nedc"
    assert stats["distance_km"] == pytest.approx(NEDC_DISTANCE_KM, rel=1e-3)
    assert stats["duration_s"] == pytest.approx(1180.0)
    assert stats["max_speed_kmh"] == pytest.approx(120.0)


def test_cycles_table_has_units_and_accepts_routes(capsys):
    code, out, _ = run(capsys, "cycles", "nedc", "nedc*2")
    assert code == 0
    header, _, one, two = out.splitlines()
    for unit in ("duration [s]", "distance [km]", "max speed [km/h]", "mean speed [km/h]"):
        assert unit in header
    assert one.split()[0] == "nedc" and two.split()[0] == "nedc*2"
    assert float(two.split()[2]) == pytest.approx(2 * float(one.split()[2]), rel=1e-3)


def test_cycles_without_names_shows_every_registered_cycle(capsys):
    code, out, _ = run(capsys, "cycles")
    assert code == 0
    shown = [ln.split()[0] for ln in out.splitlines()[2:]]
    assert shown == registry.registries().cycles.names()
    assert "nedc" in shown and "udds" in shown


def test_unknown_cycle_is_one_line_listing_known_cycles(capsys):
    code, out, err = run(capsys, "cycles", "nosuchcycle")
    assert code == 2 and out == ""
    line = error_line(err)
    assert "nosuchcycle" in line and "known cycles:" in line and "nedc" in line and "udds" in line


def test_missing_cycle_file_is_named(capsys):
    code, _, err = run(capsys, "cycles", "/no/such/file.csv")
    assert code == 2
    assert "/no/such/file.csv" in error_line(err)


def test_unknown_strategy_lists_strategies(capsys):
    code, _, err = run(capsys, "solve", "--strategy", "nosuch", "--cycle", "nedc")
    assert code == 2
    line = error_line(err)
    assert "nosuch" in line and "known strategies:" in line and "baseline_cdcs" in line


def test_debug_shows_the_traceback(capsys):
    code, _, err = run(capsys, "--debug", "cycles", "nosuchcycle")
    assert code == 2
    assert "Traceback (most recent call last)" in err and "InputError" in err


@pytest.mark.parametrize("argv", [
    [], ["nosuchcommand"], ["solve", "--cycle", "nedc"],
    ["solve", "--strategy", "x", "--cycle", "nedc", "--option", "no_equals_sign"],
    ["solve", "--strategy", "x", "--cycle", "nedc", "--soc-initial", "1.5"],
    ["solve", "--strategy", "x", "--cycle", "nedc", "--dt", "0"],
    ["list", "nosuchkind"],
])
def test_usage_errors_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "usage: emsbench" in capsys.readouterr().err


@pytest.mark.parametrize("text, expected", [
    ("share=0.3", ("share", 0.3)), ("n=4", ("n", 4)), ("flag=true", ("flag", True)),
    ("label=abc", ("label", "abc")), ("label='0.3'", ("label", "0.3")), ("empty=", ("empty", "")),
])
def test_option_values_are_read_as_yaml(text, expected):
    assert _key_value(text) == expected


def test_python_dash_m_emsbench_help():
    proc = subprocess.run([sys.executable, "-m", "emsbench", "--help"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for command in ("list", "cycles", "solve", "--debug"):
        assert command in proc.stdout


def test_solve_with_a_cold_soak_writes_the_warm_up(capsys, tmp_path):
    """``--soak cold --ambient-c``: the run's results carry the cold engine's fuel, the block's and the cells'
    temperatures; a car without engine.thermal is refused with one line naming soak.  (16 degC: below 14 degC
    prius_hev's cold pack cannot drive UDDS, docs/validation/cold-start.md.)"""
    import xarray as xr

    code, out, _ = run(capsys, "solve", "--strategy", "ecms", "--cycle", "udds", "--vehicle", "prius_hev",
                       "--soc-initial", "0.6", "--soak", "cold", "--ambient-c", "16", "-o", str(tmp_path))
    assert code == 0 and "ok" in out
    tree = xr.open_datatree(tmp_path / "results.nc")
    assert float(tree["cold_fuel_g"].values.ravel()[0]) > 0
    temp = tree["timeseries/udds"]["engine_temp_c"].values.ravel()
    assert temp[0] == 16.0 and temp.max() > 80.0
    assert float(tree["battery_temp_initial_c"].values.ravel()[0]) == 16.0
    assert float(tree["battery_temp_final_c"].values.ravel()[0]) > 20.0
    code, _, err = run(capsys, "solve", "--strategy", "ecms", "--cycle", "udds", "--soak", "cold")
    assert code == 2 and "no engine.thermal" in error_line(err) and "soak" in error_line(err)
