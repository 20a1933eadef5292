# What a preview of the route is worth (issue 16; beyond the thesis, its future work): the
# receding-horizon ddp_ecms_mpc re-plans every 10 s over the next 30-600 s of the route, on an exact
# preview and on a noisy one (traffic 5 % slower than driven, events expected 2 s late, 3 km/h speed
# noise and 0.5 % grade noise, smoothed over 5 s, seed 0), against ddp_ecms (the whole route known
# exactly), aecms (nothing known) and global_dp (the optimum), charge sustaining and in blended
# depletion.  The horizon is a zip sweep, so the dimension `sweep` carries it as the coordinates
# strategy.mpc.horizon_s and strategy.mpc_noisy.horizon_s; the strategies without it run once.
# figures/gap_vs_sweep_<scenario>.png draws the gap to the optimum against the horizon.
# 104 runs; 55 minutes on one worker of a 2-core machine shared with other jobs (global_dp takes most):
#   emsbench run studies/route_preview.yaml --workers 1
name: route_preview
description: >
  Receding-horizon DDP/ECMS (ddp_ecms_mpc) at horizons of 30, 60, 120, 300 and 600 s with an exact and
  a noisy preview, against ddp_ecms (full exact preview), aecms (no preview) and global_dp (the optimum),
  charge sustaining and blended depletion on NEDC, WLTC class 3b, UDDS and HWFET.
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  mpc: {strategy: ddp_ecms_mpc}
  mpc_noisy: {strategy: ddp_ecms_mpc, options: {preview: noisy, seed: 0}}
  aecms:
  global_dp:
    options: {soc_points: 1001, refine: 1}
reference: ddp_ecms     # its costate prices the small final-SoC differences in equivalent fuel
cycles: [nedc, wltc_class3b, udds, hwfet]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
  blended: {soc_initial: 0.6, soc_final: 0.4}
sweeps:
  mode: zip
  parameters:
    strategy.mpc.horizon_s: [30, 60, 120, 300, 600]
    strategy.mpc_noisy.horizon_s: [30, 60, 120, 300, 600]
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: ratios
