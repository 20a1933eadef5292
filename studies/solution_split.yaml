# Thesis Table 7.10 and Figure 7.6 (section 7.4): NEDC charge sustaining with a manipulated
# (tightened) lower SoC limit, so that the unconstrained solution leaves the window and the
# solution split (thesis 5.7) has to act.  The solution-split figure shows the SoC before the
# split (it leaves the window), after it, the split times and the segment costates.
#   emsbench run studies/solution_split.yaml
name: solution_split
description: >
  Table 7.10: ddp_ecms on NEDC with the battery's SoC window (f) and with a lower limit of 0.47
  (f_split), where the SoC trajectory of the unconstrained optimum dips to about 0.45.
vehicle: spa_t8
dt_s: 1.0
strategies:
  ddp_ecms:
reference: ddp_ecms
cycles:
  - nedc
scenarios:
  window: {soc_initial: 0.5, soc_final: 0.5}
  tightened: {soc_initial: 0.5, soc_final: 0.5, soc_min: 0.47}
outputs:
  tables: true
  plots: true
  timeseries: true
  table_layout: scenarios
