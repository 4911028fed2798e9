import io
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch):
    """``terminal()`` replaces stderr by a buffer that says it is a terminal (so progress
    bars show) and returns it; called in the test itself, since pytest's capture sets stderr
    again between a fixture's set-up and the test."""

    def install() -> io.StringIO:
        term = _Terminal()
        monkeypatch.setattr(sys, "stderr", term)
        return term

    return install
