"""Results: the tree and its files, the comparison policy, tables and figures.

- :mod:`.tree`: :class:`RunResult`, the xarray DataTree of a study or a
  solve, the provenance attributes;
- :mod:`.netcdf`: results.nc and the run files on disk, written atomically;
- :mod:`.compare`: equivalent-fuel re-pricing, Δξ0, the gap to the optimum,
  ratios to the reference;
- :mod:`.tables`: ``table.md`` and ``table.csv`` (rendering only);
- :mod:`.plotting`: drawing each figure, from a results tree alone;
- :mod:`.figures`: which figures a results tree has, their captions, writing them;
- :mod:`.report`: the self-contained HTML report.
"""

from emsbench.model.evaluator import equivalent_fuel_g
from emsbench.results.compare import (
                                      RATIO_METRICS,
                                      comparison_frame,
                                      delta_soc0_pct,
                                      gap_to_optimum_pct,
                                      reprice_equivalent_fuel,
                                      root_dataset,
                                      sweep_dims,
)
from emsbench.results.netcdf import (check_output_dir, open_results, read_run, run_from_dataset, run_to_dataset,
                                      write_results, write_run)
from emsbench.results.tree import (
                                      METRIC_VARIABLES,
                                      OPTIONAL_METRIC_VARIABLES,
                                      STRING_METRICS,
                                      RunResult,
                                      build_tree,
                                      internals_datasets,
                                      metrics_table,
                                      netcdf_name_problem,
                                      provenance_attrs,
                                      vehicle_group,
)

__all__ = [
    "METRIC_VARIABLES", "OPTIONAL_METRIC_VARIABLES", "RATIO_METRICS", "STRING_METRICS",
    "RunResult", "build_tree", "check_output_dir", "comparison_frame", "delta_soc0_pct", "equivalent_fuel_g", "gap_to_optimum_pct",
    "internals_datasets", "metrics_table", "netcdf_name_problem", "open_results", "provenance_attrs", "read_run", "reprice_equivalent_fuel",
    "root_dataset", "run_from_dataset", "run_to_dataset", "sweep_dims", "vehicle_group", "write_results", "write_run",
]
