"""The report's provenance section: the vehicle, strategies, scenarios, inputs, files, hashes and versions.

Read from the attributes of ``results.nc`` alone (see :mod:`emsbench.results.report`).
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import xarray as xr
import yaml

from emsbench.results.html import code, details, grid_table, kv_table

MAX_LISTED_RUNS = 200


def _json_attr(attrs: dict, key: str, default: Any) -> Any:
    try:
        return json.loads(attrs.get(key) or "null") or default
    except (TypeError, ValueError):
        return default


def _data_files(node: Any, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted key, file) of every ``file:`` entry of the vehicle parameters (its maps and tables)."""
    out: list[tuple[str, str]] = []
    if isinstance(node, dict):
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if k == "file" and isinstance(v, str):
                out.append((prefix, v))
            else:
                out += _data_files(v, key)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _data_files(v, f"{prefix}[{i}]")
    return out


def _cycle_text(spec: Any) -> str:
    """A study cycle's spec (``{parts, repeat, grade_pct}`` or ``{path}``) in the route grammar's words."""
    if not isinstance(spec, dict):
        return code(spec)
    text = code(spec["path"]) if spec.get("path") else code("+".join(map(str, spec.get("parts") or [])) or "?")
    if (spec.get("repeat") or 1) > 1:
        text += f", driven {int(spec['repeat'])} times"
    if spec.get("grade_pct") is not None:
        text += f", grade {float(spec['grade_pct']):g} %"
    return text


def provenance_html(ds: xr.Dataset, source: str | None) -> str:
    """The provenance section of the report: vehicle, strategies, scenarios, inputs, files and versions."""
    a = ds.attrs
    versions = _json_attr(a, "versions", {})
    parts = _vehicle_html(a) + _strategies_html(a, versions) + _scenarios_html(a) + _inputs_html(a)
    return "\n".join(parts + _files_html(a, source, versions))


def _vehicle_html(a: dict) -> list[str]:
    e = html.escape
    parts: list[str] = []
    try:
        params = yaml.safe_load(a.get("vehicle_parameters") or "") or {}
    except yaml.YAMLError:
        params = {}
    spec = _json_attr(a, "vehicle_spec", {})
    vsrc = str(a.get("vehicle_source", ""))
    rows = [("name", e(str(a.get("vehicle_name", "")))), ("topology", e(str(a.get("vehicle_topology", "")) or "-")),
            ("file", code(vsrc) if vsrc else "-")]
    if isinstance(params, dict) and params.get("description"):
        rows.append(("description", e(" ".join(str(params["description"]).split()))))
    if spec.get("overrides"):
        rows.append(("overrides", "<br>".join(f"{code(k)} = {code(v)}" for k, v in spec["overrides"].items())))
    if "battery_capacity_ah" in a:
        rows.append(("battery capacity", f"{float(a['battery_capacity_ah']):g} Ah"))
    files = _data_files(params)
    if files:
        rows.append(("data files", "<br>".join(f"{e(k)}: {code(f)}" for k, f in files)))
    if vsrc and (Path(vsrc).parent / "PROVENANCE.md").is_file():
        where = code(Path(vsrc).parent / "PROVENANCE.md")
        text = f"status (VERIFIED, DERIVED, ESTIMATE) and source of every value: {where}, and the file's comments"
        rows.append(("sources", text))
    parts += ["<h3>Vehicle</h3>", kv_table(rows)]
    if a.get("vehicle_parameters"):
        parts.append(details("vehicle parameters (as used)", str(a["vehicle_parameters"])))
    return parts


def _strategies_html(a: dict, versions: dict) -> list[str]:
    e = html.escape
    strategies = _json_attr(a, "strategy_options", {})
    plugins = versions.get("strategies", {}) if isinstance(versions, dict) else {}
    srows = []
    for label, s in strategies.items():
        plugin = plugins.get(label, {})
        dist = " ".join(str(x) for x in (plugin.get("distribution"), plugin.get("version")) if x) or "-"
        opts = s.get("options") or {}
        shown = "<br>".join(f"{code(k)} = {code(json.dumps(v, default=str))}" for k, v in opts.items()) or "defaults"
        srows.append([e(label), code(s.get("strategy", label)), e(dist), shown])
    if not srows:
        return []
    return ["<h3>Strategies</h3>",
            grid_table(["Label", "Strategy", "Plugin distribution", "Options"], srows, [False] * 4, "prov-table")]


def _scenarios_html(a: dict) -> list[str]:
    e = html.escape
    scen = _json_attr(a, "scenarios", {})
    if not scen:
        return []

    def f(x: Any) -> str:
        return "-" if x is None else f"{float(x):g}"
    rows_s = [[e(n), f(s.get("soc_initial")), f(s.get("soc_final")),
               f"{f(s.get('soc_min'))} to {f(s.get('soc_max'))}", "yes" if s.get("match_reference") else "no",
               e(", ".join(s.get("cycles") or []) or "all")]
              for n, s in scen.items()]
    return ["<h3>Scenarios</h3>",
            grid_table(["Scenario", "SoC initial", "SoC target", "SoC window", "matches the reference",
                        "cycles"], rows_s, [False, True, True, True, False, False], "prov-table")]


def _inputs_html(a: dict) -> list[str]:
    e = html.escape
    rows = [("time step", f"{float(a.get('dt_s', float('nan'))):g} s")]
    cycles = _json_attr(a, "cycles", {})
    if cycles:
        rows.append(("cycles", "<br>".join(f"{e(k)}: {_cycle_text(v)}" for k, v in cycles.items())))
    elif a.get("cycle_source"):
        rows.append(("cycle source", code(a["cycle_source"])))
    sweeps = _json_attr(a, "sweeps", {})
    if sweeps.get("parameters"):
        rows.append(("sweeps", f"mode {e(str(sweeps.get('mode')))}: " + "<br>".join(
            f"{code(k)}: {e(', '.join(map(str, v)))}" for k, v in sweeps["parameters"].items())))
    return ["<h3>Inputs</h3>", kv_table(rows)]


def _files_html(a: dict, source: str | None, versions: dict) -> list[str]:
    e = html.escape
    rows = []
    if source:
        rows.append(("results file", code(source)))
    if a.get("study_file"):
        rows.append(("study file", code(a["study_file"])))
    if a.get("study_sha256"):
        rows.append(("study file SHA-256", code(a["study_sha256"])))
    hashes = _json_attr(a, "inputs_hashes", {})
    if a.get("inputs_sha256"):
        what = (f"{code(a['inputs_sha256'])} (of the {len(hashes)} runs' inputs hashes: strategy and options, "
                "cycle, scenario, vehicle, Δt, versions)")
        rows.append(("inputs SHA-256", what))
    if versions:
        vers = {k: v for k, v in versions.items() if k != "strategies"}
        rows.append(("versions", "<br>".join(f"{e(k)} {e(str(v))}" for k, v in vers.items())))
    else:
        rows.append(("versions", f"emsbench {e(str(a.get('emsbench_version', '')))}"))
    parts = ["<h3>Files, hashes and versions</h3>", kv_table(rows)]
    if hashes:
        listed = sorted(hashes.items())[:MAX_LISTED_RUNS]
        more = f"\n... and {len(hashes) - len(listed)} more" if len(hashes) > len(listed) else ""
        parts.append(details(f"inputs hash of each run ({len(hashes)})",
                             "\n".join(f"{h}  {r}" for r, h in listed) + more))
    if a.get("study_yaml"):
        parts.append(details("study file (as run)", str(a["study_yaml"])))
    return parts
