"""YAML input files: a line-recording reader and an error collector, for vehicle and study files alike.

:func:`read_yaml_tree` parses a file into plain Python values and records the
1-based line of every dotted key (``battery.capacity_ah``, ``cycles[2]``);
:func:`line_of` finds the line of a key or of its closest parent;
:class:`ErrorCollector` gathers every problem of a file, each naming the
file, the line and the dotted key, and raises them together as
:class:`~emsbench.errors.InputErrors`.  The reader refuses what a safe tool
must: alias bombs, excessive nesting, non-name keys and duplicate keys.
"""

from __future__ import annotations

import pathlib
import re
from os import PathLike
from typing import Any

import yaml

from emsbench.errors import InputError, InputErrors

MAX_YAML_NODES = 100_000  # guards against alias bombs
MAX_YAML_DEPTH = 32
_STR_TAG = "tag:yaml.org,2002:str"


# ---------------------------------------------------------------------------
# YAML with line numbers
# ---------------------------------------------------------------------------

class _YamlLoader(yaml.SafeLoader):
    """Safe loader that also reads ``1e3`` and ``2.5e3`` (no dot / no exponent sign) as floats."""


_YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _plain(node: yaml.Node, key: str, lines: dict[str, int], loader: _YamlLoader,
           count: list[int], depth: int) -> Any:
    """Turn a composed YAML node into plain Python values, recording the line of every key."""
    count[0] += 1
    line = node.start_mark.line + 1
    if count[0] > MAX_YAML_NODES or depth > MAX_YAML_DEPTH:
        raise InputError("the YAML document is too large or too deeply nested (recursive aliases?)",
                         source=loader.name, line=line, field=key or None)
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for knode, vnode in node.value:
            kline = knode.start_mark.line + 1
            if not isinstance(knode, yaml.ScalarNode) or knode.tag != _STR_TAG:
                raise InputError("keys must be plain names (merge keys, numbers and lists are not allowed)",
                                 source=loader.name, line=kline, field=key or None)
            sub = f"{key}.{knode.value}" if key else knode.value
            if knode.value in out:
                raise InputError(f"duplicate key '{knode.value}' (first given on line {lines[sub]})",
                                 source=loader.name, line=kline, field=sub)
            lines[sub] = kline
            out[knode.value] = _plain(vnode, sub, lines, loader, count, depth + 1)
        return out
    if isinstance(node, yaml.SequenceNode):
        items = []
        for i, item in enumerate(node.value):
            lines[f"{key}[{i}]"] = item.start_mark.line + 1
            items.append(_plain(item, f"{key}[{i}]", lines, loader, count, depth + 1))
        return items
    try:
        return loader.construct_object(node, deep=True)
    except (ValueError, TypeError, OverflowError, KeyError, AttributeError, IndexError) as exc:
        # the safe constructor fails like this on e.g. an impossible date 2020-13-45 or "!!bool maybe"
        raise InputError(f"cannot read value {node.value!r}: {exc}", source=loader.name, line=line,
                         field=key or None) from None


def read_yaml_tree(path: str | PathLike, what: str = "vehicle") -> tuple[dict, dict[str, int], str]:
    """Parse a YAML file into a plain tree, the line of every dotted key, and its text.

    The line-recording reader shared by vehicle and study files; ``what``
    names the kind of file in messages.

    Raises
    ------
    InputError
        If the file cannot be read, is not UTF-8, is not valid YAML (with the
        line of the syntax error) or has duplicate or non-name keys.
    """
    path = pathlib.Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {what} file: {exc.strerror or exc}", source=source) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", source=source,
                         line=raw[:exc.start].count(b"\n") + 1) from None
    loader = None
    try:
        loader = _YamlLoader(text)
        loader.name = source
        node = loader.get_single_node()
        if node is None:
            raise InputError(f"empty {what} file", source=source)
        lines: dict[str, int] = {}
        tree = _plain(node, "", lines, loader, [0], 0)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = ", ".join(str(s) for s in (exc.context, exc.problem) if s) or str(exc)
        raise InputError(f"invalid YAML: {what}", source=source,
                         line=mark.line + 1 if mark else None) from None
    except yaml.YAMLError as exc:  # ReaderError: control characters and the like
        pos = getattr(exc, "position", None)
        line = text[:pos].count("\n") + 1 if isinstance(pos, int) else None
        raise InputError(f"invalid YAML: {exc}", source=source, line=line) from None
    except RecursionError:
        raise InputError("the YAML document is too deeply nested", source=source) from None
    finally:
        if loader is not None:
            loader.dispose()
    return tree, lines, text


def line_of(lines: dict[str, int], key: str) -> int | None:
    """Line of the dotted ``key``, else of its closest parent present in ``lines``."""
    while key:
        if key in lines:
            return lines[key]
        cut = max(key.rfind("."), key.rfind("["))
        if cut <= 0:
            return None
        key = key[:cut]
    return None


class ErrorCollector:
    """Gathers the problems of one file, each as an :class:`InputError` with its line and dotted key."""

    def __init__(self, source: str, lines: dict[str, int] | None = None) -> None:
        self.source = source
        self.lines = lines or {}
        self.errors: list[InputError] = []

    def line(self, key: str) -> int | None:
        return line_of(self.lines, key) if key else None

    def add(self, key: str, message: str) -> None:
        self.errors.append(InputError(message, source=self.source, line=self.line(key), field=key or None))

    def add_error(self, exc: InputError) -> None:
        """Record an error raised elsewhere (every error of an :class:`InputErrors`)."""
        self.errors.extend(exc.errors if isinstance(exc, InputErrors) else [exc])

    def raise_if_any(self, cls: type[InputErrors] = InputErrors) -> None:
        if self.errors:
            raise cls(self.errors)
