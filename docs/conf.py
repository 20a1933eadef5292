"""Sphinx configuration of the emsbench manual (Markdown pages through myst-parser).

Built by ``python -m sphinx -W --keep-going -b html docs docs/_build/html``; the
test suite builds it the same way (``tests/docs/test_docs_build.py``).  Nothing here
runs notebooks or fetches anything from the network.
"""

from __future__ import annotations

import sys
from pathlib import Path

import emsbench

sys.path.insert(0, str(Path(__file__).parent / "_ext"))  # emsbench_docs: tables made from the code

project = "emsbench"
author = "the emsbench authors"
copyright = "the emsbench authors, MIT licence"
version = release = emsbench.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "emsbench_docs",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# Markdown: ::: fences, definition lists, anchors for the headings so that pages can link sections
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

# API reference: the signatures as written, members in source order
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()
autosummary_generate = False  # numpydoc loads autosummary; nothing here asks it to write pages

html_theme = "pydata_sphinx_theme"
html_title = f"emsbench {release}"
html_static_path = ["_static"]
html_css_files = ["emsbench.css"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
    "header_links_before_dropdown": 6,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
# the top-level pages without sub-pages have no section navigation to show
html_sidebars = {"**": ["sidebar-nav-bs"], "index": [], "getting-started": [], "performance": [], "changelog": []}
html_show_sourcelink = False
