"""What the command line imports: each command only what it needs (issue 23, start-up).

Each check runs in a fresh interpreter and reads ``sys.modules`` after the
command; the time this saves is the benchmark's to report (``emsbench bench
--startup``), not a test's.  Only the built-in plugins are loaded, so that a
third-party plugin installed next to emsbench cannot change what is imported.
"""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata

from emsbench.registry import ENV_ALLOW

#: never needed to list, or to show a built-in cycle's statistics
HEAVY = ("numba", "llvmlite", "scipy", "pandas", "xarray", "dask", "gpxpy", "matplotlib", "netCDF4")
#: a track is read by these only
GPX = ("gpxpy", "scipy.signal", "scipy.interpolate", "emsbench.cycles.gpx")


def _builtin_plugins() -> str:
    return ",".join(ep.name for ep in metadata.distribution("emsbench").entry_points if ep.group == "emsbench")


def _modules_after(code: str) -> list[str]:
    """``sys.modules`` after running `code` in a fresh interpreter with only the built-in plugins."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    env = {**__import__("os").environ, ENV_ALLOW: _builtin_plugins()}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def _optimisers(modules: list[str]) -> list[str]:
    """The optimisers' modules among `modules` (``emsbench.optimal`` and its options are light)."""
    return [m for m in modules if m.startswith("emsbench.optimal.") and m != "emsbench.optimal.options"]


def _loaded(modules: list[str], names) -> list[str]:
    return [n for n in names if n in modules]


def test_importing_the_command_line_imports_no_numerics():
    modules = _modules_after("import emsbench.cli")
    assert _loaded(modules, ("numpy", "pydantic", "pluggy", *HEAVY)) == []
    light = ("emsbench.cli", "emsbench.cli.parser", "emsbench.cli.commands", "emsbench.errors", "emsbench.text",
             "emsbench.inputs", "emsbench.faults", "emsbench.interrupts")
    assert [m for m in modules if m.startswith("emsbench.") and m not in light] == []


def test_list_loads_every_plugin_but_no_optimiser_no_judge_and_no_compiled_kernels():
    modules = _modules_after("from emsbench import cli\nassert cli.main(['list']) == 0")
    assert "emsbench.plugins.ddp_ecms" in modules and "emsbench.plugins.global_dp" in modules
    assert _loaded(modules, HEAVY) == [] and _optimisers(modules) == []
    assert _loaded(modules, ("emsbench.model.evaluator", "emsbench.results", "emsbench.single")) == []


def test_the_statistics_of_a_builtin_cycle_read_no_track_machinery():
    modules = _modules_after("from emsbench import cli\nassert cli.main(['cycles', 'udds']) == 0")
    assert _loaded(modules, HEAVY) == [] and _optimisers(modules) == []


def test_a_solve_imports_its_own_strategy_s_machinery_and_no_gpx_reader():
    """baseline_cdcs needs no optimiser; every solve needs the kernels (numba) and the judge (xarray)."""
    modules = _modules_after("from emsbench import cli\n"
                             "assert cli.main(['solve', '--strategy', 'baseline_cdcs', '--cycle', 'nedc']) == 0")
    assert _loaded(modules, GPX) == [] and _optimisers(modules) == []
    assert _loaded(modules, ("numba", "xarray", "emsbench.model.evaluator")) == ["numba", "xarray", "emsbench.model.evaluator"]


def test_a_gpx_name_of_emsbench_cycles_imports_the_reader_when_first_used():
    modules = _modules_after("import emsbench.cycles as c\nassert c.GpxFilter().as_dict()\n"
                             "from emsbench.cycles import import_gpx, load_cycle_gpx")
    assert _loaded(modules, GPX) == list(GPX)


def test_the_program_leaves_its_objects_to_the_process_s_end():
    """The interpreter's shutdown would collect garbage over every object the imports made (a second after a
    solve): the program freezes them just before it exits; exit handlers still run."""
    code = ("import atexit, gc\n"
            "from emsbench import cli\n"
            "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
            "cli.main = lambda argv=None: 0\n"
            "cli.entry()\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.split() == ["frozen", "True"], proc.stderr
