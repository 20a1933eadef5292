# Driveability constraints for ddp_ecms (beyond the thesis, its future work 9.2): minimum engine
# run time and minimum gear hold time, enforced exactly by dwell counters in the DP state, swept
# to show the fuel they cost against the engine starts and gear shifts they save.
#   emsbench run studies/driveability.yaml
name: driveability
description: >
  ddp_ecms on WLTC class 3b and NEDC, charge sustaining, with minimum engine run times of
  0-30 s and minimum gear hold times of 0-8 s (each swept with the other off).
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  ice_hold: {strategy: ddp_ecms}
  gear_hold: {strategy: ddp_ecms}
reference: ddp_ecms
cycles:
  - nedc
  - wltc_class3b
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
sweeps:
  mode: zip
  parameters:
    strategy.ice_hold.min_ice_on_s: [5.0, 10.0, 20.0, 30.0]
    strategy.gear_hold.min_gear_dwell_s: [2.0, 4.0, 6.0, 8.0]
outputs:
  tables: true
  plots: true
  timeseries: false
  table_layout: ratios
