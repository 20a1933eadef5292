"""Small HTML pieces of the report: the results' Markdown tables as HTML, key-value and grid tables, code.

Plain string building with :func:`html.escape` on every value; no template engine.
"""

from __future__ import annotations

import html
import re
from typing import Any

from emsbench.strategy import Status

NUM = ' class="num"'
_STATUS_WORDS = {str(s) for s in Status} | {"missing"}  # "missing": a pair the study left out

def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    out = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", out)
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", out)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _table_html(lines: list[str], css: str) -> str:
    headers, aligns, rows = _cells(lines[0]), _cells(lines[1]), [_cells(ln) for ln in lines[2:]]
    numeric = [a.endswith(":") for a in aligns]

    def cell(tag: str, text: str, j: int) -> str:
        cls = ["num"] if j < len(numeric) and numeric[j] else []
        if tag == "td" and text in _STATUS_WORDS:
            cls += ["status", f"status-{text}"]
        attr = f' class="{" ".join(cls)}"' if cls else ""
        return f"<{tag}{attr}>{_inline(text)}</{tag}>"

    head = "".join(cell("th", h, j) for j, h in enumerate(headers))
    body = "\n".join("<tr>" + "".join(cell("td", c, j) for j, c in enumerate(r)) + "</tr>" for r in rows)
    return (f'<div class="table-wrap"><table class="{css}">\n<thead><tr>{head}</tr></thead>\n'
            f"<tbody>\n{body}\n</tbody></table></div>")


def markdown_html(text: str, *, heading_offset: int = 1, skip_title: bool = True,
                  table_class: str = "results-table") -> str:
    """The Markdown that :mod:`emsbench.results.tables` writes, as HTML.

    Headings, paragraphs (``**bold**``, `` `code` ``), lists of ``- `` items
    and pipe tables (``---:`` marks a numeric column).  Heading levels are
    moved down by `heading_offset`; with `skip_title` the level-1 heading (the
    study's name, which the report shows already) is left out.
    """
    parts: list[str] = []
    for block in re.split(r"\n\s*\n", text.strip()):
        lines = [ln for ln in block.splitlines() if ln.strip()]
        if not lines:
            continue
        first = lines[0]
        m = re.match(r"^(#{1,6})\s+(.*)$", first)
        if m and len(lines) == 1:
            level = len(m.group(1))
            if level == 1 and skip_title:
                continue
            tag = f"h{min(6, level + heading_offset)}"
            parts.append(f"<{tag}>{_inline(m.group(2))}</{tag}>")
        elif all(ln.lstrip().startswith("|") for ln in lines) and len(lines) >= 2:
            parts.append(_table_html(lines, table_class))
        elif all(ln.startswith("- ") for ln in lines):
            parts.append('<ul class="notes">' + "".join(f"<li>{_inline(ln[2:])}</li>" for ln in lines) + "</ul>")
        else:
            parts.append(f"<p>{_inline(' '.join(ln.strip() for ln in lines))}</p>")
    return "\n".join(parts)


def count_markdown_tables(text: str) -> int:
    """The number of pipe tables in a Markdown text (one alignment row each)."""
    return sum(1 for ln in text.splitlines() if re.match(r"^\|(\s*:?-{3,}:?\s*\|)+\s*$", ln.strip()))


def kv_table(rows: list[tuple[str, str]], css: str = "kv") -> str:
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f'<div class="table-wrap"><table class="{css}"><tbody>{body}</tbody></table></div>'


def grid_table(headers: list[str], rows: list[list[str]], numeric: list[bool], css: str) -> str:
    def cells(tag: str, values: list[str]) -> str:
        return "".join(f"<{tag}{NUM if n else ''}>{v}</{tag}>" for v, n in zip(values, numeric))
    body = "".join(f"<tr>{cells('td', r)}</tr>" for r in rows)
    return (f'<div class="table-wrap"><table class="{css}"><thead><tr>{cells("th", [html.escape(h) for h in headers])}'
            f"</tr></thead><tbody>{body}</tbody></table></div>")


def code(text: Any) -> str:
    return f"<code>{html.escape(str(text))}</code>"


def details(summary: str, body: str) -> str:
    return f"<details><summary>{html.escape(summary)}</summary><pre>{html.escape(body)}</pre></details>"
