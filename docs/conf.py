"""Sphinx configuration of the knitcad documentation.

Build locally (what CI runs, warnings as errors)::

    .venv/bin/pip install -e '.[docs]'
    .venv/bin/sphinx-build -W --keep-going -b html docs docs/_build/html

Nothing here reaches the network: intersphinx is not loaded, and no extension
fetches an inventory, a font or a script at build time.
"""

from __future__ import annotations

import sys
from pathlib import Path

import knitcad

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))

project = "knitcad"
author = "knitcad developers"
copyright = "knitcad developers, Apache-2.0"  # noqa: A001 (the name Sphinx reads)
release = knitcad.__version__
version = release

extensions = [
    "myst_parser",  # Markdown pages (MyST)
    "sphinx.ext.autodoc",  # the API reference from the docstrings
    "sphinx.ext.autosummary",  # ... one generated page per module, found by walking the package
    "numpydoc",  # numpy-style docstrings (Parameters, Returns, Attributes ...)
    "sphinx.ext.mathjax",
    "sphinxarg.ext",  # the command-line reference from knitcad.cli.parser.make_parser()
    "knitcad_docs",  # _ext/: the table of knitcad.__all__
]

# -- sources -------------------------------------------------------------------
# .rst: the pages autosummary generates for the API reference.
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "_ext", "figures", "data", "README.md"]
templates_path = ["_templates"]

# "ref.python": a short cross-reference in a docstring that names two objects (``:mod:`.mesh``` is
# both knitcad.fea.mesh and knitcad.cli.mesh) links to the first; it is no broken link (with
# nitpicky off, unresolved Python references are not reported at all).
suppress_warnings = ["ref.python"]

# -- MyST ----------------------------------------------------------------------
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
# Headings get anchors (#the-rule-for-failed-runs), so a page can link to a section
# and the README's links into the docs resolve on the repository host too.
myst_heading_anchors = 3

# -- API reference -------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    # A sub-package's __init__ re-exports its modules' names: each object is documented
    # once, in the module that defines it, not again where it is re-exported.
    "ignore-module-all": True,
}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the signatures carry the hints; numpydoc sections state types
autodoc_preserve_defaults = True
numpydoc_show_class_members = False  # autodoc lists members; numpydoc would add stub tables
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()  # ruff's pydocstyle (numpy convention) checks the docstrings

# -- no network ----------------------------------------------------------------
# CI reaches the package registries only: no intersphinx inventories.
intersphinx_mapping: dict[str, tuple[str, str | None]] = {}

# -- HTML ----------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"knitcad {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 5,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False
