"""Problem: where each inertia sits, and the shafts' speeds at the interval boundaries."""

from __future__ import annotations

import numpy as np
import pytest

from emsbench.vehicle import components as comp


def test_inertia_sits_on_its_shaft(nedc_problem):
    """Thesis eq. 4.11-4.21 shaft by shaft: the wheel demand holds the vehicle and the wheels only
    (spa_t8 has no reduction inertia), the crankshaft's and the ERAD rotor's inertia act on their
    own shafts."""
    p = nedc_problem
    veh = p.vehicle
    off = p.mode_index(False, False, 0)
    for m in range(p.n_modes):
        np.testing.assert_array_equal(p.p_req_w[:, m], p.p_req_w[:, off])
    r = veh.chassis.wheel_radius_m
    j_crank = veh.engine.inertia_kgm2 + veh.isg.inertia_kgm2 * veh.isg_ratio ** 2
    g3 = p.mode_index(True, False, 3)
    k3 = veh.gearbox.ratios[2] * veh.gearbox.final_drive_ratio
    rows = p.allowed[:, g3]
    # J w w' with w = k v / r and w' = k a / r: the quasistatic inertia power of eq. 4.11
    expected = j_crank * (k3 * p.speed_mps / r) * (k3 * p.accel_mps2 / r)
    np.testing.assert_allclose(p.p_inertia_crank_w[rows, g3], expected[rows], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(p.tau_inertia_crank_nm[rows, g3], (j_crank * k3 * p.accel_mps2 / r)[rows],
                               rtol=1e-9, atol=1e-9)
    i_e = veh.rear.reduction_ratio
    np.testing.assert_allclose(p.p_inertia_erad_w, veh.rear.machine.inertia_kgm2 * (i_e * p.speed_mps / r)
                               * (i_e * p.accel_mps2 / r), rtol=1e-9, atol=1e-6)
    # neutral and engine off: the crankshaft idles or stands, nothing to accelerate
    for m in (p.mode_index(True, False, 0), off):
        assert not p.p_inertia_crank_w[:, m].any() and not p.p_inertia_gbin_w[:, m].any()


def test_the_gearbox_efficiency_does_not_apply_to_upstream_inertia(spa_t8):
    gb = spa_t8.gearbox
    # accelerating: the crank torque first accelerates the crank, the rest passes the gearbox
    out = float(comp.front_wheel_power_w(gb, 200.0, 300.0, tau_inertia_crank_nm=20.0, p_inertia_gbin_w=600.0))
    assert out == pytest.approx(gb.efficiency * (180.0 * 300.0 - 600.0))
    back = float(comp.crank_torque_for_front_power_nm(gb, out, 300.0, 20.0, 600.0))
    assert back == pytest.approx(200.0)
    # decelerating with no crank torque: the shafts' energy flows out through the gearbox, with its loss
    coast = float(comp.front_wheel_power_w(gb, 0.0, 300.0, tau_inertia_crank_nm=-10.0, p_inertia_gbin_w=-300.0))
    assert coast == pytest.approx(gb.efficiency * 3300.0)


def test_boundary_speeds_telescope_within_a_mode(nedc_problem):
    """Within a mode the shafts' energy over consecutive intervals is the change between the first
    and the last boundary; a launch element keeps the crankshaft at idle or above in 1st gear."""
    p = nedc_problem
    g1 = p.mode_index(True, False, 1)
    idle = p.vehicle.engine.idle_speed_radps
    assert np.all(p.omega_crank_boundary_radps[:, g1] >= idle)
    e = p.p_inertia_crank_w[:, g1] * p.dt_s
    wb = p.omega_crank_boundary_radps[:, g1]
    assert float(np.sum(e[10:200])) == pytest.approx(0.5 * p.j_crank_kgm2 * (wb[200] ** 2 - wb[10] ** 2), abs=1e-6)
    # no jump when the mode stays: the diagonal of every interval's shaft energy is zero
    k = np.arange(p.n_intervals)
    assert not np.any(p.shaft_energy_charged_j(k)[:, np.arange(p.n_modes), np.arange(p.n_modes)])


def test_the_undrivable_message_names_one_mode_its_demand_and_its_limit(spa_t8):
    import re

    from emsbench.cycles import Cycle, resample
    from emsbench.errors import InfeasibleError
    from emsbench.problem import Problem, Scenario
    cyc = Cycle(name="rocket", time_s=np.array([0.0, 1.0, 2.0, 3.0]), speed_mps=np.array([0.0, 16.7, 33.3, 0.0]))
    p = Problem(resample(cyc, 1.0), spa_t8, Scenario(0.5, 0.5))
    with pytest.raises(InfeasibleError) as info:
        p.check_drivable()
    msg = str(info.value)
    label = re.search(r"best mode \(([^)]+)\)", msg).group(1)
    m = next(md.index for md in p.modes if md.label == label)
    need, have = (float(x) for x in re.findall(r"([\d.]+) kW", msg))
    assert need == pytest.approx(p.p_req_w[0, m] / 1e3, abs=0.05)
    assert have == pytest.approx(p.max_wheel_power_w()[0, m] / 1e3, abs=0.05)
    assert have < need
