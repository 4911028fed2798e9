"""The code in the docs runs (so the docs cannot rot)."""

import re
from pathlib import Path

DOCS = Path(__file__).parent.parent / "docs"


def test_extending_example_runs(capsys):
    text = (DOCS / "extending.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/extending.md", "exec"), namespace)  # noqa: S102
    out = capsys.readouterr().out
    speed = float(re.search(r"speed after 0.5 s: ([-\d.]+)", out).group(1))
    assert 9.0 < speed < 10.5
    pole = float(re.search(r"\|z\| = ([\d.]+)", out).group(1))
    assert pole < 1.0
