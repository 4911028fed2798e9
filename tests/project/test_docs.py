"""The code in the docs runs (so the docs cannot rot)."""

import re
import shlex
from pathlib import Path

import pytest

from pmsmlab.cli.main import main
from pmsmlab.control.registry import unregister

DOCS = Path(__file__).parents[2] / "docs"


def test_extending_example_runs(capsys):
    text = (DOCS / "extending.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 3
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, "docs/extending.md", "exec"), namespace)  # noqa: S102
    finally:
        unregister("p-v")
    out = capsys.readouterr().out
    speed = float(re.search(r"speed after 0.5 s: ([-\d.]+)", out).group(1))
    assert 9.0 < speed < 10.5
    pole = float(re.search(r"\|z\| = ([\d.]+)", out).group(1))
    assert pole < 1.0
    assert "registered: P-v" in out


@pytest.mark.slow
def test_extending_user_controller_file_runs_on_the_command_line(tmp_path, monkeypatch, capsys):
    """The commands of docs/extending.md run (a smoke test: files, names, row counts); the
    example controller's numbers are checked in :func:`test_extending_example_runs`."""
    text = (DOCS / "extending.md").read_text(encoding="utf-8")
    (source,) = re.findall(r"```python my_ctrl.py\n(.*?)```", text, flags=re.S)
    (commands,) = re.findall(
        r"```sh\n(pmsmlab simulate --controller my_ctrl.*?)```", text, flags=re.S
    )
    (tmp_path / "my_ctrl.py").write_text(source)
    monkeypatch.chdir(tmp_path)
    lines = [ln for ln in commands.splitlines() if ln.strip()]
    assert len(lines) == 3
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "pmsmlab"
        assert main(argv[1:] + (["--quiet"] if argv[1] == "stiffness" else [])) == 0, line
    assert (tmp_path / "out/mine/simulation.csv").exists()
    assert "P-v" in (tmp_path / "out/mine-vs-pi1/metrics.csv").read_text()
    rows = (tmp_path / "out/mine-stiffness/stiffness.csv").read_text().splitlines()
    assert len(rows) == 5 and all(r.startswith("P-v,") for r in rows[1:])
    assert (
        main(
            ["simulate", "--from-result", "out/mine/simulation.json", "--out", "again", "--no-plot"]
        )
        == 0
    )
    assert (tmp_path / "again/simulation.csv").read_bytes() == (
        tmp_path / "out/mine/simulation.csv"
    ).read_bytes()
