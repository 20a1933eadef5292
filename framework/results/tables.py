"""Comparison tables of a results tree, in the layouts of the thesis.

Both are reductions of the root dataset of ``results.nc`` (docs/developer/design.md,
Results), so they can be rebuilt from the file alone:

``ratios`` (thesis Tables 7.1-7.6)
    One table per compared strategy, a block per scenario, rows cycle (x
    sweep point); columns the fuel ratio, Δξ0 [%] (final SoC minus the
    reference's, in percent: < 0 means the strategy used more electric
    energy), and the ratios of ICE starts, gear shifts and ERAD starts, all
    relative to the study's reference strategy.  An equivalent-fuel ratio
    (SoC-corrected, one equivalence factor for all) is added, since a fuel
    ratio alone favours whoever drains the battery more (thesis 8.1).
``scenarios`` (thesis Tables 7.7-7.9)
    A block per cycle x scenario (x sweep point), rows strategy; columns m_f
    relative to the reference, the costate λ relative to the
    ``costate_reference`` strategy, and the SoC-use difference
    Δξ_ref − Δξ [%] with Δξ = ξ0 − ξf.

``table.csv`` is the tidy table behind both: one row per strategy, cycle,
scenario and sweep point with the absolute values and every ratio.
A ratio whose reference is 0 is ``inf`` (or undefined, NaN, when both are 0).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from emsbench.results.compare import comparison_frame, root_dataset, sweep_dims
from emsbench.results.files import write_text

# ---------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------

def _num(value, fmt: str = "{:.3f}") -> str:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if np.isnan(v):
        return "-"
    if np.isinf(v):
        return "inf" if v > 0 else "-inf"
    return fmt.format(v)


def _coord(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):g}"
    return str(value)


def _md_table(headers: list[str], rows: list[list[str]], numeric: list[bool]) -> str:
    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join("---:" if n else "---" for n in numeric) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _scenario_title(ds: xr.Dataset, name: str) -> str:
    try:
        sc = json.loads(ds.attrs.get("scenarios", "{}")).get(name)
    except (TypeError, ValueError):
        sc = None
    if not sc:
        return f"**{name}**"
    return f"**{name}** (SoC {sc['soc_initial']:g} → {sc['soc_final']:g})"


def _sweep_columns(frame: pd.DataFrame, ds: xr.Dataset) -> list[str]:
    dims = sweep_dims(ds)
    extra = [c for c in ds.coords if c not in ds.dims and set(ds[c].dims) <= set(dims)]
    return dims + extra


def ratios_markdown(tree, reference: str | None = None) -> str:
    """Tables 7.1-7.6: each strategy relative to the reference, a block per scenario."""
    ds = root_dataset(tree)
    ref = reference or ds.attrs.get("reference_strategy")
    frame = comparison_frame(ds, ref)
    sweeps = _sweep_columns(frame, ds)
    others = [s for s in map(str, ds["strategy"].values) if s != ref]
    if not others:
        return f"Only the reference strategy {ref!r} was run: no ratios to show."
    headers = ["Drive cycle", *sweeps, "Fuel cons.", "Equiv. fuel", "Δξ0 [%]", "ICE starts",
               "Gear shifts", "ERAD starts", "status"]
    numeric = [False] + [True] * (len(headers) - 2) + [False]
    blocks = []
    for strat in others:
        blocks.append(f"### {strat} relative to {ref}")
        for scen in map(str, ds["scenario"].values):
            sub = frame[(frame["strategy"] == strat) & (frame["scenario"] == scen)]
            if sub.empty:
                continue
            rows = [[str(r["cycle"]), *(_coord(r[c]) for c in sweeps),
                     _num(r["fuel_ratio"]), _num(r["equivalent_fuel_ratio"]),
                     _num(r["delta_soc0_pct"]), _num(r["ice_starts_ratio"], "{:.2f}"),
                     _num(r["gear_shifts_ratio"], "{:.2f}"), _num(r["erad_starts_ratio"], "{:.2f}"),
                     str(r["status"])] for _, r in sub.iterrows()]
            blocks.append(_scenario_title(ds, scen) + "\n\n" + _md_table(headers, rows, numeric))
    return "\n\n".join(blocks)


def scenarios_markdown(tree, reference: str | None = None,
                       costate_reference: str | None = None) -> str:
    """Tables 7.7-7.9: per cycle and scenario, rows strategy with m_f, λ and the SoC-use difference."""
    ds = root_dataset(tree)
    ref = reference or ds.attrs.get("reference_strategy")
    cref = costate_reference or ds.attrs.get("costate_reference") or ref
    frame = comparison_frame(ds, ref, cref)
    sweeps = _sweep_columns(frame, ds)
    strategies = [ref] + [s for s in map(str, ds["strategy"].values) if s != ref]
    headers = ["Strategy", "m_f", "λ", "Δξ_ref − Δξ [%]", "status"]
    blocks = [f"m_f relative to {ref}, λ relative to {cref}; Δξ = ξ0 − ξf."]
    group_cols = ["cycle", "scenario", *sweeps]
    for keys, sub in frame.groupby(group_cols, sort=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        title = _scenario_title(ds, str(keys[1])) + f" on {keys[0]}"
        if sweeps:
            title += " (" + ", ".join(f"{c} = {_coord(v)}" for c, v in zip(sweeps, keys[2:])) + ")"
        rows = []
        for strat in strategies:
            if (sub["strategy"] == strat).sum() == 0:
                continue
            r = sub[sub["strategy"] == strat].iloc[0]
            name = f"{strat} (reference)" if strat == ref else strat
            rows.append([name, _num(r["fuel_ratio"]), _num(r["costate_ratio"]),
                         _num(r["delta_soc_use_pct"]), str(r["status"])])
        blocks.append(title + "\n\n" + _md_table(headers, rows, [False, True, True, True, False]))
    return "\n\n".join(blocks)


def absolute_markdown(tree) -> str:
    """Every run's absolute metrics (units in the header)."""
    ds = root_dataset(tree)
    frame = comparison_frame(ds)
    sweeps = _sweep_columns(frame, ds)
    cols = [("fuel_g", "fuel [g]", "{:.1f}"), ("fuel_l_per_100km", "fuel [L/100km]", "{:.2f}"),
            ("equivalent_fuel_g", "equiv. fuel [g]", "{:.1f}"), ("soc_initial", "SoC0 [-]", "{:.4f}"),
            ("soc_final", "SoCf [-]", "{:.4f}"), ("electric_energy_kwh", "E_batt [kWh]", "{:.3f}"),
            ("ice_starts", "ICE starts", "{:.0f}"), ("gear_shifts", "gear shifts", "{:.0f}"),
            ("erad_starts", "ERAD starts", "{:.0f}"), ("costate", "λ [-]", "{:.4f}"),
            ("solve_time_s", "solve [s]", "{:.2f}")]
    if "gap_to_optimum_pct" in frame:
        cols.insert(3, ("gap_to_optimum_pct", "gap to optimum [%]", "{:+.2f}"))
    headers = ["cycle", "scenario", *sweeps, "strategy", "status", *(c[1] for c in cols)]
    numeric = [False] * (4 + len(sweeps)) + [True] * len(cols)
    rows = [[str(r["cycle"]), str(r["scenario"]), *(_coord(r[c]) for c in sweeps),
             str(r["strategy"]), str(r["status"]), *(_num(r[k], f) for k, _, f in cols)]
            for _, r in frame.iterrows()]
    text = _md_table(headers, rows, numeric)
    notes = [f"- {r['strategy']} / {r['cycle']} / {r['scenario']}: {r['status']}: {r['message']}"
             for _, r in frame.iterrows() if r["status"] != "ok" and "message" in frame]
    return text + ("\n\n" + "\n".join(notes) if notes else "")


def gap_markdown(tree) -> str:
    """Distance of every strategy from the global optimum [%]: a block per scenario (and sweep point), cycles as columns."""
    ds = root_dataset(tree)
    if "gap_to_optimum_pct" not in ds:
        return ""
    frame = comparison_frame(ds)
    sweeps = _sweep_columns(frame, ds)
    cycles = [str(c) for c in ds["cycle"].values]
    optimum = str(ds.attrs.get("optimum_strategy", ""))
    strategies = [s for s in map(str, ds["strategy"].values) if s != optimum]
    priced = _priced_note(ds)
    blocks = [f"Equivalent fuel above the fuel of the global optimum ({optimum} on its SoC grid), in %; "
              "the last row is the optimum's fuel in g.  The optimum ends at or above the SoC target and gets "
              "no credit for a surplus (it keeps charge only where using it would not save fuel)."
              + (f"  {priced.capitalize()}." if priced else "")]
    for keys, sub in frame.groupby(["scenario", *sweeps], sort=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        present = [c for c in cycles if (sub["cycle"] == c).any()]
        title = _scenario_title(ds, str(keys[0]))
        if sweeps:
            title += " (" + ", ".join(f"{c} = {_coord(v)}" for c, v in zip(sweeps, keys[1:])) + ")"

        def cell(strat, cyc, col, fmt):
            hit = sub[(sub["strategy"] == strat) & (sub["cycle"] == cyc)]
            return _num(hit.iloc[0][col], fmt) if len(hit) else "-"

        rows = [[strat, *(cell(strat, c, "gap_to_optimum_pct", "{:+.2f}") for c in present)] for strat in strategies]
        rows.append([f"{optimum} fuel [g]", *(cell(optimum, c, "fuel_g", "{:.1f}")
                                                    for c in present)])
        blocks.append(title + "\n\n" + _md_table(["Strategy", *present], rows, [False] + [True] * len(present)))
    return "\n\n".join(blocks)


def tables_markdown(tree, layout: str = "ratios", costate_reference: str | None = None) -> str:
    """The whole ``table.md``: the chosen layout(s), then the absolute values."""
    ds = root_dataset(tree)
    name = ds.attrs.get("study_name") or ds.attrs.get("title") or "results"
    ref = ds.attrs.get("reference_strategy")
    parts = [f"# {name}", f"Reference strategy: {ref}. "
             f"Equivalent fuel uses one equivalence factor per cycle and scenario "
             f"(the reference's costate, else the vehicle's default)."]
    if layout in ("ratios", "both"):
        parts += ["## Relative to the reference (thesis Tables 7.1-7.6)", ratios_markdown(ds, ref)]
    if layout in ("scenarios", "both"):
        parts += ["## Per scenario (thesis Tables 7.7-7.9)",
                  scenarios_markdown(ds, ref, costate_reference)]
    if "gap_to_optimum_pct" in ds:
        parts += ["## Distance from the global optimum", gap_markdown(ds)]
    parts += ["## Absolute values", absolute_markdown(ds)]
    return "\n\n".join(parts) + "\n"


def write_tables(tree, out_dir: str | os.PathLike, layout: str = "ratios",
                 costate_reference: str | None = None, written: list[Path] | None = None) -> list[Path]:
    """Write ``table.md`` and ``table.csv`` into `out_dir`, each whole or not at all; returns their paths.

    Each path is also appended to `written` as soon as its file is in place.  A failure to write raises
    :class:`~emsbench.errors.WriteError` naming the file.
    """
    out = Path(out_dir)
    written = [] if written is None else written
    written.append(write_text(out / "table.md", tables_markdown(tree, layout, costate_reference), "table"))
    written.append(write_text(out / "table.csv", comparison_frame(tree, costate_reference=costate_reference)
                              .to_csv(index=False), "table"))
    return written[-2:]


# ---------------------------------------------------------------------------
# The command line's summary
# ---------------------------------------------------------------------------

#: rows of the summary printed after a study; the rest are in table.md / table.csv
SUMMARY_ROWS = 40


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 1] + "~"


def _priced_note(ds) -> str:
    """A note where the objective prices NOx or wear ("" otherwise): the optimum minimises that cost, not the fuel,
    so a strategy may burn less fuel than it (a negative gap) and pay more."""
    priced = [name for name in ("nox_cost", "wear_cost") if name in ds and np.any(np.nan_to_num(ds[name].values) > 0)]
    if not priced:
        return ""
    what = " and ".join({"nox_cost": "NOx", "wear_cost": "wear"}[n] for n in priced)
    return f"priced: the optimum minimises fuel plus priced {what} (total_cost); a gap below 0 can cost more"


def _warm_up_note(tree, optimum: str) -> str:
    """The table's note on a study with the engine's warm-up: whether its optimum planned with the engine's (or the
    catalyst's) temperature as a state (``temperature_points``, ``catalyst_state`` in its internals) or warm like
    the others."""
    for node in tree.subtree:
        ds = node.ds
        if node.path.startswith("/internals/") and "temperature_points" in ds and optimum in ds["strategy"].values:
            points = ds["temperature_points"].sel(strategy=optimum).values
            if np.any(np.nan_to_num(points) > 0):
                catalyst = "catalyst_state" in ds and np.any(
                    np.nan_to_num(ds["catalyst_state"].sel(strategy=optimum).values) > 0)
                part = "catalyst" if catalyst else "engine"
                return f"warm-up: {optimum} keeps the better of its plans with and without the {part}'s temperature"
    return "warm-up: all plan warm, the judge charges the cold engine: the gap is to the warm optimum"


def summary_table(tree, width: int = 100, max_rows: int = SUMMARY_ROWS) -> str:
    """The results at a glance, for the terminal: one row per cycle, scenario, sweep point and strategy.

    Columns: fuel [g], equivalent fuel [g], its ratio to the reference strategy, the gap to the global
    optimum [%] when the study has one, and the status.  Names are shortened (``~``, to 6 characters at
    the least) so that no line is longer than ``width``; after ``max_rows`` rows a line says how many more there are.
    """
    ds = root_dataset(tree)
    frame = comparison_frame(ds)
    ref = str(ds.attrs.get("reference_strategy") or frame["strategy"].iloc[0])
    sweeps = _sweep_columns(frame, ds)
    if len(sweeps) > 1:  # a zipped sweep: its values say more than the point's index
        sweeps = [c for c in sweeps if c != "sweep"]
    gap = "gap_to_optimum_pct" in frame and frame["gap_to_optimum_pct"].notna().any()
    headers = ["cycle", "scenario", *(["/".join(c.rsplit(".", 1)[-1] for c in sweeps)] if sweeps else []), "strategy", "fuel [g]", "eq. fuel [g]",
               "x ref", *(["gap [%]"] if gap else []), "status"]
    numeric = [False, False, *([False] if sweeps else []), False, True, True, True, *([True] if gap else []),
               False]
    rows, last = [], None
    for _, r in frame.head(max_rows).iterrows():
        point = "/".join(_coord(r[c]) for c in sweeps)
        key = (r["cycle"], r["scenario"], point)
        lead = ["", "", *([""] if sweeps else [])] if key == last else [str(k) for k in key[: 3 if sweeps else 2]]
        last = key
        rows.append([*lead, str(r["strategy"]), _num(r["fuel_g"], "{:.1f}"), _num(r["equivalent_fuel_g"], "{:.1f}"),
                     _num(r["equivalent_fuel_ratio"], "{:.3f}"),
                     *([_num(r["gap_to_optimum_pct"], "{:+.2f}")] if gap else []), str(r["status"])])
    # shorten the name columns, widest first, until the table fits
    names = [i for i in range(len(headers)) if not numeric[i] and headers[i] != "status"]  # cycle ... strategy

    def line_width() -> int:
        cols = [max(len(str(x[i])) for x in [headers, *rows]) for i in range(len(headers))]
        return sum(cols) + 2 * (len(cols) - 1)

    def room(i: int) -> int:  # how much a name column can still shrink
        return max(len(str(x[i])) for x in [headers, *rows]) - 6

    while line_width() > width:
        col = max(names, key=room)
        if room(col) <= 0:
            break
        w = max(len(str(x[col])) for x in [headers, *rows])
        for x in [headers, *rows]:
            x[col] = _clip(x[col], w - 1)
    from emsbench.text import format_table

    text = format_table(headers, rows, numeric)
    notes = [f"eq. fuel: SoC-corrected; x ref: equivalent fuel relative to the reference strategy, {ref}"]
    if gap:
        notes.append(f"gap: equivalent fuel above the global optimum's fuel, {ds.attrs.get('optimum_strategy', '')}")
        if "cold_fuel_g" in ds:  # a scenario's soak: the judge charges the cold engine
            notes.append(_warm_up_note(tree, str(ds.attrs.get("optimum_strategy", ""))))
        priced = _priced_note(ds)
        if priced:
            notes.append(priced)
    if sweeps:
        notes.append("sweep: " + " / ".join(sweeps))
    if len(frame) > max_rows:
        notes.append(f"... and {len(frame) - max_rows} more rows in table.csv")
    return text + "\n" + "\n".join(_clip(n, width) for n in notes)
