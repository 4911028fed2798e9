"""Sphinx configuration: the API reference from the docstrings (numpydoc) with the docs pages.

Build: ``make docs`` (installs the ``docs`` extra, then ``sphinx-build -W``: a warning
fails the build). Output: ``docs/_build/html/index.html``.
"""

from __future__ import annotations

import re
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pmsmlab  # noqa: E402

project = "pmsmlab"
author = "pmsmlab contributors"
release = version = pmsmlab.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "api/generated/*.md"]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "signature"  # the annotations, the return type's one source, in the signature
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False

myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
# The docs pages link to files of the repository (sources, tests, benchmarks) that are
# not part of the site; MyST would warn about each as a missing document.
suppress_warnings = ["myst.xref_missing"]

html_theme = "alabaster"
html_static_path: list[str] = []
html_title = f"pmsmlab {release}"


_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")


def _absolute_values(app, what, name, obj, options, lines):  # noqa: ARG001
    """The docstrings write an absolute value or a norm as ``|x|`` in plain text; escape
    those bars outside literals so that reStructuredText does not read a substitution."""
    for n, line in enumerate(lines):
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[n] = "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _type_aliases(app, what, name, obj, skip, options):  # noqa: ARG001
    """Leave out module-level type aliases (``Inline = tuple[Part, ...]``): autodoc cannot
    format them as classes; the module docstrings describe them."""
    if isinstance(obj, types.GenericAlias):
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _absolute_values)
    app.connect("autodoc-skip-member", _type_aliases)
