"""The report as data: sections of paragraphs, tables, figures and lists.

:mod:`pmsmlab.report.builder` fills a :class:`Document` for every study;
:mod:`pmsmlab.report.render` turns the same document into HTML and Markdown with Jinja2
templates, so both formats carry the same tables, figures and claims. Text is plain here
(no markup, no escaping): the templates escape it for their format.

Inline content is a string or one of :class:`Link` and :class:`Styled`; a paragraph, a table
cell or a list item is a tuple of them (:data:`Inline`). Files are :class:`pathlib.Path`
objects relative to the report's folder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from pmsmlab.report.layout import svg_of


@dataclass(frozen=True)
class Link:
    """A link to a file beside the report or to an anchor in it.

    Attributes
    ----------
    text : str
        What the reader sees.
    path : Path, optional
        A file, relative to the report.
    anchor : str
        An anchor id in the report (without ``#``), used when ``path`` is None.
    """

    kind: ClassVar[str] = "link"
    text: str
    path: Path | None = None
    anchor: str = ""

    @property
    def href(self) -> str:
        """The link target: the file's POSIX path or ``#anchor``."""
        return self.path.as_posix() if self.path is not None else f"#{self.anchor}"


def file_link(path: Path, text: str | None = None) -> Link:
    """A link to ``path`` showing the path itself (or ``text``).

    Parameters
    ----------
    path : Path
        A file relative to the report.
    text : str, optional
        What to show instead of the path.
    """
    return Link(text if text is not None else path.as_posix(), path=path)


@dataclass(frozen=True)
class Styled:
    """Text with a meaning the format renders its own way.

    Attributes
    ----------
    text : str
        The text.
    style : str
        ``"strong"``, ``"em"``, ``"code"``, ``"small"``, ``"quote"``, or a verdict class
        ``"v-holds"``, ``"v-fails"``, ``"v-nc"``.
    """

    kind: ClassVar[str] = "styled"
    text: str
    style: str


Part = str | Link | Styled
#: Inline content: a sequence of parts.
Inline = tuple[Part, ...]


@dataclass(frozen=True)
class Paragraph:
    """A paragraph.

    Attributes
    ----------
    parts : tuple
        :data:`Inline` content.
    style : str
        ``""`` or ``"note"`` (a highlighted box).
    """

    kind: ClassVar[str] = "paragraph"
    parts: Inline
    style: str = ""


@dataclass(frozen=True)
class Table:
    """A table of inline cells.

    Attributes
    ----------
    head : tuple of str
        Column titles.
    rows : tuple of tuple
        One tuple of cells (:data:`Inline`) per row.
    id : str
        Anchor id, ``""`` for none.
    numeric_from : int
        Cells from this column on that look like numbers are right-aligned.
    """

    kind: ClassVar[str] = "table"
    head: tuple[str, ...]
    rows: tuple[tuple[Inline, ...], ...]
    id: str = ""
    numeric_from: int = 1


@dataclass(frozen=True)
class Figure:
    """A figure: its PNG shown, its SVG and data files linked.

    Attributes
    ----------
    key : str
        Anchor (``fig-<key>``).
    png : Path
        The PNG, relative to the report.
    caption : str
        The caption; names the paper's figure.
    paper : str
        The paper's figure number(s) (``"Fig. 8"``), ``""`` for an evidence figure.
    data : tuple of Path
        The data files behind it.
    """

    kind: ClassVar[str] = "figure"
    key: str
    png: Path
    caption: str
    paper: str = ""
    data: tuple[Path, ...] = ()

    @property
    def svg(self) -> Path:
        """The SVG beside the PNG."""
        return svg_of(self.png)

    @property
    def title(self) -> str:
        """The bold start of the caption: ``"Fig. 8: "`` or ``"Evidence: "``."""
        return f"{self.paper}: " if self.paper else "Evidence: "


@dataclass(frozen=True)
class BulletList:
    """An unordered list.

    Attributes
    ----------
    items : tuple
        One :data:`Inline` per item.
    """

    kind: ClassVar[str] = "list"
    items: tuple[Inline, ...]


@dataclass
class Section:
    """A section: a title and blocks (paragraphs, tables, figures, lists, subsections).

    Attributes
    ----------
    id : str
        Anchor id.
    title : tuple
        :data:`Inline` title.
    blocks : list
        The content, in order.
    level : int
        Heading level (2 for the report's sections, 3 for subsections).
    """

    kind: ClassVar[str] = "section"
    id: str
    title: Inline
    blocks: list[Block] = field(default_factory=list)
    level: int = 2


Block = Paragraph | Table | Figure | BulletList | Section


@dataclass
class Document:
    """The whole report.

    Attributes
    ----------
    title : tuple
        :data:`Inline` title.
    intro : list
        Blocks before the sections (the verdict counts, the quick-run note).
    sections : list of Section
        In order.
    """

    title: Inline
    intro: list[Block]
    sections: list[Section]

    def walk(self) -> list[Block]:
        """Every block, depth first, in reading order."""
        out: list[Block] = []

        def visit(blocks: list[Block]) -> None:
            for b in blocks:
                out.append(b)
                if isinstance(b, Section):
                    visit(b.blocks)

        visit([*self.intro, *self.sections])
        return out

    def tables(self) -> list[Table]:
        """Every table of the document."""
        return [b for b in self.walk() if isinstance(b, Table)]

    def figures(self) -> list[Figure]:
        """Every figure of the document."""
        return [b for b in self.walk() if isinstance(b, Figure)]


def plain(parts: Inline) -> str:
    """The text of inline content without its links and styles.

    Parameters
    ----------
    parts : tuple
        :data:`Inline` content.
    """
    return "".join(p if isinstance(p, str) else p.text for p in parts)
