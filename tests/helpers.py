"""Helpers shared by the tests (imported as a module, not from conftest)."""

from __future__ import annotations

from pathlib import Path


def make_problem(vehicle, cycle_name="nedc", soc0=0.5, socf=None, dt=1.0, **window):
    from emsbench.cycles import load_builtin_cycle, resample
    from emsbench.problem import Problem, Scenario
    cyc = load_builtin_cycle(cycle_name)
    return Problem(resample(cyc, dt), vehicle, Scenario(soc0, soc0 if socf is None else socf, **window))


def cycle_piece(name: str, seconds: float):
    """The first ``seconds`` of a built-in cycle, ending at standstill (a short route for fast episodes)."""
    from emsbench.cycles import Cycle, load_builtin_cycle

    c = load_builtin_cycle(name)
    keep = c.time_s <= seconds
    speed = c.speed_mps[keep].copy()
    speed[-1] = 0.0
    return Cycle(f"{name}_{seconds:g}s", c.time_s[keep], speed, source=f"{c.source} (first {seconds:g} s)")


#: The repository's root (README.md, docs/, studies/) and the example third-party distribution.
REPO_ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_PLUGIN = Path(__file__).resolve().parent / "example_plugin"


#: positions a random topology is drawn from: the machine upstream of the gearbox, the one downstream
UPSTREAM_CHOICES = (None, "p0", "p1", "p2", "p2+k0")
DOWNSTREAM_CHOICES = (None, "p3", "p3+clutch", "p4", "p4 fixed")


def topology_vehicle(upstream: str | None, downstream: str | None):
    """spa_t8's components in another topology: its CISG at `upstream`, its ERAD at `downstream`."""
    from emsbench.vehicle import builtin_vehicle_path, read_vehicle_tree, vehicle_from_tree
    path = builtin_vehicle_path("spa_t8")
    tree, _ = read_vehicle_tree(path)
    isg, rear = tree.pop("isg"), tree.pop("rear")
    tree["name"] = f"spa_t8 as {upstream}/{downstream}"
    if upstream == "p0":
        isg.pop("ratio")
        tree["p0"] = {**isg, "pulley_ratio": 1.6, "belt_efficiency": 0.95, "max_speed_rpm": 10700}
    elif upstream in ("p1", "p2", "p2+k0"):
        tree[upstream[:2]] = isg
        tree["k0_clutch"] = upstream == "p2+k0"
    if downstream in ("p4", "p4 fixed"):
        tree["p4"] = {**rear, "decouplable": downstream == "p4"}
    elif downstream in ("p3", "p3+clutch"):
        ratio = rear.pop("reduction_ratio") / tree["gearbox"]["final_drive_ratio"]
        eff = rear.pop("reduction_efficiency")
        rear.pop("reduction_inertia_kgm2")
        tree["p3"] = {**rear, "ratio": ratio, "efficiency": eff, "decouplable": downstream == "p3+clutch"}
    return vehicle_from_tree(tree, path.parent, source=tree["name"])


def exhaustive(problem, table):
    """Every feasible (mode, candidate) sequence: (final SoC, fuel [g], modes, candidates) arrays.

    Expands every sequence with the evaluator's interval battery model (transition power inside the
    current), keeps those inside the battery limits and the SoC window.  With a battery price the fuel
    includes the wear's (global_dp's stage cost: the judge's rule at each interval's charge).
    """
    import numpy as np

    from emsbench.optimal.extended import _transition_kinds, transition_battery
    from emsbench.optimal.global_dp import exact_candidates, interval_charge_as, wear_cost, wear_fuel_g
    from emsbench.vehicle import components as comp
    p = problem
    veh = p.vehicle
    bat = veh.battery
    dt = p.dt_s
    kind = _transition_kinds(p)
    e_ice = veh.transitions.ice_start_energy_j
    p_batt_all, fuel_gps, feasible = exact_candidates(p, table)  # the evaluator's operating_point
    wear = wear_cost(p)
    soc = np.array([p.scenario.soc_initial])
    prev = np.array([p.initial_mode])
    fuel = np.zeros(1)
    hist_m = np.zeros((1, 0), dtype=np.int64)
    hist_k = np.zeros((1, 0), dtype=np.int64)
    for i in range(p.n_intervals):
        mi, ki = np.nonzero(feasible[i])
        pb = p_batt_all[i, mi, ki][None, :]
        kd = kind[prev[:, None], mi[None, :]]
        extra, e_sync, tsy = transition_battery(p, i, kd)
        lo, hi = comp.battery_power_limits_w(bat, soc)
        adm = (pb >= lo[:, None]) & (pb <= hi[:, None] - e_ice / dt)
        charge, ok = interval_charge_as(bat, np.where(adm, pb, 0.0), extra, e_sync, tsy, dt, soc[:, None])
        s_next = soc[:, None] - charge / bat.capacity_as
        ok &= adm & (s_next >= p.soc_min) & (s_next <= p.soc_max)
        f_next = fuel[:, None] + fuel_gps[i, mi, ki][None, :] * dt + p.transition_fuel_g[i, prev[:, None], mi]
        if wear.weight_g_per_pct > 0.0:
            f_next = f_next + wear_fuel_g(wear, charge, dt)
        r, c = np.nonzero(ok)
        soc, fuel, prev = s_next[r, c], f_next[r, c], mi[c]
        hist_m = np.column_stack([hist_m[r], mi[c]])
        hist_k = np.column_stack([hist_k[r], ki[c]])
    return soc, fuel, hist_m, hist_k


def random_feasible_decisions(problem, table, seed: int, among=None):
    """A random mode and power-split candidate per interval among the feasible ones of ``table`` (or those of the
    (N, M, K) mask ``among``)."""
    import numpy as np

    from emsbench.strategy import Decisions
    rng = np.random.default_rng(seed)
    dec = Decisions.zeros(problem.n_intervals, problem.initial_mode)
    allowed = table.feasible if among is None else among
    for i in range(problem.n_intervals):
        modes, ks = np.nonzero(allowed[i])
        j = int(rng.integers(modes.size))
        m, k = int(modes[j]), int(ks[j])
        dec.mode[i] = m
        dec.t_ice_nm[i], dec.t_isg_nm[i], dec.t_erad_nm[i] = (table.t_ice_nm[i, m, k], table.t_isg_nm[i, m, k],
                                                              table.t_erad_nm[i, m, k])
    return dec


def assert_rest_to_rest_closes(problem, dec, stored_j: float) -> dict:
    """The judge on ``dec``: no mechanical violation (the battery's limits and the SoC window may be broken by a
    random sequence), the ledger closes, from rest to rest the kinetic energy booked is ``stored_j`` (what the
    last mode's shafts keep), no mode change creates energy. Returns the ledger."""
    from emsbench.model.evaluator import evaluate
    ev = evaluate(problem, dec)
    mech = [v for v in ev.violations if "battery" not in v.constraint and "SoC" not in v.constraint]
    assert not mech, mech[:3]
    led = ev.ledger
    scale = max(led["fuel_j"] + abs(led["battery_chemical_j"]), 1e3)
    assert abs(led["residual_j"]) <= 1e-6 * scale
    assert float(problem.grid.speed_end_mps[-1]) == 0.0
    assert abs(led["kinetic_total_j"] - stored_j) <= 1e-7 * scale
    assert led["loss_transition_j"] >= -1e-9 * scale
    return led


def narrow_window_optimum(cycle, vehicle):
    """``(problem, fuel [g])``: global_dp's optimum of ``cycle`` charge sustaining at 0.5 in a narrow window on a
    fine grid (4e-7 SoC per step: the grid's interpolation blurs the optimum by a few milligrams at most;
    measured against 20001 points on 40 random routes, by at most 0.005 g), judged ok."""
    from emsbench.cycles import resample
    from emsbench.model.evaluator import evaluate
    from emsbench.problem import Problem, Scenario
    from emsbench.resolve import make_strategy
    problem = Problem(resample(cycle, 1.0), vehicle, Scenario(0.5, 0.5, soc_min=0.498, soc_max=0.502))
    ev = evaluate(problem, make_strategy("global_dp", {"soc_points": 10001, "refine": 0}).solve(problem))
    assert ev.ok, ev.message
    return problem, ev.metrics["fuel_g"]


def vehicle_with_wear(name: str, cells_in_parallel: int, temperature_c: float = 25.0):
    """A shipped vehicle with Wang et al.'s wear model on its pack (``battery.wear``)."""
    import yaml

    from emsbench.vehicle.loader import builtin_vehicle_path, vehicle_from_tree
    path = Path(builtin_vehicle_path(name))
    tree = yaml.safe_load(path.read_text())
    tree["battery"]["wear"] = {"model": "wang2011", "cells_in_parallel": cells_in_parallel,
                               "temperature_c": temperature_c}
    return vehicle_from_tree(tree, path.parent, source=f"{name} with wear")


def without_cell_temperature(name: str = "prius_hev"):
    """A shipped vehicle without its ``battery.thermal`` section: the engine's warm-up alone, for the tests of the
    optimisers' engine temperature (the cells' model holds -10 to 50 degC, which drawn soaks leave, and from
    -7 degC its cold pack cannot carry FTP-75's hardest accelerations)."""
    import yaml

    from emsbench.vehicle.loader import builtin_vehicle_path, vehicle_from_tree

    path = Path(builtin_vehicle_path(name))
    tree = yaml.safe_load(path.read_text())
    tree["battery"].pop("thermal")
    return vehicle_from_tree(tree, path.parent, source=f"{name} without battery.thermal")


def refusal_of_edited_vehicle(tmp_path, name: str, edit) -> tuple[Path, str]:
    """A shipped vehicle's file with ``edit(tree)`` applied, written to ``tmp_path`` beside its maps (``'.nan'``
    written as YAML's NaN) and loaded: (the file, the message of the InputError it must raise)."""
    import pytest
    import yaml

    import emsbench
    from emsbench.vehicle.loader import builtin_vehicle_path, load_vehicle

    data = Path(builtin_vehicle_path(name)).parent
    tree = yaml.safe_load((data / f"{name}.yaml").read_text())
    edit(tree)
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(tree, sort_keys=False).replace("'.nan'", ".nan"))
    (tmp_path / "maps").symlink_to(data / "maps")
    with pytest.raises(emsbench.InputError) as exc:
        load_vehicle(path)
    return path, str(exc.value)
