"""A third-party plugin end to end: build and install ``tests/example_plugin``, then use it.

The distribution is installed into a temporary folder (not the test
environment) and the command line runs in subprocesses with that folder on
``PYTHONPATH``, so discovery goes through real entry-point metadata.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from helpers import EXAMPLE_PLUGIN

EXAMPLE = EXAMPLE_PLUGIN
PROJECT = tomllib.loads((EXAMPLE / "pyproject.toml").read_text("utf-8"))["project"]


def emsbench(plugin_site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("EMSBENCH_PLUGINS", "EMSBENCH_DISABLE_PLUGINS")}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(plugin_site), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "emsbench", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=600)


def test_list_shows_the_plugin_with_its_distribution_and_version(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "list", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    listing = json.loads(proc.stdout)
    strategy = {s["name"]: s for s in listing["strategies"]}["late_sustain"]
    assert (strategy["plugin"], strategy["distribution"], strategy["version"]) == (
        "example", PROJECT["name"], PROJECT["version"])
    cycle = {c["name"]: c for c in listing["cycles"]}["example_hill"]
    assert (cycle["distribution"], cycle["version"]) == (PROJECT["name"], PROJECT["version"])
    assert "nedc" in {c["name"] for c in listing["cycles"]}  # the built-ins are still there


def test_plugin_cycle_is_usable_by_name_and_in_routes(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "cycles", "example_hill", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    row = proc.stdout.splitlines()[-1].split()
    assert row[0] == "example_hill" and float(row[1]) == 300.0
    proc = emsbench(plugin_site, "cycles", "example_hill*2+nedc", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (stats,) = json.loads(proc.stdout)
    assert stats["has_grade"] and stats["duration_s"] == pytest.approx(300 + 1 + 300 + 1 + 1180)


def test_plugin_strategy_passes_the_static_contract(plugin_site, tmp_path):
    code = ("from emsbench.testing import check_strategy_class\n"
            "import emsbench_example_plugin as m\n"
            "check_strategy_class(m.LateSustain)\n")
    env = dict(os.environ, PYTHONPATH=str(plugin_site))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_plugin_strategy_solves_through_the_registry(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "solve", "--strategy", "late_sustain", "--cycle", "nedc",
                    cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "fuel" in proc.stdout


def test_plugin_option_errors_are_reported_as_input_errors(plugin_site, tmp_path):
    proc = emsbench(plugin_site, "solve", "--strategy", "late_sustain", "--cycle", "nedc",
                    "--option", "sustain_soc=1.5", cwd=tmp_path)
    assert proc.returncode == 2
    assert "late_sustain" in proc.stderr and "sustain_soc" in proc.stderr
