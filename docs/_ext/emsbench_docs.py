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
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _default(field) -> str:
    if field.is_required():
        return "(required)"
    value = field.get_default(call_default_factory=True)
    return "(none)" if value is None else f"``{value!r}``"


class _TableDirective(SphinxDirective):
    def _render(self, header: list[str], rows: list[list[str]], widths: str) -> list[nodes.Node]:
        lines = [".. list-table::", "   :header-rows: 1", f"   :widths: {widths}", ""]
        for row in [header, *rows]:
            lines.append(f"   * - {row[0]}")
            lines.extend(f"     - {cell}" for cell in row[1:])
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="emsbench_docs"), self.content_offset, container)
        return container.children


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
        rows = [[f"``{name}``", _default(f), _cell(f.description or "")] for name, f in fields.items()]
        return self._render(["option", "default", "what it sets"], rows, "20 15 65")


class StrategyList(_TableDirective):
    """Every built-in strategy: name, summary, plugin."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from emsbench.registry import registries

        rows = [[f"``{e.name}``", _cell(e.obj.summary), f"``{e.plugin}``"]
                for e in registries().strategies.entries() if e.distribution == "emsbench"]  # the built-ins only
        return self._render(["strategy", "what it does", "plugin"], rows, "20 65 15")


def setup(app):
    app.add_directive("strategy-options", StrategyOptions)
    app.add_directive("strategy-list", StrategyList)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
