"""The README runs as written: each of its shell blocks, in a fresh folder, with the
``pmsmlab`` of this tree; a block preceded by ``<!-- not run by tests/project/test_readme.py:
REASON -->`` is skipped, with its reason."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SKIP = "<!-- not run by tests/project/test_readme.py:"


def _blocks() -> list[tuple[int, str, str | None]]:
    """(line, code, reason to skip or None) of each ```sh block of the README."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for m in re.finditer(r"```sh\n(.*?)```", text, flags=re.S):
        line = text.count("\n", 0, m.start()) + 1
        before = text[: m.start()].rstrip().splitlines()[-1]
        reason = before[len(SKIP) :].rstrip(" ->").strip() if before.startswith(SKIP) else None
        out.append((line, m.group(1), reason))
    return out


BLOCKS = _blocks()


def test_the_readme_has_runnable_blocks_and_every_skip_says_why():
    assert sum(1 for _, _, r in BLOCKS if r is None) >= 4
    assert all(r for _, _, r in BLOCKS if r is not None)


@pytest.mark.slow
@pytest.mark.parametrize("line, code, reason", BLOCKS, ids=[f"README.md:{b[0]}" for b in BLOCKS])
def test_readme_block_runs(line, code, reason, tmp_path):
    if reason is not None:
        pytest.skip(reason)
    bin_dir = tmp_path / ".bin"
    bin_dir.mkdir()
    shim = bin_dir / "pmsmlab"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m pmsmlab.cli.main "$@"\n')
    shim.chmod(0o755)
    env = dict(
        os.environ,
        PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
        PYTHONPATH=str(ROOT / "src"),
    )
    env.pop("PMSMLAB_DEBUG", None)
    work = tmp_path / "work"
    work.mkdir()
    p = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", code],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert p.returncode == 0, f"README.md:{line}: exit {p.returncode}\n{p.stderr[-3000:]}"
    assert "warning" not in p.stderr, f"README.md:{line}: a good file warns\n{p.stderr}"
    assert not (work / "out").exists()  # your runs go to runs/, not to the reproduction
