"""One document model, two renderers: report.html and report.md carry the same tables,
figures and claims; text is escaped by the library (HTML) and in Markdown table cells; a
single-file report embeds its images; the templates ship with the package."""

from __future__ import annotations

import base64
import dataclasses
import re
import tomllib
from importlib import resources
from pathlib import Path

import markupsafe
import pytest

from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.report import claims as cl
from pmsmlab.report import layout, stages
from pmsmlab.report.document import Link, Styled, plain
from pmsmlab.report.render import render_html, render_markdown
from pmsmlab.report.reproduction_report import build_document

ROOT = Path(__file__).resolve().parents[2]
#: a 1x1 PNG
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="
)


@pytest.fixture(scope="module")
def doc():
    wide, long = stages.table2(MotorParams(), InverterParams().T_s)
    row = {
        "rise_time_s": 0.0165,
        "overshoot_pct": 28.8,
        "settling_time_s": 0.157,
        "dip_1_rad_s": 1.34,
        "recovery_1_s": 0.113,
        "dip_2_rad_s": 0.67,
        "recovery_2_s": float("nan"),
        "rebound_1_rad_s": 0.11,
        "rebound_2_rad_s": 0.06,
        "peak_i_q_1_A": 2.99,
        "peak_v_1_V": 101.5,
        "peak_i_q_2_A": 3.88,
        "peak_v_2_V": 119.1,
        "rms_i_d_A": 0.0367,
        "peak_i_q_A": 10.5,
    }
    tracking = {"PI-1": row, "PI-2 <b>|x|</b>": dict(row, rise_time_s=0.03)}
    results = cl.evaluate(cl.Measured(table2=long, tracking=tracking), cl.CLAIMS)
    meta = {
        "pmsmlab_version": "0.1.0",
        "quick": True,
        "command": ["pmsmlab", "reproduce"],
        "motor": dataclasses.asdict(MotorParams()),
        "sweeps": {},
    }
    return build_document(meta, wide, results, tracking, stages={"table2": 0.01})


@pytest.fixture(scope="module")
def both(doc):
    return render_html(doc), render_markdown(doc)


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def test_every_table_cell_is_in_both_formats(doc, both):
    html, md = both
    tables = doc.tables()
    assert len(tables) >= 5  # settings, stages, Table II, tracking, claims
    for t in tables:
        for h in t.head:
            assert str(markupsafe.escape(h)) in html and _md(h) in md, h
        for row in t.rows:
            for cell in row:
                for part in cell:
                    text = part if isinstance(part, str) else part.text
                    assert str(markupsafe.escape(text)) in html, text
                    assert _md(text) in md, text


def test_every_claim_and_verdict_is_in_both_formats(doc, both):
    html, md = both
    claims_table = next(t for t in doc.tables() if t.id == "claims-table")
    assert len(claims_table.rows) == len(cl.CLAIMS)
    for c in cl.CLAIMS:
        assert f"<td>{c.id}</td>" in html and f"| {c.id} |" in md
        assert str(markupsafe.escape(c.statement)) in html and _md(c.statement) in md
    for row in claims_table.rows:
        verdict = plain(row[5])
        assert verdict in cl.VERDICTS
        assert re.search(rf"\| {row[0][0]} \|.*\| \*\*{verdict}\*\* \|", md)


def test_every_figure_is_in_both_formats(doc, both):
    html, md = both
    figs = doc.figures()
    assert {f.png for f in figs} >= {layout.FIG2, layout.FIG8, layout.FIG11}
    for f in figs:
        assert f'<img src="{f.png.as_posix()}"' in html
        assert f"]({f.png.as_posix()})" in md and f"[SVG]({f.svg.as_posix()})" in md


def test_text_is_escaped_by_the_library(both):
    html, md = both
    assert "PI-2 <b>" not in html and "PI-2 &lt;b&gt;|x|&lt;/b&gt;" in html
    assert "| PI-2 <b>\\|x\\|</b> |" in md  # a cell's pipe does not split the row


def test_evidence_links_resolve_inside_the_page(both):
    html, md = both
    ids = set(re.findall(r' id="([^"]+)"', html))
    for ref in re.findall(r'href="#([^"]+)"', html):
        assert ref in ids, ref
    md_ids = set(re.findall(r'<a id="([^"]+)"></a>', md))
    for ref in re.findall(r"\]\(#([^)]+)\)", md):
        assert ref in md_ids, ref


def test_single_file_report_inlines_every_image(doc, tmp_path):
    for f in doc.figures():
        (tmp_path / f.png).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f.png).write_bytes(PNG)
    html = render_html(doc, tmp_path, inline_images=True)
    srcs = re.findall(r'<img src="([^"]+)"', html)
    assert len(srcs) == len(doc.figures())
    assert all(s == "data:image/png;base64," + base64.b64encode(PNG).decode() for s in srcs)


def test_templates_are_package_data():
    for name in ("report.html.j2", "report.md.j2"):
        assert resources.files("pmsmlab.report").joinpath("templates", name).is_file()
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "templates/*.j2" in conf["tool"]["setuptools"]["package-data"]["pmsmlab.report"]


def test_inline_parts_render_their_style(doc):
    assert isinstance(doc.title[1], Styled)
    claims = next(t for t in doc.tables() if t.id == "claims-table")
    reasons = [row[6] for row in claims.rows]
    assert all(isinstance(r[-1], Link) for r in reasons if len(r) > 1)
