"""The one writer of a study's files: its data files, its figures and its report
(``report.html`` and ``report.md``, rendered from the same document by
:mod:`pmsmlab.report.render`). Every file is written atomically (:mod:`pmsmlab.files`), so
a file that exists is whole.
"""

from __future__ import annotations

from pathlib import Path

from pmsmlab.files import atomic_write_text
from pmsmlab.report.builder import StudyReport, build_document
from pmsmlab.report.document import Document
from pmsmlab.report.layout import REPORT_HTML, REPORT_MD
from pmsmlab.report.render import render_html, render_markdown


def write_report(doc: Document, out: str | Path, single_file: bool = False) -> list[Path]:
    """Render ``doc`` into ``out/report.html`` and ``out/report.md``.

    Parameters
    ----------
    doc : Document
        The report.
    out : str or Path
        The folder (the figures the document shows are there).
    single_file : bool
        Embed the figures in the HTML as ``data:`` URIs (one file to mail).

    Returns
    -------
    list of Path
        The HTML and the Markdown file.
    """
    out = Path(out)
    return [
        atomic_write_text(out / REPORT_HTML, render_html(doc, out, inline_images=single_file)),
        atomic_write_text(out / REPORT_MD, render_markdown(doc)),
    ]


def write_study(study: StudyReport, out: str | Path, report: bool = False) -> list[Path]:
    """Write a study's data files and figures into ``out``, and (``report``) its report.

    Parameters
    ----------
    study : StudyReport
        The study.
    out : str or Path
        The folder; created.
    report : bool
        Also write ``report.html`` and ``report.md``.

    Returns
    -------
    list of Path
        Every file written, data files first.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [atomic_write_text(out / f.path, f.text) for f in study.files if f.text is not None]
    for fig in study.figures:
        paths += fig.draw(out / fig.key)
    if report:
        paths += write_report(build_document(study), out)
    return paths
