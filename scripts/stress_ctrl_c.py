"""Ctrl-C at uniformly random moments of a whole study's life, many times over: the stress test of issue 24.

Not part of the test suite (it takes long).  It runs a study twice without interruption and times the quicker run,
then, in each trial, starts the same study in a fresh folder (the real command line, a subprocess),
sends SIGINT after a delay drawn uniformly between 0 and a little more than that time (so that the
start, the runs, the assembly, the tables, the figures, the report and the interpreter's exit all get
their share), and records the outcome: the exit code, whether stderr holds a traceback, whether the
stderr holds exactly one line besides the study's first one (for 130), whether a temporary file was
left.  Then it runs ``--resume`` on that folder and checks that it exits 0, that no run file saved before
was written again, and that the numbers of results.nc equal the uninterrupted run's, bit for bit.

Run from the repository (``nice`` leaves the machine to others)::

    nice python scripts/stress_ctrl_c.py --trials 200
    nice python scripts/stress_ctrl_c.py --study studies/quickstart.yaml --trials 20 --json counts.json
    nice python scripts/stress_ctrl_c.py --max-minutes 20      # as many trials as fit, then the counts

The exit code is 0 when every trial ended in 130 with one line or in 0, without a traceback, and every
resume gave the uninterrupted run's numbers; else 1.
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

#: The default study: 2 strategies x 2 cycles x 2 scenarios, with figures and the report (about 15 s here).
STUDY = """
name: stress
strategies: [baseline_cdcs, aecms]
cycles: [jp1015_dpm, nedc]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
  cd: {soc_initial: 0.8, soc_final: 0.3}
outputs: {tables: true, plots: true, timeseries: true, report: true}
"""
#: root variables compared with the uninterrupted run (every number but the wall-clock ones)
TIMING = {"solve_time_s"}
#: the delay's upper end, as a multiple of the uninterrupted study's time (beyond it: the process has ended)
OVERSHOOT = 1.1


def _command(study: Path, out: Path, workers: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "emsbench", "run", str(study), "--no-progress", "--workers", str(workers),
            "-o", str(out), *extra]


def _numbers(results: Path) -> dict[str, np.ndarray]:
    with xr.open_datatree(results) as tree:
        root = tree.to_dataset()
        return {name: root[name].values.copy() for name in root.data_vars if name not in TIMING}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(
        np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)


def _run_files(out: Path) -> dict[str, int]:
    return {f.name: f.stat().st_mtime_ns for f in (out / "runs").glob("*.nc")}


def _other_lines(err: str, study_name: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(f"{study_name}: ")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=200, help="interrupted studies (default 200)")
    parser.add_argument("--study", type=Path, help="study file (default: a small study of 8 runs with figures)")
    parser.add_argument("--workers", type=int, default=2, help="local workers of the study (default 2)")
    parser.add_argument("--seed", type=int, default=24, help="seed of the random moments (default 24)")
    parser.add_argument("--json", type=Path, help="also write the counts and every trial's record here")
    parser.add_argument("--keep", action="store_true", help="keep the folder of each trial that went wrong")
    parser.add_argument("--max-minutes", type=float, help="start no trial after this many minutes; the counts "
                                                          "are of the trials done")
    args = parser.parse_args(argv)

    work = Path(tempfile.mkdtemp(prefix="emsbench-stress-"))
    study = args.study.resolve() if args.study else work / "stress.yaml"
    if not args.study:
        study.write_text(STUDY)
    name = "stress" if not args.study else _study_name(study)

    started = time.monotonic()
    lives_s = []
    for copy in ("reference", "reference-2"):  # the first may fill caches: the second is the life to cover
        begun = time.monotonic()
        ref = subprocess.run(_command(study, work / copy, args.workers), capture_output=True, text=True)
        lives_s.append(time.monotonic() - begun)
        if ref.returncode != 0:
            print(f"the uninterrupted study failed (exit {ref.returncode}):\n{ref.stderr}", file=sys.stderr)
            return 1
    expected = _numbers(work / "reference" / "results.nc")
    if not _same(expected, _numbers(work / "reference-2" / "results.nc")):
        print("two uninterrupted runs of the study gave different numbers", file=sys.stderr)
        return 1
    life_s = min(lives_s)
    n_runs = len(_run_files(work / "reference"))
    print(f"uninterrupted: {lives_s[0]:.1f} s, then {lives_s[1]:.1f} s, {n_runs} runs; "
          f"SIGINT after U(0, {OVERSHOOT * life_s:.1f} s)", flush=True)

    rng = random.Random(args.seed)
    counts: collections.Counter[str] = collections.Counter()
    records = []
    done = 0
    for trial in range(1, args.trials + 1):
        if args.max_minutes is not None and time.monotonic() - started > 60 * args.max_minutes:
            print(f"time is up after {trial - 1} trials (--max-minutes {args.max_minutes:g})", flush=True)
            break
        done = trial
        out = work / f"trial-{trial}"
        delay_s = rng.uniform(0.0, OVERSHOOT * life_s)
        proc = subprocess.Popen(_command(study, out, args.workers), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(delay_s)
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            err += "\n(killed: no end within 600 s of the SIGINT)"
        lines = _other_lines(err, name)
        traceback = "Traceback" in err or "Exception ignored" in err
        one_line = (proc.returncode == 130 and len(lines) == 1 and lines[0].startswith("emsbench: interrupted")
                    or proc.returncode == 0 and not lines)
        leftovers = sorted(str(p.relative_to(out)) for p in out.rglob("*.tmp")) if out.exists() else []
        saved = _run_files(out) if (out / "runs").is_dir() else {}

        resume = subprocess.run(_command(study, out, args.workers, "--resume"), capture_output=True, text=True)
        rewritten = [f for f, mtime in saved.items() if _run_files(out).get(f) != mtime]
        same = resume.returncode == 0 and _same(expected, _numbers(out / "results.nc"))

        record = {"trial": trial, "delay_s": round(delay_s, 3), "exit": proc.returncode, "traceback": traceback,
                  "one_line": one_line, "stderr_lines": lines, "tmp_left": leftovers, "runs_saved": len(saved),
                  "resume_exit": resume.returncode, "resume_rewrote_saved_runs": len(rewritten),
                  "resume_same_numbers": same}
        records.append(record)
        counts[f"exit {proc.returncode}"] += 1
        counts["traceback on stderr" if traceback else "no traceback"] += 1
        counts["one line (or none at 0)" if one_line else "not one line"] += 1
        counts["resume: same numbers" if same else "resume: DIFFERENT or failed"] += 1
        if rewritten:
            counts["resume: rewrote a saved run file"] += 1
        if leftovers:
            counts["temporary file left"] += 1
        good = proc.returncode in (0, 130) and not traceback and one_line and same and not rewritten
        if not good:
            counts["bad trials"] += 1
            print(f"trial {trial}: BAD {json.dumps(record)}\n{err}\n{resume.stderr}", flush=True)
        if good or not args.keep:
            shutil.rmtree(out, ignore_errors=True)
        last = lines[-1] if lines else ""
        print(f"trial {trial}/{args.trials}: SIGINT at {delay_s:5.2f} s -> exit {proc.returncode}, "
              f"{len(saved)} runs saved, resume {'ok' if same else 'FAILED'}  {last[:110]}", flush=True)

    print(f"\ncounts over {done} trials:")
    for key, value in sorted(counts.items()):
        print(f"  {key}: {value}")
    if args.json:
        args.json.write_text(json.dumps({"life_s": life_s, "trials_done": done, "counts": counts,
                                         "trials": records}, indent=1))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if not counts["bad trials"] else 1


def _study_name(path: Path) -> str:
    import yaml

    return str((yaml.safe_load(path.read_text()) or {}).get("name") or path.stem)


if __name__ == "__main__":
    sys.exit(main())
