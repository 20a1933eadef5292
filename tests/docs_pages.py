"""The documentation's pages for the tests that read them: pages, sections and fenced code blocks.

A test that reads a page or a section *fails* when it is missing (a moved
or renamed page must take its test along), it never skips.  The rules for
examples (which blocks run, which are parsed) are in
docs/developer/documentation.md.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest
from helpers import REPO_ROOT

DOCS = REPO_ROOT / "docs"
#: Markdown files outside docs/ whose examples are tested too
FRONT = ("README.md", "CHANGELOG.md")

_FENCE = re.compile(r"^(?P<fence>`{3,})(?P<info>[^`\n]*)\n(?P<body>.*?)^(?P=fence)[ \t]*$", re.M | re.S)
_HEADING = re.compile(r"^(?P<level>#{1,6}) +(?P<title>.+?)[ \t]*$", re.M)


@dataclass(frozen=True)
class Block:
    """One fenced code block: its language (the info string's first word), code and 1-based first line."""

    lang: str
    code: str
    line: int
    #: text between the end of the previous block (or the page's start) and this one
    before: str


def pages() -> list[str]:
    """Every Markdown page of the site, relative to the repository, and the front files."""
    found = sorted(p.relative_to(REPO_ROOT).as_posix() for p in DOCS.rglob("*.md") if "_build" not in p.parts)
    return [*FRONT, *found]


def read_page(rel: str) -> str:
    """The text of a page (path relative to the repository); the calling test fails if it is missing."""
    path = REPO_ROOT / rel
    if not path.is_file():
        pytest.fail(f"{rel} is missing, and a test reads its examples: move the test along with the page")
    return path.read_text("utf-8")


def _mask_fences(text: str) -> str:
    """The text with fenced blocks blanked out (same length), so '#' lines in code are no headings."""
    return _FENCE.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def section(text: str, title: str, page: str = "page") -> str:
    """The part of `text` under the heading `title` (any level), up to the next heading of that level or higher."""
    masked = _mask_fences(text)
    heads = list(_HEADING.finditer(masked))
    for k, h in enumerate(heads):
        if h.group("title").strip() == title:
            level = len(h.group("level"))
            end = next((n.start() for n in heads[k + 1:] if len(n.group("level")) <= level), len(text))
            return text[h.end():end]
    pytest.fail(f"{page} has no section {title!r}, and a test reads it: move the test along with the section")


def code_blocks(text: str, lang: str | None = None) -> list[Block]:
    """The fenced code blocks of `text` (of one language if `lang` is given), in page order."""
    out, last = [], 0
    for m in _FENCE.finditer(text):
        info = m.group("info").strip()
        word = info.split()[0] if info else ""
        word = word[1:-1] if word.startswith("{") and word.endswith("}") else word
        block = Block(word, m.group("body"), text.count("\n", 0, m.start()) + 1, text[last:m.start()])
        last = m.end()
        if lang is None or word == lang:
            out.append(block)
    return out
