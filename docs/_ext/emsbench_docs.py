"""Sphinx directives of the emsbench manual: tables made from the code, so that they stay true.

``strategy-options NAME``
    The options of a registered strategy (its ``Options`` class): name, default and description;
    ``:except-those-of: OTHER`` leaves out the options OTHER has too.
``strategy-list``
    Every built-in strategy with its summary and plugin.
"""

from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective


def _text(text: str) -> str:
    return " ".join(str(text).split())


class Code(str):
    """A cell shown as inline code."""


def _default(field) -> str | Code:
    if field.is_required():
        return "(required)"
    value = field.get_default(call_default_factory=True)
    return "(none)" if value is None else Code(repr(value))


def _entry(cell: str) -> nodes.entry:
    para = nodes.paragraph()
    para += nodes.literal(text=cell) if isinstance(cell, Code) else nodes.Text(cell)
    return nodes.entry("", para)


class _TableDirective(SphinxDirective):
    def _render(self, header: list[str], rows: list[list[str]], widths: list[int]) -> list[nodes.Node]:
        """A docutils table (built as nodes, so it works in Markdown and reStructuredText pages alike)."""
        table = nodes.table(classes=["table"])
        group = nodes.tgroup(cols=len(header))
        table += group
        group.extend(nodes.colspec(colwidth=w) for w in widths)
        head = nodes.thead()
        head += nodes.row("", *(_entry(h) for h in header))
        body = nodes.tbody()
        body.extend(nodes.row("", *(_entry(c) for c in row)) for row in rows)
        group += head
        group += body
        return [table]


class StrategyOptions(_TableDirective):
    """The options table of one registered strategy."""

    required_arguments = 1
    has_content = False
    option_spec = {"except-those-of": directives.unchanged_required}

    def run(self) -> list[nodes.Node]:
        from emsbench.registry import registries

        regs = registries().strategies
        cls = regs.get(self.arguments[0])  # an unknown name fails the build
        fields = dict(cls.Options.model_fields)
        if "except-those-of" in self.options:  # only the options beyond another strategy's
            shared = regs.get(self.options["except-those-of"]).Options.model_fields
            fields = {k: f for k, f in fields.items() if k not in shared}
        if not fields:
            return [nodes.paragraph(text=f"{cls.name} takes no options beyond these.")]
        rows = [[Code(name), _default(f), _text(f.description or "")] for name, f in fields.items()]
        return self._render(["option", "default", "what it sets"], rows, [20, 15, 65])


class StrategyList(_TableDirective):
    """Every built-in strategy: name, summary, plugin."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from emsbench.registry import registries

        rows = [[Code(e.name), _text(e.obj.summary), Code(e.plugin)]
                for e in registries().strategies.entries() if e.distribution == "emsbench"]  # the built-ins only
        return self._render(["strategy", "what it does", "plugin"], rows, [20, 65, 15])


def setup(app):
    app.add_directive("strategy-options", StrategyOptions)
    app.add_directive("strategy-list", StrategyList)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
