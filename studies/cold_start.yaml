# Cold and hot starts: the first-generation Prius (prius_hev, whose engine has FASTSim's lumped warm-up model,
# engine.thermal in its file) on FTP-75 (three bags, the 10-minute key-off soak before the hot bag) and WLTC
# class 3b, from a cold soak at 24 degC and warm. The strategies plan with the warm fuel map, global_dp with the
# engine's temperature as a second state of its DP; the judge charges every plan the cold engine's fuel. Charge
# sustaining at 0.6. About six minutes on 2 cores.
#   emsbench run studies/cold_start.yaml
name: cold_start
description: >
  The cold start's fuel on prius_hev: baseline_cdcs, ecms, aecms, ddp_ecms and global_dp on FTP-75 and WLTC class
  3b, engine cold at 24 degC and warm, charge sustaining at 0.6.
vehicle: prius_hev
dt_s: 1.0
strategies:
  ddp_ecms:
  baseline_cdcs:
  ecms:
  aecms:
  global_dp:
reference: ddp_ecms
cycles: [ftp75, wltc_class3b]
scenarios:
  hot: {soc_initial: 0.6, soc_final: 0.6, soak: hot, ambient_c: 24.0}
  cold: {soc_initial: 0.6, soc_final: 0.6, soak: cold, ambient_c: 24.0}
outputs:
  tables: true
  plots: true
  timeseries: true
