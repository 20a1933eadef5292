# Fuel against tailpipe NOx: a price of NOx swept from 0 to 1 EUR per gram (fuel 1.80 EUR/L) on prius_hev (its
# engine has ADVISOR's engine-out maps and catalyst, engine.emissions), cold starts at 24 degC on FTP-75 and WLTC
# class 3b, charge sustaining at 0.6. The optimisers price the NOx of each candidate through the warm catalyst;
# the judge reports the tailpipe NOx of the cold start. global_dp plans with the warm engine here (temperature_points:
# 0): with the engine's temperature as a state it gains 0.01-0.05 % of fuel on these cycles (studies/cold_start.yaml)
# for about ten times the time; studies/catalyst_light_off.yaml plans with the catalyst's temperature. About two
# minutes on 2 cores.
#   emsbench run studies/fuel_nox.yaml
name: fuel_nox
description: >
  The fuel-NOx trade-off of prius_hev from a cold start: baseline_cdcs, ecms, aecms, ddp_ecms and global_dp with
  tailpipe NOx priced from 0 to 1 EUR/g (fuel 1.80 EUR/L), on FTP-75 and WLTC class 3b.
vehicle: prius_hev
dt_s: 1.0
strategies:
  ddp_ecms:
  baseline_cdcs:
  ecms:
  aecms:
  global_dp: {options: {temperature_points: 0}}
reference: ddp_ecms
cycles: [ftp75, wltc_class3b]
scenarios:
  cold: {soc_initial: 0.6, soc_final: 0.6, soak: cold, ambient_c: 24.0}
objective: {fuel_price_per_l: 1.80, electricity_price_per_kwh: 0.30, nox_price_per_g: 0.0, currency: EUR}
sweeps:
  parameters:
    objective.nox_price_per_g: [0.0, 0.03, 0.1, 0.3, 1.0]
outputs:
  tables: true
  plots: true
  timeseries: false
