# Thesis Tables 7.7-7.9 (section 7.2): the production-like controller (baseline_cdcs, the thesis's
# f_Vsim) against the developed strategy (ddp_ecms, f) and its forward replay with an online split
# on the actual SoC (ddp_ecms_replay, f_Vsim,mod), on a long route, over four scenarios of initial
# SoC and depletion.  As in the thesis, the baseline sets the depletion the others must match
# (match_reference) in scenarios 1, 2 and 4; in scenario 3 the optimisers deplete the battery fully.
#   emsbench run studies/production_comparison.yaml
name: production_comparison
description: >
  Tables 7.7-7.9: fuel relative to the production-like baseline, costate relative to ddp_ecms,
  and the difference in SoC use, on a 52 km commute (UDDS + HWFET + WLTC class 3b).
vehicle: spa_t8
dt_s: 1.0
strategies:
  baseline_cdcs:
  ddp_ecms:
  ddp_ecms_replay:
  aecms:            # beyond the thesis: adaptive ECMS without route preview
reference: baseline_cdcs
cycles:
  - {route: "udds+hwfet+wltc_class3b", name: commute}
scenarios:
  scenario_1: {soc_initial: 0.95, soc_final: 0.15, match_reference: true}   # full battery: CD then CS
  scenario_2: {soc_initial: 0.55, soc_final: 0.15, match_reference: true}   # part-charged battery
  scenario_3: {soc_initial: 0.55, soc_final: 0.15}                          # deplete fully
  scenario_4: {soc_initial: 0.30, soc_final: 0.30, match_reference: true}   # charge sustaining
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: scenarios
  costate_reference: ddp_ecms
