"""Comparison tables are reductions of the results tree (thesis Tables 7.1-7.6 and 7.7-7.9)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from emsbench.results import RunResult, build_tree
from emsbench.results.tables import comparison_frame, ratios_markdown, scenarios_markdown, write_tables

STRATEGIES = ("ref", "ddp", "ecms")
CYCLES = ("nedc", "shc")
SCENARIOS = ("cs", "cd")


@pytest.fixture(scope="module")
def tree():
    rng = np.random.default_rng(7)
    runs = []
    for s in STRATEGIES:
        for c in CYCLES:
            for sc in SCENARIOS:
                for q in (26.82, 35.0):
                    soc0 = 0.5 if sc == "cs" else 0.9
                    m = {"fuel_g": float(rng.uniform(300, 700)),
                         "equivalent_fuel_g": float(rng.uniform(300, 700)),
                         "soc_initial": soc0, "soc_final": float(soc0 - rng.uniform(0, 0.3)),
                         "ice_starts": float(rng.integers(1, 20)),
                         "gear_shifts": float(rng.integers(10, 90)),
                         "erad_starts": float(rng.integers(0, 3)) if s != "ref" else 0.0,
                         "costate": float(rng.uniform(2, 3)) if s != "ref" else float("nan")}
                    if s == "ecms" and c == "shc" and sc == "cd" and q == 35.0:
                        m["erad_starts"] = 0.0  # 0/0 against the reference: undefined
                    runs.append(RunResult(s, c, sc, "ok", metrics=m,
                                          sweep={"vehicle.battery.capacity_ah": q}))
    return build_tree(runs, reference_strategy="ref",
                      attrs={"costate_reference": "ddp", "scenarios":
                             '{"cs": {"soc_initial": 0.5, "soc_final": 0.5}, '
                             '"cd": {"soc_initial": 0.9, "soc_final": 0.3}}'})


def test_ratios_are_the_trees_values_divided_by_the_reference(tree):
    root = tree.to_dataset()
    frame = comparison_frame(tree)
    assert len(frame) == 3 * 2 * 2 * 2
    assert list(frame.columns[:5]) == ["cycle", "scenario", "vehicle.battery.capacity_ah", "strategy",
                                       "status"]
    assert list(frame.strategy[:3]) == list(STRATEGIES)  # rows: the strategies of one cell together
    ref_rows = frame[frame.strategy == "ref"]
    assert (ref_rows.fuel_ratio == 1.0).all() and (ref_rows.ice_starts_ratio == 1.0).all()
    assert (ref_rows.delta_soc0_pct == 0.0).all()
    for _, row in frame.iterrows():
        at = {"cycle": row.cycle, "scenario": row.scenario,
              "vehicle.battery.capacity_ah": row["vehicle.battery.capacity_ah"]}
        mine = root.sel(strategy=row.strategy, **at)
        ref = root.sel(strategy="ref", **at)
        assert row.fuel_ratio == float(mine.fuel_g) / float(ref.fuel_g)
        assert row.gear_shifts_ratio == float(mine.gear_shifts) / float(ref.gear_shifts)
        assert row.delta_soc0_pct == pytest.approx(100 * (float(mine.soc_final) - float(ref.soc_final)))
        use = lambda d: 100 * (float(d.soc_initial) - float(d.soc_final))  # noqa: E731
        assert row.delta_soc_use_pct == pytest.approx(use(ref) - use(mine))
        ddp = root.sel(strategy="ddp", **at)
        if row.strategy != "ref":
            assert row.costate_ratio == float(mine.costate) / float(ddp.costate)
        else:
            assert np.isnan(row.costate_ratio)
    # a count the reference does not have: inf, or undefined when neither has one
    ecms = frame[frame.strategy == "ecms"]
    assert np.isinf(ecms.erad_starts_ratio[ecms.erad_starts > 0]).all()
    assert np.isnan(ecms.erad_starts_ratio[ecms.erad_starts == 0]).all()


def test_markdown_layouts(tree):
    text = ratios_markdown(tree)
    assert "### ddp relative to ref" in text and "### ecms relative to ref" in text
    assert "### ref relative" not in text
    assert "**cs** (SoC 0.5 → 0.5)" in text
    frame = comparison_frame(tree)
    row = frame[(frame.strategy == "ddp") & (frame.cycle == "shc") & (frame.scenario == "cd")].iloc[0]
    assert f"| shc | 26.82 | {row.fuel_ratio:.3f} | {row.equivalent_fuel_ratio:.3f} | " \
           f"{row.delta_soc0_pct:.3f} | {row.ice_starts_ratio:.2f} |" in text
    per_scenario = scenarios_markdown(tree)
    assert "λ relative to ddp" in per_scenario
    assert "| ref (reference) | 1.000 | - | 0.000 | ok |" in per_scenario
    assert "| ddp | " in per_scenario and "| 1.000 | " in per_scenario.split("| ddp | ")[1][:20]


def test_written_files(tree, tmp_path):
    md, csv = write_tables(tree, tmp_path, layout="both")
    text = md.read_text()
    assert "Tables 7.1-7.6" in text and "Tables 7.7-7.9" in text and "Absolute values" in text
    back = pd.read_csv(csv)
    pd.testing.assert_frame_equal(back[["fuel_ratio", "delta_soc_use_pct"]],
                                  comparison_frame(tree)[["fuel_ratio", "delta_soc_use_pct"]],
                                  check_exact=False, rtol=1e-12)
