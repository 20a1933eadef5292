"""The runner: phases, per-run files, resume, progress.

:func:`run_study` sends the runs to an executor, writes each finished run to
``OUT/runs/<run-id>.nc`` as it arrives, keeps the ones whose inputs hash
still matches on ``resume``, and assembles the results at the end
(:mod:`emsbench.study.assemble`).
"""

from __future__ import annotations

import os
import sys
import traceback
from pathlib import Path

from emsbench import __version__, faults, interrupts
from emsbench.errors import WriteError
from emsbench.executors import LocalExecutor, SchedulerLost
from emsbench.results import RunResult, check_output_dir, write_run
from emsbench.study.assemble import (
    StudyInterrupted,
    StudyOutcome,
    StudyWriteError,
    assemble_study,
    reference_targets,
    run_file_finished,
    run_file_path,
)
from emsbench.study.lock import output_lock
from emsbench.study.plan import AnyTarget, RunTask, Study
from emsbench.study.worker import TaskOutcome, execute_task, log_text, one_line


def run_study(study: Study, out_dir: str | os.PathLike | None = None, *, executor=None,
              resume: bool = False, progress: bool = True,
              stream=None) -> StudyOutcome:
    """Run every distinct run of `study` and assemble the results.

    Parameters
    ----------
    study
        From :func:`load_study`.
    out_dir
        Output folder (default :meth:`Study.default_output_dir`).
    executor
        An executor of :mod:`emsbench.executors` (default: local worker
        processes, one per core).
    resume
        Keep the runs already in ``out_dir/runs`` whose recorded inputs hash
        matches and whose status is not ``failed``; compute only the others.

    With a ``match_reference`` scenario the study runs in two phases: first
    everything but the runs that need the reference's final SoC, then those.
    progress
        Show a progress bar (runs done, failed, ETA) on `stream` (stderr).

    The study holds the lock of ``out_dir`` while it runs (:mod:`emsbench.study.lock`): a second study on
    the same folder raises :class:`~emsbench.study.lock.OutputLocked` at once.  A Ctrl-C raises
    ``StudyInterrupted`` and a file that cannot be written ``StudyWriteError``, each with one line saying
    what is saved and how to resume.

    Returns
    -------
    StudyOutcome
        ``exit_code`` is 1 if any run failed or was infeasible.
    """

    stream = sys.stderr if stream is None else stream
    out = check_output_dir(Path(out_dir) if out_dir is not None else study.default_output_dir())
    with output_lock(out):  # one study at a time in a folder: a second one is refused (OutputLocked)
        return _run_study(study, out, executor, resume, progress, stream)


def _remove_if_empty(folders: list[Path]) -> None:
    """Remove each of the folders that holds nothing (one that holds a file stays)."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            pass


def _run_study(study: Study, out: Path, executor, resume: bool, progress: bool, stream) -> StudyOutcome:
    made = [d for d in (out / "runs", out / "logs") if not d.exists()]  # removed again if the study fails empty
    for folder in made:
        folder.mkdir(parents=True, exist_ok=True)
    executor = executor if executor is not None else LocalExecutor()
    file_attrs = {"study_name": study.name, "emsbench_version": __version__}
    computed: list[str] = []
    reused: list[str] = []
    kept = ResultCache()  # the runs computed here, for the assembly (it need not read them back)
    n_failed = 0
    scheduler_lost: list[str] = []  # runs not finished because the Dask scheduler went away
    lost_why = ""
    bar = None
    total = len(study.expand(AnyTarget() if study.matches_reference else None)[0])
    phases = [None, "targets"] if study.matches_reference else [None]
    try:
        for phase in phases:
            targets = reference_targets(study, out) if phase == "targets" else None
            tasks, points = study.expand(targets)
            done = set(computed) | set(reused)
            fresh = [t for t in tasks if t.run_id not in done]
            reused += [t.run_id for t in fresh
                       if resume and run_file_finished(run_file_path(out, t.run_id), t.inputs_hash)]
            todo = [t for t in fresh if t.run_id not in set(reused)]
            if bar is None:
                bar = _progress_bar(total, len(reused), study.name, stream, progress and bool(todo))
            elif todo:
                bar.update(len(reused) - (bar.n - len(computed)))
            faults.point("runs")
            for task, outcome in executor.run(execute_task, todo):
                if isinstance(outcome, SchedulerLost):
                    scheduler_lost.append(task.run_id)
                    lost_why = str(outcome)
                if isinstance(outcome, BaseException):  # the worker itself died, or the scheduler
                    outcome = _worker_died(task, outcome)
                result = outcome.result
                try:
                    _write_outcome(out, task, outcome, file_attrs)
                except (OSError, WriteError) as exc:  # the output went away or filled up: stop, keep what is written
                    if interrupts.pending():  # the library's own error for a Ctrl-C that landed inside it
                        raise KeyboardInterrupt from None
                    lost = [t.run_id for t in todo if t.run_id not in set(computed)]
                    raise _write_failed(exc, task, len(computed) + len(reused), total, lost, out) from None
                computed.append(task.run_id)
                kept.add(task.run_id, result)
                if result.status in ("failed", "infeasible"):
                    n_failed += 1
                if bar is not None:
                    bar.set_postfix_str(f"failed={n_failed}", refresh=False)
                    bar.update(1)
        if bar is not None:
            bar.close()
            bar = None
        outcome = assemble_study(study, out, tasks, points, computed=computed, reused=reused, in_memory=kept)
        if scheduler_lost:
            why = lost_why.replace(" before this run finished", "")
            outcome.lost = (f"{why}: {len(scheduler_lost)} of {total} runs not finished, recorded as failed; "
                            f"compute them with --resume -o {out} (on a new scheduler, or --executor local)")
        return outcome
    except StudyInterrupted:  # from the assembly, which says what it wrote
        raise
    except Exception:
        if not interrupts.pending():
            _remove_if_empty(made)  # e.g. a scheduler that cannot be reached: no empty folders left behind
            raise
        # an error raised for a Ctrl-C that landed in a library's C code: the interrupt
        _interrupted(bar, computed, reused, total, out)
    except KeyboardInterrupt:
        _interrupted(bar, computed, reused, total, out)
    finally:
        if bar is not None:
            bar.close()


def _write_outcome(out: Path, task: RunTask, outcome: TaskOutcome, file_attrs: dict) -> None:
    """The run's log (an earlier one removed if it has none) and its run file (``runs/<run-id>.nc``)."""
    log_path = out / "logs" / f"{task.run_id}.log"
    if outcome.log:
        log_path.write_text(outcome.log, encoding="utf-8")
    elif log_path.exists():
        log_path.unlink()
    write_run(outcome.result, run_file_path(out, task.run_id),
              {**file_attrs, "run_id": task.run_id, "inputs_hash": task.inputs_hash})


def _write_failed(exc: OSError | WriteError, task: RunTask, saved: int, total: int, lost: list[str],
                  out: Path) -> StudyWriteError:
    """The one line of a run file that could not be written: what is saved, what is not, how to go on."""
    reason = exc.reason if isinstance(exc, WriteError) else exc.strerror or exc
    named = ", ".join(lost[:3]) + (f" and {len(lost) - 3} more" if len(lost) > 3 else "")
    return StudyWriteError(f"cannot write the run {task.run_id} into {out}: {reason}; {saved} of {total} runs are "
                           f"saved in {out / 'runs'}; not saved: {named}; fix the folder and continue with "
                           f"--resume -o {out}")


def _interrupted(bar, computed: list[str], reused: list[str], total: int, out: Path):
    """Ctrl-C during the runs: the progress bar closed, StudyInterrupted with what is saved."""
    interrupts.acknowledge()
    if bar is not None:
        bar.close()
    raise StudyInterrupted(f"{len(computed) + len(reused)} of {total} runs are saved in "
                           f"{out / 'runs'}; continue with --resume -o {out}") from None


class ResultCache(dict):
    """Run results kept in memory after their run file is written, up to `max_bytes` of time series
    [bytes] (512 MiB: about 1800 runs of WLTC class 3b); the assembly reads the others from their files."""

    def __init__(self, max_bytes: int = 2**29) -> None:
        super().__init__()
        self.max_bytes = max_bytes
        self.bytes = 0

    def add(self, run_id: str, result: RunResult) -> None:
        size = int(result.timeseries.nbytes) if result.timeseries is not None else 0
        if self.bytes + size <= self.max_bytes:
            self[run_id] = result
            self.bytes += size


def _progress_bar(total: int, initial: int, name: str, stream, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, initial=initial, desc=name, unit="run", file=stream,
                mininterval=0.5, dynamic_ncols=True, postfix="failed=0",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} runs "
                           "[{elapsed}<{remaining}{postfix}]")


def _worker_died(task: RunTask, exc: BaseException) -> TaskOutcome:

    msg = one_line(f"not computed: {exc}" if isinstance(exc, SchedulerLost)
                   else f"worker failed: {type(exc).__name__}: {exc}")
    result = RunResult(task.label, task.cycle_label, task.scenario["name"], "failed", msg,
                       sweep=dict(task.sweep))
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return TaskOutcome(task.run_id, result, log_text(task, result, tb))
