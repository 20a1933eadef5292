"""The package's shape: no import cycle, modules and functions of a readable size, the core names no strategy.

Imports are read from the source (``ast``), module-level and function-local
alike, so a cycle hidden inside a function is found too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import emsbench

PACKAGE = Path(emsbench.__file__).resolve().parent
MAX_LINES = 500
MAX_FUNCTION_LINES = 80
#: declarations, exempt from the function limit: their length is the list of what they declare
DECLARATIONS = {"emsbench.cli.parser.build_parser"}
#: Parts of the package that judge, compare and run: they must find strategies through the registry.
CORE = ("study", "results", "model", "problem.py", "single.py", "executors.py")


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = ["emsbench", *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """emsbench modules that ``name`` imports (resolving relative imports)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("emsbench")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("emsbench"):
                continue
            for a in node.names:  # "from pkg import module" imports a module
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in known else mod)
    return {m for m in out if m in known and m != name}


def test_no_import_cycle():
    mods = _modules()
    known = set(mods)
    graph = {n: _imports(n, p, known) for n, p in mods.items()}
    # a package's __init__ re-exporting its own submodules is not a cycle of the design
    for n in graph:
        graph[n] = {m for m in graph[n] if not (n.startswith(m + ".") and mods[m].name == "__init__.py")}
    seen: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        seen[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if seen.get(m) == 1:
                cycle = stack[stack.index(m):] + [m]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if m not in seen:
                visit(m)
        stack.pop()
        seen[n] = 2

    for n in sorted(graph):
        if n not in seen:
            visit(n)


def _sources() -> dict[str, Path]:
    """Every module of the package and of the built-in plugins (``emsbench.plugins``), by name."""
    from helpers import REPO_ROOT

    plugins = {f"emsbench.plugins.{p.stem}": p for p in (REPO_ROOT / "plugins").glob("*.py") if p.stem != "__init__"}
    return {**_modules(), **plugins}


def test_modules_stay_readable():
    long = {n: len(p.read_text().splitlines()) for n, p in _sources().items()}
    assert {n: k for n, k in long.items() if k > MAX_LINES} == {}


def test_functions_stay_readable():
    """No function over MAX_FUNCTION_LINES lines (docstring included), but for the declarations."""
    long = {}
    for name, path in _sources().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                size = node.end_lineno - node.lineno + 1
                if size > MAX_FUNCTION_LINES and f"{name}.{node.name}" not in DECLARATIONS:
                    long[f"{name}.{node.name}"] = size
    assert long == {}


def test_the_core_names_no_builtin_strategy():
    """study/, results/, the judge and the physics find strategies through the registry only."""
    from emsbench.registry import registries

    names = set(registries().strategies.names())
    assert {"global_dp", "ddp_ecms", "baseline_cdcs"} <= names
    offenders = []
    for n, p in _modules().items():
        rel = p.relative_to(PACKAGE).as_posix()
        if not any(rel == c or rel.startswith(c + "/") for c in CORE):
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
                offenders.append(f"{rel}:{node.lineno}: {node.value!r}")
    assert offenders == []


def test_the_global_optimum_is_a_role():
    from emsbench.registry import registries

    regs = registries().strategies
    optima = [n for n in regs.names() if regs.get(n).global_optimum]
    assert optima == ["global_dp"]


def test_every_subpackage_is_installed():
    """A non-editable install ships only the packages pyproject.toml lists: every folder of the package must be."""
    import tomllib

    from helpers import REPO_ROOT

    listed = set(tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    source = REPO_ROOT / "framework"  # the source tree, not the installed copy (which lacks what is not listed)
    folders = {".".join(["emsbench", *p.parent.relative_to(source).parts]) for p in source.rglob("__init__.py")}
    assert folders and folders - listed == set()


#: the decorators that compile a function with numba: numba's own and the package's lazy ones
NUMBA_DECORATORS = {"_jit", "_jit_inline", "njit", "jit", "vectorize", "guvectorize", "generated_jit", "cfunc",
                    "stencil"}
#: a compiled function's arguments at most: more are grouped into named structures (docs/developer/kernels.md)
MAX_KERNEL_ARGS = 8


def _decorator_name(node) -> str:
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _long_kernels(tree: ast.AST) -> list[tuple[int, str, int]]:
    """(line, name, number of parameters) of each numba-compiled function of ``tree`` with more than
    :data:`MAX_KERNEL_ARGS` parameters (``*args`` and ``**kwargs`` count one each)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and any(
                _decorator_name(d) in NUMBA_DECORATORS for d in node.decorator_list):
            a = node.args
            n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
            if n > MAX_KERNEL_ARGS:
                out.append((node.lineno, node.name, n))
    return out


def test_the_check_of_the_kernels_arguments_finds_a_long_one():
    source = ("@_jit\ndef long(a, b, c, d, e, f, g, h, i):\n    pass\n\n"
              "@numba.njit(cache=True)\ndef wide(a, b, c, d, e, f, g, h, *rest):\n    pass\n\n"
              "@_jit_inline\ndef short(a, b, c, d, e, f, g, h):\n    pass\n\n"
              "def plain(a, b, c, d, e, f, g, h, i):\n    pass\n")
    assert [name for _, name, _ in _long_kernels(ast.parse(source))] == ["long", "wide"]


def test_kernels_take_at_most_eight_arguments():
    """Every compiled function of the package and of the built-in plugins takes at most eight arguments: longer
    lists are grouped into named structures per component (a battery, a grid, the split candidates, ...)."""
    import emsbench.plugins

    roots = (PACKAGE, Path(emsbench.plugins.__file__).resolve().parent)
    long = [f"{p.relative_to(root.parent)}:{line}: {name} ({n} arguments)" for root in roots
            for p in sorted(root.rglob("*.py")) for line, name, n in _long_kernels(ast.parse(p.read_text()))]
    assert long == []
