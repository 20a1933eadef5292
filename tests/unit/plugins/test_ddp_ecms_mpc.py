"""ddp_ecms_mpc: the receding horizon on exact and imperfect previews, judged on the route driven."""

from __future__ import annotations

import textwrap

import matplotlib.image
import numpy as np
import pytest

from emsbench.cycles import load_builtin_cycle, resample
from emsbench.cycles.preview import preview_grid, smooth_noise
from emsbench.executors import SerialExecutor
from emsbench.model.evaluator import evaluate
from emsbench.plugins.ddp_ecms import DdpEcms
from emsbench.plugins.ddp_ecms_mpc import DdpEcmsMpc
from emsbench.problem import Problem, Scenario
from emsbench.results import open_results
from emsbench.study import load_study, run_study
from emsbench.vehicle import load_builtin_vehicle


def _extra_urban(vehicle: str = "spa_t8", soc_initial: float = 0.5, soc_final: float = 0.5,
                 stop: int = 1180) -> Problem:
    """NEDC's extra-urban part (400 s, standstill to standstill, as in the contract suite), or its start."""
    grid = resample(load_builtin_cycle("nedc"), 1.0)
    full = Problem(grid, load_builtin_vehicle(vehicle), Scenario(soc_initial, soc_final))
    return full.segment(780, stop, soc_initial, soc_final)


@pytest.fixture(scope="module")
def extra_urban():
    return _extra_urban()


def test_a_horizon_over_the_whole_route_with_exact_preview_matches_ddp_ecms(extra_urban):
    """The first re-plan is ddp_ecms itself; the later ones re-solve the rest from the SoC reached.

    They differ from it only through the battery's planning SoC (the mean of each horizon's own
    initial and final SoC) and each horizon's costate search to 0.1 % SoC, so the SoC-corrected fuel
    agrees to 0.5 % (measured: +0.0001 % with re-plans every 40 s, +0.25 % every 10 s) and the final
    SoC to the search's tolerance.
    """
    p = extra_urban
    ref = DdpEcms().solve(p)
    lam = float(np.atleast_1d(ref.costate)[0])
    mpc = DdpEcmsMpc(horizon_s=p.n_intervals * p.dt_s, replan_s=40).solve(p)
    a, b = evaluate(p, ref, equivalence_factor=lam), evaluate(p, mpc, equivalence_factor=lam)
    assert a.status == b.status == "ok"
    rel = b.metrics["equivalent_fuel_g"] / a.metrics["equivalent_fuel_g"] - 1
    assert -0.005 < rel < 0.005, rel
    assert abs(b.metrics["soc_final"] - 0.5) <= 1e-3
    # the first re-plan saw the whole route: its first 40 s are ddp_ecms's decisions
    np.testing.assert_array_equal(mpc.mode[:40], ref.mode[:40])
    assert mpc.info["replans"] == 10 and mpc.info["replans_resplit"] == 0


def test_the_last_horizon_lands_on_the_final_target_and_the_others_on_the_distance_reference():
    p = _extra_urban("spa_t8", 0.6, 0.45)
    dec = DdpEcmsMpc(horizon_s=120, replan_s=20).solve(p)
    ev = evaluate(p, dec)
    assert ev.status == "ok", ev.message
    assert abs(ev.metrics["soc_final"] - 0.45) <= 1e-3
    start = np.asarray(dec.info["replan_start_s"]) - p.grid.time_s[0]
    targets = np.asarray(dec.info["replan_target_soc"])
    dist = np.concatenate(([0.0], np.cumsum(p.grid.speed_mps)))  # dt = 1 s
    end = np.minimum(start.astype(int) + 120, p.n_intervals)
    expected = np.where(end == p.n_intervals, 0.45, 0.6 - 0.15 * dist[end] / dist[-1])
    np.testing.assert_allclose(targets, expected, atol=1e-12)
    assert (end == p.n_intervals).sum() >= 2  # several re-plans close on the final target


@pytest.mark.parametrize("vehicle", ["spa_t8", "p2_phev"])
def test_decisions_planned_on_a_noisy_preview_are_feasible_on_the_route_driven(vehicle):
    p = _extra_urban(vehicle, stop=1000)
    dec = DdpEcmsMpc(horizon_s=60, preview="noisy", speed_noise_kmh=5.0, seed=3).solve(p)
    ev = evaluate(p, dec)
    assert not ev.violations and ev.ok, ev.message
    assert dec.info["replans_resplit"] == dec.info["replans"]  # every planned split was redone on the route
    exact = DdpEcmsMpc(horizon_s=60).solve(p)
    assert (dec.mode != exact.mode).sum() > 10  # the preview did change the plan


def test_preview_is_reproducible_from_its_seed_and_differs_between_seeds(extra_urban):
    g = extra_urban.grid
    short = _extra_urban(stop=900)
    kw = {"speed_noise_kmh": 3.0, "grade_noise_pct": 0.5, "noise_smoothing_s": 5.0}
    a, b, c = preview_grid(g, seed=1, **kw), preview_grid(g, seed=1, **kw), preview_grid(g, seed=2, **kw)
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    np.testing.assert_array_equal(a.grade_rad, b.grade_rad)
    assert np.abs(a.speed_mps - c.speed_mps).max() > 0.1
    assert np.abs(a.grade_rad - c.grade_rad).max() > 1e-3
    # and the strategy's preview is that one
    pa = DdpEcmsMpc(horizon_s=30, preview="noisy", seed=1).solve(short)
    pb = DdpEcmsMpc(horizon_s=30, preview="noisy", seed=1).solve(short)
    np.testing.assert_array_equal(pa.mode, pb.mode)
    np.testing.assert_array_equal(pa.t_ice_nm, pb.t_ice_nm)


def test_preview_imperfections_in_their_stated_units(extra_urban):
    g = extra_urban.grid
    v_b = np.append(g.speed_start_mps, g.speed_end_mps[-1])
    shifted = preview_grid(g, traffic_factor=0.9, time_shift_s=3.0)
    np.testing.assert_allclose(shifted.speed_start_mps[3:], 0.9 * v_b[:-4], atol=1e-12)
    np.testing.assert_allclose(shifted.speed_start_mps[:3], 0.0)
    assert shifted.accel_mps2 == pytest.approx(np.diff(np.append(shifted.speed_start_mps,
                                                                  shifted.speed_end_mps[-1])))
    # noise: standard deviation [km/h] and smoothing [s] as stated (autocorrelation exp(-tau^2 / 4 s^2))
    x = smooth_noise(np.random.default_rng(0), 200_000, 1.0, 5.0)
    assert x.std() == pytest.approx(1.0, rel=0.02)
    lag = 5
    assert np.corrcoef(x[:-lag], x[lag:])[0, 1] == pytest.approx(np.exp(-lag ** 2 / 100.0), abs=0.02)
    noisy = preview_grid(g, speed_noise_kmh=4.0, noise_smoothing_s=5.0, seed=0)
    moving = v_b[1:-1] > 0
    err_kmh = (noisy.speed_start_mps[1:] - g.speed_start_mps[1:])[moving] * 3.6
    assert 2.0 < err_kmh.std() < 6.0
    np.testing.assert_array_equal(noisy.speed_start_mps[~np.append(True, moving)], 0.0)  # stops stay stops


def test_options_refuse_imperfections_on_an_exact_preview_and_a_horizon_below_the_replan():
    with pytest.raises(ValueError, match="set preview: noisy"):
        DdpEcmsMpc(speed_noise_kmh=2.0)
    with pytest.raises(ValueError, match="shorter than replan_s"):
        DdpEcmsMpc(horizon_s=5, replan_s=10)


def test_carried_costate_lands_on_the_final_target(extra_urban):
    dec = DdpEcmsMpc(horizon_s=120, terminal="costate").solve(extra_urban)
    ev = evaluate(extra_urban, dec)
    assert ev.status == "ok" and abs(ev.metrics["soc_final"] - 0.5) <= 1e-3
    steps = np.asarray(dec.info["replan_steps"])
    assert steps[0] > 1 and np.all(steps[1:len(steps) - 28] == 1)  # one DDP solve until the last horizons


def test_a_study_draws_the_gap_to_the_optimum_against_the_horizon(tmp_path):
    v = np.concatenate([np.linspace(0, 50, 26), np.full(30, 50.0), np.linspace(50, 0, 26), np.zeros(5)])
    (tmp_path / "hill.csv").write_text("time_s,speed_kmh\n" + "".join(f"{i},{x:.3f}\n" for i, x in enumerate(v)))
    (tmp_path / "s.yaml").write_text(textwrap.dedent("""
        strategies:
          ddp_ecms:
          mpc: {strategy: ddp_ecms_mpc, options: {replan_s: 10}}
          global_dp: {options: {soc_points: 101, refine: 0}}
        cycles: [{path: hill.csv}]
        sweeps:
          mode: zip
          parameters:
            strategy.mpc.horizon_s: [10, 40]
        outputs: {timeseries: false}
        """))
    outcome = run_study(load_study(tmp_path / "s.yaml"), tmp_path / "out", executor=SerialExecutor(),
                        progress=False)
    assert outcome.exit_code == 0
    path = next(p for p in outcome.figures if p.name == "gap_vs_sweep_cs.png")
    image = matplotlib.image.imread(path)
    assert image[..., :3].std() > 0.01
    root = open_results(outcome.results_path).to_dataset()
    gap = root["gap_to_optimum_pct"].sel(strategy="mpc", cycle="hill", scenario="cs").values
    assert np.isfinite(gap).all() and np.unique(gap).size > 1  # the horizon changes the mpc's result
