"""Every example of the documentation runs or parses (the rules: docs/developer/documentation.md).

- ```python blocks run, each page's blocks in order in one namespace, in a
  fresh folder that holds a copy of the repository's studies/; where a
  python block is followed by a ```text block with nothing but "It prints:"
  (or nothing) between them, the printed output must be that text, numbers
  to 1 % (the figures move a little with the model; the words do not).
- ```sh blocks: every command that starts with ``emsbench`` (or
  ``python -m emsbench``) is parsed by the real argument parser, and holds
  no placeholder: a synopsis with NAME, [optional] parts or a|b goes into a
  ```text block.
- ```text blocks that are a synopsis (lines starting with ``emsbench ``)
  name only options the command has.
- ```yaml blocks that are a study file (with ``strategies`` and ``cycles``)
  validate.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import shlex
import shutil

import pytest
import yaml
from docs_pages import code_blocks, pages, read_page
from helpers import REPO_ROOT

#: pages whose examples must be there: a page that loses them (or goes) fails here
PAGES_WITH_PYTHON = ("README.md", "docs/getting-started.md", "docs/user/python.md", "docs/extending/plugins.md",
                     "docs/extending/toolkit.md")
PAGES_WITH_COMMANDS = ("README.md", "docs/getting-started.md", "docs/user/command-line.md", "docs/user/studies.md",
                       "docs/user/cycles.md", "docs/performance.md")
SHELLS = ("sh", "shell", "bash", "console")
_PLACEHOLDER = re.compile(r"^(?:[A-Z][A-Z0-9_]*(?:[.|][A-Za-z0-9_.|]*)?|[A-Z_]+=[A-Z_]+|.*\[.*\].*|.*\|.*)$")
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _python_pages() -> list[str]:
    return [p for p in pages() if (REPO_ROOT / p).is_file() and code_blocks(read_page(p), "python")]


def _shell_pages() -> list[str]:
    return [p for p in pages()
            if (REPO_ROOT / p).is_file() and any(b.lang in SHELLS for b in code_blocks(read_page(p)))]


def test_the_pages_with_examples_have_them():
    for page in PAGES_WITH_PYTHON:
        assert code_blocks(read_page(page), "python"), f"{page} has no ```python example any more"
    for page in PAGES_WITH_COMMANDS:
        assert any(b.lang in SHELLS for b in code_blocks(read_page(page))), f"{page} has no ```sh example any more"


def _same_output(printed: str, shown: str) -> bool:
    """Equal word for word, with every number within 1 % (or 1e-9) of the shown one."""
    a, b = printed.split(), shown.split()
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if x == y:
            continue
        nx, ny = _NUMBER.findall(x), _NUMBER.findall(y)
        if _NUMBER.sub("#", x) != _NUMBER.sub("#", y) or len(nx) != len(ny):
            return False
        if not all(math.isclose(float(p), float(q), rel_tol=0.01, abs_tol=1e-9) for p, q in zip(nx, ny)):
            return False
    return True


@pytest.fixture
def in_fresh_folder(tmp_path):
    shutil.copytree(REPO_ROOT / "studies", tmp_path / "studies", ignore=shutil.ignore_patterns("runs"))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        yield tmp_path
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("page", _python_pages())
def test_the_python_examples_run(page, in_fresh_folder):
    text = read_page(page)
    blocks = code_blocks(text)
    namespace: dict = {"__name__": "__docs__"}
    for k, block in enumerate(blocks):
        if block.lang != "python":
            continue
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(block.code, f"{page}:{block.line}", "exec"), namespace)
        after = blocks[k + 1] if k + 1 < len(blocks) else None
        if after is not None and after.lang == "text" and after.before.strip() in ("", "It prints:"):
            assert _same_output(out.getvalue(), after.code), (
                f"{page}:{block.line}: the example prints\n{out.getvalue()}\nbut the page shows\n{after.code}")


def _commands(code: str):
    """(line, argv) of every emsbench command in a shell block; continuation lines joined."""
    for line in code.replace("\\\n", " ").splitlines():
        words = shlex.split(line, comments=True)
        command: list[str] = []
        for w in [*words, ";"]:
            if w in ("&&", "||", ";", "|"):
                while command and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", command[0]):
                    command.pop(0)  # VAR=value before the command
                if command[:1] == ["emsbench"]:
                    yield line, command[1:]
                elif command[:3] == ["python", "-m", "emsbench"]:
                    yield line, command[3:]
                command = []
            else:
                command.append(w)


@pytest.mark.parametrize("page", _shell_pages())
def test_the_commands_parse(page):
    from emsbench.cli import build_parser

    parser = build_parser()
    checked = 0
    for block in code_blocks(read_page(page)):
        if block.lang not in SHELLS:
            continue
        for line, argv in _commands(block.code):
            placeholders = [w for w in argv if _PLACEHOLDER.match(w)]
            assert not placeholders, (f"{page}:{block.line}: {line!r} has placeholders {placeholders}: "
                                      "put a synopsis into a ```text block, or give real names")
            try:
                with contextlib.redirect_stderr(io.StringIO()) as err:
                    parser.parse_args(argv)
            except SystemExit:
                pytest.fail(f"{page}:{block.line}: {line!r} does not parse: {err.getvalue().strip()}")
            checked += 1
    assert checked or page not in PAGES_WITH_COMMANDS


def _options(parser) -> dict[str, set[str]]:
    """The option strings of the program (key '') and of each subcommand."""
    import argparse

    out = {"": {s for a in parser._actions for s in a.option_strings}}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out[name] = {s for a in sub._actions for s in a.option_strings}
    return out


@pytest.mark.parametrize("page", [p for p in pages() if (REPO_ROOT / p).is_file()])
def test_synopses_name_real_options(page):
    from emsbench.cli import build_parser

    known = _options(build_parser())
    for block in code_blocks(read_page(page), "text"):
        for line in block.code.splitlines():
            if not line.startswith("emsbench "):
                continue
            words = line.split("#", 1)[0].split()[1:]
            command = next((w for w in words if w in known and w), None)
            assert command, f"{page}:{block.line}: {line!r} names no emsbench command"
            for flag in re.findall(r"(?<![\w-])(--?[a-z][a-z-]*)", " ".join(words)):
                assert flag in known[command] | known[""], f"{page}:{block.line}: {command} has no option {flag}"


def _study_blocks():
    for page in pages():
        if not (REPO_ROOT / page).is_file():
            continue
        for block in code_blocks(read_page(page), "yaml"):
            spec = yaml.safe_load(block.code)
            if isinstance(spec, dict) and {"strategies", "cycles"} <= set(spec):
                yield pytest.param(page, block, id=f"{page}:{block.line}")


@pytest.mark.parametrize(("page", "block"), list(_study_blocks()))
def test_the_study_files_validate(page, block, tmp_path):
    from emsbench.study import load_study

    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "hill.csv").write_text("time_s,speed_kmh\n0,0\n1,5\n2,10\n3,10\n")
    path = tmp_path / "study.yaml"
    path.write_text(block.code)
    assert load_study(path).expand()


def test_the_results_page_lists_every_variable():
    """docs/user/results.md names every metric and time-series variable a results file can hold."""
    from emsbench.model.evaluator import TIMESERIES_VARIABLES
    from emsbench.results import METRIC_VARIABLES, OPTIONAL_METRIC_VARIABLES

    text = read_page("docs/user/results.md")
    names = [*METRIC_VARIABLES, *OPTIONAL_METRIC_VARIABLES, *TIMESERIES_VARIABLES, "planned_soc"]
    missing = [n for n in names if f"| `{n}` |" not in text]
    assert not missing, f"docs/user/results.md does not list {missing}"
