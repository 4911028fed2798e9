"""Layers point down, as the README's "Layout" section lists them (bottom up): params,
plant, observers, control, engine, analysis, runs, report, export, api, cli; beside them at
the bottom pmsmlab.files, pmsmlab.errors, pmsmlab.packed, pmsmlab.outdir, pmsmlab.user_code,
pmsmlab.compiling and pmsmlab.variants, which any layer may use. The engine drives
controllers through the interface of control/base.py only. Checked on the imports of every
module's source (also the ones inside functions); the table below is checked against that
order and the README.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import pmsmlab

SRC = Path(pmsmlab.__file__).parent
README = SRC.parents[1] / "README.md"
#: The layers bottom up (the README's "Layout" section says the same).
ORDER = [
    "params",
    "plant",
    "observers",
    "control",
    "engine",
    "analysis",
    "runs",
    "report",
    "export",
    "api",
    "cli",
]
#: Modules any layer may import.
BOTTOM = ["files", "errors", "packed", "outdir", "user_code", "compiling", "variants"]
#: What each layer may import from pmsmlab (besides itself, files, errors and the package).
ALLOWED = {
    "files": set(),
    "errors": set(),
    # records packed into structured arrays for numba (the plant's and the controllers')
    "packed": set(),
    # output folders: manifests and locks (a bottom layer like files)
    "outdir": set(),
    # the user's code told apart from pmsmlab's, and numba's compiling said (stdlib only)
    "user_code": set(),
    "compiling": set(),
    # compiled variants of a function without the branches a run never takes
    "variants": set(),
    "params": set(),
    "plant": {"params"},
    # the observers: settings, records and compiled steps on the plant's records
    "observers": {"params", "plant"},
    # the engine drives the Controller interface, which lives in control/base.py, and runs
    # an observer's step in the loop
    "engine": {"params", "plant", "observers", "control.base"},
    "control": {"params", "plant"},
    "analysis": {"params", "plant", "observers", "engine", "control"},
    # the record of a run (controller reference, scenario, motors) that --from-result replays
    "runs": {"params", "plant", "engine", "control"},
    "report": {"params", "plant", "observers", "engine", "control", "analysis", "runs"},
    # C export of the built-in controllers, its host build (PIL) and its cost on a target
    "export": {"params", "plant", "engine", "control"},
    "cli": {
        "params",
        "plant",
        "observers",
        "engine",
        "control",
        "analysis",
        "report",
        "api",
        "outdir",
        "runs",
        "export",
    },
    "api": {
        "params",
        "plant",
        "observers",
        "engine",
        "control",
        "analysis",
        "report",
        "outdir",
        "runs",
    },
}


def _layer(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py") if rel.parts[0] != "__init__.py" else ""


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for n in names:
            parts = n.split(".")
            if parts[0] == "pmsmlab" and len(parts) > 1:
                out.add(".".join(parts[1:3]))
    return out


MODULES = sorted(p for p in SRC.rglob("*.py") if _layer(p))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SRC)) for p in MODULES])
def test_imports_point_down(path: Path) -> None:
    layer = _layer(path)
    ok = ALLOWED[layer] | {layer, "files", "errors", "packed", "user_code", "compiling", "variants"}
    bad = {m for m in _imports(path) if m not in ok and m.split(".")[0] not in ok}
    assert not bad, f"{path.relative_to(SRC)} ({layer}) imports {sorted(bad)}"


def test_engine_and_below_never_import_report_or_cli() -> None:
    for path in MODULES:
        if _layer(path) in (
            "files",
            "errors",
            "params",
            "plant",
            "observers",
            "engine",
            "control",
            "analysis",
        ):
            assert not {m.split(".")[0] for m in _imports(path)} & {"report", "cli", "api"}, path


def test_the_table_agrees_with_the_order() -> None:
    """Every layer of the table may import only layers below it in ORDER, or the bottom."""
    assert set(ALLOWED) == set(ORDER) | set(BOTTOM)
    for layer in ORDER:
        for dep in ALLOWED[layer]:
            top = dep.split(".")[0]
            assert top in BOTTOM or ORDER.index(top) < ORDER.index(layer), (layer, dep)
    for layer in BOTTOM:
        assert all(dep in BOTTOM for dep in ALLOWED[layer]), layer


def test_the_readme_layout_states_the_same_order() -> None:
    """The README's "Layout" section lists the layers in ORDER and the bottom modules."""
    text = README.read_text(encoding="utf-8")
    layout = text[text.index("## Layout") :]
    line = next(ln for ln in layout.splitlines() if ln.startswith("Layers, bottom up:"))
    named = [w.strip(" .`/") for w in line.removeprefix("Layers, bottom up:").split(",")]
    assert named == ORDER, line
    for name in BOTTOM:
        assert f"{name}.py" in layout, name
    for name in ORDER:
        assert f"  {name}/" in layout or f"  {name}.py" in layout, name


def test_the_readme_layout_names_only_modules_that_exist() -> None:
    """Every ``name.py`` the README's "Layout" tree names under a package is a module of
    that package (``robustness*.py`` a pattern matching one at least), so a module moved or
    split cannot leave the tree describing the old one."""
    text = README.read_text(encoding="utf-8")
    layout = text[text.index("## Layout") :]
    tree = layout[layout.index("src/pmsmlab/") : layout.index("tests/ ")]
    package, named = "", []
    for line in tree.splitlines()[1:]:
        head = line[2:14].strip()
        if head.endswith("/"):
            package = head.rstrip("/")
        elif head.endswith(".py") or head.endswith(".py,"):
            package = ""  # a top-level module's line
        for word in re.findall(r"[\w*]+\.py", line[14:] if head else line):
            named.append((package, word))
    assert len(named) > 20, named
    for package, word in named:
        folder = SRC / package if package else SRC
        found = list(folder.glob(word)) or list(SRC.glob(word))
        assert found, f"README Layout names {word} under {package or 'src/pmsmlab'}/"
