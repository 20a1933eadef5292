"""Executors: every task comes back once, errors and dead workers come back as exceptions."""

from __future__ import annotations

import math
import os

import pytest

from emsbench.errors import InputError
from emsbench.executors import DaskExecutor, LocalExecutor, SerialExecutor, make_executor


@pytest.mark.parametrize("executor", [SerialExecutor(), LocalExecutor(2)], ids=["serial", "local"])
def test_results_and_errors_come_back_per_task(executor):
    tasks = [4.0, 9.0, -1.0, 16.0]
    got = dict(executor.run(math.sqrt, tasks))
    assert set(got) == set(tasks)
    assert [got[t] for t in (4.0, 9.0, 16.0)] == [2.0, 3.0, 4.0]
    assert isinstance(got[-1.0], ValueError)


def test_a_dying_worker_is_reported_not_raised():
    got = list(LocalExecutor(1).run(os._exit, [3]))
    assert len(got) == 1 and isinstance(got[0][1], BaseException)


def test_no_tasks_start_no_workers():
    assert list(LocalExecutor(2).run(math.sqrt, [])) == []
    assert list(DaskExecutor(workers=2).run(math.sqrt, [])) == []


def test_make_executor():
    assert isinstance(make_executor("local", workers=3), LocalExecutor)
    assert make_executor("local", workers=3).workers == 3
    assert make_executor("local").workers == (os.cpu_count() or 1)
    dask = make_executor("dask", scheduler="tcp://127.0.0.1:8786")
    assert isinstance(dask, DaskExecutor) and dask.scheduler == "tcp://127.0.0.1:8786"
    with pytest.raises(InputError, match="--executor dask"):
        make_executor("local", scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(ValueError):
        LocalExecutor(0)


def test_dask_results_come_back_and_the_client_is_not_the_default_scheduler():
    """The study's Dask client serves only its runs: it is not made the process's default dask scheduler,
    so the runner's NetCDF writes take xarray's local lock, not a distributed lock held by the scheduler
    (with one, a lost scheduler was reported as a failed write to the output folder)."""
    from xarray.backends.locks import get_dask_scheduler

    got, schedulers = {}, []
    for task, outcome in DaskExecutor(workers=1).run(math.sqrt, [4.0, -1.0]):
        got[task] = outcome
        schedulers.append(get_dask_scheduler())  # what a run file written now would lock with
    assert got[4.0] == 2.0 and isinstance(got[-1.0], ValueError)
    assert len(schedulers) == 2 and "distributed" not in schedulers
