"""Every test file the tree names (``tests/...py`` in src, docs, benchmarks, tests and the
README) exists: a test moved or renamed takes its citations along."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: ``tests/<folder>/<file>.py`` not preceded by another path segment (``control/tests/...``
#: is python-control's, cited as a style model).
CITED = re.compile(r"(?<![\w/])tests/(?:[a-z_]+/)?[a-z0-9_]+\.py")


def _citing_files():
    for folder in ("src", "docs", "benchmarks", "tests"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in {".py", ".md", ".rst", ".j2", ".toml"} and path.is_file():
                yield path
    yield ROOT / "README.md"


def test_every_cited_test_file_exists():
    missing = sorted(
        f"{path.relative_to(ROOT)}: {cited}"
        for path in _citing_files()
        for cited in set(CITED.findall(path.read_text(encoding="utf-8", errors="replace")))
        if not (ROOT / cited).is_file()
    )
    assert missing == []


def test_a_missing_test_file_is_found():
    nowhere = "tests/plant/" + "test_nowhere.py"  # split, so the scan above skips it
    assert CITED.findall(f"see {nowhere} and control/tests/x_test.py") == [nowhere]
