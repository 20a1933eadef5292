# A learned agent against the optimum on cycles it never saw (issue 28): the reference agent (PPO on the
# costate action of emsbench/PHEV-v0, trained on UDDS, HWFET, NEDC, JC08, Artemis urban and rural and SC03 by
# scripts/train_reference_agent.py; its weights are framework/gym/data/reference_spa_t8.npz) beside the
# production-like baseline, adaptive ECMS, DDP/ECMS and global_dp, charge sustaining on four other cycles.
# table.md's section "Distance from the global optimum" is the validation page's table
# (docs/validation/learned-agent.md).  Under a minute on 2 cores.
#   emsbench run studies/learned_agent.yaml
name: learned_agent
description: >
  The reference learned agent (policy strategy, shipped weights) on unseen cycles, charge sustaining:
  against baseline_cdcs, aecms, ddp_ecms and the global optimum.
vehicle: spa_t8
dt_s: 1.0
strategies:
  agent:
    strategy: policy
    options: {policy: reference_spa_t8}
  baseline_cdcs:
  aecms:
  ddp_ecms:
  global_dp:
    options: {soc_points: 1001, refine: 1}
reference: ddp_ecms     # its costate prices the final-SoC differences in equivalent fuel
cycles: [wltc_class3b, us06, artemis_motorway_130, cltc_p]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: ratios
