"""Output files are written whole or not at all, and a failed write names the file (emsbench.results.files);
the output folder's lock (emsbench.study.lock).  The NetCDF library's own failures are made here by
patching the library where it writes, after part of the file is on disk."""

from __future__ import annotations

import errno
import os

import netCDF4
import numpy as np
import pytest
import xarray as xr

from emsbench.errors import WriteError
from emsbench.results import RunResult, build_tree, read_run, write_results, write_run
from emsbench.results.files import write_text
from emsbench.results.plotting import PlotReport, _new_figure, _save
from emsbench.results.tables import write_tables


def _result(status: str = "ok") -> RunResult:
    ts = xr.Dataset({"soc": ("time", np.linspace(0.5, 0.4, 5))}, coords={"time_s": ("time", np.arange(5.0))})
    return RunResult("a", "nedc", "cs", status, metrics={"fuel_g": 12.5, "soc_final": 0.4}, timeseries=ts)


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_a_netcdf_error_while_a_run_file_is_written_leaves_nothing(tmp_path, monkeypatch):
    def hdf_error(self, name, value):  # the library fails after the variables are written
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(netCDF4.Dataset, "setncattr", hdf_error)
    path = tmp_path / "runs" / "one.nc"
    with pytest.raises(WriteError, match="NetCDF: HDF error") as err:
        write_run(_result(), path, {"inputs_hash": "abc"})
    assert err.value.path == path and str(err.value).startswith(f"cannot write {path}: ")
    assert not path.exists() and _leftovers(path.parent) == []


def test_a_failed_results_file_keeps_the_earlier_one_whole(tmp_path, monkeypatch):
    path = tmp_path / "results.nc"
    write_results(build_tree([_result()]), path)
    before = path.read_bytes()
    write = xr.DataTree.to_netcdf

    def half_then_hdf_error(self, target, *args, **kwargs):
        write(self, target, *args, **kwargs)
        with open(target, "r+b") as fh:  # half of the file, as a write cut short leaves it
            fh.truncate(os.path.getsize(target) // 2)
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.DataTree, "to_netcdf", half_then_hdf_error)
    with pytest.raises(WriteError, match="NetCDF: HDF error"):
        write_results(build_tree([_result("failed")]), path)
    assert path.read_bytes() == before and _leftovers(tmp_path) == []


def test_a_full_disk_while_a_figure_or_a_table_is_written(tmp_path, monkeypatch):
    fig, _ = _new_figure()

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(type(fig), "savefig", full)
    report = PlotReport()
    with pytest.raises(WriteError, match="No space left on device"):
        _save(fig, tmp_path / "figures" / "soc.png", report)
    assert report.written == [] and list((tmp_path / "figures").iterdir()) == []

    written = []
    monkeypatch.setattr("pathlib.Path.write_text", full)
    with pytest.raises(WriteError, match=f"cannot write {tmp_path / 'table.md'}: No space left on device"):
        write_tables(build_tree([_result()]), tmp_path, written=written)
    assert written == [] and not (tmp_path / "table.md").exists() and _leftovers(tmp_path) == []


def test_a_file_is_replaced_only_once_it_is_whole(tmp_path):
    path = tmp_path / "report.html"
    write_text(path, "first", "report")
    assert path.read_text() == "first" and oct(path.stat().st_mode & 0o777) != "0o600"
    write_text(path, "second", "report")
    assert path.read_text() == "second" and _leftovers(tmp_path) == []


def test_a_run_file_written_after_a_failure_reads_back(tmp_path, monkeypatch):
    """The failure leaves nothing in the way of the next write of the same file."""
    path = tmp_path / "runs" / "one.nc"
    with monkeypatch.context() as m:
        m.setattr(netCDF4.Dataset, "setncattr", lambda *a: (_ for _ in ()).throw(RuntimeError("NetCDF: HDF error")))
        with pytest.raises(WriteError):
            write_run(_result(), path)
    write_run(_result(), path)
    assert read_run(path)[0].metrics == {"fuel_g": 12.5, "soc_final": 0.4}


def test_the_output_lock_names_its_holder_and_goes_with_it(tmp_path):
    from emsbench.study.lock import OutputLocked, output_lock

    with output_lock(tmp_path / "out") as lock:
        assert lock.read_text().startswith(f"pid {os.getpid()}\ncommand ")
        with pytest.raises(OutputLocked, match=f"is being written by another study \\(pid {os.getpid()}: "):
            with output_lock(tmp_path / "out"):
                pass
    with output_lock(tmp_path / "out"):  # released
        pass
