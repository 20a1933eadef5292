"""A study's cycles checked: names, routes and files resolved, their sizes at the study's time step.

Part of :mod:`emsbench.study.validation`: a cycle entry is resolved by the rule that later loads it
(:func:`emsbench.resolve.cycle_file` from the study's folder), every problem collected with its dotted key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from emsbench.cycles.resample import check_interval_count
from emsbench.cycles.route import route_item
from emsbench.errors import InputError
from emsbench.inputs import results_group_problem
from emsbench.resolve import cycle_file, resolve_cycle
from emsbench.study.plan import CycleEntry, sha256_file
from emsbench.study.schema import CycleSpec, ErrorCollector, StudySpec


def check_cycles(spec: StudySpec, base_dir: Path, regs, out: ErrorCollector,
                  file_hashes: dict[str, str], intervals: dict[str, int]) -> list[CycleEntry]:
    """The cycle entries with unique labels; the files they read are hashed into `file_hashes`, their
    interval counts at the study's time step go into `intervals`."""
    cycles: list[CycleEntry] = []
    loaded: dict[str, Any] = {}
    for i, c in enumerate(spec.cycles):
        key = f"cycles[{i}]"
        entry = _check_cycle(c, key, base_dir, regs, out)
        if entry is None or not _check_cycle_data(entry, key, float(spec.dt_s), loaded, out, intervals):
            continue
        for f in entry.files:
            digest = sha256_file(f)
            if digest:
                file_hashes[f] = digest
        if any(e.label == entry.label for e in cycles):
            out.add(f"{key}.name" if c.name else key,
                    f"cycle label {entry.label!r} is used twice; give one of them a 'name'")
            continue
        cycles.append(entry)

    return cycles


def _check_cycle_data(entry: CycleEntry, key: str, dt_s: float, loaded: dict[str, Any], out: ErrorCollector,
                      intervals: dict[str, int]) -> bool:
    """Read every part of a cycle entry (as ``run`` will) and check its size at the study's time step.

    The route's duration is added up from its parts, so ``nedc*10000`` is
    refused by its interval count without building it.
    """
    duration = 0.0
    for part in entry.parts:
        name, k = route_item(part)
        if name not in loaded:
            try:
                loaded[name] = resolve_cycle(name)
            except InputError as exc:
                out.add(key, str(exc))
                return False
        cyc = loaded[name]
        step = float(cyc.time_s[-1] - cyc.time_s[-2])
        duration += k * (float(cyc.duration_s) + step)
    duration = duration * entry.repeat - step  # the parts follow each other one sampling step apart
    try:
        intervals[entry.label] = check_interval_count(duration, dt_s, entry.label)
    except InputError as exc:
        out.add(key, exc.message)
        return False
    return True


def _check_cycle(c: CycleSpec, key: str, base_dir: Path, regs, out: ErrorCollector) -> CycleEntry | None:
    """Resolve the parts of a cycle entry without loading registered cycles."""
    n_before = len(out.errors)
    if c.path is not None:
        raw_parts: list[tuple[str, str]] = [(c.path, f"{key}.path")]
        is_path = True
    elif isinstance(c.route, list):
        raw_parts = [(p, f"{key}.route[{j}]") for j, p in enumerate(c.route)]
        is_path = False
    else:
        route_key = f"{key}.route" if f"{key}.route" in out.lines else key
        raw_parts = [(p, route_key) for p in re.sub(r"\s+", "", c.route or "").split("+")]
        is_path = False
    parts: list[str] = []
    files: list[str] = []
    label_parts: list[str] = []
    for text, pkey in raw_parts:
        text = text.strip()
        if is_path:
            name, k_txt = text, None
        else:
            try:
                name, k = route_item(text)
            except InputError as exc:
                out.add(pkey, f"route part {exc.message}" if "malformed" in exc.message else exc.message)
                continue
            k_txt = str(k) if "*" in text else None
        candidate = base_dir / name if is_path else cycle_file(name, base_dir)
        if candidate is not None:
            full = candidate.resolve()
            if not full.is_file():
                out.add(pkey, f"cycle file not found: {full}")
                continue
            if "+" in str(full) or "*" in str(full):
                out.add(pkey, "a cycle file's path must not contain '+' or '*'")
                continue
            files.append(str(full))
            parts.append(str(full) + (f"*{k_txt}" if k_txt else ""))
            label_parts.append(full.stem + (f"*{k_txt}" if k_txt else ""))
        elif name in regs.cycles:
            parts.append(text)
            label_parts.append(text)
        else:
            out.add(pkey, f"unknown cycle {name!r}; known cycles: {', '.join(regs.cycles.names())} "
                          "(or a CSV or GPX file)")
    if len(out.errors) > n_before:
        return None
    label = c.name
    if label is None:
        label = "+".join(label_parts)
        if c.repeat > 1:  # a NetCDF group name may not start with '('
            label = f"{c.repeat}*({label})" if ("+" in label or "*" in label) else f"{label}*{c.repeat}"
        if c.grade_pct is not None:
            label += f"@{float(c.grade_pct):g}%"
    problem = results_group_problem(label, what="cycle label", fix="give the entry a 'name'")
    if problem is not None:
        out.add(f"{key}.name" if c.name else key, problem)
        return None
    return CycleEntry(label, tuple(parts), int(c.repeat),
                      None if c.grade_pct is None else float(c.grade_pct), tuple(files))
