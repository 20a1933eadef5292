# Why the thesis's pure ECMS is so much worse than here (issue 16): the thesis finds `ecms` needs 1.8 times
# the fuel of `ddp_ecms` on NEDC; on this model it needs about +5 %.  The transition costs are the
# difference the README names: this study raises them, from the vehicle's own (0.15 g and 2 kJ per
# engine start, no fixed downshift fuel: the shafts' kinetic energy is charged from their speeds) far
# beyond anything physical (8 g and 40 kJ per start, 1 g per gear stepped down), every combination, and
# draws both strategies' fuel, equivalent-fuel ratio, engine starts and gear shifts against each cost
# (figures/sweep_*).  144 runs, about 8 minutes on 2 cores.
#   emsbench run studies/transition_costs.yaml
name: transition_costs
description: >
  ecms against ddp_ecms on NEDC, charge sustaining, with the engine-start fuel and energy and the
  downshift fuel raised from the vehicle's values far beyond physical ones (grid sweep).
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  ecms:
reference: ddp_ecms
cycles: [nedc]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
sweeps:
  mode: grid              # every combination; the figures vary one cost with the others at their first value
  parameters:
    # fuel of one engine start [g]: 0.15 is the vehicle's (about 1 s of idle fuel)
    vehicle.transitions.ice_start_fuel_g: [0.15, 0.3, 0.6, 1.0, 2.0, 3.0, 5.0, 8.0]
    # battery energy of one engine start [J]: 2 kJ is the vehicle's (the ISG spins the crank to idle)
    vehicle.transitions.ice_start_energy_j: [2000, 10000, 40000]
    # fixed fuel per gear stepped down [g]: 0 is the vehicle's (the shafts' energy is charged), 0.2 the thesis's
    vehicle.transitions.downshift_fuel_g_per_gear: [0.0, 0.2, 1.0]
outputs:
  tables: true
  plots: true
  timeseries: false
  table_layout: ratios
