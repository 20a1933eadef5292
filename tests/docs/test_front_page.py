"""The README is the front page: short, with the two set-up commands CI runs, and links that resolve."""

from __future__ import annotations

import re

import pytest
from docs_pages import pages, read_page
from helpers import REPO_ROOT

MAIN_JOB = "python -m pip install . && emsbench run studies/quickstart.yaml"
TEST_COMMAND = 'python -m pip install ".[test]" && python -m pytest -q'
_LINK = re.compile(r"\[[^\]]*\]\((?P<target>[^)\s]+)\)")


def test_the_readme_is_a_front_page():
    text = read_page("README.md")
    assert len(text.splitlines()) <= 200
    blocks = re.findall(r"^```\n(.*?)^```", text, re.M | re.S)
    assert f"{MAIN_JOB}\n" in blocks and f"{TEST_COMMAND}\n" in blocks


def test_ci_runs_the_readmes_test_command():
    script = read_page(".ci/run")
    assert script.rstrip().splitlines()[-1] == TEST_COMMAND


@pytest.mark.parametrize("page", pages())
def test_relative_links_resolve(page):
    """Links between the Markdown files work on a code host as in the site: each names a file that exists."""
    text = re.sub(r"^```.*?^```", "", read_page(page), flags=re.M | re.S)
    broken = []
    for m in _LINK.finditer(text):
        target = m.group("target").split("#", 1)[0]
        if not target or re.match(r"^[a-z]+:", target):
            continue  # an anchor on the same page, or a URL
        if not (REPO_ROOT / page).parent.joinpath(target).resolve().exists():
            broken.append(m.group("target"))
    assert not broken, f"{page} links to missing files: {broken}"
