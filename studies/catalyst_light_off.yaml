# When to start the engine to light the catalyst: prius_hev (ADVISOR's engine-out maps and catalyst,
# engine.emissions) on FTP-75 from a cold soak at 24 degC, charge sustaining at 0.6, with tailpipe NOx priced at
# 0.3 and 1 EUR per gram (fuel 1.80 EUR/L). global_dp plans with the catalyst's temperature as its second state
# (temperature_state: catalyst), each candidate's NOx priced through the conversion at that temperature;
# global_dp_warm and ddp_ecms price it through the warm catalyst, as the optimisers do in studies/fuel_nox.yaml.
# About four minutes on 2 cores.
#   emsbench run studies/catalyst_light_off.yaml
name: catalyst_light_off
description: >
  The catalyst's light-off planned: global_dp with the catalyst's temperature as a state against global_dp and
  ddp_ecms pricing the NOx through the warm catalyst, prius_hev on FTP-75 from a cold soak, NOx at 0.3 and
  1 EUR/g.
vehicle: prius_hev
dt_s: 1.0
strategies:
  ddp_ecms:
  global_dp: {options: {temperature_state: catalyst}}
  global_dp_warm: {strategy: global_dp, options: {temperature_points: 0}}
reference: ddp_ecms
cycles: [ftp75]
scenarios:
  cold: {soc_initial: 0.6, soc_final: 0.6, soak: cold, ambient_c: 24.0}
objective: {fuel_price_per_l: 1.80, electricity_price_per_kwh: 0.30, nox_price_per_g: 0.3, currency: EUR}
sweeps:
  parameters:
    objective.nox_price_per_g: [0.3, 1.0]
outputs:
  tables: true
  plots: true
  timeseries: true
