"""The Examples sections of the public API's docstrings run, and print what they say.

Each module below is run through :mod:`doctest` (the numbers in the examples are the
documented ones: a changed result fails here). The examples write only into temporary
folders.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

#: Modules whose docstrings carry Examples of the public API.
MODULES = [
    "pmsmlab.api",
    "pmsmlab.control.registry",
    "pmsmlab.control.pi_design",
    "pmsmlab.engine.scenario",
    "pmsmlab.engine.simulate",
    "pmsmlab.analysis.envelope",
    "pmsmlab.analysis.sweep",
]


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name: str, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
