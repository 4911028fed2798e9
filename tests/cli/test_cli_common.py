"""What the commands share (pmsmlab.cli.common): the command line that repeats a study, and
a study command's run, files, summary and failed points."""

import argparse
import json
import types

from pmsmlab.cli import common
from pmsmlab.outdir import MANIFEST
from pmsmlab.report import writer


def test_the_repeating_command_line_writes_each_option_given():
    line = common.command_line(
        "envelope",
        [("--motor", "paper"), ("--v-dc", 540.0), ("--seed", 3), ("--k-u", None)]
        + [("--grid", True), ("--report", False), ("--t-end", 1e-05)],
        "out/env",
    )
    assert line == (
        "pmsmlab envelope --motor paper --v-dc 540 --seed 3 --grid --t-end 1e-05 --out out/env"
    )


def _run(tmp_path, monkeypatch, failed, failure):
    written = []

    def write_study(study, out, report=False):
        written.append((study, report))
        return [out / "data.csv", out / "report.html", out / "report.md"]

    monkeypatch.setattr(writer, "write_study", write_study)
    args = argparse.Namespace(out=str(tmp_path / "o"), command="robustness", force=False)
    args.report = True
    result = types.SimpleNamespace(meta={"failed_points": failed})
    code = common.study_command(
        args,
        lambda: result,
        lambda r: (("study of", r), "claims"),
        lambda r, claims, out: f"summary of {out.name} with {claims}",
        failure,
    )
    assert written == [(("study of", result), True)]
    manifest = json.loads((tmp_path / "o" / MANIFEST).read_text())
    return code, manifest["status"]


def test_a_study_command_says_each_failed_point_and_records_them(tmp_path, monkeypatch, capsys):
    code, status = _run(
        tmp_path,
        monkeypatch,
        [{"draw": 3, "error": "boom"}, {"draw": 7, "error": "bang"}],
        lambda f: f"draw {f['draw']}: {f['error']}",
    )
    out, err = capsys.readouterr()
    assert code == common.EXIT_DIVERGED and status == "points failed"
    assert out.splitlines() == [
        "summary of o with claims",
        f"report: {tmp_path / 'o' / 'report.html'}",
    ]
    assert err.splitlines() == ["pmsmlab: failed: draw 3: boom", "pmsmlab: failed: draw 7: bang"]


def test_a_study_command_without_failed_points_ends_ok(tmp_path, monkeypatch, capsys):
    code, status = _run(tmp_path, monkeypatch, [{"draw": 3, "error": "not read"}], None)
    out, err = capsys.readouterr()
    assert code == common.EXIT_OK and status == "ok" and err == ""
