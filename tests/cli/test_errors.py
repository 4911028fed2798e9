"""Every bad input of docs/errors.md: its exit status, one line naming the field or file, no
traceback; and the table in docs/errors.md is what the command prints."""

from __future__ import annotations

from pathlib import Path

import pytest
from error_cases import CASES, make_files, normalize, ports, run_case, the_line

DOC = Path(__file__).resolve().parents[2] / "docs" / "errors.md"


@pytest.fixture(scope="module")
def port_map():
    with ports() as p:
        yield p


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.args for c in CASES])
def test_case(case, port_map, tmp_path):
    make_files(tmp_path)
    code, err = run_case(case, tmp_path, port_map)
    # numba's compile notice (pmsmlab.compiling) comes first when this worker compiles a
    # kernel for the first time; it is progress, not part of the error
    err = "\n".join(
        ln
        for ln in err.splitlines()
        if not ln.startswith(
            ("pmsmlab: compiling", "pmsmlab: still compiling", "pmsmlab: compiled")
        )
    )
    assert "Traceback" not in err
    assert code == case.status, err
    line = the_line(case, err)
    assert line, err
    assert line.startswith("pmsmlab"), line
    if case.status == 2 and not case.frames:
        assert len(err.strip().splitlines()) == 1, err  # one line, and only that
    if case.frames:  # the line, then the user's frames (file, line, source), indented
        first, *rest = err.strip().splitlines()
        assert rest[0] == "  in your code (innermost last):" and ".py, line " in rest[1], err
        assert all(r.startswith("    ") for r in rest[1:]), err


def test_the_doc_table_is_what_the_command_prints():
    rows = [r for r in DOC.read_text(encoding="utf-8").splitlines() if r.startswith("| ")]
    body = {int(r.split("|")[1]): r for r in rows[1:] if r.split("|")[1].strip().isdigit()}
    assert len(body) == len(CASES) >= 150
    for i, case in enumerate(CASES, 1):
        cells = [c.strip() for c in body[i].split("|")]
        assert cells[3] == str(case.status), body[i]
        assert normalize(case.needle).replace("|", "\\|") in cells[4], body[i]


def test_readme_links_the_table():
    readme = (DOC.parents[1] / "README.md").read_text(encoding="utf-8")
    assert "docs/errors.md" in readme
