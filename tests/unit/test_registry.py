"""Plugin manager and registries: discovery, selection, contracts and error messages.

Plugins are in-test module objects registered on a fresh manager, or fake
distributions (a ``.dist-info`` folder with ``entry_points.txt`` and a
module) put on ``sys.path``, so entry-point discovery runs for real without
installing anything.
"""

from __future__ import annotations

import sys
import textwrap
import types
import warnings

import numpy as np
import pluggy
import pydantic
import pytest

import emsbench
from emsbench import PROJECT_NAME, hookimpl, hookspecs, registry, resolve
from emsbench.cycles import Cycle
from emsbench.errors import EmsbenchError, InputError
from emsbench.registry import (
    ENV_ALLOW,
    ENV_DISABLE,
    PluginWarning,
    RegistrationError,
    Registries,
    get_plugin_manager,
    load_registries,
)
from emsbench.strategy import Decisions, Strategy, StrategyOptions
from emsbench.testing import check_strategy_class

# ---------------------------------------------------------------------------
# Helpers and fixtures
# ---------------------------------------------------------------------------

@pytest.fixture(autouse=True)
def _clean_environment(monkeypatch):
    """No plugin selection from the caller's environment; no cached registries across tests."""
    monkeypatch.delenv(ENV_ALLOW, raising=False)
    monkeypatch.delenv(ENV_DISABLE, raising=False)
    registry.registries.cache_clear()
    yield
    registry.registries.cache_clear()


def plugin(name: str, **hooks) -> types.ModuleType:
    """A module object named `name` whose functions `hooks` are hook implementations."""
    mod = types.ModuleType(name)
    for hook_name, fn in hooks.items():
        setattr(mod, hook_name, hookimpl(fn))
    return mod


def manager(*plugins) -> pluggy.PluginManager:
    """A fresh manager with only `plugins` (no entry points)."""
    pm = pluggy.PluginManager(PROJECT_NAME)
    pm.add_hookspecs(hookspecs)
    for p in plugins:
        pm.register(p)
    pm.check_pending()
    return pm


def strategy_class(name: str, options: type[StrategyOptions] = StrategyOptions) -> type[Strategy]:
    return type(f"S_{name}", (Strategy,), {
        "name": name, "summary": f"test strategy {name}", "Options": options,
        "solve": lambda self, problem: Decisions.zeros(1)})


def small_cycle(name: str = "flat") -> Cycle:
    return Cycle(name=name, time_s=np.arange(11.0), speed_mps=np.linspace(0.0, 10.0, 11))


@pytest.fixture
def fake_dist(tmp_path, monkeypatch):
    """Factory for fake installed distributions providing `emsbench` entry points.

    ``fake_dist(dist, version, {entry_point_name: module_source})`` writes one
    module per entry point (named ``<entry point>_mod``) and the dist-info
    folder, and puts them on ``sys.path``.
    """
    created: list[str] = []
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))

    def make(dist: str, version: str, modules: dict[str, str]) -> None:
        info = site / f"{dist}-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
        lines = ["[emsbench]"]
        for ep, source in modules.items():
            (site / f"{ep}_mod.py").write_text(textwrap.dedent(source))
            lines.append(f"{ep} = {ep}_mod")
            created.append(f"{ep}_mod")
        (info / "entry_points.txt").write_text("\n".join(lines) + "\n")

    yield make
    for mod in created:
        sys.modules.pop(mod, None)


STRATEGY_PLUGIN = """
    from emsbench import hookimpl
    from emsbench.strategy import Decisions, Strategy

    class {cls}(Strategy):
        name = "{name}"
        summary = "from a fake distribution"

        def solve(self, problem):
            return Decisions.zeros(1)

    @hookimpl
    def register_strategies(register):
        register({cls})
"""


# ---------------------------------------------------------------------------
# The manager
# ---------------------------------------------------------------------------

def test_each_call_builds_a_fresh_manager_and_registries_are_cached_until_cleared():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        assert get_plugin_manager() is not get_plugin_manager()
        first = registry.registries()
        assert registry.registries() is first
        registry.registries.cache_clear()
        assert registry.registries() is not first


def test_builtins_are_found_through_the_entry_point_group():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        pm = get_plugin_manager()
        regs = load_registries(pm)
    assert pm.get_plugin("builtin_data") is not None
    nedc = regs.cycles.entry("nedc")
    assert (nedc.plugin, nedc.distribution, nedc.version) == ("builtin_data", "emsbench",
                                                              emsbench.__version__)
    assert "spa_t8" in regs.vehicles


def test_every_builtin_cycle_and_vehicle_has_a_one_line_description():
    """`emsbench list` shows them; the cycles' come from the provenance table, the vehicles' from their files."""
    from emsbench.cycles import builtin_cycle_names

    regs = registry.registries()
    names = builtin_cycle_names()
    assert {"jp1015_dpm", "nedc_manual_qss"} <= set(names)
    blank = [n for n in names if not regs.cycles.entry(n).description.strip()]
    assert not blank, f"built-in cycles without a description: {blank}"
    assert all(len(regs.cycles.entry(n).description) <= 60 for n in names)  # fits the listing
    assert all(regs.vehicles.entry(n).description.strip() for n in regs.vehicles.names()
               if regs.vehicles.entry(n).distribution == "emsbench")


def test_entries_record_plugin_distribution_and_version(fake_dist, monkeypatch):
    fake_dist("fakeplug", "1.2.3", {"fake_alpha": STRATEGY_PLUGIN.format(cls="Alpha", name="alpha")})
    monkeypatch.setenv(ENV_ALLOW, "fake_alpha")
    regs = load_registries(get_plugin_manager())
    entry = regs.strategies.entry("alpha")
    assert (entry.plugin, entry.distribution, entry.version) == ("fake_alpha", "fakeplug", "1.2.3")
    assert entry.description == "from a fake distribution"
    assert regs.strategies.names() == ["alpha"]  # the allow-list blocked the built-ins


def test_misspelt_hook_fails_at_start_up(fake_dist, monkeypatch):
    fake_dist("typo", "0.1", {"typo_ep": """
        from emsbench import hookimpl

        @hookimpl
        def register_strategy(register):
            pass
    """})
    monkeypatch.setenv(ENV_ALLOW, "typo_ep")
    with pytest.raises(EmsbenchError, match=r"typo_ep.*register_strategy.*register_strategies"):
        get_plugin_manager()


def test_misspelt_hook_is_caught_by_check_pending():
    pm = pluggy.PluginManager(PROJECT_NAME)
    pm.add_hookspecs(hookspecs)
    pm.register(plugin("typo", register_cycle=lambda register: None))
    with pytest.raises(pluggy.PluginValidationError, match="register_cycle"):
        pm.check_pending()


def test_hook_with_an_unknown_argument_is_refused():
    with pytest.raises(pluggy.PluginValidationError, match="registry"):
        manager(plugin("bad_args", register_cycles=lambda registry: None))


def test_disable_variable_blocks_named_entry_points(fake_dist, monkeypatch):
    fake_dist("two", "1.0", {"ep_one": STRATEGY_PLUGIN.format(cls="One", name="one"),
                             "ep_two": STRATEGY_PLUGIN.format(cls="Two", name="two")})
    monkeypatch.setenv(ENV_DISABLE, " ep_one , baseline_cdcs")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        pm = get_plugin_manager()
    assert pm.is_blocked("ep_one") and pm.get_plugin("ep_one") is None
    assert pm.get_plugin("ep_two") is not None
    assert pm.get_plugin("builtin_data") is not None
    names = load_registries(pm).strategies.names()
    assert "two" in names and "one" not in names


def test_allow_variable_loads_only_named_entry_points(fake_dist, monkeypatch):
    fake_dist("two", "1.0", {"ep_one": STRATEGY_PLUGIN.format(cls="One", name="one"),
                             "ep_two": STRATEGY_PLUGIN.format(cls="Two", name="two")})
    monkeypatch.setenv(ENV_ALLOW, "ep_two")
    pm = get_plugin_manager()
    assert pm.get_plugin("ep_two") is not None
    assert pm.get_plugin("ep_one") is None and pm.get_plugin("builtin_data") is None
    assert load_registries(pm).strategies.names() == ["two"]


def test_empty_allow_variable_loads_nothing(monkeypatch):
    monkeypatch.setenv(ENV_ALLOW, "")
    regs = load_registries(get_plugin_manager())
    assert (len(regs.strategies), len(regs.cycles), len(regs.vehicles)) == (0, 0, 0)
    with pytest.raises(InputError, match=f"none registered.*{ENV_ALLOW}"):
        regs.cycles.get("nedc")


def test_unknown_name_in_selection_variable_warns(monkeypatch):
    monkeypatch.setenv(ENV_ALLOW, "no_such_plugin")
    with pytest.warns(PluginWarning, match=r"no_such_plugin.*installed: .*builtin_data"):
        get_plugin_manager()


def test_plugin_whose_import_fails_warns_and_is_skipped(fake_dist, monkeypatch):
    fake_dist("mixed", "2.0", {
        "good_ep": STRATEGY_PLUGIN.format(cls="Good", name="good"),
        "bad_ep": "import emsbench\nraise RuntimeError('broken on purpose')\n",
    })
    monkeypatch.setenv(ENV_ALLOW, "good_ep,bad_ep")
    with pytest.warns(PluginWarning, match=r"'bad_ep'.*RuntimeError: broken on purpose"):
        pm = get_plugin_manager()
    assert pm.is_blocked("bad_ep")
    assert load_registries(pm).strategies.names() == ["good"]


def test_hook_that_raises_warns_and_its_items_are_dropped():
    def broken(register):
        register("half", small_cycle)
        raise ValueError("data missing")

    pm = manager(plugin("ok_plugin", register_cycles=lambda register: register("flat", small_cycle)),
                 plugin("broken_plugin", register_cycles=broken))
    with pytest.warns(PluginWarning, match=r"broken_plugin.*register_cycles.*data missing"):
        regs = load_registries(pm)
    assert regs.cycles.names() == ["flat"]


# ---------------------------------------------------------------------------
# Registry contracts
# ---------------------------------------------------------------------------

def test_duplicate_strategy_names_are_refused_naming_both_plugins():
    first, second = strategy_class("dup"), strategy_class("dup")
    pm = manager(plugin("plugin_first", register_strategies=lambda register: register(first)),
                 plugin("plugin_second", register_strategies=lambda register: register(second)))
    with pytest.raises(RegistrationError) as info:
        load_registries(pm)
    message = str(info.value)
    assert "'dup'" in message and "plugin_first" in message and "plugin_second" in message


def test_duplicate_cycle_names_are_refused_naming_both_plugins():
    pm = manager(plugin("cyc_a", register_cycles=lambda register: register("same", small_cycle)),
                 plugin("cyc_b", register_cycles=lambda register: register("same", small_cycle)))
    with pytest.raises(InputError, match=r"cycle 'same'.*cyc_.*cyc_"):
        load_registries(pm)


def test_unknown_names_list_the_valid_ones():
    pm = manager(plugin("p", register_strategies=lambda register: (
        register(strategy_class("beta")), register(strategy_class("alpha")))))
    regs = load_registries(pm)
    assert regs.strategies.names() == ["alpha", "beta"]
    with pytest.raises(InputError) as info:
        regs.strategies.get("gamma")
    assert info.value.field == "gamma"
    assert "known strategies: alpha, beta" in str(info.value)


@pytest.mark.parametrize("bad, match", [
    (object(), "not a subclass"),
    (type("NotAStrategy", (), {"name": "x"}), "not a subclass"),
    (strategy_class("CamelCase"), "lower_snake_case"),
    (strategy_class(""), "lower_snake_case"),
    (type("Opts", (Strategy,), {"name": "opts", "Options": pydantic.BaseModel}), "Options"),
])
def test_strategy_registry_refuses_classes_breaking_the_contract(bad, match):
    with pytest.raises(RegistrationError, match=match):
        registry.StrategyRegistry().add(bad)


def test_strategy_instance_instead_of_class_is_refused():
    with pytest.raises(RegistrationError, match="not an instance"):
        registry.StrategyRegistry().add(strategy_class("inst")())


@pytest.mark.parametrize("name", ["", "a+b", "a*2", "with space", 3])
def test_cycle_names_that_would_break_routes_are_refused(name):
    with pytest.raises(RegistrationError, match="invalid name"):
        registry.CycleRegistry().add(name, small_cycle)


def test_cycle_loader_must_be_callable_and_return_a_cycle():
    cycles = registry.CycleRegistry()
    with pytest.raises(RegistrationError, match="not callable"):
        cycles.add("x", small_cycle())
    cycles.add("wrong", lambda: "not a cycle")
    with pytest.raises(EmsbenchError, match="returned str"):
        cycles.load("wrong")
    cycles.add("fails", lambda: 1 / 0)
    with pytest.raises(EmsbenchError, match="'fails'.*ZeroDivisionError"):
        cycles.load("fails")


def test_vehicle_registry_takes_a_path_or_a_loader():
    vehicles = registry.VehicleRegistry()
    vehicles.add("by_path", "some/vehicle.yaml", "a file")
    vehicles.add("by_loader", lambda overrides: overrides)
    with pytest.raises(RegistrationError, match="YAML path or a loader"):
        vehicles.add("neither", 42)
    assert vehicles.entry("by_path").obj.name == "vehicle.yaml"
    assert vehicles.names() == ["by_loader", "by_path"]


# ---------------------------------------------------------------------------
# Convenience functions
# ---------------------------------------------------------------------------

class BoundedOptions(StrategyOptions):
    share: float = pydantic.Field(0.5, gt=0.0, lt=1.0, description="a fraction [-]")
    label: str = pydantic.Field("a", description="a label")


@pytest.fixture
def fake_registries(monkeypatch):
    """Replace the process registries by a small hand-filled set."""
    regs = Registries(registry.StrategyRegistry(), registry.CycleRegistry(),
                      registry.VehicleRegistry())
    regs.strategies.add(strategy_class("bounded", BoundedOptions))
    regs.cycles.add("flat", small_cycle)
    regs.cycles.add("hill", lambda: Cycle(name="hill", time_s=np.arange(5.0),
                                          speed_mps=np.full(5, 3.0), grade_rad=np.full(5, 0.04)))
    regs.vehicles.add("stub", lambda overrides: ("not a vehicle", overrides))
    monkeypatch.setattr(registry, "load_registries", lambda pm=None: regs)
    registry.registries.cache_clear()
    return regs


def test_make_strategy_validates_options(fake_registries):
    s = resolve.make_strategy("bounded", {"share": 0.2})
    assert s.options.share == 0.2 and s.options.label == "a"
    assert resolve.make_strategy("bounded", None).options.share == 0.5


def test_out_of_range_option_names_strategy_field_and_allowed_options(fake_registries):
    with pytest.raises(InputError) as info:
        resolve.make_strategy("bounded", {"share": 1.5})
    message = str(info.value)
    assert info.value.field == "share"
    assert "bounded" in message and "1.5" in message
    assert "allowed options: share (default 0.5), label (default 'a')" in message


def test_unknown_and_wrongly_typed_options_are_all_named(fake_registries):
    with pytest.raises(InputError) as info:
        resolve.make_strategy("bounded", {"shares": 0.3, "label": [1]})
    assert set(info.value.field.split(", ")) == {"shares", "label"}
    assert "shares: unknown option" in str(info.value)
    assert "label: Input should be a valid string (got [1])" in str(info.value)


def test_options_must_be_a_mapping(fake_registries):
    with pytest.raises(InputError, match="mapping"):
        resolve.make_strategy("bounded", [("share", 0.3)])


def test_unknown_strategy_lists_known_ones(fake_registries):
    with pytest.raises(InputError, match="known strategies: bounded"):
        resolve.make_strategy("nosuch", {})
    assert resolve.get_strategy("bounded").name == "bounded"


def test_resolve_cycle_by_name_route_and_file(fake_registries, tmp_path):
    flat = resolve.resolve_cycle("flat")
    assert flat.name == "flat" and flat.duration_s == 10.0
    route = resolve.resolve_cycle("flat*2 + hill")
    # each part starts one sampling step after the previous one ends
    assert route.duration_s == pytest.approx(10.0 + 1.0 + 10.0 + 1.0 + 4.0)
    assert route.grade_rad is not None and route.grade_rad[-1] == pytest.approx(0.04)
    csv = tmp_path / "trace.csv"
    csv.write_text("time_s,speed_kmh\n0,0\n1,36\n2,36\n")
    from_file = resolve.resolve_cycle(csv)
    assert from_file.max_speed_mps == pytest.approx(10.0)
    no_suffix = tmp_path / "trace"
    no_suffix.write_text(csv.read_text())
    assert resolve.resolve_cycle(str(no_suffix)).n_samples == 3


def test_resolve_cycle_errors_name_the_input(fake_registries):
    with pytest.raises(InputError, match="known cycles: flat, hill"):
        resolve.resolve_cycle("nosuch")
    with pytest.raises(InputError, match="known cycles: flat, hill"):
        resolve.resolve_cycle("flat+nosuch")
    with pytest.raises(InputError, match="/no/such/file.csv"):
        resolve.resolve_cycle("/no/such/file.csv")


def test_resolve_vehicle_errors_name_the_input(fake_registries):
    with pytest.raises(EmsbenchError, match="'stub'.*returned tuple"):
        resolve.resolve_vehicle("stub")
    with pytest.raises(InputError, match="known vehicles: stub"):
        resolve.resolve_vehicle("nosuch")
    with pytest.raises(InputError, match="missing.yaml"):
        resolve.resolve_vehicle("some/dir/missing.yaml")


def test_resolve_builtin_vehicle_by_name_path_and_loader():
    from emsbench.vehicle import load_vehicle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        by_name = resolve.resolve_vehicle("spa_t8")
        path = registry.registries().vehicles.get("spa_t8")
    assert by_name.name == "spa_t8"
    assert resolve.resolve_vehicle(path).name == "spa_t8"
    vehicles = registry.VehicleRegistry()
    seen = []
    vehicles.add("wrapped", lambda overrides: seen.append(overrides) or load_vehicle(path, overrides))
    assert vehicles.load("wrapped").name == "spa_t8" and seen == [None]


# ---------------------------------------------------------------------------
# Contract helper for plugin authors
# ---------------------------------------------------------------------------

def test_check_strategy_class_accepts_a_valid_class():
    check_strategy_class(strategy_class("fine", BoundedOptions))


@pytest.mark.parametrize("attrs, match", [
    ({"name": "Bad-Name"}, "lower_snake_case"),
    ({"summary": ""}, "summary"),
    ({"solve": Strategy.solve}, "solve"),
    ({"Options": type("Undocumented", (StrategyOptions,), {"__annotations__": {"x": int}, "x": 1})},
     "without a description: x"),
    ({"Options": type("Required", (StrategyOptions,), {
        "__annotations__": {"x": int}, "x": pydantic.Field(description="no default")})},
     "default options fails"),
])
def test_check_strategy_class_names_the_broken_rule(attrs, match):
    cls = type("Broken", (strategy_class("broken", BoundedOptions),), attrs)
    with pytest.raises(AssertionError, match=match):
        check_strategy_class(cls)


@pytest.fixture(scope="module")
def short_problem():
    """60 s launch, cruise at 54 km/h and stop, on the built-in spa_t8."""
    from emsbench.cycles import resample
    from emsbench.problem import Problem, Scenario
    from emsbench.vehicle import load_vehicle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        path = registry.load_registries().vehicles.get("spa_t8")
    t = np.arange(61.0)
    cycle = Cycle(name="short", time_s=t, speed_mps=np.interp(t, [0, 5, 25, 45, 60], [0, 0, 15, 15, 0]))
    return Problem(resample(cycle, 1.0), load_vehicle(path), Scenario(0.5, 0.5))


def test_check_strategy_accepts_the_builtin_baseline(short_problem):
    from emsbench.testing import check_strategy

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        baseline = resolve.get_strategy("baseline_cdcs")
    assert check_strategy(baseline, short_problem).status == "ok"


def test_check_strategy_reports_the_evaluator_verdict(short_problem):
    from emsbench.testing import check_strategy

    class Coast(Strategy):
        """Never drives: zero torque in mode 0, which cannot meet a traction demand."""

        name, summary = "coast", "zero torque everywhere"

        def solve(self, problem):
            return Decisions.zeros(problem.n_intervals)

    class Short(Coast):
        name = "short"

        def solve(self, problem):
            return Decisions.zeros(problem.n_intervals - 1)

    with pytest.raises(AssertionError, match=r"'coast': evaluator status 'infeasible'; violations:\n  \S"):
        check_strategy(Coast, short_problem)
    with pytest.raises(AssertionError, match="'short': the evaluator rejects its decisions"):
        check_strategy(Short, short_problem)


@pytest.mark.parametrize("options, words", [({"max_iterations": "abc"}, "Input should be a valid integer (got 'abc')"),
                                            ({"turbo": True}, "unknown option")])
def test_an_option_error_has_one_wording_in_a_solve_and_in_a_study(tmp_path, options, words):
    """The command line / Python API and the study validation translate an option error with the same words."""
    from emsbench.resolve import get_strategy
    from emsbench.study import StudyError, load_study

    allowed = f"allowed options: {get_strategy('ddp_ecms').Options.describe()}"
    registry.registries.cache_clear()
    with pytest.raises(InputError) as solved:
        resolve.make_strategy("ddp_ecms", options)
    assert str(solved.value).endswith(f"{words}; {allowed}")
    study = tmp_path / "s.yaml"
    (name, value), = options.items()
    study.write_text(f"strategies:\n  a: {{strategy: ddp_ecms, options: {{{name}: {value!r}}}}}\ncycles: [nedc]\n")
    with pytest.raises(StudyError) as studied:
        load_study(study)
    (err,) = [e for e in studied.value.errors if e.field == f"strategies.a.options.{name}"]
    assert err.message == f"{words}; {allowed} (strategy 'ddp_ecms')"
