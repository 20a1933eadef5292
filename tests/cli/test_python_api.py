"""The Python API (emsbench.solve, run_study, open_results): the example of docs/user/python.md, run as written,
gives the command line's numbers; bad input raises InputError with the command line's message."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
import yaml
from docs_pages import code_blocks, read_page

import emsbench
from emsbench.results.tables import summary_table

TIMING = {"solve_time_s"}


#: the page whose first Python block is the API's example (the test fails if it is missing)
PAGE = "docs/user/python.md"


def _api_example() -> str:
    blocks = code_blocks(read_page(PAGE), "python")
    assert blocks and "emsbench.run_study(" in blocks[0].code, f"{PAGE}'s first python block is not the example"
    return blocks[0].code


def _cli(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "emsbench", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """The page's code block, executed in a fresh folder; its variables."""
    where = tmp_path_factory.mktemp("api")
    cwd = os.getcwd()
    os.chdir(where)
    try:
        namespace: dict = {}
        exec(compile(_api_example(), PAGE, "exec"), namespace)
    finally:
        os.chdir(cwd)
    namespace["where"] = where
    return namespace


def _same_metrics(a: xr.Dataset, b: xr.Dataset) -> list[str]:
    bad = []
    for name in a.data_vars:
        if name in TIMING:
            continue
        x, y = a[name].values, b[name].values
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f" else np.array_equal(x, y)
        if not same:
            bad.append(name)
    return bad


def test_the_examples_solve_gives_the_command_lines_numbers(example, tmp_path):
    proc = _cli("solve", "--strategy", "ddp_ecms", "--cycle", "nedc", "--vehicle", "spa_t8",
                "--soc-initial", "0.5", "-o", str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    cli = xr.open_datatree(tmp_path / "results.nc")
    tree = example["tree"]
    assert _same_metrics(cli.to_dataset(), tree.to_dataset()) == []
    assert _same_metrics(cli["timeseries/nedc"].to_dataset(), tree["timeseries/nedc"].to_dataset()) == []
    assert tree.attrs["strategy_options"] == cli.attrs["strategy_options"]
    assert example["soc"].dims == ("time",) and example["soc"].size == tree["timeseries/nedc"].sizes["time"]


def test_the_examples_study_gives_the_command_lines_numbers(example, tmp_path):
    code = _api_example()
    spec = eval(code.split("emsbench.run_study(", 1)[1].split(", output=", 1)[0])  # the mapping, as written
    study = tmp_path / "api_example.yaml"
    study.write_text(yaml.safe_dump(spec))
    proc = _cli("run", str(study), "-o", str(tmp_path / "out"), "--workers", "1", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    cli = xr.open_datatree(tmp_path / "out" / "results.nc").to_dataset()
    api = example["results"].to_dataset()
    assert _same_metrics(cli, api) == []
    assert _same_metrics(cli, example["again"].to_dataset()) == []
    # the run ends with the table at a glance, the same as the API's results give
    assert summary_table(api) in proc.stdout
    quiet = _cli("run", str(study), "-o", str(tmp_path / "out"), "--workers", "1", "--no-progress", "--resume",
                 "--quiet", cwd=tmp_path)
    assert quiet.returncode == 0, quiet.stderr
    assert "eq. fuel [g]" not in quiet.stdout and "results:" in quiet.stdout


def test_the_summary_fits_the_width_it_is_given(example):
    ds = example["results"].to_dataset()
    text = summary_table(ds)
    lines = text.splitlines()
    assert max(map(len, lines)) <= 100
    ref = [ln for ln in lines if " baseline " in f" {ln} " and "ok" in ln]
    assert ref and all("1.000" in ln for ln in ref)  # the reference relative to itself
    ddp = float(ds["equivalent_fuel_g"].sel(strategy="ddp_ecms", cycle="udds", scenario="cs"))
    assert f"{ddp:.1f}" in text
    width = max(map(len, lines[:2])) - 3  # narrower than the table: the names give way (down to 6 characters)
    narrow = summary_table(ds, width=width)
    assert max(map(len, narrow.splitlines())) <= width and "~" in narrow
    assert len(summary_table(ds, max_rows=1).splitlines()) == len(lines)  # one row less, one note more


def test_errors_are_value_errors_with_the_command_lines_message(tmp_path):
    proc = _cli("solve", "--strategy", "nosuch", "--cycle", "nedc", cwd=tmp_path)
    assert proc.returncode == 2
    with pytest.raises(emsbench.InputError) as info:
        emsbench.solve("nosuch", "nedc")
    assert isinstance(info.value, ValueError)
    assert proc.stderr.strip() == f"emsbench: error: {info.value}"
    with pytest.raises(ValueError, match="state of charge"):
        emsbench.solve("ddp_ecms", "nedc", soc_initial=1.5)
    with pytest.raises(emsbench.InputError, match="results file not found"):
        emsbench.open_results(tmp_path / "nothing.nc")


@pytest.mark.parametrize("flag, keyword, value", [("--soc-initial", "soc_initial", "1.5"),
                                                  ("--soc-min", "soc_min", "low"), ("--dt", "dt_s", "0"),
                                                  ("--dt", "dt_s", "inf")])
def test_a_bad_argument_reads_the_same_in_a_shell_and_in_python(tmp_path, flag, keyword, value):
    """One checker per kind of input (emsbench.inputs): the command line prints the words the API raises."""
    proc = _cli("solve", "--strategy", "ddp_ecms", "--cycle", "nedc", flag, value, cwd=tmp_path)
    assert proc.returncode == 2
    with pytest.raises(emsbench.InputError) as info:
        emsbench.solve("ddp_ecms", "nedc", **{keyword: value})
    assert info.value.field == keyword
    assert proc.stderr.strip().endswith(f"argument {flag}: {info.value.message}"), proc.stderr


def test_a_study_mapping_is_checked_like_a_file(tmp_path):
    from emsbench.study import StudyError

    bad = {"name": "bad", "strategies": {"b": {"strategy": "baseline_cdcs", "options": {"no_such_option": 1}}},
           "cycles": ["udds", "no_such_cycle"], "scenarios": {"cs": {"soc_initial": 0.5}}}
    with pytest.raises(StudyError) as info:
        emsbench.run_study(bad, output=tmp_path / "out")
    fields = {e.field for e in info.value.errors}
    assert "strategies.b.options.no_such_option" in fields and "cycles[1]" in fields
    assert not (tmp_path / "out").exists()  # nothing started


def test_importing_the_package_stays_light():
    code = "import sys, emsbench; print('emsbench.api' in sys.modules, 'xarray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
    assert callable(emsbench.solve) and "run_study" in dir(emsbench)
