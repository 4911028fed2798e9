"""The package's metadata: an SPDX licence string, and a setuptools that reads it."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_license_is_an_spdx_string_and_setuptools_knows_it():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"
    req = [r for r in meta["build-system"]["requires"] if r.startswith("setuptools")][0]
    assert int(req.split(">=")[1].split(".")[0]) >= 77  # SPDX strings: setuptools 77
