"""Study files: the schema, validation with file/line/key errors, expansion and the runner.

A study file is YAML; :class:`StudySpec` and the models it refers to are its
schema.  Every mapping is strict (an unknown key is an error naming the keys
allowed there), choices are literals, and each strategy's ``options`` are
validated against that strategy's own ``Options`` class.  Errors name the
file, the line and the dotted key.

Example (``studies/quickstart.yaml`` is a complete one)::

    name: quickstart
    vehicle: {name: spa_t8, overrides: {auxiliary.power_w: 700}}
    dt_s: 1.0
    strategies:
      baseline: {strategy: baseline_cdcs}
      eager: {strategy: baseline_cdcs, options: {ice_on_power_kw: 15}}
    reference: baseline
    cycles: [nedc, "wltc_class3b*2", {route: "udds+hwfet", name: city_highway},
             {path: data/hill.csv}, {route: nedc, grade_pct: 2.0, name: nedc_uphill}]
    scenarios:
      cs: {soc_initial: 0.5, soc_final: 0.5}
      depletion: {soc_initial: 0.9, soc_final: 0.3}
    sweeps:
      mode: grid
      parameters:
        vehicle.battery.capacity_ah: [26.82, 35.0]
        strategy.eager.ice_on_power_kw: [10, 15, 20]
    outputs: {tables: true, plots: true, timeseries: true}

The package: :mod:`.schema` (the file's pydantic schema and its errors),
:mod:`.validation` (reading a file, checks against the registries),
:mod:`.plan` (the validated :class:`Study`, its expansion, the inputs
hash), :mod:`.worker` (one run in any process), :mod:`.runner` (phases,
run files, resume, progress) and :mod:`.assemble` (results, tables,
figures).

:func:`load_study` reads and validates a file into a :class:`Study`;
:meth:`Study.runs` expands it into one :class:`RunTask` per distinct run
(strategy x cycle x scenario x sweep point; a run that a sweep parameter
does not affect is done once); :func:`run_study` executes them with an
executor of :mod:`emsbench.executors`, writes each finished run to
``OUT/runs/<run-id>.nc`` as it arrives, and assembles ``results.nc``,
``table.md``/``table.csv`` and the figures at the end.
"""

from emsbench.study.assemble import (  # noqa: F401
    StudyOutcome,
    assemble_study,
    reference_targets,
    run_file_finished,
    run_file_path,
)
from emsbench.study.plan import (  # noqa: F401
    AnyTarget,
    CycleEntry,
    RunPoint,
    RunTask,
    ScenarioEntry,
    StrategyEntry,
    Study,
    SweepPoint,
    coords_key,
    sha256_file,
)
from emsbench.study.runner import run_study  # noqa: F401
from emsbench.study.schema import (  # noqa: F401
    DEFAULT_VEHICLE,
    LABEL_RE,
    NAME_RE,
    STATUSES,
    CycleSpec,
    ErrorCollector,
    OutputSpec,
    ScenarioSpec,
    StrategiesField,
    StrategySpec,
    StudyError,
    StudySpec,
    SweepSpec,
    SweepValue,
    VehicleSpec,
    pydantic_errors,
    read_study_tree,
)
from emsbench.study.validation import load_study, study_from_tree  # noqa: F401
from emsbench.study.worker import (  # noqa: F401
    TaskOutcome,
    build_cycle,
    execute_task,
    log_text,
    one_line,
    resolve_study_vehicle,
)
