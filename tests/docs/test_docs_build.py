"""The documentation site builds with warnings as errors, and says what the API's public names are.

The build runs here, inside the test suite, because CI runs only the README's
test command; the ``test`` extra installs the ``docs`` extra for it.  A
missing Sphinx or extension fails the test: it does not skip.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib

import pytest
from helpers import REPO_ROOT

#: what the build needs, as the docs extra installs it
NEEDED = ("sphinx", "myst_parser", "numpydoc", "pydata_sphinx_theme")
#: the public names the API reference must document, by the page that holds them
PUBLIC = {
    "api/python.html": ["emsbench.solve", "emsbench.run_study", "emsbench.open_results"],
    "api/errors.html": ["emsbench.InputError", "emsbench.InfeasibleError", "emsbench.EmsbenchError"],
    "api/strategy.html": ["emsbench.strategy.Strategy", "emsbench.strategy.StrategyOptions",
                          "emsbench.strategy.Decisions", "emsbench.strategy.Status"],
    "api/problem.html": ["emsbench.problem.Problem", "emsbench.problem.Scenario"],
    "api/toolkit.html": ["emsbench.toolkit.split_candidates", "emsbench.toolkit.admissible_splits",
                         "emsbench.toolkit.best_split", "emsbench.toolkit.battery_step",
                         "emsbench.toolkit.modes_where", "emsbench.toolkit.to_decisions"],
    "api/plugins.html": ["emsbench.hookspecs.register_strategies", "emsbench.hookspecs.register_cycles",
                         "emsbench.hookspecs.register_vehicles", "emsbench.testing.check_strategy"],
}


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built from docs/ into a fresh folder, as `sphinx-build -W --keep-going -b html` does."""
    for name in NEEDED:
        try:
            __import__(name)
        except ImportError:
            pytest.fail(f"{name} is not installed: python -m pip install '.[docs]' (the test extra includes it)")
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                           "-d", str(out / ".doctrees"), str(REPO_ROOT / "docs"), str(out / "html")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"the docs build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return out / "html"


def test_the_site_builds_without_a_warning(site):
    assert (site / "index.html").is_file()
    for page in ("getting-started", "user/studies", "theory/model", "extending/toolkit", "validation/thesis",
                 "performance", "developer/design", "api/index", "changelog"):
        assert (site / f"{page}.html").is_file(), f"{page} was not built"


@pytest.mark.parametrize("page", sorted(PUBLIC))
def test_the_api_reference_documents_the_public_names(site, page):
    html = (site / page).read_text("utf-8")
    ids = set(re.findall(r'id="([^"]+)"', html))
    missing = [name for name in PUBLIC[page] if name not in ids]
    assert not missing, f"{page} does not document {missing}"


def test_the_strategy_tables_come_from_the_code(site):
    from emsbench.registry import registries

    html = (site / "theory" / "strategies.html").read_text("utf-8")
    builtin = [e.name for e in registries().strategies.entries() if e.distribution == "emsbench"]
    assert html.count("<table") >= 8 and "list-table" not in html  # tables, not their source as text
    assert builtin and all(f">{name}<" in html for name in builtin)
    assert "soc_points" in html and "horizon_s" in html  # options of global_dp and ddp_ecms_mpc


def test_the_docs_extra_installs_the_build_and_the_test_extra_includes_it():
    extras = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    docs = " ".join(extras["docs"]).lower().replace("-", "_")
    assert all(name in docs for name in NEEDED), extras["docs"]
    assert any(dep.replace(" ", "").startswith("emsbench[docs]") for dep in extras["test"]), extras["test"]
