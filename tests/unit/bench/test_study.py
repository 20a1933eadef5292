"""`emsbench bench --study-overhead`: the study it runs (its timing is reported, never asserted)."""

from emsbench.bench.study import overhead_study_text
from emsbench.study import load_study


def test_overhead_study_is_a_valid_sweep_of_distinct_runs_on_one_problem(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(overhead_study_text(25))
    study = load_study(path)
    tasks, points = study.expand()
    assert len(tasks) == len(points) == 25
    assert len({t.run_id for t in tasks}) == 25  # every option value is its own run ...
    assert len({t.problem_key() for t in tasks}) == 1  # ... on one problem, built once per worker
    values = [t.options["ice_on_power_kw"] for t in tasks]
    assert min(values) == 15.0 and max(values) == 35.0

