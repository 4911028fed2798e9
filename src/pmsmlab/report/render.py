"""Render a :class:`~pmsmlab.report.document.Document` to HTML and Markdown.

One Jinja2 environment loads the two templates shipped with the package
(``pmsmlab/report/templates/report.html.j2`` and ``report.md.j2``); the HTML one is
autoescaped by Jinja2, the Markdown one escapes table cells with the ``md`` filter. Both walk
the same document, so they carry the same tables, figures and claims.

A single-file HTML report (:func:`render_html` with ``inline_images=True``) embeds every
figure as a ``data:image/png;base64`` URI, so ``report.html`` alone can be mailed; its links
to the SVG and data files still point beside it.
"""

from __future__ import annotations

import base64
import functools
import re
from collections.abc import Callable
from pathlib import Path

import jinja2

from pmsmlab.report.document import Document, Inline, plain


def _numeric(cell: Inline) -> bool:
    """True if a cell's text looks like a number (right-aligned in HTML)."""
    t = plain(cell).replace("%", "").replace("+", "").replace("-", "").replace(".", "")
    return t.replace(" ", "").isdigit()


def _md(text: str, cell: bool = False) -> str:
    """Markdown text; in a table cell ``|`` is escaped and line breaks become spaces."""
    return text.replace("|", "\\|").replace("\n", " ") if cell else text


def _strip_number(title: str) -> str:
    """``"3. Figures"`` → ``"Figures"`` (the navigation numbers its items itself)."""
    return re.sub(r"^\d+\.\s*", "", title).split(":")[0]


@functools.cache
def environment() -> jinja2.Environment:
    """The Jinja2 environment of the report templates (built once).

    Returns
    -------
    jinja2.Environment
        Autoescaping for ``*.html.j2``, none for ``*.md.j2``; undefined names are errors.
    """
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("pmsmlab.report", "templates"),
        autoescape=jinja2.select_autoescape(
            enabled_extensions=("html.j2",), default_for_string=False, default=False
        ),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters.update(numeric=_numeric, md=_md, plain=plain, strip_number=_strip_number)
    return env


def _image_source(folder: Path | None) -> Callable[[Path], str]:
    def source(png: Path) -> str:
        if folder is None:
            return png.as_posix()
        data = base64.b64encode((folder / png).read_bytes()).decode("ascii")
        return f"data:image/png;base64,{data}"

    return source


def render_html(doc: Document, folder: Path | None = None, inline_images: bool = False) -> str:
    """The report as one HTML page.

    Parameters
    ----------
    doc : Document
        The content.
    folder : Path, optional
        The report's folder (where the PNG files are); needed for ``inline_images``.
    inline_images : bool
        Embed every PNG as a ``data:`` URI (a single-file report).
    """
    source = _image_source(folder if inline_images else None)
    return environment().get_template("report.html.j2").render(doc=doc, image_src=source)


def render_markdown(doc: Document) -> str:
    """The report as Markdown with relative links (the same content as :func:`render_html`).

    Parameters
    ----------
    doc : Document
        The content.
    """
    text = environment().get_template("report.md.j2").render(doc=doc)
    return re.sub(r"\n{3,}", "\n\n", text).rstrip("\n") + "\n"
