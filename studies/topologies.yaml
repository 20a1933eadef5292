# The same strategies on four topologies (beyond the thesis's car): spa_t8 (P1 + P4, the thesis's), parallel_p1
# (P1, illustrative), p2_phev (P2 behind a clutch K0, illustrative) and dpm_hev (ETH DPM's P2 example), swept as
# the study's 'vehicles'. DPM's problem for every car: charge sustaining at 0.55 in the window 0.4..0.7.
# jp1015_dpm prescribes DPM's 5-speed gear schedule (every car follows it, in its own gear ratios); the others
# leave the gears free. global_dp gives each car's optimum, so the gap column reads per car.
# About 6 minutes on 2 cores.
#   emsbench run studies/topologies.yaml
name: topologies
description: >
  ddp_ecms, ecms, baseline_cdcs and global_dp on four topologies (P1+P4, P1, P2 with K0, DPM's P2
  example) on jp1015_dpm, UDDS, WLTC class 3b and HWFET; charge sustaining at 0.55 in [0.4, 0.7].
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  ecms:
  baseline_cdcs:
  global_dp:
    options: {soc_points: 1001}
reference: ddp_ecms
cycles: [jp1015_dpm, udds, wltc_class3b, hwfet]
scenarios:
  cs: {soc_initial: 0.55, soc_final: 0.55, soc_min: 0.4, soc_max: 0.7}
sweeps:
  mode: grid
  parameters:
    vehicles: [spa_t8, parallel_p1, p2_phev, dpm_hev]
outputs:
  tables: true
  plots: true
  timeseries: false
  table_layout: ratios
