# How far each strategy is from the best possible on the same model (beyond the thesis, 9.2):
# global_dp (dynamic programming over SoC grid and mode, exact final-SoC boundary line) on four
# cycles, charge sustaining, against the developed strategy, its pure-ECMS and adaptive variants and
# the production-like baseline.  table.md gets a section "Distance from the global optimum"
# (gap_to_optimum_pct, equivalent fuel above global_dp's, in %).  About 4 minutes on 2 cores.
#   emsbench run studies/optimality_gap.yaml
name: optimality_gap
description: >
  Gap to the global optimum in charge sustaining on NEDC, WLTC class 3b, UDDS and HWFET:
  ddp_ecms, ddp_ecms_extended, ecms, aecms and baseline_cdcs against global_dp.
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
  ddp_ecms_extended:
  ecms:
  aecms:
  baseline_cdcs:
  global_dp:
    options: {soc_points: 1001, refine: 1}   # 1001 points over the window, then over the band used
reference: ddp_ecms     # its costate prices the small final-SoC differences in equivalent fuel
cycles: [nedc, wltc_class3b, udds, hwfet]
scenarios:
  cs: {soc_initial: 0.5, soc_final: 0.5}
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: ratios
