"""Meta-tests keeping the plugin surface documented.

Every hook specification states its exact signature in its docstring, and
the call form of its ``register`` argument matches the registry method
behind it; the plugin page of the documentation shows every hook, and the toolkit tutorial's
code is the example plugin's.
"""

from __future__ import annotations

import inspect
import json

import pytest
from docs_pages import code_blocks, read_page
from helpers import EXAMPLE_PLUGIN

from emsbench import PROJECT_NAME, hookspecs, registry

SPECS = {name: fn for name, fn in vars(hookspecs).items()
         if callable(fn) and hasattr(fn, f"{PROJECT_NAME}_spec")}
REGISTRY_OF = {"register_strategies": registry.StrategyRegistry,
               "register_cycles": registry.CycleRegistry,
               "register_vehicles": registry.VehicleRegistry}
#: the pages these tests read (they fail if a page is missing)
PLUGIN_PAGE = "docs/extending/plugins.md"
TOOLKIT_PAGE = "docs/extending/toolkit.md"


def _call_form(method) -> str:
    """``register(a, b, c="")`` from the public parameters of a registry's ``add``."""
    parts = []
    for p in list(inspect.signature(method).parameters.values())[1:]:
        if p.kind is p.KEYWORD_ONLY:
            continue  # ``origin`` is bound by the registry, not passed by plugins
        parts.append(p.name if p.default is p.empty else f"{p.name}={json.dumps(p.default)}")
    return f"register({', '.join(parts)})"


def test_the_three_hooks_are_specified():
    assert set(SPECS) == set(REGISTRY_OF)


@pytest.mark.parametrize("name", sorted(REGISTRY_OF))
def test_hookspec_docstring_states_its_signature(name):
    fn = SPECS[name]
    signature = f"{name}({', '.join(inspect.signature(fn).parameters)})"
    doc = inspect.getdoc(fn) or ""
    assert doc.splitlines()[0] == signature, f"first docstring line of {name} must be {signature!r}"


@pytest.mark.parametrize("name", sorted(REGISTRY_OF))
def test_hookspec_docstring_shows_how_to_call_register(name):
    expected = _call_form(REGISTRY_OF[name].add)
    assert expected in (inspect.getdoc(SPECS[name]) or ""), (
        f"{name}'s docstring must show the call {expected!r} accepted by the registry")


@pytest.mark.parametrize("name", sorted(REGISTRY_OF))
def test_hookspec_bodies_are_docstring_only(name):
    source = inspect.getsource(SPECS[name])
    body = source.split('"""', 2)[2]  # whatever follows the docstring
    assert body.strip() == "", f"{name} must have no code besides its docstring"


def test_the_plugin_page_shows_the_hooks():
    code = "\n".join(b.code for b in code_blocks(read_page(PLUGIN_PAGE), "python"))
    missing = [name for name in SPECS if f"def {name}(register)" not in code]
    assert not missing, f"{PLUGIN_PAGE}'s example does not implement: {', '.join(missing)}"


def test_the_toolkit_tutorial_is_the_example_plugins_code():
    """The tutorial's strategies are the example plugin's, which the contract suite and
    tests/cli/test_example_plugin.py run: every Python block of the page is in that file."""
    blocks = [b.code for b in code_blocks(read_page(TOOLKIT_PAGE), "python")]
    source = (EXAMPLE_PLUGIN / "emsbench_example_plugin.py").read_text("utf-8")
    assert any('name = "thermostat"' in b for b in blocks) and any('name = "feedback_ecms"' in b for b in blocks)
    for block in blocks:
        assert block in source, f"{TOOLKIT_PAGE} block not in the example plugin:\n{block[:300]}"
