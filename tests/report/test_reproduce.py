"""`pmsmlab reproduce --quick` end to end: every promised file exists and parses, the report
links only to files that exist and carries a verdict for every claim, and a rerun comes from
the caches."""

import contextlib
import csv
import io
import json
import re
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

from pmsmlab.cli.main import main
from pmsmlab.report import claims as cl

PNG = b"\x89PNG\r\n\x1a\n"
TRACE = [
    "time_s",
    "speed_ref_rad_s",
    "speed_rad_s",
    "load_torque_Nm",
    "i_d_A",
    "i_q_A",
    "v_d_V",
    "v_q_V",
]
STIFF = [
    "controller",
    "frequency_hz",
    "stiffness_db",
    "predicted_stiffness_db",
    "phase_deg",
    "limiters",
    "flag",
]
BODE = [
    "controller",
    "frequency_hz",
    "gain_db",
    "predicted_gain_db",
    "phase_deg",
    "limiters",
    "flag",
]

#: Every file the module docstring of pmsmlab.report.reproduce promises, with its columns
#: (CSV) or keys (JSON); figures are checked for their signature.
CSV_FILES = {
    "claims.csv": [
        "id",
        "slug",
        "section",
        "figures",
        "statement",
        "quote",
        "criterion",
        "measured",
        "verdict",
        "reason",
    ],
    "table2.csv": [
        "loop",
        "w_z_paper",
        "w_z_rad_s",
        "K_p_paper",
        "K_p",
        "K_p_rel_diff",
        "K_i_paper",
        "K_i",
        "K_i_rel_diff",
        "w_c_paper",
        "w_c_rad_s",
    ],
    "tracking/metrics.csv": ["controller", "rise_time_s", "dip_1_rad_s", "peak_v_1_V", "rms_i_d_A"],
    "tracking/load_steps.csv": [
        "controller",
        "event",
        "t_s",
        "load_Nm",
        "dip_rad_s",
        "rebound_rad_s",
        "recovery_s",
        "peak_i_q_A",
        "peak_v_V",
    ],
    "stiffness/stiffness.csv": STIFF,
    "stiffness/traces.csv": [*STIFF, "rms_i_d_A", "rms_i_q_A"],
    "stiffness/traces/stiffness_pi-1_10Hz.csv": TRACE,
    "stiffness/traces/stiffness_mpc-1_10Hz.csv": TRACE,
    "bode/bode.csv": BODE,
    "bode/traces.csv": [*BODE, "rms_i_d_A", "rms_i_q_A"],
    "bode/traces/bode_mpc-1_15Hz.csv": TRACE,
    "bode/traces/bode_pi-1_15Hz.csv": TRACE,
    "evidence/pi1_peak.csv": ["frequency_hz", "linear_gain_db", "ct_gain_db"],
    "evidence/pi1_5rad_s/bode.csv": BODE,
    "evidence/pi1_10rad_s/bode.csv": BODE,
    **{
        f"tracking/{n}.csv": ["time_s", "speed_ref_rad_s", "speed_rad_s", "i_d_A", "i_q_A"]
        for n in ("pi-1", "pi-2", "mpc-1")
    },
    **{
        f"tracking/{n}_phase_currents.csv": ["time_s", "i_a_A", "i_b_A", "i_c_A"]
        for n in ("pi-1", "pi-2", "mpc-1")
    },
}
JSON_FILES = {
    "run.json": [
        "pmsmlab_version",
        "started",
        "command",
        "quick",
        "executor",
        "motor",
        "inverter",
        "simulation",
        "sweeps",
        "stages_s",
        "wall_s",
        "files",
        "counts",
        "versions",
    ],
    "claims.json": ["criteria", "counts", "claims"],
    "table2.json": ["rows", "long", "motor"],
    "tracking/metrics.json": ["scenario", "definitions", "controllers"],
    "stiffness/stiffness.json": ["settings", "motor", "operating_points"],
    "bode/bode.json": ["settings", "motor", "operating_points"],
    "evidence/pi1_peak.json": [
        "ct_peak_db",
        "linear_peak_db",
        "zero_factor_for_target",
        "delay_for_target_s",
        "check_amplitude_rows",
    ],
    **{f"tracking/{n}.json": ["pmsmlab_version", "status"] for n in ("pi-1", "pi-2", "mpc-1")},
}
FIGURES = [
    "tracking/pi-1",
    "tracking/pi-2",
    "tracking/mpc-1",
    "tracking/compare",
    "stiffness/stiffness",
    "stiffness/traces/stiffness_pi-1_10Hz",
    "stiffness/traces/stiffness_mpc-1_10Hz",
    "bode/bode",
    "bode/traces/bode_mpc-1_15Hz",
    "bode/traces/bode_pi-1_15Hz",
    "evidence/pi1_peak",
    "evidence/pi1_5rad_s/bode",
    "evidence/pi1_10rad_s/bode",
]


def _run(out: Path, *extra: str) -> tuple[int, str, float]:
    buf = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf):
        code = main(["reproduce", "--quick", "--quiet", "--out", str(out), *extra])
    return code, buf.getvalue(), time.perf_counter() - t0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code, stdout, seconds = _run(out)
    print(f"\nreproduce --quick: {seconds:.1f} s")
    return out, code, stdout, seconds


@pytest.mark.slow
def test_exit_status_and_terminal_output(run):
    out, code, stdout, _ = run
    assert code == 0
    assert stdout.splitlines()[0] == f"report: {out / 'report.html'}"
    for c in cl.CLAIMS:
        line = re.search(rf"^{c.id}\s+(holds|does not hold|not comparable)\s", stdout, re.M)
        assert line, c.id
    assert re.search(r"^\d+ hold, \d+ do not hold, \d+ not comparable$", stdout, re.M)


@pytest.mark.slow
def test_every_promised_csv_exists_with_its_columns(run):
    out = run[0]
    for name, cols in CSV_FILES.items():
        with (out / name).open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
        missing = [c for c in cols if c not in (reader.fieldnames or [])]
        assert not missing, (name, missing)
        assert rows, name


@pytest.mark.slow
def test_every_promised_json_exists_with_its_keys(run):
    out = run[0]
    for name, keys in JSON_FILES.items():
        data = json.loads((out / name).read_text(encoding="utf-8"))
        missing = [k for k in keys if k not in data]
        assert not missing, (name, missing)


@pytest.mark.slow
def test_every_figure_is_a_png_and_an_svg(run):
    out = run[0]
    for stem in FIGURES:
        assert (out / f"{stem}.png").read_bytes()[:8] == PNG, stem
        head = (out / f"{stem}.svg").read_text(encoding="utf-8")[:400]
        assert head.startswith("<?xml") and "<svg" in head, stem
    assert not list(out.rglob("*.tmp")), "no temporary file left behind"


@pytest.mark.slow
def test_run_json_lists_files_that_exist(run):
    out = run[0]
    meta = json.loads((out / "run.json").read_text())
    assert meta["quick"] is True and meta["failed_points"] == 0
    assert meta["command"][:2] == ["pmsmlab", "reproduce"]
    assert set(meta["stages_s"]) == {
        "table2",
        "tracking",
        "stiffness",
        "bode",
        "evidence",
        "claims",
        "report",
    }
    for f in meta["files"]:
        assert (out / f).is_file(), f
    promised = (
        set(CSV_FILES) | set(JSON_FILES) | {f"{s}.{e}" for s in FIGURES for e in ("png", "svg")}
    )
    assert promised <= set(meta["files"]) | {"run.json"}


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs: list[str] = []
        self.ids: set[str] = set()
        self.tags: set[str] = set()
        self.rows: list[list[str]] = []
        self._table = self._row = self._cell = None
        self._depth = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        for key in ("src", "href"):
            if a.get(key):
                self.refs.append(a[key])
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "table" and a.get("id") == "claims-table":
            self._table = True
        elif tag == "table" and self._table:
            self._depth += 1
        if self._table and tag == "tr":
            self._row = []
        if self._table and tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if self._table and tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif self._table and tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "table" and self._table:
            if self._depth:
                self._depth -= 1
            else:
                self._table = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.mark.slow
def test_html_is_self_contained_and_links_only_existing_files(run):
    out = run[0]
    text = (out / "report.html").read_text(encoding="utf-8")
    p = _Links()
    p.feed(text)
    assert "script" not in p.tags and "http://" not in text and "https://" not in text
    assert not re.search(r"<link[^>]+stylesheet", text) and "@import" not in text
    assert p.refs
    for ref in p.refs:
        if ref.startswith("#"):
            assert ref[1:] in p.ids, ref
        else:
            assert "://" not in ref and not ref.startswith("/"), ref
            assert (out / ref).is_file(), ref
    imgs = re.findall(r'<img src="([^"]+)"', text)
    assert {f"{s}.png" for s in FIGURES} - {"evidence/pi1_5rad_s/bode.png"} <= set(imgs)


@pytest.mark.slow
def test_html_has_the_sections_in_order_and_a_verdict_in_every_claim_row(run):
    out = run[0]
    text = (out / "report.html").read_text(encoding="utf-8")
    order = [
        text.index(f'id="{k}"') for k in ("run", "table2", "figures", "claims", "evidence", "files")
    ]
    assert order == sorted(order)
    for fig in (
        "Fig. 2",
        "Fig. 3",
        "Fig. 5",
        "Fig. 6",
        "Fig. 7",
        "Fig. 8",
        "Fig. 9",
        "Fig. 10",
        "Figs. 11, 12",
    ):
        assert f"<b>{fig}: </b>" in text, fig
    for printed in ("1.171", "43.973", "2.198", "23.88", "9734"):
        assert printed in text
    p = _Links()
    p.feed(text)
    head, body = p.rows[0], p.rows[1:]
    assert head == [
        "#",
        "statement",
        "the paper's words",
        "criterion",
        "measured",
        "verdict",
        "reason",
    ]
    assert [r[0] for r in body] == [c.id for c in cl.CLAIMS]
    assert all(r[5] in cl.VERDICTS for r in body)
    for r, c in zip(body, cl.CLAIMS, strict=True):
        if r[5] != cl.HOLDS:  # the reason links to its evidence
            assert f'href="#evidence-{c.slug}"' in text


@pytest.mark.slow
def test_markdown_carries_the_same_claims_and_relative_links(run):
    out = run[0]
    md = (out / "report.md").read_text(encoding="utf-8")
    for link in re.findall(r"\]\(([^)#][^)]*)\)", md):
        assert (out / link).is_file(), link
    html_rows = {
        r["id"]: r["verdict"] for r in csv.DictReader((out / "claims.csv").open(encoding="utf-8"))
    }
    assert list(html_rows) == [c.id for c in cl.CLAIMS]
    for cid, v in html_rows.items():
        assert re.search(rf"^\| {cid} \|.*\| \*\*{v}\*\* \|", md, re.M), cid


def _results(out: Path) -> dict[str, object]:
    """Every CSV (bytes) and JSON (values) but run.json and the folder's manifest (both
    carry timestamps), without the cached-point counts."""
    from pmsmlab.outdir import MANIFEST

    got: dict[str, object] = {}
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out).as_posix()
        if ".cache" in p.parts or rel in ("run.json", MANIFEST):
            continue
        if p.suffix == ".csv":
            got[rel] = p.read_bytes()
        elif p.suffix == ".json":
            data = json.loads(p.read_text(encoding="utf-8"))
            if isinstance(data, dict):
                data.pop("cached_points", None)
            got[rel] = data
    return got


@pytest.mark.slow
def test_rerun_comes_from_the_caches(run):
    out, _, first_stdout, first_s = run
    first = _results(out)
    code, stdout, seconds = _run(out)
    print(f"\nrerun: {seconds:.1f} s (first {first_s:.1f} s)")
    assert code == 0 and stdout == first_stdout
    meta = json.loads((out / "run.json").read_text())
    assert meta["cached_points"]["stiffness"] > 0 and meta["cached_points"]["bode"] > 0
    assert meta["figures_skipped_unchanged"] == 9  # 4 tracking, 2 sweeps, 2 evidence, peak
    assert seconds < first_s
    # what comes from the cache (points, the continuous-time evidence) writes the same files
    assert _results(out) == first


@pytest.mark.slow
def test_single_file_report_embeds_the_figures(run):
    out = run[0]
    code, _, _ = _run(out, "--single-file")  # from the caches: only the report is new
    assert code == 0
    text = (out / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img src="([^"]+)"', text)
    assert len(srcs) >= len(FIGURES) - 1
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "--single-file" in json.loads((out / "run.json").read_text())["command"]
    assert "](tracking/pi-1.png)" in (out / "report.md").read_text(encoding="utf-8")


def test_bad_worker_count_is_a_one_line_error_before_any_work(tmp_path, capsys):
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "x"), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "workers: must be an integer >= 1" in err[0]
    assert not (tmp_path / "x").exists()
