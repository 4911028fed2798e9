"""The one writer: atomic files, CSV by the csv module, strict JSON for numpy values."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.files import (
    atomic_write_text,
    csv_cell,
    csv_rows_text,
    csv_text,
    json_text,
    jsonable,
)


def test_csv_cells_and_quoting_round_trip_through_the_csv_module() -> None:
    rows = [
        {"name": 'say "hi", twice', "x": 1.0 / 3.0, "ok": True, "n": 3, "none": None},
        {"name": "two\nlines", "x": math.nan, "ok": np.bool_(False), "n": np.int64(4)},
    ]
    text = csv_rows_text(rows)
    assert text.splitlines()[0] == "name,x,ok,n,none"
    back = list(csv.DictReader(io.StringIO(text)))
    assert back[0] == {
        "name": 'say "hi", twice',
        "x": "0.333333333",
        "ok": "true",
        "n": "3",
        "none": "",
    }
    assert back[1] == {"name": "two\nlines", "x": "nan", "ok": "false", "n": "4", "none": ""}
    assert csv_cell(np.float32(0.5)) == "0.5" and csv_cell(-math.inf) == "-inf"
    assert csv_rows_text([]) == "\n" and csv_rows_text([], ["a", "b"]) == "a,b\n"


def test_numeric_csv_matches_the_row_writer() -> None:
    data = np.array([[0.1, 2.0], [1e-12, -3.5]])
    assert csv_text("a,b", data) == csv_rows_text([{"a": a, "b": b} for a, b in data.tolist()])


def test_json_is_strict_and_takes_numpy_and_paths() -> None:
    obj = {
        "nan": math.nan,
        "inf": -math.inf,
        "np": np.float64(0.1),
        "arr": np.arange(3),
        "path": Path("a/b"),
        "t": (1, "ω"),
        3: np.bool_(True),
    }
    text = json_text(obj)
    assert json.loads(text) == {
        "nan": None,
        "inf": None,
        "np": 0.1,
        "arr": [0, 1, 2],
        "path": "a/b",
        "t": [1, "ω"],
        "3": True,
    }
    assert "ω" in text and text.endswith("}\n")
    with pytest.raises(TypeError):
        jsonable({"x": object()})
    assert jsonable({"x": object()}, default=lambda o: "obj") == {"x": "obj"}


def test_atomic_write_leaves_the_old_file_on_failure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "deep" / "f.txt"
    atomic_write_text(target, "old")

    def broken(src: str, dst: str) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk on fire"):
        atomic_write_text(target, "new")
    monkeypatch.undo()
    assert target.read_text() == "old"
    assert [p.name for p in target.parent.iterdir()] == ["f.txt"]  # no temporary file left
