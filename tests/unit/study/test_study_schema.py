"""Study files: the strict schema, errors with file, line and key, expansion into runs."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from docs_pages import code_blocks, read_page, section
from helpers import REPO_ROOT

from emsbench.errors import InputError
from emsbench.study import StudyError, load_study

STUDIES = REPO_ROOT / "studies"


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def errors_of(path: Path) -> list[InputError]:
    with pytest.raises(StudyError) as info:
        load_study(path)
    return info.value.errors


def find(errors: list[InputError], field: str) -> InputError:
    hits = [e for e in errors if e.field == field]
    assert hits, f"no error about {field!r}; got {[(e.field, e.message) for e in errors]}"
    return hits[0]


MINIMAL = """
strategies:
  base: {strategy: baseline_cdcs}
cycles: [nedc]
"""


def test_minimal_study_takes_the_documented_defaults(tmp_path):
    study = load_study(write(tmp_path, MINIMAL, "mini.yaml"))
    assert study.name == "mini"
    assert study.vehicle == {"name": "spa_t8", "overrides": {}}
    assert study.dt_s == 1.0
    assert [s.name for s in study.scenarios] == ["cs"]
    assert (study.scenarios[0].soc_initial, study.scenarios[0].soc_final) == (0.5, 0.5)
    assert study.reference == "base"
    assert study.default_output_dir() == tmp_path / "runs" / "mini"
    tasks, points = study.expand()
    assert len(tasks) == len(points) == 1


def test_unknown_keys_are_reported_with_their_line_and_the_allowed_keys(tmp_path):
    path = write(tmp_path, """
        strategies:
          base: {strategy: baseline_cdcs}
        cycles:
          - nedc
          - {rout: udds}
        outputs:
          tabels: true
        colour: red
        """)
    errors = errors_of(path)
    err = find(errors, "cycles[1].rout")
    assert err.line == 5 and err.source == str(path)
    assert "unknown key" in err.message and "route" in err.message and "grade_pct" in err.message
    assert find(errors, "outputs.tabels").line == 7
    top = find(errors, "colour")
    assert top.line == 8 and "strategies" in top.message


def test_wrong_types_and_literals(tmp_path):
    path = write(tmp_path, """
        dt_s: fast
        strategies:
          base: {strategy: baseline_cdcs}
        cycles: [nedc]
        scenarios:
          cs: {soc_initial: "0.5", soc_final: 1.5}
        sweeps:
          mode: gird
          parameters: {vehicle.battery.capacity_ah: [30]}
        """)
    errors = errors_of(path)
    assert find(errors, "dt_s").line == 1
    assert "number" in find(errors, "dt_s").message
    assert find(errors, "scenarios.cs.soc_initial").line == 6  # strict: no "0.5" -> 0.5
    assert "less than or equal to 1" in find(errors, "scenarios.cs.soc_final").message
    mode = find(errors, "sweeps.mode")
    assert mode.line == 8 and "'grid' or 'zip'" in mode.message


def test_strategy_names_and_options_are_checked_by_the_strategy(tmp_path):
    path = write(tmp_path, """
        strategies:
          base:
            strategy: baseline_cdcs
            options:
              ice_on_power_kw: -3
              turbo: true
          other:
            strategy: no_such_strategy
        cycles: [nedc]
        """)
    errors = errors_of(path)
    bad = find(errors, "strategies.base.options.ice_on_power_kw")
    assert bad.line == 5 and "greater than or equal to 0" in bad.message
    unknown = find(errors, "strategies.base.options.turbo")
    assert unknown.line == 6 and "unknown option" in unknown.message
    assert "ice_off_power_kw" in unknown.message  # the allowed options are listed
    name = find(errors, "strategies.other.strategy")
    assert name.line == 8 and "baseline_cdcs" in name.message  # the known strategies


def test_cycles_vehicle_scenarios_and_sweeps_are_resolved(tmp_path):
    path = write(tmp_path, """
        vehicle:
          name: spa_t8
          overrides: {battery.capacity_ahh: 30}
        strategies:
          base: {strategy: baseline_cdcs}
        cycles:
          - nosuchcycle
          - "udds+hwfet*0"
          - {path: missing.csv}
        scenarios:
          low: {soc_initial: 0.05, soc_final: 0.5}
        sweeps:
          parameters:
            strategy.base.turbo: [1, 2]
            strategy.nobody.x: [1]
            engine.power: [1]
        reference: nobody
        """)
    errors = errors_of(path)
    cyc = find(errors, "cycles[0]")
    assert cyc.line == 7 and "unknown cycle 'nosuchcycle'" in cyc.message and "nedc" in cyc.message
    assert "repeat count" in find(errors, "cycles[1]").message
    assert "not found" in find(errors, "cycles[2].path").message
    over = find(errors, "vehicle.overrides.battery.capacity_ahh")
    assert over.line == 3 and "capacity_ah" in over.message
    assert find(errors, "sweeps.parameters.strategy.base.turbo").line == 14
    assert "unknown strategy label" in find(errors, "sweeps.parameters.strategy.nobody.x").message
    assert "vehicle.<dotted key>" in find(errors, "sweeps.parameters.engine.power").message
    assert find(errors, "reference").line == 17
    # errors are ordered by line
    lines = [e.line for e in errors if e.line is not None]
    assert lines == sorted(lines)


def test_scenario_window_and_swept_vehicle_values_are_checked_against_the_vehicle(tmp_path):
    path = write(tmp_path, """
        strategies: [baseline_cdcs]
        cycles: [nedc]
        scenarios:
          low: {soc_initial: 0.05, soc_final: 0.5}
        sweeps:
          mode: zip
          parameters:
            vehicle.battery.capacity_ah: [20, -30]
            strategy.baseline_cdcs.ice_on_power_kw: [1, 2, 3]
        """)
    errors = errors_of(path)
    low = find(errors, "scenarios.low.soc_initial")
    assert low.line == 4 and "SoC window" in low.message
    neg = find(errors, "sweeps.parameters.vehicle.battery.capacity_ah[1]")
    assert neg.line == 8 and "> 0" in neg.message
    assert "one length" in find(errors, "sweeps.parameters").message


def test_invalid_yaml_names_the_line(tmp_path):
    path = write(tmp_path, "strategies: {a: {}}\ncycles: [nedc]\n  bad: indent\n")
    with pytest.raises(InputError) as info:
        load_study(path)
    assert info.value.line == 3 and "invalid YAML" in info.value.message


def test_list_form_labels_and_duplicates(tmp_path):
    path = write(tmp_path, """
        strategies:
          - baseline_cdcs
          - {strategy: baseline_cdcs, label: eager, options: {ice_on_power_kw: 10}}
          - {strategy: baseline_cdcs}
        cycles: [nedc, nedc]
        """)
    errors = errors_of(path)
    assert "used twice" in find(errors, "strategies[2]").message
    assert "used twice" in find(errors, "cycles[1]").message


def test_expansion_grid_zip_and_runs_shared_across_unrelated_sweeps(tmp_path):
    grid = load_study(write(tmp_path, """
        strategies:
          base: {strategy: baseline_cdcs}
          eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 10}}
        cycles: [nedc, {route: [udds, hwfet], name: city_highway}, {route: "nedc*2", grade_pct: 2}]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
          cd: {soc_initial: 0.9, soc_final: 0.3}
        sweeps:
          parameters:
            strategy.eager.ice_on_speed_kmh: [40, 60, 80]
            vehicle.battery.capacity_ah: [26.82, 35]
        """, "grid.yaml"))
    assert [c.label for c in grid.cycles] == ["nedc", "city_highway", "nedc*2@2%"]
    tasks, points = grid.expand()
    assert len(points) == 2 * 3 * 2 * 3 * 2
    # base does not depend on eager's option: one run per capacity, not three
    assert len(tasks) == 3 * 2 * 2 * (1 + 3)
    base_runs = {p.run_id for p in points if p.label == "base"}
    assert len(base_runs) == 3 * 2 * 2
    eager = [t for t in tasks if t.label == "eager"]
    assert {t.options["ice_on_speed_kmh"] for t in eager} == {40, 60, 80}
    assert all(t.options["ice_on_power_kw"] == 10 for t in eager)
    assert {t.vehicle["overrides"]["battery.capacity_ah"] for t in tasks} == {26.82, 35.0}

    zipped = load_study(write(tmp_path, """
        strategies: [baseline_cdcs]
        cycles: [nedc]
        sweeps:
          mode: zip
          parameters:
            vehicle.battery.capacity_ah: [26.82, 35]
            strategy.baseline_cdcs.ice_on_power_kw: [20, 30]
        """, "zip.yaml"))
    assert zipped.sweep_dims == ["sweep"]
    tasks, points = zipped.expand()
    assert len(tasks) == 2
    pairs = {(t.vehicle["overrides"]["battery.capacity_ah"], t.options["ice_on_power_kw"]) for t in tasks}
    assert pairs == {(26.82, 20), (35.0, 30)}


def test_run_ids_depend_on_the_inputs_only(tmp_path):
    a = load_study(write(tmp_path, MINIMAL, "a.yaml"))
    b = load_study(write(tmp_path, "description: other words\n" + textwrap.dedent(MINIMAL), "b.yaml"))
    explicit = load_study(write(tmp_path, MINIMAL.replace(
        "{strategy: baseline_cdcs}", "{strategy: baseline_cdcs, options: {ice_on_power_kw: 25.0}}"),
        "c.yaml"))
    changed = load_study(write(tmp_path, MINIMAL.replace(
        "{strategy: baseline_cdcs}", "{strategy: baseline_cdcs, options: {ice_on_power_kw: 20.0}}"),
        "d.yaml"))
    ids = [s.expand()[0][0].inputs_hash for s in (a, b, explicit, changed)]
    assert ids[0] == ids[1] == ids[2]  # a description or an explicit default changes nothing
    assert ids[3] != ids[0]


def test_shipped_studies_validate():
    shipped = sorted(STUDIES.glob("*.yaml"))
    assert any(p.name == "quickstart.yaml" for p in shipped)
    for path in shipped:
        load_study(path)


def test_validate_command(tmp_path):
    good = subprocess.run([sys.executable, "-m", "emsbench", "validate", str(STUDIES / "quickstart.yaml")],
                          capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    assert "ok" in good.stdout and "16 distinct runs" in good.stdout
    bad = write(tmp_path, """
        strategies:
          base: {strategy: baseline_cdcs, options: {nope: 1}}
        cycles: [nedc, atlantis]
        """)
    proc = subprocess.run([sys.executable, "-m", "emsbench", "validate", str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 2
    assert f"{bad}, line 2, 'strategies.base.options.nope'" in lines[0]
    assert f"{bad}, line 3, 'cycles[1]'" in lines[1] and "atlantis" in lines[1]
    run = subprocess.run([sys.executable, "-m", "emsbench", "run", str(bad), "-o", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_the_documented_study_file_validates(tmp_path):
    """The annotated study file of docs/user/studies.md (section "The file"); the test fails if it is missing."""
    page = "docs/user/studies.md"
    blocks = code_blocks(section(read_page(page), "The file", page), "yaml")
    assert blocks, f"{page}, 'The file', has no yaml block"
    example = blocks[0].code
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "hill.csv").write_text("time_s,speed_kmh\n0,0\n1,5\n2,10\n3,10\n")
    study = load_study(write(tmp_path, example, "documented.yaml"))
    assert [s.label for s in study.strategies] == ["baseline", "eager", "ddp_ecms"]
    assert [c.label for c in study.cycles] == ["nedc", "wltc_class3b*3", "city_highway",
                                               "2*(udds+hwfet)", "hill", "nedc_uphill"]
    assert study.costate_reference == "ddp_ecms"
    # 6 cycles x 2 scenarios x 2 capacities for each strategy, x 3 options for eager only
    assert study.summary().endswith("= 216 results, 120 distinct runs")


@pytest.mark.parametrize("name", ["quickstart", "thesis_tables", "production_comparison", "solution_split"])
def test_shipped_thesis_studies_expand(name):
    from emsbench.study import load_study
    study = load_study(STUDIES / f"{name}.yaml")
    assert study.expand()


def test_scenario_limited_to_cycles(tmp_path):
    from emsbench.study import load_study
    path = write(tmp_path, """
        strategies: [baseline_cdcs]
        cycles: [nedc, udds]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
          cd: {soc_initial: 0.9, soc_final: 0.3, cycles: [udds]}
        """)
    tasks, _ = load_study(path).expand()
    combos = {(t.cycle_label, t.scenario["name"]) for t in tasks}
    assert combos == {("nedc", "cs"), ("udds", "cs"), ("udds", "cd")}
    bad = write(tmp_path, """
        strategies: [baseline_cdcs]
        cycles: [nedc]
        scenarios:
          cd: {soc_initial: 0.9, soc_final: 0.3, cycles: [atlantis]}
        """)
    proc = subprocess.run([sys.executable, "-m", "emsbench", "validate", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2 and "'scenarios.cd.cycles'" in proc.stderr and "atlantis" in proc.stderr


def test_a_vehicles_sweep_swaps_the_whole_vehicle(tmp_path):
    study = load_study(write(tmp_path, """
        vehicle: {name: spa_t8, overrides: {auxiliary.power_w: 300}}
        strategies: [ddp_ecms]
        cycles: [udds]
        scenarios:
          cs: {soc_initial: 0.55, soc_final: 0.55, soc_min: 0.4, soc_max: 0.7}
        sweeps:
          parameters:
            vehicles: [spa_t8, dpm_hev]
        """))
    assert study.sweep_dims == ["vehicles"]
    tasks, points = study.expand()
    assert {t.vehicle["name"] for t in tasks} == {"spa_t8", "dpm_hev"}
    assert all(t.vehicle["overrides"] == {"auxiliary.power_w": 300} for t in tasks)
    assert {p.sweep["vehicles"] for p in points} == {"spa_t8", "dpm_hev"}


def test_a_vehicles_sweep_names_each_bad_value(tmp_path):
    errors = errors_of(write(tmp_path, """
        strategies: [ddp_ecms]
        cycles: [udds]
        scenarios:
          low: {soc_initial: 0.1, soc_final: 0.1}
        sweeps:
          parameters:
            vehicles: [no_such_car, dpm_hev]
        """))
    assert "unknown vehicle 'no_such_car'" in find(errors, "sweeps.parameters.vehicles[0]").message
    # dpm_hev's battery window is 0..1, spa_t8's 0.15..0.95: the study's own vehicle refuses the scenario
    assert any(e.field and e.field.startswith("scenarios.low") for e in errors)


@pytest.mark.parametrize("name, why", [(" padded", "starts with ' '"), ("-minus", "starts with '-'"),
                                        ("a/b", "contains '/'"), ("tail ", "ends with a space")])
def test_cycle_labels_netcdf_refuses_are_refused_up_front(tmp_path, name, why):
    errors = errors_of(write(tmp_path, f"""
        strategies: [baseline_cdcs]
        cycles: [{{route: nedc, name: "{name}"}}]
        """))
    assert why in find(errors, "cycles[0].name").message


def test_a_repeated_route_runs_and_writes(tmp_path):
    """The label of a repeated multi-part route is a name NetCDF accepts (it once began with '(')."""
    (tmp_path / "a.csv").write_text("time_s,speed_kmh\n0,0\n1,10\n2,20\n3,10\n4,0\n")
    (tmp_path / "b.csv").write_text("time_s,speed_kmh\n0,0\n1,15\n2,15\n3,0\n")
    path = write(tmp_path, """
        strategies: [baseline_cdcs]
        cycles: [{route: [a.csv, b.csv], repeat: 2}]
        outputs: {tables: false, plots: false}
        """)
    proc = subprocess.run([sys.executable, "-m", "emsbench", "run", str(path), "--no-progress", "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    import xarray as xr
    tree = xr.open_datatree(tmp_path / "out" / "results.nc")
    assert list(tree["timeseries"].children) == ["2*(a+b)"]


def test_strategy_option_values_are_not_coerced(tmp_path):
    errors = errors_of(write(tmp_path, """
        strategies:
          eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: "15", ice_min_on_s: 4}}
        cycles: [nedc]
        """))
    err = find(errors, "strategies.eager.options.ice_on_power_kw")
    assert "valid number" in err.message and err.line == 2
    # an int for a float is a number, not a coercion
    assert not any(e.field and e.field.endswith("ice_min_on_s") for e in errors)


def test_a_bad_value_in_the_vehicle_file_is_reported_at_its_own_line(tmp_path):
    import shutil
    src = REPO_ROOT / "framework" / "vehicle" / "data"
    shutil.copytree(src / "maps", tmp_path / "maps")
    text = (src / "parallel_p1.yaml").read_text().splitlines()
    line = next(i for i, t in enumerate(text, 1) if t.strip().startswith("mass_kg:"))
    text[line - 1] = "  mass_kg: -5"
    (tmp_path / "car.yaml").write_text("\n".join(text) + "\n")
    errors = errors_of(write(tmp_path, """
        vehicle: {path: car.yaml, overrides: {battery.capacity_ah: -1}}
        strategies: [baseline_cdcs]
        cycles: [nedc]
        """))
    own = find(errors, "chassis.mass_kg")
    assert own.source.endswith("car.yaml") and own.line == line
    assert "got -1" in find(errors, "vehicle.overrides.battery.capacity_ah").message


def test_validate_reports_schema_and_later_problems_together(tmp_path):
    """A bad entry is set aside after the schema stage, so the registry and value checks still run."""
    errors = errors_of(write(tmp_path, """
        strategies:
          base: {strategy: baseline_cdcs, options: {ice_on_power_kw: "15"}}
          ddp: {strategy: no_such_strategy}
          ok1: {strategy: ddp_ecms, optionz: {}}
        cycles: [nedc, no_such_cycle, {route: udds, grade_pct: "x"}]
        dt_s: -1
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 2.0}
        """))
    fields = {e.field for e in errors}
    assert {"strategies.ok1.optionz", "cycles[2].grade_pct", "dt_s", "scenarios.cs.soc_final",  # schema
            "strategies.base.options.ice_on_power_kw", "strategies.ddp.strategy", "cycles[1]"} <= fields


def test_validate_refuses_a_strategy_whose_memory_would_not_fit(tmp_path, monkeypatch):
    monkeypatch.setenv("EMSBENCH_MAX_MEMORY_GIB", "1")
    errors = errors_of(write(tmp_path, """
        strategies:
          dp: {strategy: global_dp, options: {soc_points: 20001}}
          light: {strategy: ddp_ecms}
        cycles: [wltc_class3b]
        """))
    err = find(errors, "strategies.dp")
    assert "needs about 5.4 GiB" in err.message and "1800 intervals x 20 modes" in err.message
    assert not any(e.field == "strategies.light" for e in errors)
