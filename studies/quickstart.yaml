# A small study that finishes in well under a minute:
#   emsbench run studies/quickstart.yaml
# writes studies/runs/quickstart/{results.nc, table.md, table.csv, figures/}.
name: quickstart
description: >
  The production-like rule-based controller and the developed DDP/ECMS
  strategy on two short cycles, charge sustaining and depleting, with the
  shipped battery and a larger one.
vehicle:
  name: spa_t8
dt_s: 1.0
strategies:
  baseline:
    strategy: baseline_cdcs
  ddp_ecms:
reference: baseline
cycles:
  - nedc
  - udds
scenarios:
  cs:
    soc_initial: 0.5
    soc_final: 0.5
  depletion:
    soc_initial: 0.6
    soc_final: 0.45
sweeps:
  mode: grid
  parameters:
    vehicle.battery.capacity_ah: [26.82, 35.0]
outputs:
  tables: true
  plots: true
  timeseries: true
